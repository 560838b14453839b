"""A run's summary: per-cycle KPIs from the plant, their means over completed cycles, and the run's facts.

:func:`summarise` is what the runner (:mod:`ruledsl.run.loop`) calls once the loop has ended.
"""

from __future__ import annotations

import math
import time
from typing import Any

from .timeouts import run_warnings

__all__ = ["NOT_AVERAGED", "averages", "summarise"]


NOT_AVERAGED = {"cycle", "completed", "start_s", "phase_durations_s"}


def summarise(rec, st: Any, spec: Any, pspec, compiled, machine, site, params, wall0) -> dict:
    """The run's ``summary.json`` (plus ``"_frame"``, the time series, for the writers).

    ``rec`` is the run's :class:`~ruledsl.run.record.Recorder`, ``st`` the loop's state (its
    cycles, failure, stop reason and wall times), ``spec`` the :class:`~ruledsl.run.loop.RunSpec`,
    ``pspec`` the plant's spec (its ``kpis`` hook gives the per-cycle KPIs).
    """
    from ..report.operability import operability
    from ..version import __version__

    rate = float(spec.rate)
    df = rec.frame()
    kpis, kpi_error = pspec.kpis, None  # a callable (PlantSpec refuses anything else) or None
    cycles = []
    for c in st.cycles:
        n_rows = sum(c.counts.values())
        if n_rows == 0 and not c.completed:
            continue
        entry: dict[str, Any] = {
            "cycle": c.number,
            "completed": c.completed,
            "start_s": c.start_k / rate,
            "cycle_time_s": n_rows / rate,
            "phase_durations_s": {p: n / rate for p, n in c.counts.items()},
        }
        if kpis is not None:
            try:
                extra = kpis(df.iloc[c.start_row : c.start_row + n_rows], machine=machine, site=site, rate=rate)
                for key, v in dict(extra).items():
                    entry.setdefault(key, v)
            except Exception as exc:  # noqa: BLE001 - a KPI bug must not lose the run
                from ..errors import environment_error

                kpi_error = f"KPIs of cycle {c.number}: {type(exc).__name__}: {exc}"
                st.environment = st.environment or environment_error(exc)  # a lazy hook's import failed
        cycles.append(entry)
    done = [c for c in cycles if c["completed"]]
    summary: dict[str, Any] = {
        "completed": st.failure is None,
        "failure": st.failure,
        "stop_reason": st.stop or st.failure,
        "ruleset": str(spec.ruleset) if spec.ruleset is not None else None,
        "ruleset_name": getattr(compiled, "name", None),
        "plant": pspec.name,
        "machine": getattr(machine, "name", spec.machine),
        "site": getattr(site, "name", spec.site),
        "seed": spec.seed,
        **({"operator": spec.operator, "operator_seed": spec.operator_seed} if spec.operator is not None else {}),
        "rate_hz": rate,
        "cycles_requested": spec.cycles,
        "cycles_completed": len(done),
    }
    # a KPI function may name keys that are instants or labels, not amounts: no mean of those;
    # and keys that are settings of the run, the same in every cycle: their value, not a mean
    skip = set(getattr(kpis, "not_averaged", ()) or ())
    same = set(getattr(kpis, "per_run", ()) or ())
    summary.update(averages(done, skip, same))
    continuous = [i.name for i in pspec.inputs if i.choices is None]
    summary["operability"] = operability(df, continuous, 1.0 / rate) if len(df) else None
    warnings = run_warnings(compiled, params, st.taken, cycles, getattr(kpis, "delivered", None))
    for c in cycles:
        c["warnings"] = [w["message"] for w in warnings if w["cycle"] == c["cycle"]]
    summary["cycles"] = cycles
    summary["warnings"] = warnings  # time-outs that drove the run, cycles that delivered nothing
    summary["params"] = dict(params)
    summary["sets"] = {str(k): v for k, v in spec.sets.items()}
    sim = sum(sum(c.counts.values()) for c in st.cycles) / rate
    summary["simulated_time_s"] = sim
    summary["wall_time_s"] = time.perf_counter() - wall0
    summary["wall_time_setup_s"] = st.setup_wall_s  # plant, configs, ruleset, params
    summary["wall_time_loop_s"] = st.loop_wall_s
    # simulated time over the co-simulation loop's wall time (plant + operator + recorder) ...
    summary["real_time_factor"] = sim / st.loop_wall_s if st.loop_wall_s > 0 else None
    # ... and over the whole call (setup, lazy imports in a fresh process, writing the data files)
    summary["real_time_factor_run"] = sim / summary["wall_time_s"] if summary["wall_time_s"] > 0 else None
    summary["rows"] = len(df)
    summary["ruledsl_version"] = __version__
    if kpi_error:
        summary["kpi_error"] = kpi_error
    if st.detail:
        summary["failure_traceback"] = st.detail
    if st.environment:  # a sweep does not keep such a run as a result (see ruledsl.studies.executors.execute)
        summary["environment_error"] = True
    summary["_frame"] = df  # removed before writing; handed to the figure and file writers
    return summary


def averages(done: list[dict], skip: set[str] = frozenset(), same: set[str] = frozenset()) -> dict[str, Any]:
    """Means over completed cycles of every numeric per-cycle key, and of the phase durations.

    A key in ``same`` is a setting of the run (``particles``): the first completed cycle's value,
    as it is (an integer stays an integer).
    """
    out: dict[str, Any] = {}
    keys: list[str] = []
    for c in done:
        for key in c:
            if key not in NOT_AVERAGED and key not in skip and key not in keys:
                keys.append(key)
    for key in keys:
        vals = [c.get(key) for c in done]
        if key in same:
            out[key] = next((v for v in vals if v is not None), None)
            continue
        if not all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals):
            continue  # lists, texts, flags: per cycle only
        nums = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
        out[key] = sum(nums) / len(nums) if nums else None
    phases: list[str] = []
    for c in done:
        for p in c["phase_durations_s"]:
            if p not in phases:
                phases.append(p)
    out["phase_durations_s"] = (
        {p: sum(c["phase_durations_s"].get(p, 0.0) for c in done) / len(done) for p in phases} if done else {}
    )
    if not done:
        out.setdefault("cycle_time_s", None)
    return out
