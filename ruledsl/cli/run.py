"""``ruledsl run``: one co-simulation run from the command line.

``ruledsl run`` with no arguments runs the shipped short loading cycle on the lumped plant with
the default machine and site, one cycle, and writes into ``runs/<ruleset>-<plant>-<time>/``.
It prints a short result table; exit 0 when the run completed, 1 when it failed, 130 when it was
interrupted (the files are written in every case).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import RuledslError, UsageError
from .common import ProgressBar, add_run_options, parse_assignments, run_settings
from .lang import add_plant_arg

__all__ = ["ProgressBar", "add_allow_plant", "add_overwrite", "check_plant_arg", "check_run_plant", "claim_out", "default_out", "default_ruleset",
           "parse_assignments", "register", "result_table", "run_spec", "table_kpis"]

DEFAULT_RULESET = "short_loading_cycle.rules"
MAX_ROWS = 10  # cycles shown in the result table (first and last halves beyond that)
EPILOG = """\
examples:
  ruledsl run                                        shipped rules, the default plant, machine and site
  ruledsl run --machine medium-weak-converter --cycles 3 --out runs/weak
  ruledsl run --machine my_loader.toml               a file; it may say: extends = "medium"
  ruledsl run --param slip_limit=0.08 --param bearing_band=25deg   a bare number: the written unit
  ruledsl run --set engine.inertia_kgm2=3 --set site.pile.slope_deg=34
  ruledsl run --animate                              and an animation, from a plant that draws one
  ruledsl run --operator novice --operator-seed 3      operator 3 drawn from the novice profile
  ruledsl run --plant fmu --fmu machine.fmu [--fmu-map machine-map.toml]   a machine exported as an FMU

A run that fails (operator stuck in a phase, NaN, solver failure, tipped machine) still writes its
files with completed: false and the reason in summary.json, and exits 1; Ctrl-C exits 130.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a ruleset against a plant and write time series, summary and figures",
        description="Co-simulate a ruleset's operator with a plant and write timeseries.parquet, "
        "summary.json and figures into --out.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("ruleset", nargs="?", default=None,
                   help=f"rule file (default: the shipped rulesets/{DEFAULT_RULESET})")
    add_plant_arg(p, "registered plant name, or a module:attr given with --allow-plant", None)
    p.add_argument("--out", default=None, metavar="DIR", help="output directory (default: runs/<ruleset>-<plant>-<time>)")
    add_run_options(p)  # one per RunSpec field: --machine, --site, --cycles, --param, --set, --seed ...
    p.add_argument("--animate", action="store_true", help="ask the plant for an animation (a plant that draws one)")
    p.add_argument("--fmu", default=None, metavar="FILE.fmu",
                   help="the FMU of the plant 'fmu' (--plant fmu): an FMI 2.0 co-simulation FMU")
    p.add_argument("--fmu-map", default=None, metavar="MAP.toml",
                   help="how the FMU's variables meet the plant contract (names, units, ranges); see docs/interop.md")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no result table")
    p.add_argument("--check-plant", action="store_true",
                   help="first run the plant conformance suite on the plant, machine and site (exit 1 if it fails)")
    add_allow_plant(p)
    add_overwrite(p)
    p.set_defaults(func=cmd_run)


def add_overwrite(p: argparse.ArgumentParser) -> None:
    """``--overwrite``, shared by run and compare (the sweep words its own)."""
    p.add_argument("--overwrite", action="store_true",
                   help="--out holds another run's outputs: remove exactly those first (else it is refused)")


def add_allow_plant(p: argparse.ArgumentParser) -> None:
    """``--allow-plant MODULE:ATTR`` (repeatable), shared by run, compare and sweep."""
    p.add_argument("--allow-plant", action="append", default=[], metavar="MODULE:ATTR",
                   help="allow this plant from a module that is not registered (importing it runs its code)")


def check_plant_arg(plant: str, allowed: list[str]) -> None:
    """UnknownPlantError (a UsageError: exit 2) for a ``--plant`` that is neither registered nor
    allowed; nothing is imported."""
    from ..errors import UnknownPlantError
    from ..plant.interface import plant_refusal

    why = plant_refusal(plant, allowed)
    if why:
        raise UnknownPlantError(f"--plant: {why}")


def default_ruleset() -> Path:
    """The shipped ruleset: in the source checkout, under the CWD, else the installed copy (:mod:`ruledsl.shipped`)."""
    from ..shipped import default_ruleset as shipped

    return shipped()


def default_out(*parts: str) -> Path:
    """``runs/<part>-<part>-<UTC time>`` (``-2``, ``-3`` ... if it exists): the one default ``--out``
    of every command, in UTC so that names sort the same on every machine."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    safe = [p.replace(":", "_").replace("/", "_").replace(".", "_") for p in parts]
    base = Path("runs") / "-".join([*safe, stamp])
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def _fmt(v, scale: float = 1.0, digits: int = 2) -> str:
    if v is None:
        return "-"
    try:
        return f"{float(v) * scale:.{digits}f}"
    except (TypeError, ValueError):
        return str(v)


def table_kpis(plant: str) -> tuple:
    """The plant's headline KPIs (its class's spec) for the result table; none if it has no class spec."""
    from .lang import load_spec

    try:
        return load_spec(plant).headline
    except RuledslError:
        return ()


def result_table(summary: dict, headline=()) -> str:
    """Per cycle: the plant's headline KPIs marked for the table (``PlantSpec.headline``); then the
    mean and the outcome."""
    cols = [k for k in headline if k.table]
    rows = [("cycle", *(k.heading for k in cols))]
    cycles = list(summary.get("cycles", []))
    shown = cycles if len(cycles) <= MAX_ROWS else cycles[: MAX_ROWS // 2] + [None] + cycles[-(MAX_ROWS // 2):]
    for c in shown:
        if c is None:
            rows.append((f"... {len(cycles) - 2 * (MAX_ROWS // 2)} more", *("" for _ in cols)))
            continue
        mark = "" if c.get("completed") else " (incomplete)"
        rows.append((f"{c.get('cycle')}{mark}", *(_fmt(c.get(k.name), k.scale, k.digits) for k in cols)))
    if summary.get("cycles_completed", 0) > 1:
        rows.append(("mean", *(_fmt(summary.get(k.name), k.scale, k.digits) for k in cols)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.rjust(w) if i else cell.ljust(w) for i, (cell, w) in enumerate(zip(r, widths))) for r in rows]
    if summary.get("completed"):
        outcome = f"completed: {summary.get('stop_reason')}"
    else:
        outcome = f"FAILED: {summary.get('failure')}"
    sim, wall = summary.get("simulated_time_s") or 0.0, summary.get("wall_time_s") or 0.0
    lines.append(f"{outcome}  ({sim:.1f} s simulated in {wall:.1f} s)")
    for w in summary.get("warnings") or []:  # completed or not: what drove the run
        lines.append(f"warning: {w.get('message', w) if isinstance(w, dict) else w}")
    if summary.get("figure_error"):
        lines.append(f"figures failed: {summary['figure_error']}")
    if summary.get("kpi_error"):
        lines.append(f"KPIs failed: {summary['kpi_error']}")
    if summary.get("artifact_error"):
        lines.append(f"plant artifacts failed: {summary['artifact_error']}")
    return "\n".join(lines)


def _accepts(factory, name: str) -> bool:
    import inspect

    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return True  # cannot tell: let the plant decide
    return name in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def _animate_option(plant: str) -> dict:
    """``{"animate": True}`` for a plant that can animate; a note and nothing for one that cannot."""
    from ..plant.interface import load_plant

    if _accepts(load_plant(plant), "animate"):
        return {"animate": True}
    print(f"ruledsl run: plant {plant!r} makes no animation; --animate ignored", file=sys.stderr)
    return {}


def claim_out(out: Path, command: str, overwrite: bool, dirs: list[str] | None = None) -> None:
    """Another run's outputs in ``out`` are refused, or removed with ``--overwrite``.

    Called once every setting of the command is checked, so a refused one removes nothing.
    """
    from ..run.outdir import claim

    if out.is_dir():
        claim(out, command, overwrite=overwrite, dirs=dirs or [])


def _plant_options(args: argparse.Namespace) -> dict:
    """The plant factory's keyword arguments from --animate, --fmu and --fmu-map."""
    from ..plant.interface import load_plant

    options = _animate_option(args.plant) if args.animate else {}
    if args.fmu is None and args.fmu_map is None:
        return options
    if args.fmu is None:
        raise UsageError("--fmu-map needs --fmu FILE")
    if not _accepts(load_plant(args.plant), "fmu"):
        raise UsageError(f"--fmu needs a plant that runs an FMU (--plant fmu); plant {args.plant!r} does not")
    options["fmu"] = args.fmu
    if args.fmu_map is not None:
        options["map"] = args.fmu_map
    return options


def check_run_plant(spec, *, quiet: bool = False) -> list[str]:
    """``--check-plant``: the conformance suite on the run's plant (with its options), machine and site.

    A plant that fails it is a :class:`~ruledsl.errors.PlantError` naming the failed check (exit 1).
    """
    from ..errors import PlantError
    from ..plant.conformance import ConformanceFailure, check_plant
    from ..plant.interface import load_plant
    from ..run.setup import load_configs

    factory = load_plant(spec.plant)
    options = dict(spec.plant_options or {})
    probe = factory(**options)
    try:
        machine, site = load_configs(probe.spec, spec.machine, spec.site, spec.sets)
    finally:
        probe.close()
    try:
        done = check_plant(lambda: factory(**options), machine, site, seed=spec.seed)
    except ConformanceFailure as exc:
        raise PlantError(f"--check-plant: plant {spec.plant!r} fails the conformance suite: {exc}") from None
    if not quiet:
        print(f"--check-plant: plant {spec.plant!r} passes the conformance suite ({len(done)} checks)", file=sys.stderr)
    return done


def run_spec(args: argparse.Namespace):
    """The :class:`~ruledsl.run.spec.RunSpec` of ``ruledsl run``'s arguments (checked as usage)."""
    from ..run.spec import RunSpec

    check_plant_arg(args.plant, args.allow_plant)
    ruleset = Path(args.ruleset) if args.ruleset else default_ruleset()
    settings = run_settings(args)
    if settings.get("operator_seed") is not None and settings.get("operator") is None:
        raise UsageError("--operator-seed picks an operator of a profile: give --operator PROFILE too")
    if settings.get("operator") is not None:
        from ..studies.profiles import profile_path

        profile_path(settings["operator"])  # an unknown profile name is wrong usage, before anything runs
    out = Path(args.out) if args.out else default_out(ruleset.stem, args.plant)
    return RunSpec(ruleset=ruleset, plant=args.plant, out=out, plant_options=_plant_options(args), **settings)


def cmd_run(args: argparse.Namespace) -> int:
    from ..run.loop import RunInterrupted, run
    from ..run.outdir import record, run_outputs

    spec = run_spec(args)
    out = spec.out
    if args.check_plant:
        check_run_plant(spec, quiet=args.quiet)
    bar = None if args.quiet else ProgressBar(sys.stderr)
    try:
        summary = run(spec, progress=bar, prepare_out=lambda d: claim_out(d, "run", args.overwrite))
    except RunInterrupted as exc:
        record(out, "run", files=run_outputs(exc.summary))
        if bar:
            bar.finish()
        if not args.quiet:
            print(result_table(exc.summary, table_kpis(args.plant)))
        print(f"ruledsl run: interrupted; what was simulated is in {out}", file=sys.stderr)
        return 130
    record(out, "run", files=run_outputs(summary))  # what --overwrite removes next time
    if not args.quiet:
        print(result_table(summary, table_kpis(args.plant)))
        print(f"output: {out}")
    return 0 if summary.get("completed") else 1
