"""The co-simulation runner: a compiled operator drives a plant on a fixed grid, everything recorded.

``run(RunSpec(...))`` loads the machine and site through the plant's ``config_loader``, compiles the
ruleset against the plant's spec, and then, for ``k = 0, 1, ...`` at ``t = k / rate`` (computed from
the integer, never accumulated):

1. the operator reads the observation at ``t`` and returns its inputs (``op.step``);
2. coming back to the initial phase from another phase ends a cycle (the first starts at
   ``t = 0``; a transition of the initial phase to itself restarts the phase, not the cycle);
   entering a ``final`` phase ends the cycle and the run; after ``cycles`` cycles the run stops;
3. the inputs are clamped to the plant's ranges and recorded with the observation (one row);
4. the plant holds them over ``[t, t + 1/rate)`` (split into equal sub-steps when ``1/rate`` is
   larger than the plant's ``max_step``).

A run *fails* (``completed: false`` with a ``failure`` reason, not an exception) when the operator
stays in one phase longer than ``phase_time_limit`` ("operator stuck in phase 'fill' for 60 s";
every phase entry restarts that clock, a taken transition of a phase to itself included),
when the whole run exceeds ``cycle_time_limit`` per requested cycle, when the plant reports
``failed`` (a NaN, a solver failure, a tipped machine), returns a non-finite value, raises, or the
operator produces a NaN.  Whatever happens, the rows so far are written (``timeseries.parquet``,
then ``summary.json``, then figures, each atomically); Ctrl-C writes them with
``failure: "interrupted"`` and raises :class:`RunInterrupted` (a KeyboardInterrupt carrying the
summary).  Mistakes found before the first step (a bad config, an unknown param, a broken rule
file) raise a :class:`~ruledsl.errors.RuledslError` and write nothing.

The runner knows nothing of wheel loaders: KPIs per cycle (``spec.kpis``), figures
(``spec.figures``), config loading (``spec.config_loader``) and extra artifacts (a plant's optional
``artifacts(out_dir)``, which may also take ``progress=callable(stage, step, steps)``) come from the
plant.  It adds what is generic: cycle and phase times, the
operability measures of :mod:`ruledsl.report.operability`, and the bookkeeping of the run.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
import traceback
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import PlantError, RuledslError, RunError
from ..lang.runtime.driven import DrivenOperator
from ..plant.control import ControlStep
from .record import Recorder, write_json, write_parquet
from .setup import load_configs, load_ruleset, resolve_params
from .spec import RunSpec
from .summary import summarise
from .timeouts import Taken

__all__ = ["CONFIG", "SUMMARY", "TIMESERIES", "RunInterrupted", "RunSpec", "run", "run_frame"]

TIMESERIES = "timeseries.parquet"
SUMMARY = "summary.json"
CONFIG = "config.json"
PROGRESS_EVERY_S = 0.2  # simulated seconds between progress reports


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: the files are written; ``summary`` says ``failure: "interrupted"``."""

    def __init__(self, summary: dict):
        super().__init__("interrupted")
        self.summary = summary


@dataclass
class _Cycle:
    number: int
    start_k: int
    start_row: int
    end_k: int | None = None
    end_row: int | None = None
    completed: bool = False
    counts: dict[str, int] = field(default_factory=dict)  # rows per phase


@dataclass
class _State:
    """What the loop leaves behind, complete or not."""

    k: int = 0
    failure: str | None = None
    stop: str | None = None
    detail: str | None = None  # a traceback for unexpected exceptions
    environment: bool = False  # the failure was the environment's (an import error...), not the run's
    interrupted: bool = False
    cycles: list[_Cycle] = field(default_factory=list)
    taken: list = field(default_factory=list)  # ruledsl.run.timeouts.Taken: every transition seen taken
    loop_wall_s: float = 0.0
    setup_wall_s: float = 0.0


def run(
    spec: RunSpec,
    *,
    plant: Any = None,
    progress: Callable[[dict], None] | None = None,
    compiled: Any = None,
    prepare_out: Callable[[Path], Any] | None = None,
) -> dict:
    """Carry out one run and return its summary (also written to ``spec.out/summary.json``).

    ``plant``: an already built plant to reuse (it is reset, not closed); by default one is built
    from ``spec.plant`` and closed at the end.  ``compiled``: an already loaded ruleset (what
    ``ruledsl.load`` returns) to skip parsing.  ``progress(info)`` is called a few times per
    simulated second with ``t``, ``cycle``, ``cycles``, ``phase`` and ``wall_s``; while the
    figures and the plant's artifacts are written, with ``stage`` (what is being written) and,
    where the writer counts, ``step`` of ``steps``; and once at the end with ``done: True``.
    ``prepare_out(out)`` is called once every setting has been checked, before anything is written
    into ``spec.out`` (the command claims the directory there: a refused setting then leaves an
    earlier run's outputs alone, also with ``--overwrite``).
    """
    return run_frame(spec, plant=plant, progress=progress, compiled=compiled, prepare_out=prepare_out)[0]


def run_frame(
    spec: RunSpec,
    *,
    plant: Any = None,
    progress: Callable[[dict], None] | None = None,
    compiled: Any = None,
    prepare_out: Callable[[Path], Any] | None = None,
) -> tuple[dict, Any]:
    """:func:`run`, returning ``(summary, time series as a pandas DataFrame)``; the frame's
    ``attrs["units"]`` maps its columns to their units (as the Parquet file's field metadata)."""
    wall0 = time.perf_counter()
    spec.validate()
    own = plant is None
    if own:
        from ..plant.interface import load_plant

        factory = load_plant(spec.plant)
        try:
            plant = factory(**dict(spec.plant_options))
        except TypeError as exc:
            raise PlantError(f"cannot build plant {spec.plant!r} with options {spec.plant_options!r}: {exc}") from None
    try:
        pspec = plant.spec
        machine, site = load_configs(pspec, spec.machine, spec.site, spec.sets)
        if compiled is None:
            compiled = load_ruleset(spec.ruleset, pspec)
        given = spec.params
        if spec.operator is not None:  # one operator drawn from a profile (ruledsl.studies.profiles)
            from ..studies.profiles import operator_params

            given = operator_params(spec.operator, spec.operator_seed, given, compiled)
        params = resolve_params(compiled, given)
        if spec.trace:
            from ..lang.compile import compile_traced

            compiled = compile_traced(compiled)
        op = compiled.operator(params)
        if spec.out is not None:  # a bad --out must fail now, not after a long simulation
            if prepare_out is not None:
                prepare_out(Path(spec.out))
            _make_dir(Path(spec.out))  # (and a refused setting leaves no empty directory behind)
        setup_s = time.perf_counter() - wall0
        rec, state = _simulate(plant, op, machine, site, spec, progress)
        state.setup_wall_s = setup_s
        with _deferred_interrupt() as interrupted:  # Ctrl-C now waits until the data is on disk
            summary = summarise(rec, state, spec, pspec, compiled, machine, site, params, wall0)
            df = summary.pop("_frame")
            units = _units(pspec, compiled)
            _write_data(df, summary, spec, machine, site, units)
            df.attrs["units"] = units
        late = interrupted()
        if _write_extras(df, summary, spec, pspec, plant, machine, site, skip_figures=state.interrupted or late,
                         progress=progress):
            late = True
        if late and not state.interrupted:
            state.interrupted = True  # the run itself finished: completed stays as it is
    finally:
        if own:
            plant.close()
    if progress is not None:
        progress({"done": True, "t": summary["simulated_time_s"], "wall_s": summary["wall_time_s"]})
    if state.interrupted:
        raise RunInterrupted(summary)
    return summary, df


# ---------------------------------------------------------------------------------------------
# The loop


def _first_bad(obs: dict[str, float]) -> tuple[str, float] | None:
    for name, v in obs.items():
        if not math.isfinite(v):
            return name, v
    return None


def _simulate(plant, op: DrivenOperator, machine, site, spec: RunSpec, progress) -> tuple[Recorder, _State]:
    pspec = plant.spec
    rate = float(spec.rate)
    control = ControlStep(pspec, rate)
    phase_limit_k = max(1, round(spec.phase_time_limit * rate))
    total_limit_k = max(1, round(spec.cycle_time_limit * spec.cycles * rate))
    every = max(1, round(PROGRESS_EVERY_S * rate))

    st = _State()
    rec: Recorder | None = None
    u: dict[str, Any] | None = None
    t = 0.0
    wall0 = time.perf_counter()
    try:
        r = plant.reset(machine, site, seed=spec.seed)
        op.reset()
        initial = op.phase
        prev = initial
        phase_entry_k = 0
        entries = op.transitions  # phase entries so far: sees a phase re-enter itself
        cyc = _Cycle(1, 0, 0)
        st.cycles.append(cyc)
        k = 0
        n_rows = 0  # rows of ordinary steps (a failed plant's last observation is one more)
        while True:
            st.k = k
            t = k / rate
            obs = r.observation()
            if not math.isfinite(sum(obs.values())):
                name, v = _first_bad(obs) or ("?", math.nan)
                st.failure = f"plant returned a non-finite value: {name} = {v} at t = {t:.3f} s"
                if rec is not None and u is not None:
                    rec.add(t, prev, cyc.number, u, obs, op.values)
                break
            raw = op.step(t, obs)
            phase = op.phase
            now = op.transitions
            entered = now != entries  # a transition was taken, possibly of the phase to itself
            entries = now
            if entered or phase != prev:
                if entered:  # for the warnings: which stays a time-out ended (ruledsl.run.timeouts)
                    st.taken.append(Taken(cyc.number, t, prev, phase, t - phase_entry_k / rate))
                phase_entry_k = k  # the stuck detector times each stay from its entry
            if phase != prev or k == 0:  # whether a phase is final changes only with the phase
                final = bool(op.final)
                if final or (phase == initial and phase != prev):
                    _close(cyc, k, n_rows)
                    done = sum(c.completed for c in st.cycles)
                    if final:
                        st.stop = f"operator entered final phase {phase!r}"
                        break
                    if done >= spec.cycles:
                        st.stop = f"{done} cycle(s) done"
                        break
                    cyc = _Cycle(cyc.number + 1, k, n_rows)
                    st.cycles.append(cyc)
                prev = phase
            u, nan_name = control.clamp(raw)
            if nan_name is not None:
                st.failure = f"operator output {nan_name!r} is NaN at t = {t:.3f} s (phase {phase!r})"
                break
            values = op.values
            if rec is None:
                rec = Recorder(pspec.inputs, pspec.signals, list(op.value_names))
            rec.add(t, phase, cyc.number, u, obs, values)
            n_rows += 1
            cyc.counts[phase] = cyc.counts.get(phase, 0) + 1
            if progress is not None and k % every == 0:
                progress({"t": t, "cycle": cyc.number, "cycles": spec.cycles, "phase": phase,
                          "wall_s": time.perf_counter() - wall0})
            if k + 1 - phase_entry_k >= phase_limit_k:
                st.failure = f"operator stuck in phase {phase!r} for {spec.phase_time_limit:g} s"
                k += 1
                break
            if k + 1 >= total_limit_k:
                st.failure = (
                    f"time limit: {spec.cycles} cycle(s) not done after {total_limit_k / rate:g} s "
                    f"({spec.cycle_time_limit:g} s per cycle)"
                )
                k += 1
                break
            r = control.advance(plant, u)
            k += 1
            if r.status == "failed":
                st.failure = f"plant failed at t = {r.t:.3f} s: {r.reason or 'no reason given'}"
                rec.add(k / rate, phase, cyc.number, u, r.observation(), values)
                break
            if r.status == "terminated":
                st.stop = f"plant terminated at t = {r.t:.3f} s" + (f": {r.reason}" if r.reason else "")
                break
    except KeyboardInterrupt:
        st.failure = "interrupted"
        st.interrupted = True
    except RuledslError as exc:
        st.failure = f"{type(exc).__name__} at t = {t:.3f} s: {exc}"
    except Exception as exc:  # noqa: BLE001 - a bug in a plant or operator must not lose the rows so far
        from ..errors import environment_error

        st.failure = f"{type(exc).__name__} at t = {t:.3f} s: {exc}"
        st.detail = traceback.format_exc()
        st.environment = environment_error(exc)
    st.loop_wall_s = time.perf_counter() - wall0
    if rec is None:
        rec = Recorder(pspec.inputs, pspec.signals, [])
    last = st.cycles[-1] if st.cycles else None
    if last is not None and last.end_k is None:
        _close(last, st.k, _rows_of(last), completed=False)
    return rec, st


def _rows_of(c: _Cycle) -> int:
    return c.start_row + sum(c.counts.values())


def _close(c: _Cycle, k: int, row: int, completed: bool = True) -> None:
    c.end_k = k
    c.end_row = row
    c.completed = completed and sum(c.counts.values()) > 0


# ---------------------------------------------------------------------------------------------
# Writing


@contextmanager
def _deferred_interrupt():
    """Hold SIGINT while the block runs (main thread only); yields ``() -> bool``: was there one?"""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    hits: list[int] = []
    try:
        old = signal.signal(signal.SIGINT, lambda signum, frame: hits.append(signum))
    except (ValueError, OSError):  # no signals here (embedded interpreter)
        yield lambda: False
        return
    try:
        yield lambda: bool(hits)
    finally:
        signal.signal(signal.SIGINT, old)


def _units(pspec, compiled) -> dict[str, str]:
    """Column -> unit for the time series: the plant's spec, the runner's columns, the lets."""
    from .columns import column_units

    return column_units(pspec, getattr(compiled, "let_units", None))


def _write_data(df, summary: dict, spec: RunSpec, machine, site, units: dict[str, str] | None = None) -> None:
    """timeseries.parquet (with each column's unit), config.json and summary.json, atomically, in that order."""
    if spec.out is None:
        return
    out = Path(spec.out)
    _make_dir(out)
    files: list[str] = []
    try:
        if spec.keep_timeseries:
            write_parquet(out / TIMESERIES, df, units)
            files.append(TIMESERIES)
        write_json(out / CONFIG, {"run": _spec_dict(spec), "machine": _dump(machine), "site": _dump(site)})
        files += [CONFIG, SUMMARY]
        summary["outputs"] = files
        write_json(out / SUMMARY, summary)
    except OSError as exc:
        raise RunError(f"cannot write the results into {str(out)!r}: {exc.strerror or exc}") from None


def _make_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunError(f"cannot create the output directory {str(out)!r}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK):
        raise RunError(f"the output directory {str(out)!r} is not writable")


def _takes_progress(fn) -> bool:
    import inspect

    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return "progress" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def _write_extras(df, summary: dict, spec: RunSpec, pspec, plant, machine, site, *, skip_figures: bool,
                  progress: Callable[[dict], None] | None = None) -> bool:
    """Figures and the plant's artifacts, then summary.json again.  True if Ctrl-C cut them short.

    A failing figure or artifact is recorded in the summary (``figure_error``, ``artifact_error``)
    and never loses the data written before.  ``progress`` hears ``{"stage": "figures"}`` and,
    from a plant whose ``artifacts(out_dir, progress=...)`` reports, ``{"stage": NAME, "step": i,
    "steps": n}``.
    """
    if spec.out is None:
        return False
    out = Path(spec.out)
    changed = interrupted = False

    def stage(name: str, step: int | None = None, steps: int | None = None) -> None:
        if progress is not None:
            progress({"stage": name} if steps is None else {"stage": name, "step": step, "steps": steps})

    if spec.figures and not skip_figures and len(df):
        t0 = time.perf_counter()
        stage("figures")
        try:
            draw = pspec.resolve("figures")
            if draw is not None:
                os.environ.setdefault("MPLBACKEND", "Agg")
                paths = draw(df, summary, out, machine=machine, site=site) or []
                summary["figures"] = [Path(p).name for p in paths]
                changed = True
            if spec.trace and "trace.transition" in df.columns:  # which rules acted (ruledsl.report.activity)
                from ..report.activity import draw_rule_activity

                drawn = draw_rule_activity(df, load_ruleset(spec.ruleset, pspec), out, spec.rate)
                summary["figures"] = [*summary.get("figures", []), *([drawn.name] if drawn else [])]
                changed = True
        except KeyboardInterrupt:
            summary["figure_error"] = "interrupted"
            changed = interrupted = True
        except Exception as exc:  # noqa: BLE001 - a figure bug must not lose the data
            summary["figure_error"] = f"{type(exc).__name__}: {exc}"
            changed = True
        summary["wall_time_figures_s"] = time.perf_counter() - t0
    artifacts = getattr(plant, "artifacts", None)
    if callable(artifacts):
        try:
            written = artifacts(out, progress=stage) if progress is not None and _takes_progress(artifacts) \
                else artifacts(out)
            summary["artifacts"] = [Path(p).name for p in (written or [])]
        except KeyboardInterrupt:
            summary["artifact_error"] = "interrupted"
            interrupted = True
        except Exception as exc:  # noqa: BLE001 - same for the plant's own artifacts
            summary["artifact_error"] = f"{type(exc).__name__}: {exc}"
        changed = True
    if changed:
        with _deferred_interrupt() as late:
            write_json(out / SUMMARY, summary)
        interrupted = interrupted or late()
    return interrupted


def _dump(model: Any) -> Any:
    dump = getattr(model, "model_dump", None)
    return dump(mode="json") if callable(dump) else model


def _spec_dict(spec: RunSpec) -> dict:
    d = asdict(spec)
    for key in ("ruleset", "out"):
        if d[key] is not None:
            d[key] = str(d[key])
    return d
