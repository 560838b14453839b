"""The gravel pile: surface, digging resistance (Fundamental Earthmoving Equation), bucket fill and spill.

Pile, in the dig plane: the toe at edge_x = 0, a face rising at the slope angle epsilon to the
crest height H, then flat.  The lumped pile is not depleted: every pass digs the same face.

Digging resistance: the Fundamental Earthmoving Equation in McKyes' form (reference sheet 3.1, as
implemented in Zhang's ``excavation_force.py``), applied in the frame of the pile face: the "ground"
is the face and the blade's rake angle rho is the bucket bottom's angle to it (epsilon - beta, at
least 10 deg):

    F = w (gamma g d^2 N_gamma + c d N_c)            (adhesion, surcharge and inertia terms taken as 0)
    N_gamma = (cot rho + cot b) / (2 [cos(rho+delta) + sin(rho+delta) cot(b+phi)])
    N_c     = (1 + cot b cot(b+phi)) / [cos(rho+delta) + sin(rho+delta) cot(b+phi)]

with phi the internal friction, delta the soil-steel friction, d the edge's depth below the surface
(capped at the bucket's lip height) and the failure-plane angle b the minimiser of N_gamma (the
least passive resistance).  The minimised factors are tabulated over rho once per site.  The
resistance acts on the cutting edge only while the edge moves into the pile (a passive reaction,
regularised through standstill, never a push): F_x = F sin(rho+delta) backwards plus the wall
friction of the bucket's load, tan(delta) m_load g; F_y = F cos(rho+delta) downwards, plus, while
the lift lever raises the bucket inside the pile, the column of material over the bucket floor
(w d depth gamma g).  The horizontal force follows the machine's own speed into the pile: the share
of the cutting done by lifting and tilting is carried by the column term.  Gravity's direction relative to the face is ignored (a flat-ground formula on
a slope) and so is the pile's depletion: documented simplifications.

Filling (reference sheet 3.3): dV/dt = w kappa(beta) min(d, h_lip) max(u_edge, 0), up to 1.1 x
heaped volume while the edge is in the pile; kappa rises from 0.7 with the bucket level to 1 when
rolled back 30 deg.  Out of the pile the bucket keeps at most V_cap(beta): 0.85 of heaped volume
level, 1.05 rolled back 25 deg and more, nothing tipped forward 45 deg; the excess spills with a
time constant of SPILL_TIME.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .tables import Table, smoothstep

__all__ = ["PileModel", "fee_factors"]

DEG = math.pi / 180.0
G = 9.81
SPILL_TIME = 0.25  # s
V_EPS = 0.02  # m/s: regularisation of the passive resistance
IN_PILE_CAP = 1.1  # fraction of heaped volume the pile can push into the bucket


def fee_factors(rho: float, phi: float, delta: float) -> tuple[float, float, float]:
    """(N_gamma, N_c, b) of McKyes' FEE for rake ``rho``, minimising N_gamma over b (1/4 deg grid)."""
    best = (math.inf, math.inf, 0.0)
    crd, srd = math.cos(rho + delta), math.sin(rho + delta)
    cot_r = 1.0 / math.tan(rho)
    for i in range(4, 356):
        b = i * 0.25 * DEG
        if b + phi >= math.pi:
            break
        den = crd + srd / math.tan(b + phi)
        if den <= 1e-9:
            continue
        cot_b = 1.0 / math.tan(b)
        ng = (cot_r + cot_b) / (2.0 * den)
        if ng < best[0]:
            best = (ng, (1.0 + cot_b / math.tan(b + phi)) / den, b)
    if not math.isfinite(best[0]):
        raise ValueError("no admissible failure plane for this pile and blade angle")
    return best


@dataclass(frozen=True)
class PileModel:
    slope: float
    tan_slope: float
    height: float
    density: float
    cohesion: float
    tan_delta: float
    delta: float
    width: float
    lip: float  # opening height of the bucket [m]: the deepest cut it can take
    depth: float  # bucket depth (floor length)
    heaped: float  # m^3
    n_gamma: Table  # over rho [rad]
    n_c: Table

    @classmethod
    def from_models(cls, pile, bucket) -> PileModel:
        eps = pile.slope_deg * DEG
        phi = pile.internal_friction_deg * DEG
        delta = pile.wall_friction_deg * DEG
        rhos = [r * DEG for r in range(10, 91, 5)]
        ng, nc = [], []
        for r in rhos:
            a, c, _ = fee_factors(r, phi, delta)
            ng.append(a)
            nc.append(c)
        return cls(
            slope=eps,
            tan_slope=math.tan(eps),
            height=pile.height_m,
            density=pile.bulk_density_kg_m3,
            cohesion=pile.cohesion_Pa,
            tan_delta=math.tan(delta),
            delta=delta,
            width=bucket.width_m,
            lip=bucket.depth_m,
            depth=bucket.depth_m,
            heaped=bucket.heaped_volume_m3,
            n_gamma=Table(tuple(rhos), tuple(ng)),
            n_c=Table(tuple(rhos), tuple(nc)),
        )

    def surface(self, x: float) -> float:
        """Height of the pile surface at ``x`` metres past the toe (0 before it)."""
        if x <= 0.0:
            return 0.0
        y = x * self.tan_slope
        return min(self.height, y)

    def depth_below(self, x: float, y: float) -> float:
        """Depth of the point (x past the toe, y up) below the pile surface (0 outside)."""
        d = self.surface(x) - y
        return max(0.0, d)

    def local_slope(self, x: float) -> float:
        """Slope of the face in front of a point at ``x``: epsilon up to the crest, 0 beyond."""
        return self.slope if x * self.tan_slope < self.height else 0.0

    def rake(self, beta: float) -> float:
        """Blade angle to the pile face for a bucket bottom at global angle ``beta`` (>= 10 deg)."""
        rho = self.slope - beta
        return max(10 * DEG, rho)

    def cutting_force(self, d: float, beta: float) -> float:
        """Quasi-static FEE force [N] at cut depth ``d`` with the bucket bottom at global angle ``beta``."""
        if d <= 0.0:
            return 0.0
        rho = self.rake(beta)
        d = min(self.lip, d)
        return self.width * (self.density * G * d * d * self.n_gamma(rho) + self.cohesion * d * self.n_c(rho))

    def resistance(self, d: float, beta: float, u_edge: float, load_mass: float) -> tuple[float, float]:
        """(F_x backwards, F_x slope d/du) on the cutting edge moving at ``u_edge`` m/s into the pile."""
        if d <= 0.0 or u_edge <= 0.0:
            return 0.0, 0.0
        rho = self.rake(beta)
        f = self.cutting_force(d, beta) * math.sin(rho + self.delta)
        f += self.tan_delta * load_mass * G * smoothstep(d, 0.0, 0.1)
        t = math.tanh(u_edge / V_EPS)
        return f * t, f * (1.0 - t * t) / V_EPS

    def forces(self, d: float, beta: float, u: float, load_mass: float, lift_lever: float) -> tuple[float, float, float]:
        """(:meth:`resistance` with ``u_edge = u``, its slope, :meth:`vertical_force` with ``u_machine = u``).

        The same arithmetic as the two calls, bit for bit, with the FEE force evaluated once (the
        lumped plant's hot path).
        """
        if d <= 0.0:
            return 0.0, 0.0, 0.0
        f_y = 0.0
        if u > 0.0:
            rho = max(10 * DEG, self.slope - beta)
            dd = min(self.lip, d)
            cut = self.width * (self.density * G * dd * dd * self.n_gamma(rho) + self.cohesion * dd * self.n_c(rho))
            t = math.tanh(u / V_EPS)
            f = cut * math.sin(rho + self.delta)
            f += self.tan_delta * load_mass * G * smoothstep(d, 0.0, 0.1)
            f_x, dfx = f * t, f * (1.0 - t * t) / V_EPS
            f_y = cut * math.cos(rho + self.delta) * t
        else:
            f_x = dfx = 0.0
        if lift_lever > 0.0:
            dd = min(self.lip, d)
            f_y += self.width * dd * self.depth * self.density * G * smoothstep(lift_lever, 0.0, 0.2)
        return f_x, dfx, f_y

    def vertical_force(self, d: float, beta: float, u_machine: float, lift_lever: float) -> float:
        """Downward force [N] of the pile on the bucket: the FEE's vertical part and the lifted column.

        The column of material over the bucket floor (w d depth gamma g) presses down while the lift
        lever raises the bucket inside the pile; it depends on the lever, not on the arm's rate, so a
        lift that stalls against it still feels it.
        """
        if d <= 0.0:
            return 0.0
        f = 0.0
        if u_machine > 0.0:
            rho = self.rake(beta)
            f = self.cutting_force(d, beta) * math.cos(rho + self.delta) * math.tanh(u_machine / V_EPS)
        if lift_lever > 0.0:
            dd = min(self.lip, d)
            f += self.width * dd * self.depth * self.density * G * smoothstep(lift_lever, 0.0, 0.2)
        return f

    def fill_rate(self, d: float, beta: float, u_edge: float, volume: float) -> float:
        """dV/dt [m^3/s] of material entering the bucket."""
        if d <= 0.0 or u_edge <= 0.0:
            return 0.0
        cap = IN_PILE_CAP * self.heaped
        room = (cap - volume) / (0.05 * cap)
        if room <= 0.0:
            return 0.0
        kappa = 0.7 + 0.3 * smoothstep(beta, 0.0, 30 * DEG)
        dd = min(self.lip, d)
        rate = self.width * kappa * dd * u_edge
        return rate * room if room < 1.0 else rate

    def capacity(self, beta: float) -> float:
        """Volume [m^3] a bucket at global angle ``beta`` keeps outside the pile."""
        f = 0.85 * smoothstep(beta, -45 * DEG, 0.0) + 0.2 * smoothstep(beta, 0.0, 25 * DEG)
        return f * self.heaped

    def spill_rate(self, volume: float, beta: float, in_pile: bool) -> float:
        """dV/dt [m^3/s] of material leaving the bucket (over the lip or dumped)."""
        cap = IN_PILE_CAP * self.heaped if in_pile else self.capacity(beta)
        excess = volume - cap
        return excess / SPILL_TIME if excess > 0.0 else 0.0
