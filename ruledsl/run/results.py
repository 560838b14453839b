"""One run from Python: ``ruledsl.run(...)`` returns the summary and the time series.

    >>> import ruledsl
    >>> r = ruledsl.run(cycles=1)                                   # doctest: +SKIP
    >>> r.summary["cycle_time_s"], r.timeseries[["t", "phase", "speed"]].tail()   # doctest: +SKIP

It is ``ruledsl run`` without the command line: the same :class:`~ruledsl.run.RunSpec` and the
same runner (:func:`ruledsl.run.run_frame`), with the same defaults (the shipped ruleset, the
lumped plant, its default machine and site, one cycle, seed 0).  Without ``out`` nothing is
written; with ``out`` the directory gets what the command writes (``timeseries.parquet``,
``summary.json``, ``config.json`` and, unless ``figures=False``, the figures).  As for the
command, a directory holding another run's outputs is refused (a
:class:`~ruledsl.errors.UsageError`) once every setting is checked, unless ``overwrite=True``,
which removes exactly those outputs first (:mod:`ruledsl.run.outdir`).

A run that fails (the operator stuck in a phase, the plant failed) returns normally with
``summary["completed"]`` False and the reason in ``summary["failure"]``, as the command exits 1;
mistakes found before the first step (a misspelt machine, an unknown param, a broken rule file)
raise a :class:`~ruledsl.errors.RuledslError`, and Ctrl-C raises
:class:`~ruledsl.run.RunInterrupted` with the summary so far.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["RunResult", "run"]


@dataclass
class RunResult:
    """What :func:`run` returns.

    ``summary`` is the dict ``summary.json`` holds; ``timeseries`` one row per operator step
    (columns in ``docs/timeseries.md``); ``units`` maps each column to its SI unit where it has
    one (the same as the Parquet file's field metadata); ``out`` is the output directory or None.
    """

    summary: dict
    timeseries: Any  # pandas.DataFrame
    units: dict[str, str] = field(default_factory=dict)
    out: Path | None = None

    @property
    def completed(self) -> bool:
        return bool(self.summary.get("completed"))

    def __repr__(self) -> str:
        s = self.summary
        state = "completed" if self.completed else f"failed: {s.get('failure')}"
        return (f"RunResult({s.get('ruleset_name')!r} on {s.get('plant')!r}, machine {s.get('machine')!r}: "
                f"{s.get('cycles_completed')} cycle(s), {len(self.timeseries)} rows, {state})")


def run(
    ruleset: str | os.PathLike | None = None,
    *,
    plant: str | None = None,
    machine: str | os.PathLike | None = None,
    site: str | os.PathLike | None = None,
    cycles: int = 1,
    params: Mapping[str, str | float] | None = None,
    sets: Mapping[str, Any] | None = None,
    seed: int = 0,
    out: str | os.PathLike | None = None,
    rate: float = 50.0,
    figures: bool = True,
    phase_time_limit: float = 60.0,
    cycle_time_limit: float = 120.0,
    plant_options: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    **settings: Any,
) -> RunResult:
    """Run a ruleset against a plant and return its summary and time series.

    ``ruleset``: a rule file (default: the shipped ``short_loading_cycle.rules``, found from any
    directory).  ``plant``: a registered plant name or ``"module:attr"``.  ``machine``, ``site``:
    a built-in name (``ruledsl machines``, ``ruledsl sites``) or a TOML file; None for the plant's
    default.  ``params``: ruleset params, a number in the param's written unit or text with a unit
    (``{"slope_band": "7 deg"}``), as ``--param``.  ``sets``: machine or site fields by dotted path
    (``{"engine.inertia_kgm2": 3}``), as ``--set``.  ``out``: a directory to write the run into, as
    ``ruledsl run --out``; None writes nothing.  ``overwrite``: replace another run's outputs in
    ``out``, as ``--overwrite``.  The other arguments are those of ``ruledsl run``; any other field
    of :class:`~ruledsl.run.RunSpec` (``trace=True``, ``operator="expert"``, ``keep_timeseries`` ...)
    is taken by name as a keyword, so a new run option needs no edit here.
    """
    from dataclasses import fields

    from ..plant.interface import default_plant
    from ..shipped import default_ruleset
    from .loop import RunInterrupted, RunSpec, run_frame
    from .outdir import claim, record, run_outputs

    path = Path(ruleset) if ruleset is not None else default_ruleset()
    spec = RunSpec(
        ruleset=path,
        plant=default_plant() if plant is None else plant,
        machine=None if machine is None else str(machine),
        site=None if site is None else str(site),
        cycles=cycles,
        params=dict(params or {}),
        sets=dict(sets or {}),
        seed=seed,
        rate=rate,
        out=None if out is None else Path(out),
        phase_time_limit=phase_time_limit,
        cycle_time_limit=cycle_time_limit,
        plant_options=dict(plant_options or {}),
        figures=figures,
        **_spec_settings(settings, {f.name for f in fields(RunSpec)}),
    )
    def prepare_out(d: Path) -> None:  # as the command: once every setting is checked
        if d.is_dir():
            claim(d, "run", overwrite=overwrite)

    try:
        summary, frame = run_frame(spec, prepare_out=None if out is None else prepare_out)
    except RunInterrupted as exc:
        if out is not None:
            record(Path(out), "run", files=run_outputs(exc.summary))
        raise
    if out is not None:
        record(Path(out), "run", files=run_outputs(summary))  # what overwrite removes next time
    return RunResult(summary=summary, timeseries=frame, units=dict(frame.attrs.get("units", {})),
                     out=None if out is None else Path(out))


def _spec_settings(settings: Mapping[str, Any], names: set[str]) -> dict[str, Any]:
    """The keyword arguments of :func:`run` beyond its own that are :class:`RunSpec` fields; a name
    that is none is a TypeError, as for any Python function, with the nearest field suggested."""
    from ..errors import did_you_mean

    for key in settings:  # (run's own names never get here: Python binds them to its parameters)
        if key not in names:
            raise TypeError(f"run() got an unexpected keyword argument {key!r}" + did_you_mean(key, sorted(names)))
    return dict(settings)
