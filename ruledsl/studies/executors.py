"""The one execution seam of studies: a ``concurrent.futures.Executor`` running small run tasks.

* :class:`RunTask` is what travels to a worker: a few strings and numbers, never a plant or a
  compiled ruleset.
* :func:`execute` runs one task inside a worker.  Each worker process builds a plant once per
  (plant name, options) and keeps it in a per-process cache; the runner resets it for every run.
  It never raises for a run that goes wrong: it returns a result with ``status="failed"`` (the run
  failed: a result like any other) or ``status="error"`` (the environment failed, not the run: an
  import error, memory or the disk; see :func:`ruledsl.errors.environment_error`), and the error, so a sweep goes on.
* :func:`local_pool` (a process pool, default one worker per core) and :func:`dask_executor` (a
  ``dask.distributed`` Client on an existing cluster, ``client.get_executor()``) give an
  :class:`ExecutorHandle`; the sweep does not know which one it drives.
"""

from __future__ import annotations

import os
import socket
import threading
import time
import traceback
from collections.abc import Callable
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from typing import Any

from ..errors import environment_error
from ..refs import import_ref
from ..run.spec import RunSpec

__all__ = [
    "ExecutorHandle",
    "RunTask",
    "dask_executor",
    "environment_error",
    "execute",
    "failed_result",
    "local_pool",
    "open_executor",
    "plant_for",
]

DEFAULT_RUNNER = "ruledsl.run:run"


@dataclass(frozen=True)
class RunTask:
    """One run of a study, small enough to pickle cheaply for any executor: its id, its
    :class:`~ruledsl.run.spec.RunSpec` (``spec.out`` is where it writes) and the runner."""

    run_id: str
    spec: RunSpec
    runner: str = DEFAULT_RUNNER  # "module:attr" of run(spec, *, plant=None, compiled=None)
    # path -> sha256 of the files the run reads (rule file, machine/site files), when the executor
    # shipped copies to its workers (a Dask cluster without a shared disk: see share_files)
    shared: dict[str, str] = field(default_factory=dict)

    @property
    def out_dir(self) -> str:
        """Where the run writes (its spec's ``out``)."""
        return str(self.spec.out)


# Per thread: a Dask worker with --nthreads 2 runs two tasks at once in one process, and a plant is
# a stateful object that must not be stepped by two runs together.
_LOCAL = threading.local()


def _plants() -> dict[tuple[str, str], Any]:
    cache = getattr(_LOCAL, "plants", None)
    if cache is None:
        cache = _LOCAL.plants = {}
    return cache


def plant_for(name: str, options: dict[str, Any]) -> Any:
    """This process's plant for (name, options), built on first use."""
    import json

    from ..plant.interface import load_plant

    key = (name, json.dumps(options, sort_keys=True, default=str))
    plant = _plants().get(key)
    if plant is None:
        factory = load_plant(name)
        try:
            plant = factory(**options)
        except TypeError as exc:  # not a plant factory, or options it does not take
            from ..errors import PlantError

            raise PlantError(f"cannot build plant {name!r} with options {options!r}: {exc}") from None
        _plants()[key] = plant
    return plant


def _drop_plant(name: str, options: dict[str, Any]) -> None:
    import json

    plant = _plants().pop((name, json.dumps(options, sort_keys=True, default=str)), None)
    if plant is not None:
        with suppress(Exception):  # a plant in an unknown state may also fail to close
            plant.close()


def _compiled_cache() -> dict[tuple, Any]:
    cache = getattr(_LOCAL, "compiled", None)
    if cache is None:
        cache = _LOCAL.compiled = {}
    return cache


def _compiled_for(task: RunTask, plant: Any) -> dict[str, Any]:
    """``{"compiled": ...}`` for the default runner: the ruleset parsed once per worker and file version.

    Params are not part of the compiled code, so every run of a sweep shares it.  Anything odd
    (a missing file, another runner) returns ``{}`` and leaves loading to the runner, which
    reports the problem in its own words.
    """
    if task.runner != DEFAULT_RUNNER or task.spec.ruleset is None:
        return {}
    try:
        st = os.stat(task.spec.ruleset)
    except OSError:
        return {}
    key = (os.path.abspath(task.spec.ruleset), st.st_mtime_ns, st.st_size, plant.spec.name, id(plant.spec))
    cache = _compiled_cache()  # per thread, like the plants
    compiled = cache.get(key)
    if compiled is None:
        from ..run.setup import load_ruleset

        compiled = load_ruleset(task.spec.ruleset, plant.spec)
        if len(cache) >= 8:  # a few rulesets per sweep (the axis 'ruleset'): keep the cache from growing
            cache.clear()
        cache[key] = compiled
    return {"compiled": compiled}


# ------------------------------------------------------------------------------------------------
# Files for workers without the client's disk

SHARED_DIR = "ruledsl-shared"


def file_digest(path: str | os.PathLike) -> str:
    import hashlib

    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def shared_path(digest: str, name: str) -> str:
    """Where a worker keeps the shipped copy of a file: by content, so copies never clash."""
    import tempfile

    return os.path.join(tempfile.gettempdir(), SHARED_DIR, digest, os.path.basename(name))


def _localise(task: RunTask) -> RunTask:
    """The task with every shipped file that is missing here, or different, swapped for its copy."""
    if not task.shared:
        return task
    from dataclasses import replace

    changes: dict[str, str] = {}
    for attr in ("ruleset", "machine", "site"):
        path = getattr(task.spec, attr)
        path = str(path) if path is not None else None
        digest = task.shared.get(path) if path else None
        if digest is None:
            continue
        try:
            same = file_digest(path) == digest
        except OSError:
            same = False
        if not same and os.path.exists(shared_path(digest, path)):
            changes[attr] = shared_path(digest, path)
    return replace(task, spec=replace(task.spec, **changes)) if changes else task


def worker_name() -> str:
    """Where this code runs: the Dask worker's address, else host:pid."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def execute(task: RunTask) -> dict[str, Any]:
    """Run one task here; return ``{run_id, status, error, summary, wall_time_s, cpu_time_s, worker}``.

    ``status`` is ``"ok"`` for a completed run; ``"failed"`` for a run that failed (its summary says
    why) or was refused (a bad machine name, an exception of the model: ``summary`` is None); and
    ``"error"`` when the environment kept the run from being carried out (:func:`environment_error`,
    also when the runner recorded such an exception as the run's failure): that is no result.
    """
    from ..errors import RuledslError

    t0 = time.perf_counter()
    cpu0 = time.process_time()
    summary = None
    env = False
    try:
        task = _localise(task)
        plant = plant_for(task.spec.plant, dict(task.spec.plant_options))
        runner = import_ref(task.runner)
        from ..run.outdir import clear

        clear(task.out_dir)  # a rerun (--retry-failed): no stale file of the last try beside the new ones
        os.makedirs(task.out_dir, exist_ok=True)
        summary = runner(task.spec, plant=plant, **_compiled_for(task, plant))
        env = bool(summary.get("environment_error"))  # a failed import, also of the KPIs
        ok = bool(summary.get("completed")) and not env
        error = None if ok else str(summary.get("failure") or summary.get("kpi_error") or "run did not complete")
    except Exception as exc:  # noqa: BLE001 - a bug or a broken model must not stop the sweep: record it
        ok = False
        env = environment_error(exc)
        if isinstance(exc, RuledslError):
            error = str(exc)
        else:
            tb = traceback.extract_tb(exc.__traceback__)
            where = f" (at {tb[-1].filename}:{tb[-1].lineno})" if tb else ""
            error = f"{type(exc).__name__}: {exc}{where}"
        if not isinstance(exc, RuledslError):
            _drop_plant(task.spec.plant, dict(task.spec.plant_options))  # its state is unknown now
    return {
        "run_id": task.run_id,
        "status": "ok" if ok else ("error" if env else "failed"),
        "error": error,
        "summary": summary,
        "wall_time_s": time.perf_counter() - t0,
        "cpu_time_s": time.process_time() - cpu0,  # wall >> cpu: the worker waited for a core
        "worker": worker_name(),
    }


def failed_result(task: RunTask, exc: BaseException, where: str) -> dict[str, Any]:
    """The result of a task whose worker could not return one (it died, or the result was lost).

    Its status is ``"error"``: what went wrong is the worker, not a result of the run.
    """
    return {
        "run_id": task.run_id,
        "status": "error",
        "error": f"worker error on {where}: {type(exc).__name__}: {exc}",
        "summary": None,
        "wall_time_s": None,
        "worker": None,
    }


# ------------------------------------------------------------------------------------------------
# Executors


@dataclass
class ExecutorHandle:
    """An executor, how many runs it works on at once, and a name for messages.

    ``restart`` (local pools only) replaces a pool that broke because a worker process died
    (a segfault, the out-of-memory killer): the sweep then requeues the runs that were in flight.
    A Dask cluster reschedules such runs by itself.  ``share`` (Dask only) ships the rule file and
    any machine or site file to the workers, which use the copy where they lack the file.
    """

    executor: Any
    workers: int
    describe: str
    restart: Callable[[], None] | None = field(default=None, repr=False)
    # Dask only: ``share({shared_path: bytes})`` gives every worker a copy of the run's files
    share: Callable[[dict[str, bytes]], None] | None = field(default=None, repr=False)

    def submit(self, fn, *args):
        return self.executor.submit(fn, *args)


# Imported once by the fork server, so every worker forks with them loaded (not ``fork`` of this
# process: it may hold threads, e.g. a Dask client's or pyarrow's).  ``ruledsl.studies.workers`` first: it
# ties the server's life to this process (see that module).
PRELOAD = ("ruledsl.studies.workers", "ruledsl.studies.executors", "ruledsl.run.loop", "ruledsl.api", "ruledsl.report.operability",
           "numpy", "pandas", "pyarrow.parquet")


def plant_module(name: str) -> str | None:
    """The module that defines plant ``name`` (an entry point or "module:attr"), without importing it."""
    from ..plant.interface import ENTRY_POINT_GROUP

    if ":" in name:
        from ..refs import split_ref

        return split_ref(name)[0]
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:
            return ep.module
    return None


@contextmanager
def local_pool(workers: int | None = None, *, preload: tuple[str, ...] = ()):
    """A process pool of ``workers`` processes (default: the number of cores).

    Workers come from a fork server that has imported :data:`PRELOAD` and ``preload`` (e.g. the
    plant's module), so a cold worker starts in milliseconds instead of re-importing numpy, pandas
    and ruledsl; each still compiles the ruleset once (see :func:`execute`).  Workers import from
    this process's ``sys.path`` (never the current directory ahead of it) and end when this process
    ends, also when it is killed (see :mod:`ruledsl.studies.workers`).
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from .workers import init_worker, start_forkserver

    n = workers or os.cpu_count() or 1
    forkserver = "forkserver" in multiprocessing.get_all_start_methods()
    if forkserver:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([*PRELOAD, *preload])
    else:  # Windows: no fork server; spawned workers import what they need themselves
        ctx = multiprocessing.get_context("spawn")

    def new_pool() -> ProcessPoolExecutor:
        if forkserver:
            start_forkserver()  # here, not lazily at the first run: see ruledsl.studies.workers
        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=init_worker,
                                   initargs=(os.getpid(),))

    def stop(pool: ProcessPoolExecutor) -> None:
        # Do not wait for runs in progress: they are not recorded and run again on resume.
        # (The processes are the pool's own; ProcessPoolExecutor has no public way to stop them.)
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(5)

    handle = ExecutorHandle(new_pool(), n, f"local pool of {n} process{'es' if n != 1 else ''}")

    def restart() -> None:
        stop(handle.executor)
        handle.executor = new_pool()

    handle.restart = restart
    interrupted = False
    try:
        yield handle
    except BaseException:
        interrupted = True
        raise
    finally:
        if interrupted:
            stop(handle.executor)
        else:
            handle.executor.shutdown(wait=True)


@contextmanager
def dask_executor(address: str, *, timeout: float = 10.0):
    """A ``dask.distributed`` Client on the cluster at ``address`` and its executor.

    ``address`` is the scheduler's (``tcp://HOST:PORT``) or a scheduler file, the JSON file that
    ``dask scheduler --scheduler-file FILE`` writes (a name without ``://`` ending in ``.json``); the
    client waits up to ``timeout`` seconds for the file to appear.
    """
    from ..errors import UsageError

    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise UsageError("--scheduler needs dask.distributed (pip install 'dask[distributed]')") from None
    try:
        if "://" not in address and address.endswith(".json"):
            client = Client(scheduler_file=address, timeout=timeout, set_as_default=False)
        else:
            client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    ex = None
    try:
        nthreads = client.nthreads()
        n = sum(nthreads.values()) or 1
        ex = client.get_executor(pure=False)
        handle = ExecutorHandle(ex, n, f"Dask cluster at {address} ({len(nthreads)} workers, {n} threads)")
        handle.share = lambda files: _share_with_workers(client, files)
        yield handle
    finally:
        if ex is not None:
            ex.shutdown(wait=False)
        client.close()


def _share_with_workers(client, files: dict[str, bytes]) -> None:
    """Give every worker, present and future, a copy of ``files`` (shared_path name -> content)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class ShareFiles(WorkerPlugin):  # pickled by value (cloudpickle): workers need not import it
        idempotent = False

        def __init__(self, files: dict[str, bytes]):
            self.files = files

        def setup(self, worker) -> None:
            from ruledsl.files import atomic_write  # a worker has ruledsl: it runs the tasks

            for target, data in self.files.items():
                atomic_write(target, lambda tmp, data=data: tmp.write_bytes(data))

    import hashlib

    name = "ruledsl-share-" + hashlib.sha256("\n".join(sorted(files)).encode()).hexdigest()[:16]
    client.register_plugin(ShareFiles(files), name=name)


def open_executor(workers: int | None = None, scheduler: str | None = None, *, plant: str | None = None):
    """The context manager for ``--workers`` / ``--scheduler`` (``plant``: preload its module)."""
    if scheduler:
        return dask_executor(scheduler)
    mod = plant_module(plant) if plant else None
    return local_pool(workers, preload=(mod,) if mod else ())
