"""Wheel-loader figures comparing machine variants driven by the same rules (``ruledsl compare``).

``draw_comparison`` is the ``compare_figures`` hook of the wheel-loader ``PlantSpec``.  It draws

* ``load_duty_compare.png``: the engine load duty of every machine on one chart, as the paper's
  Figure 9: each recorded operating point at (engine speed, engine torque / full-load torque at
  that speed), one colour per machine, with each machine's time-weighted mean operating point;
* ``engine_speed_hist.png``: the share of time spent at each engine speed, per machine.

Normalisation: the full-load torque comes from the machine's own curve
(``engine.full_load_rpm`` / ``engine.full_load_Nm``, linear between points).  Where that curve
is below 5 % of its peak (at and near high idle) the ratio means nothing and the point is left
out of the load-duty chart (and counted in its legend).  Time series are SI: ``engine_speed`` in
rad/s, ``engine_torque`` in N*m; the charts show rpm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["MIN_FULL_LOAD_FRACTION", "RAD_S_TO_RPM", "draw_comparison", "full_load_torque", "load_duty"]

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
MIN_FULL_LOAD_FRACTION = 0.05


def full_load_torque(engine: Any, rpm):
    """The full-load torque (N*m) at ``rpm`` from the engine's curve; 0 outside the curve."""
    import numpy as np

    return np.interp(np.asarray(rpm, dtype=float), engine.full_load_rpm, engine.full_load_Nm, left=0.0, right=0.0)


def load_duty(df, engine: Any):
    """(rpm, normalised torque) of every row where the full-load curve is meaningful.

    Returns two numpy arrays of the same length and the number of rows left out.
    """
    import numpy as np

    rpm = df["engine_speed"].to_numpy(dtype=float) * RAD_S_TO_RPM
    torque = df["engine_torque"].to_numpy(dtype=float)
    full = full_load_torque(engine, rpm)
    ok = (full >= MIN_FULL_LOAD_FRACTION * max(engine.full_load_Nm)) & np.isfinite(torque)
    return rpm[ok], torque[ok] / full[ok], int((~ok).sum())


def _engine_of(machines: Mapping[str, Any] | None, name: str) -> Any:
    m = (machines or {}).get(name)
    if m is not None and getattr(m, "engine", None) is not None:
        return m.engine
    from .machine import Engine

    return Engine()  # the default engine: only when the caller gave no machine for this run


def draw_comparison(dfs: Mapping[str, Any], summaries: Mapping[str, Mapping[str, Any] | None], out_dir,
                    *, machines: Mapping[str, Any] | None = None) -> list[Path]:
    """Draw the comparison figures of ``dfs`` (name -> time series) into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n in dfs if len(dfs[n]) and {"engine_speed", "engine_torque"} <= set(dfs[n].columns)]
    paths: list[Path] = []
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    lo, hi = math.inf, -math.inf
    for i, name in enumerate(names):
        engine = _engine_of(machines, name)
        rpm, norm, dropped = load_duty(dfs[name], engine)
        c = colours[i % len(colours)]
        label = name + (f" ({dropped} points at high idle left out)" if dropped else "")
        ax.scatter(rpm, norm, s=4, alpha=0.35, color=c, label=label, linewidths=0)
        if len(rpm):
            ax.plot([rpm.mean()], [norm.mean()], marker="X", ms=9, color=c, mec="k", ls="none",
                    label=f"{name}: mean {rpm.mean():.0f} rpm, {100 * norm.mean():.0f} %")
        lo, hi = min(lo, engine.low_idle_rpm), max(hi, engine.high_idle_rpm)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    if math.isfinite(lo):
        ax.set_xlim(lo - 100, hi + 100)
    ax.set_ylim(-0.2, 1.15)
    ax.set_xlabel("engine speed [rpm]")
    ax.set_ylabel("engine torque / full-load torque [-]")
    ax.set_title("Engine load duty, same rules on each machine")
    ax.legend(fontsize=7, loc="lower left", framealpha=0.9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p = out / "load_duty_compare.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    all_rpm = [dfs[n]["engine_speed"].to_numpy(dtype=float) * RAD_S_TO_RPM for n in names]
    finite = [r[np.isfinite(r)] for r in all_rpm]
    if any(len(r) for r in finite):
        lo_b = min(r.min() for r in finite if len(r))
        hi_b = max(r.max() for r in finite if len(r))
        bins = np.linspace(math.floor(lo_b / 50) * 50, math.ceil(hi_b / 50) * 50 + 50, 40)
        for i, (name, r) in enumerate(zip(names, finite)):
            weights = np.full(len(r), 100.0 / len(r)) if len(r) else None
            ax.hist(r, bins=bins, weights=weights, histtype="step", lw=1.8, color=colours[i % len(colours)],
                    label=f"{name} (mean {r.mean():.0f} rpm)")
    ax.set_xlabel("engine speed [rpm]")
    ax.set_ylabel("share of time [%]")
    ax.set_title("Engine speed distribution")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p = out / "engine_speed_hist.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
