"""Exact predicates against exact rational and GEOS oracles."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from nfz import InvalidArgumentError
from nfz.predicates import (
    orient2d,
    orient2d_many,
    point_in_rings,
    segment_crosses_convex_interior,
    segment_sides,
    segments_intersect,
)

from .strategies import star_polygons

finite = st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False)
points = st.tuples(finite, finite)


def oracle_orient(a, b, c) -> int:
    ax, ay, bx, by, cx, cy = map(Fraction, (*a, *b, *c))
    det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return (det > 0) - (det < 0)


@given(points, points, points)
def test_orient_matches_exact_oracle(a, b, c):
    assert orient2d(a, b, c) == oracle_orient(a, b, c)


@st.composite
def nearly_collinear(draw):
    """Triples on a line, the last perturbed by a few ulps: the float determinant's sign is unreliable."""
    base = draw(st.sampled_from([0.0, 0.5, 1e9, -3.7e5, 1e-300]))
    t = draw(st.floats(-10, 10))
    a = (base, base)
    b = (base + 12.0, base + 12.0)
    c = (base + t, base + t)
    k = draw(st.integers(-4, 4))
    c = (np.nextafter(c[0], np.inf * k) if k else c[0], c[1])
    return a, b, c


@given(nearly_collinear())
def test_orient_nearly_collinear(triple):
    a, b, c = triple
    assert orient2d(a, b, c) == oracle_orient(a, b, c)


@given(st.lists(st.tuples(points, points, points), min_size=1, max_size=30))
def test_orient_many_equals_scalar(triples):
    arr = np.array(triples, dtype=float)
    got = orient2d_many(arr[:, 0], arr[:, 1], arr[:, 2])
    assert got.tolist() == [orient2d(*t) for t in triples]


def test_orient_degenerate_inputs():
    assert orient2d((1, 1), (1, 1), (2, 3)) == 0  # duplicates
    assert orient2d((0, 0), (1e-320, 0), (0, 1e-320)) == 1  # denormals: the filter defers to exact
    assert orient2d((1e300, 1e300), (-1e300, 1e300), (0, -1e300)) == 1  # would overflow in floats


grid = st.integers(-6, 6)
grid_points = st.tuples(grid, grid)


@given(grid_points, grid_points, grid_points, grid_points)
def test_segments_intersect_matches_geos(p, q, a, b):
    expect = LineString([p, q]).intersects(LineString([a, b])) if p != q and a != b else None
    if expect is not None:
        assert segments_intersect(p, q, a, b) == expect


@given(star_polygons(convex=True, center=(0, 0), radius=5), grid_points, grid_points)
def test_convex_crossing_matches_geos(poly, p, q):
    hull = np.asarray(poly.exterior.coords)[:-1]
    if not poly.exterior.is_ccw:
        hull = hull[::-1]
    geom = LineString([p, q]) if p != q else Point(p)
    expect = bool(shapely.intersects(geom, poly) and not geom.intersection(poly).within(poly.boundary))
    assert segment_crosses_convex_interior(p, q, hull) == expect


def _ring(poly):
    ring = np.asarray(poly.exterior.coords, dtype=float)[:-1]
    return ring if poly.exterior.is_ccw else ring[::-1].copy()


@given(star_polygons(center=(0, 0), radius=6), grid_points, grid_points)
def test_segment_sides_match_geos_relate(poly, p, q):
    """On small integer grids GEOS's DE-9IM is exact; it is an independent oracle for both sides."""
    geom = LineString([p, q]) if p != q else Point(p)
    m = geom.relate(poly)
    if p != q:
        meets_in = m[0] != "F" or m[3] != "F"
        meets_out = m[2] != "F" or m[5] != "F"
    else:
        meets_in, meets_out = m[0] != "F", m[2] != "F"
    assert segment_sides(p, q, [_ring(poly)]) == (meets_in, meets_out)


@given(star_polygons(center=(0, 0), radius=6), grid_points)
def test_point_in_rings_matches_geos(poly, p):
    expect = 1 if poly.contains(Point(p)) else (0 if poly.boundary.intersects(Point(p)) else -1)
    assert point_in_rings(p, [_ring(poly)]) == expect


def test_segment_sides_grazing_cases():
    square = [np.array([(0, 0), (2, 0), (2, 2), (0, 2)], dtype=float)]
    assert segment_sides((2, -1), (2, 3), square) == (False, True)  # along an edge, beyond both ends
    assert segment_sides((3, 1), (1, 3), square) == (False, True)  # touches the corner (2, 2) only
    assert segment_sides((3, -1), (-1, 3), square) == (True, True)  # corner to corner through the middle
    assert segment_sides((0, 1), (1, 1), square) == (True, False)  # from the boundary inwards
    assert segment_sides((1, 1), (1, 1), square) == (True, False)  # a point inside
    # Two squares touching at a corner: the diagonal through the shared corner meets both interiors,
    # the anti-diagonal only touches.
    touching = [*square, np.array([(2, 2), (4, 2), (4, 4), (2, 4)], dtype=float)]
    assert segment_sides((1, 3), (3, 1), touching) == (False, True)
    assert segment_sides((1, 1), (3, 3), touching) == (True, False)


@given(
    st.lists(
        st.tuples(st.integers(-(2**26), 2**26), st.integers(-4, 4), st.integers(-3, 3)),
        min_size=3,
        max_size=40,
    )
)
def test_orient_many_exact_on_collinear_grids(rows):
    """Exactly collinear and nearly collinear integer and dyadic points: the vectorised exact stage."""
    pts = np.array([(t * 0.5 + e, t * 0.25 + f * 2.0**-30) for t, e, f in rows], dtype=float)
    a, b, c = pts[0], pts[1], pts[2:]
    got = orient2d_many(a, b, c)
    assert got.tolist() == [oracle_orient(a, b, p) for p in c]


def test_orient_terms_sum_to_the_determinant():
    """The exact stage's twelve terms sum exactly (as rationals) to the determinant, on hard inputs."""
    from nfz import predicates

    rng = np.random.default_rng(7)
    t = rng.uniform(-2, 2, (200, 3))
    pts = np.stack([1 + t * 3, 2 + t * 1.5], axis=-1) + rng.integers(-3, 4, (200, 3, 2)) * 2.0**-50
    terms, ok = predicates._orient_terms(pts[:, 0], pts[:, 1], pts[:, 2])
    assert ok.all()
    for k in range(len(pts)):
        total = sum(Fraction(x) for x in terms[:, k])
        a, b, c = pts[k]
        det = (Fraction(b[0]) - Fraction(a[0])) * (Fraction(c[1]) - Fraction(a[1])) - (
            Fraction(b[1]) - Fraction(a[1])
        ) * (Fraction(c[0]) - Fraction(a[0]))
        assert total == det


# ---------------------------------------------------------------------------------------------------
# Non-finite input has no orientation: a typed error naming the argument, never a silent sign


SQ = [np.array([(0, 0), (2, 0), (2, 2), (0, 2)], dtype=float)]
BAD = [float("nan"), float("inf"), float("-inf")]


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("which", ["a", "b", "c"])
def test_orient2d_non_finite_raises(bad, which):
    pts = {"a": (0.0, 0.0), "b": (1.0, 0.0), "c": (0.0, 1.0)} | {which: (bad, 1.0)}
    with pytest.raises(InvalidArgumentError, match=f"`{which}` must have finite coordinates"):
        orient2d(pts["a"], pts["b"], pts["c"])
    with pytest.raises(InvalidArgumentError, match=f"`{which}` must have finite coordinates"):
        orient2d_many(pts["a"], pts["b"], [(5.0, 5.0), pts["c"]] if which == "c" else pts["c"])


@pytest.mark.parametrize("bad", BAD)
def test_point_in_rings_non_finite_raises(bad):
    with pytest.raises(InvalidArgumentError, match="`point` must have finite coordinates"):
        point_in_rings((bad, 1.0), SQ)
    with pytest.raises(InvalidArgumentError, match="`rings`"):
        point_in_rings((1.0, 1.0), [np.array([(0, 0), (bad, 0), (2, 2)], dtype=float)])


@pytest.mark.parametrize("bad", BAD)
def test_segment_predicates_non_finite_raise(bad):
    with pytest.raises(InvalidArgumentError, match="`q`"):
        segments_intersect((0, 0), (bad, 1), (0, 1), (1, 0))
    with pytest.raises(InvalidArgumentError, match="`b`"):
        segments_intersect((0, 0), (1, 1), (0, 1), (1, bad))
    with pytest.raises(InvalidArgumentError, match="`p`"):
        segment_crosses_convex_interior((bad, 0), (1, 1), SQ[0])
    with pytest.raises(InvalidArgumentError, match="`hull`"):
        segment_crosses_convex_interior((0, 0), (1, 1), [(0, 0), (1, 0), (bad, 1)])
    with pytest.raises(InvalidArgumentError, match="`p`"):
        segment_sides((bad, 0), (1, 1), SQ)
    with pytest.raises(InvalidArgumentError, match="`rings`"):
        segment_sides((0, 0), (1, 1), [np.array([(0, 0), (bad, 0), (2, 2)], dtype=float)])


@given(points, points, points, st.integers(0, 5), st.sampled_from(BAD))
def test_orient2d_many_never_signs_a_non_finite_triple(a, b, c, k, bad):
    coords = [*a, *b, *c]
    coords[k] = bad
    arr = np.array(coords).reshape(3, 2)
    with pytest.raises(InvalidArgumentError):
        orient2d_many(arr[0], arr[1], arr[2])
    with pytest.raises(InvalidArgumentError):
        orient2d(arr[0], arr[1], arr[2])


# The float filter (nfz._filter), the one shared by the predicates, the hull and the visibility graph:
# wherever it claims a sign, that sign is the exact one, over the whole float range.
any_float = st.floats(allow_nan=False, allow_infinity=False)
scaled = st.builds(lambda m, e: m * 2.0**e, st.floats(-1, 1), st.integers(-1074, 1023))  # finite: |m| <= 1


@given(st.lists(st.tuples(*[st.one_of(any_float, scaled, finite)] * 6), min_size=1, max_size=20))
def test_filter_signs_are_exact_where_sure(rows):
    from nfz._filter import sure_signs, surely_left

    arr = np.array(rows, dtype=np.float64)
    ax, ay, bx, by, cx, cy = arr.T
    with np.errstate(all="ignore"):
        det, sure = sure_signs((bx - ax) * (cy - ay), (by - ay) * (cx - ax))
    left = surely_left(ax, ay, bx, by, cx, cy)
    for k, row in enumerate(rows):
        exact = oracle_orient(row[:2], row[2:4], row[4:])
        if sure[k]:
            assert np.sign(det[k]) == exact
        if left[k]:
            assert exact == 1


@given(st.lists(points, min_size=3, max_size=3), st.integers(0, 5))
def test_filter_signs_are_exact_near_collinear(pts, k):
    """Points on (or one ulp off) a line: the filter must leave every rounding-decided case open."""
    from nfz._filter import sure_signs, surely_left

    (ax, ay), (bx, by), _ = pts
    t = np.linspace(-2.0, 3.0, 64)
    cx, cy = ax + t * (bx - ax), ay + t * (by - ay)
    cx = np.nextafter(cx, np.inf) if k % 2 else cx
    cy = np.nextafter(cy, -np.inf) if k % 3 == 0 else cy
    det, sure = sure_signs((bx - ax) * (cy - ay), (by - ay) * (cx - ax))
    left = surely_left(ax, ay, bx, by, cx, cy)
    exact = [oracle_orient((ax, ay), (bx, by), (x, y)) for x, y in zip(cx.tolist(), cy.tolist(), strict=True)]
    assert all(np.sign(d) == e for d, s, e in zip(det, sure, exact, strict=True) if s)
    assert all(e == 1 for v, e in zip(left, exact, strict=True) if v)


def test_filter_decides_clear_cases_and_never_non_finite_ones():
    from nfz._filter import error_bound, sure_signs, surely_left

    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    c = np.array([[0.0, 1.0], [0.5, -1.0], [3.0, 1e-300], [np.nan, 1.0], [np.inf, 1.0], [1.0, np.inf]])
    with np.errstate(all="ignore"):
        det, sure = sure_signs((b[0] - a[0]) * (c[:, 1] - a[1]), (b[1] - a[1]) * (c[:, 0] - a[0]))
    assert sure.tolist() == [True, True, False, False, False, False]  # 1e-300 is below the underflow guard
    assert np.sign(det[:2]).tolist() == [1.0, -1.0]
    assert surely_left(*a, *b, c[:, 0], c[:, 1]).tolist() == [True, False, False, False, False, False]
    assert abs(1.0 - 0.0) > error_bound(1.0, 0.0)  # the scalar form orient2d uses
    assert not abs(0.0) > error_bound(1.0, 1.0)
