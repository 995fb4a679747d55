"""Hypothesis strategies shared by the test modules."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shapely.geometry import Point, Polygon

from flocking import Params, State

# --------------------------------------------------------------------------------------------------
# Zones and scenes (test_zones, test_planning)


@st.composite
def star_polygons(draw, *, center=None, radius=None, min_vertices=5, max_vertices=14, convex=False):
    """A simple polygon, star-shaped about its centre (convex when ``convex``), on an integer grid."""
    cx, cy = center if center is not None else (draw(st.integers(-50, 50)), draw(st.integers(-50, 50)))
    r = radius if radius is not None else draw(st.integers(4, 20))
    n = draw(st.integers(min_vertices, max_vertices))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=n, max_size=n)))
    radii = [r] * n if convex else draw(st.lists(st.floats(0.3 * r, r), min_size=n, max_size=n))
    pts = [
        (round(cx + rr * math.cos(a)), round(cy + rr * math.sin(a)))
        for a, rr in zip(angles, radii, strict=True)
    ]
    pts = [pt for k, pt in enumerate(pts) if pt != pts[k - 1]]
    poly = Polygon(pts) if len(set(pts)) >= 3 else Polygon()
    if convex:
        poly = poly.convex_hull
    if not isinstance(poly, Polygon) or not poly.is_valid or poly.area < 1:
        return Polygon([(cx - 1, cy - 1), (cx + 2, cy - 1), (cx + 1, cy + 2)])
    return poly


@st.composite
def scenes(draw, *, min_zones=1, max_zones=5, overlapping=True, convex=None):
    """``(start, goal, polygons)``: zones on an integer grid and two endpoints outside every zone."""
    k = draw(st.integers(min_zones, max_zones))
    polys = []
    for _ in range(k):
        cvx = draw(st.booleans()) if convex is None else convex
        p = draw(star_polygons(convex=cvx))
        if not overlapping and any(p.intersects(q) for q in polys):
            continue
        polys.append(p)
    if not polys:
        polys.append(draw(star_polygons(convex=True)))
    coord = st.integers(-80, 80)
    start = (draw(coord), draw(coord))
    goal = (draw(coord), draw(coord))
    assume(not any(p.intersects(Point(e)) for p in polys for e in (start, goal)))
    return np.array(start, float), np.array(goal, float), polys


# --------------------------------------------------------------------------------------------------
# Point sets (test_hull): random, and adversarial for exact hulls


def _as_array(pts):
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


def uniform_points(*, min_size=1, max_size=60, bound=1e3):
    """Points with arbitrary float coordinates in ``[-bound, bound]`` (subnormals and ties included)."""
    coord = st.floats(-bound, bound, allow_nan=False, allow_infinity=False)
    return st.lists(st.tuples(coord, coord), min_size=min_size, max_size=max_size).map(_as_array)


def grid_points(*, min_size=1, max_size=60, half=4):
    """Points on a small integer grid: many duplicates and many collinear triples."""
    coord = st.integers(-half, half)
    return st.lists(st.tuples(coord, coord), min_size=min_size, max_size=max_size).map(_as_array)


@st.composite
def circle_points(draw, *, min_size=3, max_size=60):
    """Points on a circle (cos/sin rounded to floats: almost, but not exactly, in convex position)."""
    n = draw(st.integers(min_size, max_size))
    r = draw(st.sampled_from([1.0, 1e-3, 1e3, 1e9]))
    c = draw(st.sampled_from([(0.0, 0.0), (0.5, -3.25), (1e9, 1e9)]))
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False) + draw(st.floats(0, 1))
    return np.column_stack((c[0] + r * np.cos(t), c[1] + r * np.sin(t)))


@st.composite
def nearly_collinear_points(draw, *, min_size=3, max_size=40):
    """Points on a line perturbed by a few units in the last place (~1e-15): orientation is all rounding."""
    n = draw(st.integers(min_size, max_size))
    a = np.array([draw(st.floats(-10, 10)), draw(st.floats(-10, 10))])
    d = np.array([draw(st.floats(-3, 3)), draw(st.floats(-3, 3))])
    t = np.array(draw(st.lists(st.floats(-2, 2), min_size=n, max_size=n)))
    pts = a + t[:, None] * d
    ulps = np.array(draw(st.lists(st.integers(-3, 3), min_size=2 * n, max_size=2 * n))).reshape(n, 2)
    return pts + ulps * np.spacing(np.abs(pts) + 1.0)


@st.composite
def offset_points(draw, *, min_size=1, max_size=40):
    """Small spreads (grid steps of 2^-20 or tiny floats) around a huge offset (1e9)."""
    base = draw(uniform_points(min_size=min_size, max_size=max_size, bound=1.0))
    if draw(st.booleans()):
        base = np.round(base * 8) / 8  # coarse steps: collinear triples survive the offset exactly
    return base + draw(st.sampled_from([1e9, -1e9, 2.0**40]))


def point_sets(**kwargs):
    """Any of the point-set strategies above."""
    return st.one_of(
        uniform_points(**kwargs),
        grid_points(**kwargs),
        circle_points(),
        nearly_collinear_points(),
        offset_points(),
    )


# --------------------------------------------------------------------------------------------------
# Flocking (test_flocking_sim)


@st.composite
def flocking_states(draw, max_n=10, spread=12.0):
    """A ``flocking.State`` of up to `max_n` agents in 2-D or 3-D within `spread` of the origin, with speeds
    of 0 or well above rounding and goals within 100."""
    n = draw(st.integers(0, max_n))
    dim = draw(st.sampled_from([2, 3]))
    coords = st.floats(-spread, spread, allow_nan=False)
    q = draw(arrays(np.float64, (n, dim), elements=coords))
    # c_d is ill-conditioned for a speed of a few ulps of another's: keep speeds 0 or well above that
    speeds = st.floats(-3.0, 3.0).filter(lambda x: x == 0.0 or abs(x) > 1e-6)
    p = draw(arrays(np.float64, (n, dim), elements=speeds))
    g = draw(arrays(np.float64, (n, dim), elements=st.floats(-100.0, 100.0)))
    return State(q, p, g)


def flocking_params():
    """``flocking.Params`` over the model's options: every reading of c_d, normalised or not, any gains."""
    return st.builds(
        Params,
        direction=st.sampled_from(["heading", "bearing", "none"]),
        normalise=st.booleans(),
        c1=st.floats(0.0, 1.0),
        c2=st.floats(0.0, 1.0),
        a=st.floats(1.0, 5.0),
        b=st.just(5.0),
    )


@st.composite
def small_scenes(draw, *, max_zones=3, max_vertices=6, span=30):
    """``(start, goal, polygons)`` small enough for the brute-force oracle (tests/oracle.py): up to
    `max_zones` star-shaped zones of at most `max_vertices` vertices on an integer grid (overlapping,
    touching or apart), endpoints outside every zone."""
    k = draw(st.integers(1, max_zones))
    polys = [
        draw(
            star_polygons(
                center=(draw(st.integers(-span // 2, span // 2)), draw(st.integers(-span // 2, span // 2))),
                radius=draw(st.integers(3, 10)),
                min_vertices=3,
                max_vertices=max_vertices,
                convex=draw(st.booleans()),
            )
        )
        for _ in range(k)
    ]
    coord = st.integers(-span, span)
    start = (float(draw(coord)), float(draw(coord)))
    goal = (float(draw(coord)), float(draw(coord)))
    assume(not any(p.intersects(Point(e)) for p in polys for e in (start, goal)))
    return start, goal, polys
