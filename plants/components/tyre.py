"""Tyres and axles: slip, traction saturating at mu*Fz, rolling resistance, pitch-balance axle loads.

All four wheels are driven through locked differentials, so they share one rolling speed and one
slip; the total tractive force is mu(s) * (Fz_front + Fz_rear).  The axle loads still matter: they
say whether the machine tips, and the vertical pile force on the bucket (which lifting in the pile
raises) adds normal load and therefore traction.

slip  s = (w r - v) / max(|w r|, |v|, v_eps)      (the contract's relative slip, floored at v_eps)
mu(s) = sign(s) mu_peak (1 - exp(-|s| / s0))       (exponential model, reference sheet 4.2)
"""

from __future__ import annotations

import math

__all__ = ["V_EPS", "axle_loads", "rolling_resistance", "slip", "traction", "traction_and_slope", "traction_slope"]

V_EPS = 0.2  # m/s: floor of the slip denominator (keeps slip finite at standstill)


def slip(wheel_speed: float, v: float, v_eps: float = V_EPS) -> float:
    """Relative longitudinal slip of a wheel of surface speed ``wheel_speed`` at ground speed ``v``."""
    den = max(abs(wheel_speed), abs(v), v_eps)
    return (wheel_speed - v) / den


def traction(s: float, fz: float, mu_peak: float, s0: float) -> float:
    """Tractive force [N] at slip ``s`` and normal load ``fz``; tends to ``mu_peak*fz`` at large slip."""
    if fz <= 0.0:
        return 0.0
    f = mu_peak * fz * (1.0 - math.exp(-abs(s) / s0))
    return f if s >= 0.0 else -f


def traction_slope(s: float, fz: float, mu_peak: float, s0: float) -> float:
    """dF/ds of :func:`traction`."""
    if fz <= 0.0:
        return 0.0
    return mu_peak * fz * math.exp(-abs(s) / s0) / s0


def traction_and_slope(s: float, fz: float, mu_peak: float, s0: float) -> tuple[float, float]:
    """(:func:`traction`, :func:`traction_slope`) with one exponential."""
    if fz <= 0.0:
        return 0.0, 0.0
    e = math.exp(-abs(s) / s0)
    f = mu_peak * fz * (1.0 - e)
    return (f if s >= 0.0 else -f), mu_peak * fz * e / s0


def rolling_resistance(v: float, fz: float, coefficient: float, v_eps: float = 0.05) -> float:
    """Rolling resistance [N] opposing ``v``, smoothed through standstill over ``v_eps`` m/s."""
    return coefficient * fz * math.tanh(v / v_eps)


def axle_loads(
    mass: float,
    cg_behind_front: float,
    cg_height: float,
    wheelbase: float,
    *,
    ax: float = 0.0,
    bucket_load: float = 0.0,
    bucket_x: float = 0.0,
    pile_fx: float = 0.0,
    pile_fy: float = 0.0,
    edge_x: float = 0.0,
    edge_y: float = 0.0,
    g: float = 9.81,
) -> tuple[float, float]:
    """(front, rear) axle normal loads [N] from a quasi-static pitch balance about the front contact.

    ``mass`` (chassis, at ``cg_behind_front`` behind the front axle, ``cg_height`` up) accelerates at
    ``ax`` (d'Alembert force at the CG); ``bucket_load`` [N, downward] acts ``bucket_x`` ahead of the
    front axle; the pile pushes the cutting edge (``edge_x`` ahead, ``edge_y`` up) backwards with
    ``pile_fx`` and downwards with ``pile_fy``.  A negative rear load means the machine tips forward.
    """
    w = mass * g
    moment = (
        w * cg_behind_front
        - bucket_load * bucket_x
        - pile_fy * edge_x
        + pile_fx * edge_y
        + mass * ax * cg_height
    )
    rear = moment / wheelbase
    front = w + bucket_load + pile_fy - rear
    return front, rear
