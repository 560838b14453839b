"""``ruledsl compare`` and ``ruledsl sweep``: studies of virtual prototypes (see docs/studies.md).

Heavy modules (pandas, matplotlib, dask) are imported inside the commands, so registering these
parsers costs nothing for ``ruledsl check``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import UsageError
from .common import ProgressBar, add_run_options, run_settings
from .lang import add_plant_arg
from .run import (
    add_allow_plant,
    add_overwrite,
    check_plant_arg,
    default_out,
    default_ruleset,
)

__all__ = ["register"]

# RunSpec fields compare declares itself: each column's machine and operators
_COMPARE_OWN = ("machine", "operator", "operator_seed")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..run.outdir import DirLock
    from ..shipped import plan_path
    from ..studies.executors import open_executor
    from ..studies.sweep import load_plan, preflight
    from ..studies.sweep_run import claim_sweep_dir, run_sweep

    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers sizes the local pool; with --scheduler the Dask cluster has its own workers")
    plan = load_plan(plan_path(args.plan))  # a file, or the name of a shipped example plan
    if args.ruleset and "ruleset" in plan.axes:
        raise UsageError(f"the plan {args.plan} has an axis 'ruleset': it names the rule files, so give no RULESET")
    ruleset = args.ruleset or str(default_ruleset())
    # a plant the plan may not load, a broken rule file or a misspelt param stops here, not in every run
    preflight(plan, ruleset, allowed_plants=args.allow_plant)
    out = Path(args.out)
    if args.dry_run:
        return _dry_run(plan, out, plan.fingerprint(ruleset))
    progress = None if args.quiet else ProgressBar(width=28).runs
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {out}: {exc.strerror or exc}") from None
    # The directory first (a second sweep into it, or another run's outputs), then the workers.
    with DirLock(out):
        claim_sweep_dir(out, plan, plan.fingerprint(ruleset), overwrite=args.overwrite or args.restart)
        with open_executor(args.workers, args.scheduler, plant=plan.plant) as handle:
            if not args.quiet:
                print(f"ruledsl sweep: {args.plan} on {handle.describe}", file=sys.stderr)
            report = run_sweep(plan, ruleset, out, handle, keep_timeseries=args.keep_timeseries,
                               retry_failed=args.retry_failed, progress=progress)
    errors = f", {len(report.errors)} not carried out" if report.errors else ""
    print(f"{report.total} runs: {report.skipped} already done, {report.ran} run now "
          f"({report.failed} failed{errors}) in {report.wall_time_s:.1f} s -> {report.table}")
    if report.spread is not None:
        print(report.spread.read_text(encoding="utf-8"))
        print(f"spread over the samples: {report.spread} (and spread.parquet, kpi_spread.png)")
    for rid, err in report.failures[:5]:
        print(f"  failed {rid}: {err.splitlines()[0] if err else ''}")
    if len(report.failures) > 5:
        print(f"  ... and {len(report.failures) - 5} more (see the 'error' column)")
    if report.errors:
        n = len(report.errors)
        print(f"ruledsl sweep: {n} run{'s' if n != 1 else ''} could not be carried out: the environment "
              "failed, not the simulation, so they are not recorded as results and run again when the "
              "sweep resumes", file=sys.stderr)
        for rid, err in report.errors[:5]:
            print(f"  {rid}: {err.splitlines()[0] if err else ''}", file=sys.stderr)
        if n > 5:
            print(f"  ... and {n - 5} more", file=sys.stderr)
        return 1
    return 0


def _dry_run(plan, out: Path, fingerprint: dict) -> int:
    """Print the runs a plan makes (and how many ``out`` already holds) without running any."""
    import json

    from ..studies.sweep import expand
    from ..studies.sweep_run import sweep_dir_problem

    problem = sweep_dir_problem(out, plan, fingerprint)
    if problem:
        print(f"ruledsl sweep: {problem} (the sweep would refuse it)", file=sys.stderr)
    points = expand(plan)
    done: set[str] = set()
    journal = out / "results.jsonl"
    if journal.exists():
        for line in journal.read_text(encoding="utf-8").splitlines():
            try:
                done.add(json.loads(line)["run_id"])
            except (ValueError, KeyError):
                continue
    todo = [p for p in points if p.run_id not in done]
    print(f"{len(points)} runs over {', '.join(plan.axes) or 'no axes'}; "
          f"{len(points) - len(todo)} already in {out}, {len(todo)} to run")
    for p in todo[:10]:
        print(f"  {p.run_id}  " + ", ".join(f"{k}={v!r}" for k, v in p.values.items()))
    if len(todo) > 10:
        print(f"  ... and {len(todo) - 10} more")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from ..studies.compare import compare, entries
    from .run import claim_out

    check_plant_arg(args.plant, args.allow_plant)
    if args.ruleset and args.rulesets:
        raise UsageError("give the rule files either as RULESET or as --ruleset options, not both")
    rulesets = args.rulesets or [args.ruleset or str(default_ruleset())]
    machines = args.machine or []
    if args.operators is not None and not args.operator:
        raise UsageError("--operators N draws N operators of each profile: give --operator PROFILE too")
    if args.operator_seed is not None and not args.operator:
        raise UsageError("--operator-seed picks the operators of a profile: give --operator PROFILE too")
    if args.operator:
        from ..studies.profiles import profile_path

        for p in args.operator:
            profile_path(p)  # an unknown profile name is wrong usage, before anything runs
    cols = entries(rulesets, machines or [None], args.operator or ())
    if len(cols) < 2:
        raise UsageError("give at least two machines (--machine A --machine B), two rule files "
                         "(--ruleset A --ruleset B) or two operator profiles (--operator P --operator Q)")
    out = Path(args.out) if args.out else default_out("compare", Path(rulesets[0]).stem)
    dirs = [f"runs/{e.label}" for e in cols]
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    from ..run.spec import RunSpec

    settings = run_settings(args, skip=_COMPARE_OWN)
    figures = settings.pop("figures", True)  # --no-figures: the comparison's figures and the runs'
    base = RunSpec(ruleset=rulesets[0], plant=args.plant, operator_seed=args.operator_seed or 0, **settings)
    listing = compare(
        base, machines, out, rulesets=rulesets, figures=figures, log=log,
        prepare_out=lambda d: claim_out(d, "compare", args.overwrite, dirs),  # once every setting is checked
        operators=args.operator or (), samples=args.operators or 1,
    )
    print((out / "comparison.md").read_text(encoding="utf-8"))
    print(f"written to {out}")
    return 0 if all(row.get("completed") for row in listing) else 1


def register(sub) -> None:
    p = sub.add_parser("compare", help="run the same rules on several machines (or several rule files, or "
                       "operator profiles) and compare the KPIs",
                       description="Run one ruleset unchanged on every --machine and compare them; or every "
                       "--ruleset on each machine; --operator PROFILE drives each with N operators of the profile.",
                       epilog="Writes comparison.json, comparison.md, figures and runs/<machine>/ (docs/studies.md).")
    p.add_argument("ruleset", nargs="?", metavar="RULESET", help="rule file (default: the shipped short loading cycle)")
    p.add_argument("--machine", action="append", metavar="NAME|FILE",
                   help="a machine; give two or more, or one with several rule files or profiles (default: the plant's)")
    p.add_argument("--ruleset", dest="rulesets", action="append", metavar="FILE",
                   help="a rule file to compare with the others (repeatable; instead of RULESET)")
    p.add_argument("--operator", action="append", metavar="PROFILE|FILE",
                   help="drive every run with operators of this profile (novice, average, expert or a TOML file; repeatable)")
    p.add_argument("--operators", type=int, metavar="N", help="operators drawn of each profile (default: 1)")
    p.add_argument("--operator-seed", type=int, metavar="S", help="the first operator seed (default: 0)")
    add_plant_arg(p, "registered plant name, or a module:attr given with --allow-plant", None)
    add_run_options(p, skip=_COMPARE_OWN)  # one per RunSpec field: --site, --cycles, --param, --set ...
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/compare-<ruleset>-<time>)")
    p.add_argument("--quiet", action="store_true")
    add_allow_plant(p)
    add_overwrite(p)
    p.set_defaults(func=_cmd_compare)

    s = sub.add_parser("sweep", help="run a plan of many runs (grid and Monte Carlo), resumable",
                       description="Run every point of a plan file; rerunning the same command resumes.",
                       epilog="Plan files, the results table and Dask: docs/studies.md.")
    s.add_argument("ruleset", nargs="?", metavar="RULESET", help="rule file (default: the shipped short loading cycle)")
    s.add_argument("--plan", required=True, metavar="PLAN.toml", help="the plan: [grid] and/or [random] axes; a file, or a shipped example "
                   "(converter_sweep, operator_spread)")
    s.add_argument("--out", required=True, metavar="DIR", help="results directory (the same plan resumes in it)")
    s.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: number of cores)")
    s.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster instead "
                   "(its address, or the FILE.json of dask scheduler --scheduler-file)")
    s.add_argument("--keep-timeseries", action="store_true", help="keep each run's timeseries.parquet")
    s.add_argument("--retry-failed", action="store_true", help="rerun the runs that failed before")
    s.add_argument("--overwrite", action="store_true",
                   help="DIR holds another plan's sweep or another run's outputs: remove exactly those, then run")
    s.add_argument("--restart", action="store_true", help="discard the results in DIR and start over (as --overwrite)")
    s.add_argument("--dry-run", action="store_true", help="list the runs the plan makes; run nothing")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    add_allow_plant(s)
    s.set_defaults(func=_cmd_sweep)
