"""The wheel-loader plants' hooks that live in heavy modules, as small functions importing them.

A :class:`~ruledsl.plant.interface.PlantSpec` holds its hooks as Python callables.  The machine
and site models and the config loader need pydantic, the figures matplotlib: each hook here
imports its module when first called, so building a spec (what ``ruledsl check`` does) stays
light.  The light hooks (``plants.report.kpis.cycle_kpis``, ``plants.gym.WheelLoaderTask``) are
passed as they are (``plants.contract.wheel_loader_spec``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["config_names", "default_machine", "default_site", "draw_comparison", "draw_figures", "load_config",
           "machine_model", "site_model"]


def machine_model() -> type:
    """:class:`plants.machine.Machine`."""
    from .machine import Machine

    return Machine


def site_model() -> type:
    """:class:`plants.machine.Site`."""
    from .machine import Site

    return Site


def load_config(kind: str, ref: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Any:
    """:func:`plants.config.load_config`."""
    from .config import load_config as load

    return load(kind, ref, overrides)


def config_names(kind: str) -> list[str]:
    """:func:`plants.config.list_builtins`."""
    from .config import list_builtins

    return list_builtins(kind)


def default_machine() -> str:
    """The built-in machine a run uses when none is named (:data:`plants.config.DEFAULTS`)."""
    from .config import DEFAULTS

    return DEFAULTS["machine"]


def default_site() -> str:
    """The built-in site a run uses when none is named (:data:`plants.config.DEFAULTS`)."""
    from .config import DEFAULTS

    return DEFAULTS["site"]


def draw_figures(df: Any, summary: dict, out_dir: Any, *, machine: Any, site: Any) -> list[Path]:
    """:func:`plants.report.figures.draw_figures`."""
    from .report.figures import draw_figures as draw

    return draw(df, summary, out_dir, machine=machine, site=site)


def draw_comparison(dfs: Any, summaries: Any, out_dir: Any, *, machines: Any = None) -> list[Path]:
    """:func:`plants.report.compare.draw_comparison`."""
    from .report.compare import draw_comparison as draw

    return draw(dfs, summaries, out_dir, machines=machines)
