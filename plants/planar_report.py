"""KPIs of the planar plant: the wheel-loader KPIs of :mod:`plants.report` plus the pile's size.

The runner averages every numeric per-cycle KPI into ``summary.json``, so ``particles`` (the
number of particles the pile was built with) appears there beside the lumped plant's keys.
"""

from __future__ import annotations

from typing import Any

__all__ = ["cycle_kpis"]


def cycle_kpis(df_cycle: Any, *, machine: Any, site: Any, rate: float) -> dict[str, float | None]:
    """:func:`plants.report.cycle_kpis` and ``particles`` (from ``site.pile.particles``)."""
    from .report import cycle_kpis as wheel_loader_kpis

    out = dict(wheel_loader_kpis(df_cycle, machine=machine, site=site, rate=rate))
    out["particles"] = int(site.pile.particles)
    return out
