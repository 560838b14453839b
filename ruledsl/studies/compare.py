"""``ruledsl compare``: the same unchanged rules on several machines, side by side.

The paper's purpose in one command: run one ruleset on machine A, B, ... (same site, seed, cycles,
params) and report what changed.  It compares rule files as well (``--ruleset A --ruleset B``: every
file on every machine), and operators: with operator profiles (``--operator novice --operator
expert --operators N``) every (rule file, machine) is driven by N operators of each profile, and
its KPIs are their means.  Writes into the output directory

* ``runs/<name>/``: each run's full output (time series, summary, figures), as ``ruledsl run``
  (``runs/<name>/op<seed>/`` for each operator of a profile); a name joins the parts that vary
  with ``+`` (``short_loading_cycle+medium+novice``);
* ``comparison.json``: a list, one object per name: ``name``, ``machine_ref``, ``ruleset`` and the
  run's summary keys (with profiles: ``operator``, ``operator_seeds``, every operator's summary
  under ``operators`` and the KPIs' means);
* ``comparison.md``: a table of the KPIs with the change against the first in percent, and with
  profiles each KPI's spread over the operators (mean, std, P10, P90);
* ``kpi_bars.png``: every KPI relative to the first machine (generic, any plant); with profiles
  ``kpi_spread.png``, the KPI distributions per profile and machine;
* the plant's own comparison figures (``PlantSpec.compare_figures``; the wheel loader draws the
  engine load duty of all machines on one chart and an engine-speed histogram).

A run that fails stays in the comparison with ``completed: false`` and its reason.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..files import write_text
from ..run.setup import load_configs
from ..run.spec import RunSpec
from .executors import DEFAULT_RUNNER, RunTask, execute, plant_for
from .store import summary_columns

__all__ = ["Entry", "compare", "comparison_markdown", "entries", "kpi_table", "machine_labels"]

# Summary values that describe the run (or the computer) rather than measure the machine.
NOT_KPIS = ("seed", "rate_hz", "completed", "cycles_requested", "rows", "real_time_factor", "real_time_factor_run",
            "operability.dead_band")
NOT_KPI_PREFIXES = ("wall_time", "summary.wall_time", "params.", "n_outputs", "n_figures", "n_artifacts")


def machine_labels(refs: Sequence[str]) -> list[str]:
    """Short unique names: a built-in's name, a file's stem; repeats get ``-2``, ``-3``."""
    labels: list[str] = []
    for ref in refs:
        base = Path(ref).stem if (os.sep in ref or ref.endswith(".toml")) else ref
        label, k = base, 2
        while label in labels:
            label, k = f"{base}-{k}", k + 1
        labels.append(label)
    return labels


def headline_names(spec: Any) -> tuple[str, ...]:
    """The names of the plant's headline KPIs (``PlantSpec.headline``), in its order."""
    return tuple(k.name for k in getattr(spec, "headline", ()))


def kpi_table(summaries: Mapping[str, Mapping[str, Any] | None], spec: Any = None) -> dict[str, dict[str, float | None]]:
    """KPI name -> {machine name -> value}, numeric values only, the plant's headline KPIs first.

    ``spec`` (a PlantSpec) gives the headline and the KPIs derived from others
    (``PlantSpec.derived_kpis``); without it the KPIs keep the summaries' order.
    """
    order = headline_names(spec)
    derive = getattr(spec, "derived_kpis", None)
    flat: dict[str, dict[str, Any]] = {}
    for name, s in summaries.items():
        cols = summary_columns(s or {}, ())
        if derive is not None:
            for k, v in derive(cols).items():
                cols.setdefault(k, v)  # the plant's own value wins
        flat[name] = cols
    keys: list[str] = []
    for cols in flat.values():
        for k, v in cols.items():
            if (k not in keys and k not in NOT_KPIS and not k.startswith(NOT_KPI_PREFIXES)
                    and isinstance(v, (int, float)) and not isinstance(v, bool)):
                keys.append(k)
    ordered = [k for k in order if k in keys] + [k for k in keys if k not in order]
    return {k: {name: _num(flat[name].get(k)) for name in summaries} for k in ordered}


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def _change(a: float | None, b: float | None) -> str:
    if a is None or b is None:
        return "n/a"
    if a == 0:
        return "0.0 %" if b == 0 else "n/a"
    return f"{(b - a) / abs(a) * 100:+.1f} %"


def _fmt(v: float | None) -> str:
    if v is None:
        return "-"
    if v.is_integer() and abs(v) < 1e6:
        return f"{v:.0f}"
    if 0.01 <= abs(v) < 1e6:
        return f"{v:.4g}" if abs(v) < 10 else f"{v:.1f}"
    return f"{v:.3e}"


def comparison_markdown(summaries: Mapping[str, Mapping[str, Any] | None], refs: Mapping[str, str],
                        ruleset: str, spec: Any = None) -> str:
    """The comparison table: one row per KPI, a column per machine, then each change against the first."""
    names = list(summaries)
    first = names[0]
    table = kpi_table(summaries, spec)
    lines = [f"# Comparison: `{ruleset}`", ""]
    for name in names:
        s = summaries[name] or {}
        state = "completed" if s.get("completed") else f"**failed**: {s.get('failure') or 'no summary'}"
        lines.append(f"- **{name}** (`{refs[name]}`): {state}")
    lines += ["", "| KPI | " + " | ".join(names) + " | "
              + " | ".join(f"{n} vs {first}" for n in names[1:]) + " |"]
    lines.append("|---" * (1 + len(names) + len(names) - 1) + "|")
    for kpi, row in table.items():
        cells = [_fmt(row[n]) for n in names] + [_change(row[first], row[n]) for n in names[1:]]
        lines.append(f"| {kpi} | " + " | ".join(cells) + " |")
    lines += ["", (f"Changes are (machine - {first}) / |{first}| in percent; `-` is a value the run "
                   "did not produce."), ""]
    return "\n".join(lines)


def draw_kpi_bars(summaries: Mapping[str, Mapping[str, Any] | None], out_dir: Path, spec: Any = None) -> Path:
    """The plant's headline KPIs (``spec.headline``) of every other machine as a change against the first.

    A plant whose summaries have fewer than three of them gets the first twelve KPIs instead.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summaries)
    full = {k: row for k, row in kpi_table(summaries, spec).items() if row[names[0]] not in (None, 0.0)}
    kpis = [k for k in headline_names(spec) if k in full]
    if len(kpis) < 3:
        kpis = list(full)[:12]
    others = names[1:]
    fig, ax = plt.subplots(figsize=(7.0, 1.2 + 0.42 * len(kpis) * max(1, len(others))))
    height = 0.8 / max(1, len(others))
    for i, name in enumerate(others):
        vals = [100.0 * (full[k][name] - full[k][names[0]]) / abs(full[k][names[0]])
                if full[k][name] is not None else 0.0 for k in kpis]
        ys = [j + (i - (len(others) - 1) / 2) * height for j in range(len(kpis))]
        bars = ax.barh(ys, vals, height, label=name)
        for bar, v in zip(bars, vals):
            ax.annotate(f"{v:+.1f} %", (v, bar.get_y() + bar.get_height() / 2), xytext=(3 if v >= 0 else -3, 0),
                        textcoords="offset points", va="center", ha="left" if v >= 0 else "right", fontsize=7)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(range(len(kpis)))
    ax.set_yticklabels(kpis, fontsize=8)
    ax.invert_yaxis()
    lo, hi = ax.get_xlim()
    ax.set_xlim(lo - 0.15 * (hi - lo), hi + 0.15 * (hi - lo))  # room for the labels
    ax.set_xlabel(f"change against {names[0]} [%]")
    ax.set_title("KPIs, same rules on each machine")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path = out_dir / "kpi_bars.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class Entry:
    """One column of a comparison: a rule file on a machine, driven by one operator or a profile's."""

    label: str
    ruleset: str
    machine_ref: str | None
    profile: str | None = None


def entries(rulesets: Sequence[str], machines: Sequence[str | None], profiles: Sequence[str] = ()) -> list[Entry]:
    """Every (rule file, machine, profile), labelled by the parts that vary (joined with ``+``)."""
    r_labels = machine_labels([Path(r).stem for r in rulesets])
    m_labels = machine_labels([m if m is not None else "default" for m in machines])
    p_labels = machine_labels([Path(p).stem for p in profiles]) if profiles else [None]
    out = []
    for r, rl in zip(rulesets, r_labels):
        for m, ml in zip(machines, m_labels):
            for p, pl in zip(list(profiles) or [None], p_labels):
                parts = [rl] if len(rulesets) > 1 else []
                parts += [ml] if len(machines) > 1 or len(rulesets) == 1 else []
                parts += [pl] if pl is not None else []
                out.append(Entry("+".join(parts), str(r), m, p))
    return out


def compare(base: RunSpec | str | os.PathLike | Sequence[str], machines: Sequence[str | None],
            out_dir: str | os.PathLike, *, rulesets: Sequence[str] = (), operators: Sequence[str] = (),
            samples: int = 1, figures: bool = True, run_figures: bool | None = None, runner: str = DEFAULT_RUNNER,
            log=None, prepare_out=None, **settings: Any) -> list[dict[str, Any]]:
    """Run every rule file on every machine and write the comparison; return comparison.json's list.

    ``base`` is the :class:`~ruledsl.run.spec.RunSpec` every run starts from (its rule file, plant,
    site, cycles, params, sets, seed, rate ...); each column of the comparison changes its machine
    (``machines``), its rule file (``rulesets``, compared with each other) or its operator.  For
    the keyword style of before, ``base`` may be the rule file (or the list of them) and
    ``settings`` RunSpec fields (``plant=..., cycles=...``; None keeps the default).
    ``operators`` names operator profiles (``base.operator`` is one): every (rule file, machine)
    is then driven by ``samples`` operators of each (operator seeds ``base.operator_seed`` ...),
    its KPIs are their means, and ``comparison.md`` adds each KPI's spread over them (mean, std,
    P10, P90; :mod:`ruledsl.spread`).  ``figures`` draws the comparison figures; ``run_figures``
    (default: the same) each run's own, where ``base.figures`` does too.  The runs keep their time
    series as ``base.keep_timeseries`` says (default: yes; the plant's comparison figures read
    them).  ``prepare_out(out_dir)`` is called once the machines,
    the settings and the rule file are checked, before the first run writes anything (the
    command claims the directory there).
    """
    import pandas as pd

    if not isinstance(base, RunSpec):
        files = [base] if isinstance(base, (str, os.PathLike)) else [str(r) for r in base]
        rulesets = [*files, *rulesets]
        base = RunSpec(ruleset=files[0] if files else None, **{k: v for k, v in settings.items() if v is not None})
    elif settings:
        raise TypeError(f"compare() takes the run's settings in its RunSpec, not as {', '.join(settings)}")
    rulesets = [str(r) for r in rulesets] or [str(base.ruleset)]
    if base.operator is not None and not operators:
        operators = [str(base.operator)]
    # each run's figures: the base's unless compare draws none (run_figures: the runs' alone)
    base = replace(base, figures=base.figures and (figures if run_figures is None else run_figures), operator=None)
    machines = list(machines) or [base.machine]
    operator_seed = base.operator_seed
    if samples < 1 or operator_seed < 0:
        raise UsageError("--operators must be at least 1 and --operator-seed at least 0")
    cols = entries(rulesets, machines, operators)
    if len(cols) < 2:
        raise UsageError("compare needs at least two machines, rule files or operator profiles")
    out = Path(out_dir)
    plant_obj = plant_for(base.plant, dict(base.plant_options))
    spec = plant_obj.spec
    seeds = list(range(operator_seed, operator_seed + samples)) if operators else [None]
    given = dict(base.params)
    loaded: dict[str, Any] = {}
    if runner == DEFAULT_RUNNER:  # a broken rule file, a misspelt param or a bad profile stops here
        from ..run.setup import load_ruleset, resolve_params
        from .profiles import operator_params

        for r in rulesets:
            loaded[r] = load_ruleset(r, spec)
            resolve_params(loaded[r], given)
            for prof in operators:
                operator_params(prof, operator_seed, given, loaded[r])

    def task(e: Entry, s: int | None) -> RunTask:
        where = out / "runs" / e.label / (f"op{s}" if s is not None else "")
        run = replace(base, ruleset=e.ruleset, machine=e.machine_ref, operator=e.profile,
                      operator_seed=s if s is not None else 0, out=str(where))
        return RunTask(run_id=e.label if s is None else f"{e.label}/op{s}", spec=run.drawn(), runner=runner)

    tasks = {e.label: [task(e, s) for s in seeds] for e in cols}
    base.validate()  # cycles, rate, seed no run can have stop here, not in every run
    models: dict[str, Any] = {}
    for e in cols:  # a misspelt machine or field stops before any run
        models[e.label], _site = load_configs(spec, e.machine_ref, base.site, dict(base.sets))
    if prepare_out is not None:
        prepare_out(out)
    summaries: dict[str, dict[str, Any] | None] = {}
    per_op: dict[str, list[dict[str, Any]]] = {}
    for e in cols:
        runs = []
        for t in tasks[e.label]:
            if log:
                log(f"compare: running {t.run_id} ...")
            result = execute(t)
            s = result["summary"] or {"completed": False, "failure": result["error"]}
            runs.append(s)
            if log:
                log(f"compare: {t.run_id}: " + ("completed" if s.get("completed") else f"failed: {s.get('failure')}"))
        per_op[e.label] = runs
        summaries[e.label] = runs[0] if seeds == [None] else _mean_summary(runs)
    refs = {e.label: e.machine_ref or "default" for e in cols}
    listing = [{"name": e.label, "machine_ref": e.machine_ref or "default", "ruleset": e.ruleset,
                **({"operator": e.profile, "operator_seeds": seeds, "operators": per_op[e.label]} if e.profile else {}),
                **(summaries[e.label] or {})} for e in cols]
    out.mkdir(parents=True, exist_ok=True)
    written = ["comparison.json", "comparison.md"]
    md = comparison_markdown(summaries, refs, ", ".join(rulesets), spec)
    spread_rows = None
    if operators:
        from .spread import spread_frame, spread_kpis, spread_markdown

        spread_rows = pd.DataFrame([{"entry": e.label, "operator": Path(e.profile).stem,
                                     "machine": refs[e.label], "ruleset": Path(e.ruleset).stem,
                                     **summary_columns(s, ())} for e in cols for s in per_op[e.label]])
        md += "\n" + spread_markdown(spread_frame(spread_rows, ["entry"], spread_kpis(spec)), ["entry"],
                                      f"KPI spread over the {samples} operator(s) of each profile")
    write_text(out / "comparison.json", json.dumps(listing, indent=2, allow_nan=True, default=str))
    write_text(out / "comparison.md", md)
    if figures:
        errors = []
        try:
            written.append(draw_kpi_bars(summaries, out, spec).name)
        except Exception as exc:  # noqa: BLE001 - a figure must never lose the data written above
            errors.append(f"kpi_bars.png: {type(exc).__name__}: {exc}")
        if spread_rows is not None:
            from .spread import draw_spread, spread_kpis

            by = [c for c in ("ruleset", "operator") if spread_rows[c].nunique() > 1 or c == "operator"]
            try:
                written.append(draw_spread(spread_rows, [*by, "machine"], out / "kpi_spread.png",
                                               spread_kpis(spec)).name)
            except Exception as exc:  # noqa: BLE001 - same
                errors.append(f"kpi_spread.png: {type(exc).__name__}: {exc}")
        draw = spec.resolve("compare_figures")
        if draw is not None:
            dfs = {}
            for e in cols:  # the first operator of a profile stands for it in the plant's figures
                ts = Path(tasks[e.label][0].out_dir) / "timeseries.parquet"
                if ts.exists():
                    dfs[e.label] = pd.read_parquet(ts)
            try:
                written += [Path(p).name for p in draw(dfs, summaries, out, machines=models) or []]
            except Exception as exc:  # noqa: BLE001 - same: report, keep the tables
                errors.append(f"{spec.compare_figures}: {type(exc).__name__}: {exc}")
        for e in errors:
            print(f"ruledsl compare: warning: figure failed: {e}", file=sys.stderr)
    from ..run.outdir import record

    record(out, "compare", files=written, dirs=[f"runs/{e.label}" for e in cols])  # what --overwrite removes
    return listing


def _mean_summary(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One entry's summary from its operators' runs: each numeric KPI's mean over the completed ones."""
    from .spread import spread_of

    done = [summary_columns(s, ()) for s in runs if s.get("completed")]
    keys = list(dict.fromkeys(k for cols in done for k, v in cols.items()
                              if isinstance(v, (int, float)) and not isinstance(v, bool)))
    out: dict[str, Any] = {k: spread_of([c.get(k) for c in done])["mean"] for k in keys}
    out["completed"] = len(done) == len(runs)
    if not out["completed"]:
        out["failure"] = f"{len(runs) - len(done)} of {len(runs)} operators' runs failed"
    return out

