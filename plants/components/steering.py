"""Articulated-frame steering kinematics for the top-view path.

The steer input commands the articulation rate; the articulation angle phi (front frame relative to
the rear, + left) stops at +-``articulation_max`` with a short cushion.  With the joint ``l_f``
behind the front axle and ``l_r`` ahead of the rear axle and no tyre side slip, the front frame's
heading changes at

    d(psi_f)/dt = (v sin(phi) + l_r dphi/dt) / (l_f cos(phi) + l_r)

(v: front-axle speed along the front frame).  With l_f = l_r = L/2 a steady articulation phi gives
the turning radius of the front axle  R = (l_f cos phi + l_r) / sin phi.
"""

from __future__ import annotations

import math

__all__ = ["articulation_rate", "heading_rate", "turning_radius"]


def articulation_rate(steer: float, phi: float, rate_max: float, phi_max: float, cushion: float) -> float:
    """dphi/dt for a steer command -1..1, slowing to zero over ``cushion`` rad before each stop."""
    r = steer * rate_max
    if r > 0.0:
        room = (phi_max - phi) / cushion
    else:
        room = (phi_max + phi) / cushion
    if room <= 0.0:
        return 0.0
    return r * room if room < 1.0 else r


def heading_rate(v: float, phi: float, phi_rate: float, l_f: float, l_r: float) -> float:
    """Rate of change of the front frame's heading [rad/s]."""
    return (v * math.sin(phi) + l_r * phi_rate) / (l_f * math.cos(phi) + l_r)


def turning_radius(phi: float, l_f: float, l_r: float) -> float:
    """Radius [m] of the front axle's path at a steady articulation ``phi`` (inf when straight)."""
    s = math.sin(phi)
    if abs(s) < 1e-12:
        return math.inf
    return (l_f * math.cos(phi) + l_r) / abs(s)
