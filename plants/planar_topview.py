"""Top view of the planar plant: heading and articulation from steering, and the V-pattern geometry.

The side view has no yaw, so the plant carries a top view beside it.  The front axle moves at the
side view's speed along the front frame's heading; the articulation angle phi follows the steering
command at the machine's articulation rate (clamped at its maximum), and the front frame's heading
follows the kinematics of an articulated vehicle with the hinge midway between the axles:

    dpsi/dt = (v sin(phi) + L_r dphi/dt) / (L_f cos(phi) + L_r)

(no tyre side slip).  The site's V-pattern: the dig axis is +X through the pile toe at Y = 0; the
reversal point P lies ``cycle.reverse_leg_m`` behind the toe on that axis; the truck leg leaves P at
``cycle.v_angle_deg`` to the left, and the truck's near side crosses it where it is
``truck.distance_m`` from the dig point.  The truck stands across the leg, ``TRUCK_WIDTH`` deep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["TRUCK_WIDTH", "Geometry", "TopView", "wrap"]

TRUCK_WIDTH = 2.5  # [U] inside width of a 20-25 t dump body


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Geometry:
    """Fixed top-view points of a site (the dig point moves with the pile toe)."""

    reverse_x: float  # reversal point P = (reverse_x, 0)
    leg: tuple[float, float]  # unit vector of the truck leg
    truck_near: tuple[float, float]  # where the leg crosses the truck's near side
    truck_centre: tuple[float, float]
    body_length: float
    side_height: float

    @classmethod
    def of(cls, site, toe_x: float) -> Geometry:
        px = toe_x - float(site.cycle.reverse_leg_m)
        a = math.radians(site.cycle.v_angle_deg)
        ux, uy = math.cos(a), math.sin(a)
        d = float(site.truck.distance_m)
        # |P + s u - D| = d with D = (toe, 0): s^2 + 2 s (P - D).u + |P - D|^2 - d^2 = 0
        b = (px - toe_x) * ux
        c = (px - toe_x) ** 2 - d * d
        s = -b + math.sqrt(max(b * b - c, 0.0))
        near = (px + s * ux, s * uy)
        centre = (near[0] + ux * TRUCK_WIDTH / 2, near[1] + uy * TRUCK_WIDTH / 2)
        return cls(px, (ux, uy), near, centre, float(site.truck.body_length_m), float(site.truck.side_height_m))


class TopView:
    """Integrates the front axle's top-view pose from side-view speed and steering."""

    def __init__(self, machine, x0: float):
        st = machine.steering
        self.phi_max = math.radians(st.articulation_max_deg)
        self.rate = math.radians(st.articulation_rate_deg_s)
        half = float(machine.chassis.wheelbase_m) / 2
        self.lf = half
        self.lr = half
        self.x = float(x0)
        self.y = 0.0
        self.psi = 0.0
        self.phi = 0.0

    def advance(self, v: float, steer: float, h: float) -> None:
        """Advance by ``h`` with front-axle speed ``v`` (+ forward) and steering command ``steer``."""
        phi_new = max(-self.phi_max, min(self.phi_max, self.phi + steer * self.rate * h))
        dphi = (phi_new - self.phi) / h
        phi_mid = 0.5 * (self.phi + phi_new)
        dpsi = (v * math.sin(phi_mid) + self.lr * dphi) / (self.lf * math.cos(phi_mid) + self.lr)
        psi_mid = self.psi + 0.5 * h * dpsi
        self.x += h * v * math.cos(psi_mid)
        self.y += h * v * math.sin(psi_mid)
        self.psi += h * dpsi
        self.phi = phi_new

    def point_ahead(self, d: float) -> tuple[float, float]:
        """Top-view position ``d`` ahead of the front axle along the front frame's heading."""
        return self.x + d * math.cos(self.psi), self.y + d * math.sin(self.psi)

    def cab(self) -> tuple[float, float]:
        """The cab sits near the hinge, between the axles."""
        return self.point_ahead(-self.lf)

    def bearing_to(self, px: float, py: float) -> float:
        cx, cy = self.cab()
        return wrap(math.atan2(py - cy, px - cx) - self.psi)

    def truck_relation(self, g: Geometry, edge_ahead: float) -> tuple[float, bool]:
        """Distance from the cutting edge to the truck's near side along the leg, and whether the
        edge is over the body (inside its width and length)."""
        ex, ey = self.point_ahead(edge_ahead)
        ux, uy = g.leg
        rx, ry = ex - g.truck_near[0], ey - g.truck_near[1]
        along = rx * ux + ry * uy
        across = -rx * uy + ry * ux
        over = 0.0 <= along <= TRUCK_WIDTH and abs(across) <= g.body_length / 2
        return -along, over
