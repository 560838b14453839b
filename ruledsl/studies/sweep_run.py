"""Driving a sweep: the plan's unfinished runs through one executor, journalled as they finish.

:func:`run_sweep` locks the results directory, resumes this plan's sweep there (or refuses another
command's outputs: :mod:`ruledsl.run.outdir`), and keeps a few runs per worker in flight.  A run that
failed is a result like any other; a run the environment kept from running (an import error, a
worker that died: ``status="error"`` from :func:`ruledsl.studies.executors.execute`) is none: it is not
journalled, the report lists it, and a resume runs it again.  Plans and expansion live in
:mod:`ruledsl.studies.sweep`, which re-exports :func:`run_sweep` and :class:`SweepReport`.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import RunError
from ..files import write_text
from .store import ResultStore, mismatch, summary_columns
from .sweep import Plan, RunPoint, expand, make_tasks

__all__ = ["SweepReport", "claim_sweep_dir", "run_sweep", "spread_groups", "sweep_dir_problem", "write_spread"]



@dataclass
class SweepReport:
    """What a sweep did.  ``ran`` counts the runs that gave a result now (``failed`` of them failed);
    ``errors`` lists ``(run_id, error)`` of the runs the environment kept from being carried out (an
    import error, a worker that died): no result, not recorded, run again on resume."""

    total: int
    skipped: int
    ran: int = 0
    failed: int = 0
    wall_time_s: float = 0.0
    handling_s: float = 0.0  # spent in this process on results: journal, table, progress
    table: Path | None = None
    failures: list[tuple[str, str]] = field(default_factory=list)
    errors: list[tuple[str, str]] = field(default_factory=list)
    spread: Path | None = None  # spread.md: each KPI over the samples (a plan with [random])


def _row(result: Mapping[str, Any], point: RunPoint, axes: list[str]) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": point.run_id}
    row.update({a: point.values.get(a) for a in axes})
    row.update(status=result["status"], error=result.get("error"),
               wall_time_s=result.get("wall_time_s"), worker=result.get("worker"),
               cpu_time_s=result.get("cpu_time_s"))
    row.update(summary_columns(result.get("summary"), axes))
    return row


def run_sweep(plan: Plan, ruleset: str | os.PathLike, out_dir: str | os.PathLike, executor_handle, *,
              keep_timeseries: bool = False, retry_failed: bool = False, progress=None,
              runner: str | None = None, parquet_every_s: float = 5.0, overwrite: bool = False) -> SweepReport:
    """Run every unfinished point of ``plan`` through ``executor_handle`` (see ruledsl.studies.executors).

    ``out_dir`` is locked for the sweep's life (a second sweep into it fails at once: RunError).
    It may hold this plan's sweep (resumed: the same fixed settings and axes; the axis values may
    have grown), or nothing of ruledsl's; anything else is refused (UsageError) unless
    ``overwrite``, which removes exactly those outputs first (see :mod:`ruledsl.run.outdir`).

    ``progress(done, failed, total)`` is called after every run (a run the environment kept from
    running counts as done and failed there).  At most twice as many runs as workers are in
    flight, so Ctrl-C stops quickly; on any exit the table is written.
    """
    from ..run.outdir import DirLock

    t0 = time.perf_counter()
    fingerprint = plan.fingerprint(ruleset)
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    with DirLock(out_dir):
        claim_sweep_dir(out_dir, plan, fingerprint, overwrite=overwrite)
        return _run(plan, ruleset, out_dir, executor_handle, fingerprint, t0, keep_timeseries=keep_timeseries,
                    retry_failed=retry_failed, progress=progress, runner=runner, parquet_every_s=parquet_every_s)


def sweep_dir_problem(out_dir: str | os.PathLike, plan: Plan, fingerprint: dict) -> str | None:
    """Why ``out_dir`` cannot take this plan's sweep without ``--overwrite``, or None (new or resumable)."""
    from ..run.outdir import describe, found_outputs, manifest

    out = Path(out_dir)
    found = found_outputs(out)
    if not found:
        return None
    m = manifest(out)
    if (m is not None and m.get("command") != "sweep") or "summary.json" in found or "comparison.json" in found:
        return f"{describe(out, found)}; use another --out, or --overwrite to replace them"
    why = mismatch(out, fingerprint, plan.axes)  # a sweep's directory: this plan's?
    return f"{why}; use another --out, or --overwrite to replace it" if why else None


def claim_sweep_dir(out_dir: str | os.PathLike, plan: Plan, fingerprint: dict, *, overwrite: bool) -> None:
    """Resume this plan's sweep in ``out_dir``, or make it the directory of a new one (see run_sweep).

    Raises UsageError for a directory :func:`sweep_dir_problem` finds fault with, unless
    ``overwrite``: then the outputs in it are removed first, exactly those (:func:`ruledsl.run.outdir.clear`).
    """
    from ..errors import UsageError
    from ..run.outdir import claim, found_outputs, record

    out = Path(out_dir)
    if overwrite or not found_outputs(out):
        claim(out, "sweep", overwrite=overwrite)
        return
    why = sweep_dir_problem(out, plan, fingerprint)
    if why:
        raise UsageError(why)
    record(out, "sweep")  # resumed (a directory written before manifests gets one)


def _run(plan: Plan, ruleset, out_dir, executor_handle, fingerprint: dict, t0: float, *, keep_timeseries: bool,
         retry_failed: bool, progress, runner: str | None, parquet_every_s: float) -> SweepReport:
    from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, CancelledError, wait

    from .executors import execute, failed_result

    points = expand(plan)
    store = ResultStore(out_dir, plan, points, fingerprint, parquet_every_s=parquet_every_s)
    done_ids = store.finished(retry_failed=retry_failed)
    todo = [p for p in points if p.run_id not in done_ids]
    report = SweepReport(total=len(points), skipped=len(points) - len(todo), table=store.table)
    by_id = {p.run_id: p for p in todo}
    tasks = make_tasks(plan, todo, str(ruleset), out_dir, keep_timeseries=keep_timeseries, runner=runner)
    if getattr(executor_handle, "share", None) is not None and tasks:
        tasks = _share_files(tasks, executor_handle)
    queue = list(reversed(tasks))
    limit = max(1, 2 * executor_handle.workers)
    inflight: dict[Any, Any] = {}
    failed_before = sum(1 for rid in done_ids if store.rows[rid]["status"] != "ok")
    if progress:
        progress(report.skipped, failed_before, report.total)
    suspects: set[str] = set()  # in flight when a worker process died: rerun one at a time
    restarts_idle = 0

    def record(task, result) -> None:
        t_handle = time.perf_counter()
        suspects.discard(task.run_id)
        if result["status"] == "error":  # the environment failed, not the run: no result to keep
            report.errors.append((task.run_id, str(result.get("error"))))
        else:
            _keep_summary(task, result)
            store.add(_row(result, by_id[task.run_id], plan.axes))
            report.ran += 1
            if result["status"] != "ok":
                report.failed += 1
                report.failures.append((task.run_id, str(result.get("error"))))
        if progress:
            progress(report.skipped + report.ran + len(report.errors),
                     failed_before + report.failed + len(report.errors), report.total)
        report.handling_s += time.perf_counter() - t_handle

    try:
        while queue or inflight:
            broken = False
            while queue and len(inflight) < (1 if suspects else limit):
                task = queue.pop()
                try:
                    inflight[executor_handle.submit(execute, task)] = task
                except BrokenExecutor:
                    queue.append(task)
                    broken = True
                    break
            if not broken:
                finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in finished:
                    exc = CancelledError("the executor cancelled the run") if fut.cancelled() else fut.exception()
                    if isinstance(exc, BrokenExecutor) and executor_handle.restart is not None:
                        broken = True  # this and the other runs in flight are dealt with below
                        continue
                    task = inflight.pop(fut)
                    if exc is None:
                        record(task, fut.result())
                    else:  # the result was lost (a Dask worker gone for good, unpicklable data)
                        record(task, failed_result(task, exc, executor_handle.describe))
            if broken:
                # A worker process died (segfault, out-of-memory kill).  Alone in flight, the run is
                # the cause; otherwise every run in flight is a suspect and reruns on its own.
                restarts_idle = restarts_idle + 1 if not inflight else 0
                if restarts_idle >= 3:  # the pool breaks before any run starts: it cannot work
                    raise RunError(f"the {executor_handle.describe} keeps breaking before a run starts")
                lost = list(inflight.values())
                inflight.clear()
                if len(lost) == 1 and lost[0].run_id in suspects:
                    record(lost[0], failed_result(lost[0], RuntimeError("the worker process died while running it"),
                                                  executor_handle.describe))
                else:
                    suspects.update(t.run_id for t in lost)
                    queue.extend(reversed(lost))
                executor_handle.restart()
    finally:
        for fut in inflight:
            fut.cancel()
        t_handle = time.perf_counter()
        store.flush()
        report.handling_s += time.perf_counter() - t_handle
        report.wall_time_s = time.perf_counter() - t0
    if plan.random is not None and not queue and not inflight:
        report.spread = write_spread(store.frame(), plan, Path(out_dir))
    return report


def spread_groups(plan: Plan) -> list[str]:
    """The axes a sweep's spread is grouped by: the grid's, ``machine`` last (the figure's colours)."""
    by = [a for a in plan.grid if a != "machine"]
    return [*by, "machine"] if "machine" in plan.grid else by


def write_spread(df, plan: Plan, out: Path) -> Path | None:
    """``spread.md``, ``spread.parquet`` and ``kpi_spread.png``: each KPI over the samples of every grid
    point (:mod:`ruledsl.studies.spread`).  Returns the Markdown file, or None if no run completed."""
    import sys

    from ..files import atomic_write, write_text
    from .executors import plant_for
    from .spread import draw_spread, spread_frame, spread_kpis, spread_markdown

    by = spread_groups(plan)
    kpis = spread_kpis(plant_for(plan.plant, dict(plan.plant_options)).spec)
    spread = spread_frame(df, by, kpis)
    if spread.empty or not spread["n"].any():
        return None
    what = "operators" if plan.draws_operators else "samples"
    atomic_write(out / "spread.parquet", lambda tmp: spread.to_parquet(tmp, index=False))
    md = out / "spread.md"
    write_text(md, spread_markdown(spread, by, f"KPI spread over the {what} of each grid point"))
    try:
        atomic_write(out / "kpi_spread.png", lambda tmp: draw_spread(df, by, tmp, kpis))
    except Exception as exc:  # noqa: BLE001 - a figure must never lose the tables written above
        print(f"ruledsl sweep: warning: kpi_spread.png failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    return md


def _share_files(tasks: list, executor_handle) -> list:
    """Ship the rule file and the machine/site files the tasks name to the executor's workers."""
    from dataclasses import replace

    from .executors import file_digest, shared_path

    digests: dict[str, str] = {}
    for t in tasks:
        for path in (t.spec.ruleset, t.spec.machine, t.spec.site):
            if path and path not in digests and os.path.isfile(path):
                digests[path] = file_digest(path)
    if not digests:
        return tasks
    executor_handle.share({shared_path(d, p): Path(p).read_bytes() for p, d in digests.items()})
    return [replace(t, shared={p: digests[p] for p in (t.spec.ruleset, t.spec.machine, t.spec.site) if p in digests})
            for t in tasks]


def _keep_summary(task, result: Mapping[str, Any]) -> None:
    """Write the run's summary.json where the sweep keeps it, if the worker could not (remote disk)."""
    summary = result.get("summary")
    path = Path(task.out_dir) / "summary.json"
    if summary is None or path.exists():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(summary, indent=2, allow_nan=True, default=str))
