"""One run: its description, its setup, the loop, the records and the output directory.

:mod:`ruledsl.run.spec` describes one run (:class:`RunSpec`, the one source of its options);
:mod:`ruledsl.run.loop` is the runner (:func:`run`, :func:`run_frame`);
:mod:`ruledsl.run.setup` loads the ruleset, machine and site and resolves the parameters;
:mod:`ruledsl.run.record` keeps the rows and writes the files; :mod:`ruledsl.run.columns`
describes the time series' columns; :mod:`ruledsl.run.outdir` owns the output directories;
:mod:`ruledsl.run.results` is the Python API, ``ruledsl.run(...)``.

The runner's names are re-exported here, so ``from ruledsl.run import RunSpec, run`` reads as
before, and this package itself is callable: ``ruledsl.run(...)`` is
:func:`ruledsl.run.results.run`.
"""

from __future__ import annotations

import sys
import types

from .loop import CONFIG, SUMMARY, TIMESERIES, RunInterrupted, run, run_frame
from .spec import RunSpec

__all__ = ["CONFIG", "SUMMARY", "TIMESERIES", "RunInterrupted", "RunSpec", "run", "run_frame"]


# ---------------------------------------------------------------------------------------------
# ``ruledsl.run(...)``: the package attribute ``run`` is this package (any import of it, in any
# order, binds the package there), so the package itself is made callable as the Python API.


class _CallableModule(types.ModuleType):
    """This package's type: calling ``ruledsl.run(...)`` is :func:`ruledsl.run.results.run`."""

    def __call__(self, *args, **kwargs):
        from .results import run as api_run

        return api_run(*args, **kwargs)

    @property
    def __signature__(self):  # what inspect.signature(ruledsl.run) and help() show
        import inspect

        from .results import run as api_run

        return inspect.signature(api_run)


sys.modules[__name__].__class__ = _CallableModule
