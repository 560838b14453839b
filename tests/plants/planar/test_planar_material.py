"""The planar material's pieces: the grain shapes, the heap-face fit and the pour procedure.

The shapes are checked against hand geometry (the area of a rounded polygon, its centroid, the
vertex count and the elongation drawn); the face fit against heaps drawn on exact lines; the pour
for determinism, for what it keeps on the base and for the frictionless limit.  The calibration of
the angle of repose against the site's slope is not tested here: the grains do not reach it (see
``docs/validation.md``, planar section).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from plants.planar.material import (
    ASPECT,
    ROUNDING,
    VERTS,
    face_angles,
    grain_vertices,
    main,
    make_grain,
    repose,
)


def _area(verts, rr):
    """Area of a convex polygon rounded by ``rr``: polygon + perimeter x rr + a full disc of rr."""
    x = np.array([v[0] for v in verts])
    y = np.array([v[1] for v in verts])
    poly = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    perim = float(np.sum(np.hypot(np.roll(x, -1) - x, np.roll(y, -1) - y)))
    return poly + perim * rr + math.pi * rr * rr


def test_grains_have_the_area_of_their_disc_and_sit_on_their_centroid():
    rng = np.random.default_rng(3)
    counts = set()
    for _ in range(200):
        r = float(rng.uniform(0.04, 0.06))
        verts, rr = grain_vertices(rng, r)
        counts.add(len(verts))
        assert rr == pytest.approx(ROUNDING * r)
        assert _area(verts, rr) == pytest.approx(math.pi * r * r, rel=1e-9)
        c = pymunk.Poly(None, verts, radius=rr).center_of_gravity
        assert abs(c.x) < 1e-12 and abs(c.y) < 1e-12
        # elongation: the grain is longer than wide by no more than the largest aspect ratio drawn
        # (the ellipse's axes are sqrt(a) and 1/sqrt(a); the polygon inscribed in it, plus rounding)
        pts = np.array(verts)
        d = np.hypot(pts[:, 0], pts[:, 1])
        assert d.max() + rr <= r * math.sqrt(ASPECT[1]) * 1.5
    assert counts == set(range(VERTS[0], VERTS[1] + 1))


def test_a_grain_rotates_with_the_moment_of_its_rounded_polygon():
    """The moment about the centroid, integrated by hand over a fine grid of the rounded shape."""
    rng = np.random.default_rng(0)
    for _ in range(3):
        verts, rr = grain_vertices(rng, 0.05)
        b, c = make_grain(verts, rr, 2.0)
        c.cache_bb()  # world vertices of a body at the origin, for point_query
        h = 0.001
        g = np.arange(-0.09, 0.09, h) + h / 2
        inside = [(x, y) for x in g for y in g if c.point_query((float(x), float(y))).distance <= 0.0]
        pts = np.array(inside)
        area = len(pts) * h * h
        moment = 2.0 / area * float(np.sum(pts[:, 0] ** 2 + pts[:, 1] ** 2)) * h * h
        assert area == pytest.approx(math.pi * 0.05**2, rel=0.01)
        assert b.moment == pytest.approx(moment, rel=0.03)  # the area scaling of make_grain: within 3 %
        assert b.moment >= 0.5 * 2.0 * 0.05**2  # a disc of the same area has the least moment


@pytest.mark.parametrize("left,right", [(30.0, 30.0), (36.0, 42.0), (42.0, 25.0)])
def test_face_fit_recovers_the_angles_of_a_drawn_heap(left, right):
    base, bw = 4.0, 0.1
    tl, tr = math.tan(math.radians(left)), math.tan(math.radians(right))
    h = 1.2
    # apex at x0 so that both faces reach the base inside [-base/2, base/2]
    x0 = -base / 2 + h / tl + 0.05
    xs = np.arange(-base / 2 + 0.01, base / 2, 0.01)
    tops = np.where(xs < x0, h - (x0 - xs) * tl, h - (xs - x0) * tr)
    keep = tops > 0
    a, b, hh = face_angles(xs[keep], tops[keep], base, bw)
    assert hh == pytest.approx(h, abs=0.02)
    assert a == pytest.approx(left, abs=1.0)
    assert b == pytest.approx(right, abs=1.0)


def test_face_fit_says_nan_when_a_side_has_no_face():
    xs = np.linspace(-1.0, 1.0, 201)
    tops = np.where(xs < 0.0, 1.0, 1.0 - 2.0 * xs)  # flat on the left: no column between 20 and 80 %
    a, b, _ = face_angles(xs, tops.clip(0.0), 2.0, 0.1)
    assert math.isnan(a)
    assert b == pytest.approx(math.degrees(math.atan(2.0)), abs=1.0)


def test_pour_is_deterministic_and_keeps_what_the_base_holds():
    r1 = repose(0.6, grains=150, base=2.0, seed=1)
    r2 = repose(0.6, grains=150, base=2.0, seed=1)
    assert r1 == r2  # bit for bit: same seed, same heap
    # a fixed-base heap needs an overflowing pour: a 2 m base holds a heap of about 1 m^2 at
    # 45 deg, some 100 grains of 0.05 m; the rest ran off its ends
    assert 0 < r1.kept < 150
    assert r1.height > 0.1  # more than one layer of grains


def test_frictionless_grains_pour_flatter_than_rough_ones():
    """The limit: without friction only the corners hold a face; with friction 0.8 the heap is higher."""
    smooth = repose(0.0, grains=200, base=2.0, seed=0)
    rough = repose(0.8, grains=200, base=2.0, seed=0)
    assert smooth.height < rough.height
    assert smooth.kept < rough.kept


@pytest.mark.parametrize("argv", [["repose", "--verts", "2,4"], ["repose", "--aspect", "2,1"],
                                  ["repose", "--friction", "a"], ["repose", "--seeds", "0"],
                                  ["speed", "--grains", "x"], ["nonsense"]])
def test_the_calibration_command_rejects_wrong_usage_with_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert "error:" in capsys.readouterr().err
