"""The gravel pile and the bucket moving through it: resistance, what the bucket takes in, spill.

Pile, in the dig plane: the toe at x = 0, a face rising at the slope angle epsilon (the material's
angle of repose) to the crest height H, then flat.  The edge's depth d is its height below the
surface, less what the bucket has already taken from above it (``depleted``, see below).

**Cutting resistance** (reference sheet 3.1): the Fundamental Earthmoving Equation in McKyes' form,
in the frame of the pile face: the "ground" is the face and the blade's rake rho is the bucket
bottom's angle to it (epsilon - beta, at least 10 deg):

    F = w (gamma g d^2 N_gamma + c d N_c + q d N_q)
    N_gamma = (cot rho + cot b) / (2 [cos(rho+delta) + sin(rho+delta) cot(b+phi)])
    N_c     = (1 + cot b cot(b+phi)) / [cos(rho+delta) + sin(rho+delta) cot(b+phi)]
    N_q     = (cot rho + cot b) / [cos(rho+delta) + sin(rho+delta) cot(b+phi)]

with phi the internal friction, delta the soil-steel friction, the failure-plane angle b the
minimiser of N_gamma (the least passive resistance), and q the surcharge: the weight per area of the
material the bucket holds above its strike plane that presses on the failure wedge (a bucket heaped
in the pile pushes its heap ahead).  d is not limited to the bucket's height: a bucket buried deeper
than its opening pushes the whole face above it.  The horizontal part F sin(rho+delta) plus the
wall friction of the load, tan(delta) m_load g, is the resistance to the edge moving *into* the pile;
the vertical part F cos(rho+delta) presses the bucket down.  The wedge (between the bucket bottom, the
face and the failure plane) is whole only while the failure plane meets the face below the crest;
above it the pile's flat top cuts off a corner, and the weight term shrinks with the wedge's area
(:meth:`PileModel.wedge_share`).

**Uplift** (what a rising bucket lifts): the column of material above the bucket's opening, its
weight gamma g w s z (s the opening's horizontal span, z the depth of the opening's middle below the
surface) plus the shear on its front and side faces, K0 tan(phi) gamma g z^2 / 2 (w + 2 s) with
K0 = 1 - sin(phi) (Jaky), resists the edge moving up.

**Mobilisation.**  Both are passive: the pile pushes back only as hard as it is pushed, up to these
strengths.  Each is a state that builds up over the edge's travel into the pile (horizontal) or up
through it (vertical) over a mobilisation length x_m, and unloads over the same length when the edge
backs off:

    dF/dt = (u / x_m) (F_max - F)   (u >= 0),     dF/dt = (u / x_m) F   (u < 0),    F <= F_max

(a Dahl-type friction law; the strength limit is a return to the yield surface, as in plasticity).
So the resistance follows the bucket's own motion, not a lever, and the edge's velocity enters
without an algebraic loop through the cylinders.

**What the bucket takes in**: the material its opening (the strike plane, length L, outward normal
n) sweeps through: w L (n . v) per second, v the velocity of the opening's middle relative to the
pile, for the part of the opening below the surface.  Moving straight in, that is the opening's
height times the speed; rising, its horizontal span times the rate of climb; curling about the
hinge, the opening's middle moves about half as fast as the cutting edge.  Material taken from above the edge lowers the surface there (``depleted``, a state that
moves with the bucket: cutting into fresh face renews it; out of the pile the face slumps back to its
slope over ``SLUMP_TIME``).  While the bucket is in the pile the face above the depression, standing
at its angle of repose, slides down into it over the same ``SLUMP_TIME`` as far as the material above
the repose line through the depression's bottom, up to the crest, supplies
(:meth:`PileModel.slide_supply`): on a high pile it refills the depression whole, under a crest
just above the edge only in part.  No material enters the bucket by the slide; it changes the depth
the intake and the cutting resistance see.  While buried, the bucket takes material in until its inside is full
(the struck volume: the pile in front keeps it from running out over the edge), or, rolled back, until
it also carries the heap the pile around it supports at the material's internal friction angle; what
does not fit stays in the pile.  Out of the pile it holds what
:class:`~plants.components.bucket.BucketSection` says for its angle relative to the apparent gravity
(an accelerating machine tilts it), with the heap at the material's dynamic angle of repose (``carried_repose_drop_deg`` below the
face's slope, [U] 4 deg): a load carried on a moving, shaking bucket settles below the static angle
the face stands at (the static
angle, 36 deg, would carry 1.13 x the SAE heaped volume; loaders carry 0.85-1.05 of it in gravel).
The excess runs over the lip with a time constant of SPILL_TIME.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..tables import Table, smoothstep
from .bucket import BucketSection

__all__ = ["PileModel", "fee_factors"]

DEG = math.pi / 180.0
G = 9.81
SPILL_TIME = 0.25  # s: the excess over the lip runs out with this time constant  [U]
SLUMP_TIME = 2.0  # s: a cut face slumps back to its slope with this time constant  [U]
ROOM_BAND = 0.05  # fraction of the heaped volume over which the in-pile intake closes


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
    k_up: float  # K0 tan(phi) of the uplift shear
    x_m: float  # mobilisation length [m]
    width: float
    heaped: float  # m^3
    bucket: BucketSection
    in_pile_cap: Table  # volume the buried bucket holds [m^3] over beta
    n_gamma: Table  # over rho [rad]
    n_c: Table
    n_q: Table
    fail_angle: Table  # the failure plane's angle b to the face, over rho [rad]
    wedge_reach: Table  # cos(eps) sin(eps + b) / sin(b): the wedge's top above the edge per metre of depth
    wedge_whole: Table  # cos(eps)^2 (cot rho + cot b) / 2: the wedge's cross-section per depth squared
    wedge_corner: Table  # sin(b) / (2 sin(eps) sin(eps + b)): the corner above the crest per height squared

    @classmethod
    def from_models(cls, pile, bucket) -> PileModel:
        eps = pile.slope_deg * DEG
        phi = pile.internal_friction_deg * DEG
        delta = pile.wall_friction_deg * DEG
        rhos = [r * DEG for r in range(10, 91, 5)]
        ng, nc, nq, bs = [], [], [], []
        for r in rhos:
            a, c, b = fee_factors(r, phi, delta)
            ng.append(a)
            nc.append(c)
            bs.append(b)
            nq.append(2.0 * a)  # N_q = 2 N_gamma in McKyes' form (same failure plane)
        section = BucketSection.from_model(bucket, pile.slope_deg - pile.carried_repose_drop_deg)
        buried = BucketSection.from_model(bucket, pile.internal_friction_deg)
        return cls(
            slope=eps,
            tan_slope=math.tan(eps),
            height=pile.height_m,
            density=pile.bulk_density_kg_m3,
            cohesion=pile.cohesion_Pa,
            tan_delta=math.tan(delta),
            delta=delta,
            k_up=(1.0 - math.sin(phi)) * math.tan(phi),
            x_m=pile.mobilisation_length_m,
            width=bucket.width_m,
            heaped=bucket.heaped_volume_m3,
            bucket=section,
            in_pile_cap=Table(buried.held.xs, tuple(max(v, section.struck) for v in buried.held.ys)),
            n_gamma=Table(tuple(rhos), tuple(ng)),
            n_c=Table(tuple(rhos), tuple(nc)),
            n_q=Table(tuple(rhos), tuple(nq)),
            fail_angle=Table(tuple(rhos), tuple(bs)),
            wedge_reach=Table(tuple(rhos), tuple(math.cos(eps) * math.sin(eps + b) / math.sin(b) for b in bs)),
            wedge_whole=Table(tuple(rhos), tuple(0.5 * math.cos(eps) ** 2 * (1.0 / math.tan(r) + 1.0 / math.tan(b))
                                                 for r, b in zip(rhos, bs))),
            wedge_corner=Table(tuple(rhos), tuple(0.5 * math.sin(b) / (math.sin(eps) * math.sin(eps + b)) for b in bs)),
        )

    # ------------------------------------------------------------------ geometry
    def surface(self, x: float) -> float:
        """Height of the intact pile surface at ``x`` metres past the toe (0 before it)."""
        if x <= 0.0:
            return 0.0
        return min(self.height, x * self.tan_slope)

    def depth_below(self, x: float, y: float, depleted: float = 0.0) -> float:
        """Depth of the point (x past the toe, y up) below the surface, less ``depleted`` (0 outside).

        Before the toe the floor is hard ground, not material: an edge below it there is 0 deep.
        """
        if x <= 0.0:
            return 0.0
        d = self.surface(x) - y - depleted
        return max(0.0, d)

    def local_slope(self, x: float) -> float:
        """Slope of the face in front of a point at ``x``: epsilon up to the crest, 0 beyond."""
        return self.slope if x * self.tan_slope < self.height else 0.0

    def rake(self, beta: float) -> float:
        """Blade angle to the pile face for a bucket bottom at global angle ``beta`` (>= 10 deg)."""
        return max(10 * DEG, self.slope - beta)

    # ------------------------------------------------------------------ strengths
    def surcharge(self, volume: float, beta: float) -> float:
        """q [Pa]: the part of the load above the bucket's struck volume, spread over the opening."""
        extra = volume - self.bucket.struck
        if extra <= 0.0:
            return 0.0
        return self.density * G * extra / (self.width * self.bucket.opening)

    def cutting_force(self, d: float, beta: float, q: float = 0.0, *, rho: float | None = None,
                      share: float = 1.0) -> float:
        """The FEE force F [N] at cut depth ``d``, bottom angle ``beta`` and surcharge ``q``
        (``rho``: the rake of ``beta``, when the caller has it; ``share``: the part of the failure
        wedge the pile holds, :meth:`wedge_share`, which scales the wedge's weight term)."""
        if d <= 0.0:
            return 0.0
        if rho is None:
            rho = self.rake(beta)
        return self.width * d * (self.density * G * d * self.n_gamma(rho) * share + self.cohesion * self.n_c(rho)
                                 + q * self.n_q(rho))

    def wedge_share(self, d: float, rho: float, edge_y: float) -> float:
        """The part of the FEE's failure wedge that lies in the pile, for an edge at height ``edge_y``
        and depth ``d`` below the face (rake ``rho``).

        In the face's frame the wedge is the triangle between the bucket bottom (rake rho), the face
        and the failure plane at b to the face; its cross-section is h^2 (cot rho + cot b) / 2 with
        h = d cos(epsilon) the depth normal to the face, and the failure plane, rising at epsilon + b
        from the horizontal, meets the face h sin(epsilon + b) / sin(b) above the edge.  Where that is
        above the crest H, the pile's flat top cuts off the triangle between the face, the failure
        plane and the level H: (y_W - H)^2 sin(b) / (2 sin(epsilon) sin(epsilon + b)).  The three
        factors of rho are tabulated with the FEE's (every 5 deg of rake).
        """
        if d <= 0.0:
            return 0.0
        over = edge_y + d * self.wedge_reach(rho) - self.height
        if over <= 0.0:
            return 1.0
        return 1.0 - self.wedge_corner(rho) * over * over / (self.wedge_whole(rho) * d * d)

    def opening(self, beta: float, cos_beta: float, sin_beta: float) -> tuple[float, float, float]:
        """(horizontal span, vertical extent, in-pile capacity) of the opening at bottom angle
        ``beta``: the bucket's tables looked up once for :meth:`strengths`, :meth:`intake`,
        :meth:`depletion_rate` and :meth:`spill_rate` of one evaluation."""
        b = self.bucket
        return b.open_span(beta), max(cos_beta * b.height - sin_beta * b.depth, 0.0), self.in_pile_cap(beta)

    def strengths(self, d: float, beta: float, volume: float, *, opening=None,
                  edge_y: float | None = None) -> tuple[float, float, float]:
        """(horizontal strength [N], ratio of the vertical to the horizontal cutting part, uplift strength [N]).

        The horizontal strength is F sin(rho+delta) + tan(delta) m_load g; pushing it presses the
        bucket down by cot(rho+delta) times its cutting part.  ``opening``: :meth:`opening` at ``beta``;
        ``edge_y``: the edge's height, for the wedge the crest cuts off (:meth:`wedge_share`; without it
        the wedge is whole).
        """
        if d <= 0.0:
            return 0.0, 0.0, 0.0
        rho = self.rake(beta)
        srd, crd = math.sin(rho + self.delta), math.cos(rho + self.delta)
        share = 1.0 if edge_y is None else self.wedge_share(d, rho, edge_y)
        cut = self.cutting_force(d, beta, self.surcharge(volume, beta), rho=rho, share=share) * srd
        fric = self.tan_delta * self.density * max(volume, 0.0) * G * smoothstep(d, 0.0, 0.1)
        h = cut + fric
        ratio = (cut / h) * crd / srd if h > 0.0 else 0.0
        b = self.bucket
        if opening is None:
            span, oh = b.open_span(beta), b.open_height(beta)
        else:
            span, oh = opening[0], opening[1]
        over = d - 0.5 * oh  # material above the middle of the opening
        if over > 0.0:
            col = self.density * G * over
            up = col * self.width * span + 0.5 * self.k_up * col * over * (self.width + 2.0 * span)
        else:
            up = 0.0
        return h, ratio, up

    @staticmethod
    def mobilise(force: float, strength: float, u: float, x_m: float) -> float:
        """dF/dt of a passive resistance ``force`` with ``strength`` under motion ``u`` into the material."""
        if u >= 0.0:
            return u * (strength - force) / x_m
        return u * force / x_m

    # ------------------------------------------------------------------ material flow
    def intake(self, d: float, beta: float, u_open: float, w_open: float, volume: float, *,
               opening=None, cos_sin=None) -> float:
        """dV/dt [m^3/s] of material entering the buried bucket.

        ``u_open``, ``w_open``: the velocity of the opening's middle (forward into the pile, up),
        relative to the pile.  The opening sweeps w (L n . v) of material per second, L n its length
        times its outward normal; only the part of it below the surface takes material in.
        ``opening``, ``cos_sin``: :meth:`opening` and (cos, sin) at ``beta``, when the caller has them.
        """
        if d <= 0.0:
            return 0.0
        b = self.bucket
        if opening is None:
            cap, oh = self.in_pile_cap(beta), b.open_height(beta)
        else:
            cap, oh = opening[2], opening[1]
        room = (cap - volume) / (ROOM_BAND * self.heaped)
        if room <= 0.0:
            return 0.0
        c, s = (math.cos(beta), math.sin(beta)) if cos_sin is None else cos_sin
        sweep = u_open * (b.height * c - b.depth * s) + w_open * (b.height * s + b.depth * c)
        if sweep <= 0.0:
            return 0.0
        rate = self.width * sweep * min(1.0, d / max(oh, 0.05))
        return rate * room if room < 1.0 else rate

    def slide_supply(self, depleted: float, surface_y: float) -> float:
        """Cross-section [m^2] of the pile above the repose line through the depression's bottom: what
        the face above a depression ``depleted`` deep under an intact surface at ``surface_y`` can slide
        into it.

        The line through (x_e, y_s - D) at the face's slope epsilon runs D below the face, parallel
        to it, up to the crest H, then meets the flat top D / tan(epsilon) further on: a band D thick
        (vertically) over the face's remaining horizontal run (H - y_s) / tan(epsilon), and the
        triangle the flat top adds,

            A = D (H - y_s) / tan(epsilon) + D^2 / (2 tan(epsilon)).

        An edge under the flat top (y_s = H) has only the triangle.  The face is at its angle of
        repose, so an undercut of it fails and slides down (Coetzee and Els 2009: much of a bucket's
        load enters from the failure zone above the edge); only the material above the repose line
        can go, and the crest bounds it.
        """
        if depleted <= 0.0:
            return 0.0
        run = max(self.height - surface_y, 0.0)
        return depleted * (run + 0.5 * depleted) / self.tan_slope

    def depletion_rate(self, d: float, beta: float, u_open: float, w_open: float, depleted: float, *,
                       opening=None, surface_y: float | None = None) -> float:
        """d(depleted)/dt: the surface over the edge sinks as the rising opening takes material from above
        it, is renewed as the bucket moves on into fresh face, and slumps back once the edge is out.

        While buried, the face above the depression slides into it over ``SLUMP_TIME`` as far as it
        has the material (:meth:`slide_supply` at ``surface_y``, the intact surface over the edge;
        without it, the crest is taken as out of reach): refilling D over the opening's span takes
        about D s, so the slide is -(D / T) min(1, A / (D s)).
        """
        if d <= 0.0:
            return -depleted / SLUMP_TIME if depleted > 0.0 else 0.0
        span = max(self.bucket.open_span(beta) if opening is None else opening[0], 0.1)
        rate = max(w_open, 0.0) * smoothstep(d, 0.0, 0.1) - max(u_open, 0.0) * depleted / span
        if depleted > 0.0:
            need = depleted * span
            supply = need if surface_y is None else min(need, self.slide_supply(depleted, surface_y))
            rate -= supply / (span * SLUMP_TIME)
        return rate

    def held(self, beta: float, tilt: float = 0.0) -> float:
        """Volume [m^3] the bucket holds at rest out of the pile at angle ``beta``; ``tilt`` [rad] is
        the apparent gravity's tilt backwards (an accelerating machine)."""
        return self.bucket.held(beta + tilt)

    def spill_rate(self, volume: float, beta: float, in_pile: bool, tilt: float = 0.0, *, opening=None) -> float:
        """dV/dt [m^3/s] of material leaving the bucket (over the lip, or dumped)."""
        if in_pile:
            cap = self.in_pile_cap(beta) if opening is None else opening[2]
        else:
            cap = self.held(beta, tilt)
        excess = volume - cap
        return excess / SPILL_TIME if excess > 0.0 else 0.0
