"""The planar plant's candidate material: rotating irregular convex grains, and their angle of repose.

A grain is a convex polygon of 5-7 vertices drawn per grain from a seeded RNG on an ellipse of
aspect ratio 1-1.5 (turned at random), rounded by a tenth of its radius, scaled to the area of a
disc of the grain's radius.  The grains rotate: what holds a face is the interlocking of their
corners plus Coulomb friction.

``repose(friction, ...)`` pours a heap on a fixed base with the plant's solver settings and fits
its two faces between 20 % and 80 % of its height; ``step_cost`` times settled grains against the
plant's discs.  ``python -m plants.planar.material repose`` prints the angle against friction,
``... speed`` the cost per step.  Measured (``docs/validation.md``, planar section), these grains
pour to 17-29 deg for friction 0.2-1.2 (no steeper past 0.6), elongated grains of 3-4 vertices to
at most about 40 deg, with faces that scatter by 4-10 deg: no smooth curve through 30, 36 and 42
deg, so the plant does not use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

__all__ = [
    "ASPECT",
    "ROUNDING",
    "VERTS",
    "Repose",
    "face_angles",
    "grain_vertices",
    "main",
    "make_grain",
    "repose",
    "step_cost",
]

ROUNDING = 0.1  # rounding radius of a grain, in grain radii
VERTS = (5, 7)  # vertices per grain, inclusive
ASPECT = (1.0, 1.5)  # aspect ratio of the ellipse the vertices are drawn on


def grain_vertices(rng: np.random.Generator, radius: float, verts: tuple[int, int] = VERTS,
                   aspect: tuple[float, float] = ASPECT) -> tuple[list[tuple[float, float]], float]:
    """Vertices (about the centroid) and rounding radius of one grain of nominal ``radius``.

    The rounded polygon's area is that of a disc of ``radius`` (to rounding of the scale), so the
    mass of a pile per particle count does not change with the shape.
    """
    k = int(rng.integers(verts[0], verts[1] + 1))
    ang = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * (2 * math.pi / k)
    a = math.sqrt(rng.uniform(*aspect))
    turn = rng.uniform(0.0, 2 * math.pi)
    x, y = np.cos(ang) * a, np.sin(ang) / a
    x, y = x * math.cos(turn) - y * math.sin(turn), x * math.sin(turn) + y * math.cos(turn)
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    perim = float(np.sum(np.hypot(np.roll(x, -1) - x, np.roll(y, -1) - y)))
    rr = ROUNDING * radius
    # scale s so that s^2 area + s perim rr + pi rr^2 = pi radius^2
    target = math.pi * radius * radius - math.pi * rr * rr
    s = (-perim * rr + math.sqrt((perim * rr) ** 2 + 4 * area * target)) / (2 * area)
    pts = [(float(s * xi), float(s * yi)) for xi, yi in zip(x, y)]
    c = pymunk.Poly(None, pts, radius=rr).center_of_gravity
    return [(vx - c.x, vy - c.y) for vx, vy in pts], rr


def make_grain(verts, rr: float, mass: float) -> tuple[pymunk.Body, pymunk.Poly]:
    """A rotating body and its rounded polygon (vertices about the centroid, as ``grain_vertices`` gives)."""
    c = pymunk.Poly(None, verts, radius=rr)
    # pymunk's moment_for_poly leaves the rounding out: scale the bare polygon's moment by the
    # rounded grain's area over the bare polygon's (the radius of gyration grows as the size does;
    # within 3 % of the moment integrated over the rounded shape, tests/plants/planar)
    bare = pymunk.Poly(None, verts).area
    b = pymunk.Body(float(mass), pymunk.moment_for_poly(float(mass), verts) * c.area / bare)
    c.body = b
    c.elasticity = 0.0
    return b, c


@dataclass(frozen=True)
class Repose:
    """A poured heap: the angle of each face (deg), its height (m), grains kept, simulated time (s)."""

    left_deg: float
    right_deg: float
    height: float
    kept: int
    sim_s: float
    base: float

    @property
    def angle(self) -> float:
        """Mean of the two fitted faces, deg."""
        return 0.5 * (self.left_deg + self.right_deg)

    @property
    def height_deg(self) -> float:
        """The angle of a heap of this height on the whole base (feet pinned at its ends), deg."""
        return math.degrees(math.atan(self.height / (0.5 * self.base)))


def _space(iterations: int, slop: float) -> pymunk.Space:
    """A space with the plant's settings (``plants.planar.world``): the non-threaded solver."""
    sp = pymunk.Space(threaded=False)
    sp.gravity = (0.0, -9.81)
    sp.iterations = int(iterations)
    sp.collision_slop = float(slop)
    return sp


def face_angles(x: np.ndarray, top: np.ndarray, base: float, bin_w: float) -> tuple[float, float, float]:
    """Angles (deg) of the two faces of a heap on ``[-base/2, base/2]`` and its height.

    ``x`` and ``top`` are the grains' centres and the tops of their bounding boxes; the surface is
    the highest top per column of ``bin_w``, each face a least-squares line through the columns on
    its side of the apex between 20 % and 80 % of the height.
    """
    edges = np.arange(-base / 2, base / 2 + 1e-9, bin_w)
    nb = len(edges) - 1
    idx = np.clip(np.floor((x + base / 2) / bin_w).astype(np.int64), 0, nb - 1)
    prof = np.zeros(nb)
    np.maximum.at(prof, idx, top)
    xc = 0.5 * (edges[:-1] + edges[1:])
    h = float(prof.max())
    apex = float(xc[int(np.argmax(prof))])
    out = []
    for side in (-1.0, 1.0):
        m = ((xc - apex) * side > 0) & (prof >= 0.2 * h) & (prof <= 0.8 * h)
        if int(m.sum()) < 3:
            out.append(float("nan"))
            continue
        out.append(math.degrees(math.atan(abs(float(np.polyfit(xc[m], prof[m], 1)[0])))))
    return out[0], out[1], h


def repose(friction: float, *, grains: int = 600, base: float = 3.0, seed: int = 0, radius: float = 0.05,
           spread: float = 0.2, dt: float = 1 / 240, iterations: int = 10, slop: float = 0.002,
           rate: float = 40.0, settle_max_s: float = 8.0, verts: tuple[int, int] = VERTS,
           aspect: tuple[float, float] = ASPECT) -> Repose:
    """Pour ``grains`` grains of ``friction`` onto a fixed base of width ``base`` and measure the heap.

    The base is a rough floor (friction 1 against the grain's square-root share, as the plant's
    ground) whose ends pin the heap's feet: what runs past them falls off and is not counted.  The
    grains drop one at a time, at most ``rate`` per second, from just above the heap's top at its
    centre (a spout that rises with the heap), each when the spout is clear.  Then the heap settles
    until every grain is slower than 0.02 m/s (at most ``settle_max_s``).
    """
    rng = np.random.default_rng(seed)
    sp = _space(iterations, slop)
    floor = pymunk.Segment(sp.static_body, (-base / 2, -0.05), (base / 2, -0.05), 0.05)
    floor.friction = 1.0
    sp.add(floor)
    pf = math.sqrt(friction)  # pymunk multiplies the two shapes' frictions
    reach = radius * (1 + spread) * math.sqrt(aspect[1]) * 1.1  # a grain's largest half-extent
    every = max(1, round(1.0 / (rate * dt)))
    bodies: list[pymunk.Body] = []
    shapes: list[pymunk.Poly] = []
    everything = pymunk.ShapeFilter()
    k = 0
    poured = 0
    while poured < grains:
        if k % every == 0:
            x0 = float(rng.uniform(-radius, radius))
            hit = sp.segment_query_first((x0, 50.0), (x0, -1.0), 0.0, everything)
            top = hit.point.y if hit is not None else 0.0  # the heap's surface under the spout
            spout = (x0, top + 2.0 * reach)
            if sp.point_query_nearest(spout, reach, everything) is None:
                r = radius * float(rng.uniform(1 - spread, 1 + spread))
                pts, rr = grain_vertices(rng, r, verts, aspect)
                b, c = make_grain(pts, rr, 1.0)
                b.position = spout
                c.friction = pf
                sp.add(b, c)
                bodies.append(b)
                shapes.append(c)
                poured += 1
        sp.step(dt)
        k += 1
        if k % 240 == 0:  # drop what fell off the base
            for b, c in [(b, c) for b, c in zip(bodies, shapes) if b.position.y < -1.0]:
                sp.remove(b, c)
                bodies.remove(b)
                shapes.remove(c)
    for j in range(round(settle_max_s / dt)):
        sp.step(dt)
        k += 1
        if j % 24 == 0 and j >= 240 and max((b.velocity.length for b in bodies if b.position.y > -0.5),
                                            default=0.0) < 0.02:
            break
    on = [(b.position.x, c.cache_bb().top) for b, c in zip(bodies, shapes) if b.position.y > 0.0]
    if not on:  # everything ran off the base
        return Repose(float("nan"), float("nan"), 0.0, 0, k * dt, base)
    xy = np.array(on)
    left, right, h = face_angles(xy[:, 0], xy[:, 1], base, 2 * radius)
    return Repose(left, right, h, len(on), k * dt, base)


def step_cost(grains: int, kind: str, *, seed: int = 0, radius: float = 0.05, spread: float = 0.2,
              friction: float = 0.4, dt: float = 1 / 240, iterations: int = 10, slop: float = 0.002,
              settle_s: float = 4.0, steps: int = 480) -> float:
    """CPU milliseconds per physics step of ``grains`` settled grains in a 4 m wide bin, all awake.

    ``kind`` is ``"disc"`` (the plant's non-rotating discs), ``"rdisc"`` (rotating discs) or
    ``"poly"`` (this module's grains).  The grains drop from a loose lattice, settle for
    ``settle_s`` and are then timed over ``steps`` steps (process time, one core).
    """
    import time

    rng = np.random.default_rng(seed)
    sp = _space(iterations, slop)
    width = 4.0
    for a, b in (((-0.5, 0.0), (width + 0.5, 0.0)), ((0.0, 0.0), (0.0, 40.0)), ((width, 0.0), (width, 40.0))):
        s = pymunk.Segment(sp.static_body, a, b, 0.05)
        s.friction = 1.0
        sp.add(s)
    d = 2.6 * radius
    cols = int(width / d) - 1
    pf = math.sqrt(friction)
    for i in range(grains):
        r = radius * float(rng.uniform(1 - spread, 1 + spread))
        if kind == "poly":
            pts, rr = grain_vertices(rng, r)
            b, c = make_grain(pts, rr, 1.0)
        elif kind in ("disc", "rdisc"):
            b = pymunk.Body(1.0, float("inf") if kind == "disc" else pymunk.moment_for_circle(1.0, 0.0, r))
            c = pymunk.Circle(b, r)
        else:
            raise ValueError(f"kind must be disc, rdisc or poly, got {kind!r}")
        b.position = (d * (1 + i % cols) + float(rng.uniform(-0.01, 0.01)), d * (1 + i // cols))
        c.friction = pf
        sp.add(b, c)
    for _ in range(round(settle_s / dt)):
        sp.step(dt)
    c0 = time.process_time()
    for _ in range(steps):
        sp.step(dt)
    return 1e3 * (time.process_time() - c0) / steps


def _pair(kind):
    """An argparse type: ``LO,HI`` of ``kind`` with LO <= HI."""
    import argparse

    def parse(text: str):
        try:
            lo, hi = (kind(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected LO,HI, got {text!r}") from None
        if not 0 < lo <= hi:
            raise argparse.ArgumentTypeError(f"expected 0 < LO <= HI, got {text!r}")
        return lo, hi

    return parse


def _positive(kind):
    """An argparse type: a number of ``kind`` greater than 0."""
    import argparse

    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
        return v

    return parse


def _floats(text: str) -> list[float]:
    import argparse

    try:
        out = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if any(not (0 <= f <= 10) for f in out):
        raise argparse.ArgumentTypeError(f"frictions must be in [0, 10], got {text!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    """``repose``: the angle table against friction; ``speed``: step cost of discs against grains."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m plants.planar.material", description=main.__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("repose", help="pour heaps and print the angle of repose against friction")
    a.add_argument("--friction", type=_floats, default="0.2,0.4,0.6,0.8,1.2", help="comma-separated frictions")
    a.add_argument("--seeds", type=_positive(int), default=3)
    a.add_argument("--grains", type=_positive(int), default=900)
    a.add_argument("--base", type=_positive(float), default=4.0, help="width of the fixed base, m")
    a.add_argument("--verts", type=_pair(int), default=VERTS, help="vertices per grain, LO,HI (at least 3)")
    a.add_argument("--aspect", type=_pair(float), default=ASPECT, help="aspect ratio drawn per grain, LO,HI")
    b = sub.add_parser("speed", help="CPU ms per physics step: discs against grains")
    b.add_argument("--grains", type=_positive(int), default=2000)
    args = ap.parse_args(argv)
    if args.cmd == "speed":
        for kind in ("disc", "rdisc", "poly"):
            print(f"{kind:>5} {args.grains} grains: {step_cost(args.grains, kind):.2f} ms per step", flush=True)
        return 0
    verts, aspect = args.verts, args.aspect
    if verts[0] < 3:
        ap.error(f"--verts: a polygon has at least 3 vertices, got {verts[0]}")
    print(f"{'friction':>8} {'seed':>4} {'left':>6} {'right':>6} {'height':>6} {'h deg':>6} {'kept':>5}")
    for f in args.friction:
        angles, hdeg = [], []
        for seed in range(args.seeds):
            r = repose(f, grains=args.grains, base=args.base, seed=seed, verts=verts, aspect=aspect)
            angles += [r.left_deg, r.right_deg]
            hdeg.append(r.height_deg)
            print(f"{f:8.2f} {seed:4d} {r.left_deg:6.1f} {r.right_deg:6.1f} {r.height:6.2f} {r.height_deg:6.1f} "
                  f"{r.kept:5d}", flush=True)
        print(f"{f:8.2f} faces {np.nanmean(angles):.1f} +- {np.nanstd(angles):.1f} deg (mean, sd), "
              f"height angle {np.mean(hdeg):.1f} deg", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
