"""Properties of :mod:`nfz.hull`, checked against an independent exact oracle and against Qhull."""

from __future__ import annotations

import functools
from contextlib import contextmanager
from fractions import Fraction
from unittest import mock

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from nfz import graham_scan, graham_scan_trace, hull
from nfz.hull import GrahamTrace
from tests.strategies import (
    circle_points,
    grid_points,
    point_sets,
)

METHODS = ("stepwise", "fast", "auto")


@contextmanager
def vectorised_everywhere():
    """Make the fast path prefilter and peel (vectorised) even tiny inputs, so small examples exercise it."""
    with mock.patch.object(hull, "_FAST_MIN", 1), mock.patch.object(hull, "_PEEL_MIN", 0):
        yield


def oracle_hull(points: NDArray[np.float64]) -> list[tuple[float, float]]:
    """Andrew's monotone chain in exact rational arithmetic, rotated to start at the lowest (y, x) point."""
    pts = sorted({(Fraction(x), Fraction(y)) for x, y in points.tolist()})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq):
        out: list[tuple[Fraction, Fraction]] = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    if len(pts) <= 2:
        hull = pts
    else:
        hull = chain(pts)[:-1] + chain(reversed(pts))[:-1]
    start = min(range(len(hull)), key=lambda i: (hull[i][1], hull[i][0]))
    hull = hull[start:] + hull[:start]
    return [(float(x), float(y)) for x, y in hull]


def qhull(points: NDArray[np.float64]) -> list[tuple[float, float]]:
    """Qhull's hull (counter-clockwise in 2-D), rotated to start at the lowest (y, x) vertex."""
    v = points[scipy.spatial.ConvexHull(points).vertices]
    start = np.lexsort((v[:, 0], v[:, 1]))[0]
    return [tuple(p) for p in np.roll(v, -start, axis=0).tolist()]


def as_list(hull: NDArray[np.float64]) -> list[tuple[float, float]]:
    return [tuple(p) for p in hull.tolist()]


def exactly_inside_or_on(points: NDArray[np.float64], hull: NDArray[np.float64]) -> bool:
    """Every point lies in the closed hull, decided in exact arithmetic."""
    h = [(Fraction(x), Fraction(y)) for x, y in hull.tolist()]
    for x, y in points.tolist():
        p = (Fraction(x), Fraction(y))
        if len(h) == 1:
            if p != h[0]:
                return False
            continue
        edges = list(zip(h, h[1:] + h[:1], strict=True)) if len(h) > 2 else [(h[0], h[1])]
        for a, b in edges:
            cr = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
            if cr < 0 or (len(h) == 2 and cr != 0):
                return False
        if len(h) == 2 and not (min(h[0], h[1]) <= p <= max(h[0], h[1])):
            return False
    return True


@given(point_sets())
def test_matches_exact_oracle(points: NDArray[np.float64]) -> None:
    expected = oracle_hull(points)
    for method in METHODS:
        assert as_list(graham_scan(points, method=method)) == expected
    with vectorised_everywhere():
        assert as_list(graham_scan(points, method="fast")) == expected


# Qhull is not exact: it reports "precision error" or merges nearly coplanar facets on badly conditioned
# input (tiny spreads, 1e-15 perturbations), so the comparison uses well-conditioned sets only.
qhull_friendly = st.one_of(
    grid_points(min_size=3),
    st.lists(st.tuples(st.integers(-4000, 4000), st.integers(-4000, 4000)), min_size=3, max_size=60).map(
        lambda p: np.array(p, dtype=float).reshape(-1, 2) / 16
    ),
    circle_points(max_size=40).filter(lambda p: abs(p).max() < 1e6),
)


@given(qhull_friendly)
def test_matches_qhull(points: NDArray[np.float64]) -> None:
    if len(oracle_hull(points)) < 3:
        return  # Qhull rejects degenerate (collinear) input
    assert as_list(graham_scan(points)) == qhull(points)


@given(point_sets(), st.randoms(use_true_random=False))
def test_permutation_invariance(points: NDArray[np.float64], rnd) -> None:
    perm = list(range(len(points)))
    rnd.shuffle(perm)
    for method in ("stepwise", "fast"):
        np.testing.assert_array_equal(
            graham_scan(points[perm], method=method), graham_scan(points, method=method)
        )


@given(point_sets())
def test_idempotence(points: NDArray[np.float64]) -> None:
    hull = graham_scan(points)
    np.testing.assert_array_equal(graham_scan(hull), hull)
    np.testing.assert_array_equal(graham_scan(hull[::-1]), hull)


@given(point_sets())
def test_contains_all_points(points: NDArray[np.float64]) -> None:
    with vectorised_everywhere():
        assert exactly_inside_or_on(points, graham_scan(points, method="fast"))


@given(point_sets(max_size=300))
def test_fast_equals_stepwise(points: NDArray[np.float64]) -> None:
    stepwise = graham_scan(points, method="stepwise")
    np.testing.assert_array_equal(graham_scan(points, method="fast"), stepwise)
    with vectorised_everywhere():
        np.testing.assert_array_equal(graham_scan(points, method="fast"), stepwise)


@given(point_sets(max_size=300))
def test_fast_equals_stepwise_after_one_peel(points: NDArray[np.float64]) -> None:
    """The fast path's fallback: one vectorised pass, then the sequential scan on what is left."""
    with vectorised_everywhere(), mock.patch.object(hull, "_PEEL_PASSES", 1):
        np.testing.assert_array_equal(
            graham_scan(points, method="fast"), graham_scan(points, method="stepwise")
        )


@given(point_sets())
def test_trace_consistent_with_result(points: NDArray[np.float64]) -> None:
    trace = graham_scan_trace(points)
    assert isinstance(trace, GrahamTrace)
    np.testing.assert_array_equal(trace.hull, graham_scan(points))
    np.testing.assert_array_equal(trace.points[list(trace.hull_indices)], trace.hull)
    assert trace.hull_indices[0] == trace.p0
    # the order holds every distinct point but p0 exactly once
    distinct = {tuple(p) for p in points.tolist()}
    assert len(trace.order) == len(distinct) - 1
    assert {tuple(trace.points[i]) for i in [trace.p0, *trace.order.tolist()]} == distinct
    # one step per point in order; each stack is the previous one minus what was popped, plus the point
    assert [s.point for s in trace.steps] == trace.order.tolist()
    stack = [trace.p0]
    for step in trace.steps:
        for i in step.popped:
            assert stack.pop() == i
        stack.append(step.point)
        assert tuple(stack) == step.stack
    # every rejected point is exactly the complement of the hull among the visited points
    assert set(trace.rejected) == set(trace.order.tolist()) - set(trace.hull_indices)


def test_matches_qhull_large() -> None:
    rng = np.random.default_rng(3)
    for pts in (rng.random((100_000, 2)), rng.normal(size=(50_000, 2)), rng.random((2000, 2)) * [1, 1e-3]):
        assert as_list(graham_scan(pts)) == qhull(pts)


def test_fast_equals_stepwise_large() -> None:
    rng = np.random.default_rng(5)
    for pts in (
        rng.random((20_000, 2)),
        rng.normal(size=(20_000, 2)) + 1e9,
        rng.integers(-30, 30, size=(20_000, 2)).astype(float),
        np.column_stack((np.cos(t := np.linspace(0, 2 * np.pi, 5000, endpoint=False)), np.sin(t))),
    ):
        fast = graham_scan(pts, method="fast")
        np.testing.assert_array_equal(fast, graham_scan(pts, method="stepwise"))
        assert as_list(fast) == oracle_hull(pts)


@pytest.mark.parametrize(
    ("points", "expected"),
    [
        ([(1.0, 2.0)], [(1.0, 2.0)]),
        ([(1.0, 2.0)] * 5, [(1.0, 2.0)]),
        ([(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0)], [(0.0, 0.0)]),
        ([(3.0, 1.0), (1.0, 1.0), (2.0, 1.0), (1.0, 1.0)], [(1.0, 1.0), (3.0, 1.0)]),
        ([(0.0, 3.0), (0.0, 1.0), (0.0, 2.0)], [(0.0, 1.0), (0.0, 3.0)]),
        ([(2.0, 0.0), (0.0, 2.0), (1.0, 1.0)], [(2.0, 0.0), (0.0, 2.0)]),
        ([(0.0, 0.0), (1.0, 1e-300), (2.0, 0.0)], [(0.0, 0.0), (2.0, 0.0), (1.0, 1e-300)]),
        ([(0.0, 0.0), (1.0, -1e-300), (2.0, 0.0)], [(1.0, -1e-300), (2.0, 0.0), (0.0, 0.0)]),
        ([(0, 0), (4, 0), (4, 4), (0, 4), (2, 0), (4, 2), (2, 2), (0, 0)], [(0, 0), (4, 0), (4, 4), (0, 4)]),
    ],
)
def test_degenerate_cases(points, expected) -> None:
    for method in METHODS:
        assert as_list(graham_scan(points, method=method)) == [tuple(map(float, p)) for p in expected]


def test_degenerate_nearly_collinear_turns() -> None:
    # Shewchuk's classic: points a few ulps off the line through (12, 12) and (24, 24)
    base = np.array([[0.5, 0.5], [12.0, 12.0], [24.0, 24.0]])
    for i in range(64):
        p = np.array([0.5 + i * 2.0**-53, 0.5])
        pts = np.vstack((base, p))
        assert as_list(graham_scan(pts, method="fast")) == oracle_hull(pts)
        assert as_list(graham_scan(pts, method="stepwise")) == oracle_hull(pts)


def test_degenerate_huge_and_tiny_coordinates() -> None:
    for pts in (
        np.array(
            [[-1e308, -1e308], [1e308, -1e308], [1e308, 1e308], [0.0, 0.0], [-1e308, 1e308], [5e307, 1e308]]
        ),
        np.array([[5e-324, 0.0], [0.0, 5e-324], [1e-323, 1e-323], [0.0, 0.0], [5e-324, 5e-324]]),
    ):
        for method in METHODS:
            assert as_list(graham_scan(pts, method=method)) == oracle_hull(pts)


def test_degenerate_circle_large() -> None:
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    pts = np.column_stack((1e9 + np.cos(t), 1e9 + np.sin(t)))
    assert as_list(graham_scan(pts)) == oracle_hull(pts)


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([], r"shape \(0,\)"),
        (np.zeros((0, 2)), r"shape \(0, 2\)"),
        ([1.0, 2.0], r"shape \(2,\)"),
        (np.zeros((3, 3)), r"shape \(3, 3\)"),
        ([(0.0, 0.0), (np.nan, 1.0)], r"finite.*\[nan, 1.0\] at row 1"),
        ([(0.0, np.inf)], r"finite.*\[0.0, inf\] at row 0"),
        ([(0, 0), (1, 2, 3)], r"`points`"),
        ("abc", r"`points`"),
        (np.array([(0, 0), (1 + 1j, 0), (0, 1)]), r"`points` must be real.*complex128 \(e\.g\. \(1\+1j\)\)"),
        ([(0, 0), (1, 2j), (0, 1)], r"`points` must be real.*\(e\.g\. 2j\)"),
        (np.zeros((3, 2), dtype=complex), r"`points` must be real, but found complex values"),
    ],
)
def test_degenerate_raises(points, match) -> None:
    for method in METHODS:
        with pytest.raises(ValueError, match=match):
            graham_scan(points, method=method)
    with pytest.raises(ValueError, match=match):
        graham_scan_trace(points)


def test_bad_method_raises() -> None:
    with pytest.raises(
        ValueError, match=r"`method` must be one of 'auto', 'fast', 'stepwise', but found 'qhull'"
    ):
        graham_scan([(0, 0), (1, 0), (0, 1)], method="qhull")  # type: ignore[arg-type]


def killer(n: int) -> NDArray[np.float64]:
    """The order that makes a middle-element-pivot quicksort quadratic (issue 11, item 3)."""
    s, r = list(range(n)), [0] * n
    for k in range(n):
        r[s.pop(len(s) // 2)] = k
    return np.array(r, dtype=float)


def adversarial(n: int, scale: float = 1.0) -> NDArray[np.float64]:
    """``p0 = (0, 0)`` and n points whose polar keys all fall in one run of near ties, in killer order.

    The x offsets of a few ulps make the hull more than a segment (a fan of nearly parallel rays).
    """
    k = killer(n)
    x = 1.0 + (k.astype(np.int64) % 5) * 2.0**-52
    return np.vstack(([[0.0, 0.0]], np.column_stack((x, k * 2.0**-52)))) * scale


@pytest.mark.parametrize(("n", "scale"), [(10_000, 1.0), (2_000, 1e200), (2_000, 1e-200)])
def test_adversarial_order_matches_oracle(n: int, scale: float) -> None:
    # the old middle-pivot exact re-sort took seconds here (quadratic; the exact stage is rational at 1e200)
    pts = adversarial(n, scale)
    expected = oracle_hull(pts)
    assert len(expected) >= 3
    for method in ("fast", "stepwise"):
        assert as_list(graham_scan(pts, method=method)) == expected
    rng = np.random.default_rng(11)
    assert as_list(graham_scan(rng.permutation(pts))) == expected


def exact_polar_order(points: NDArray[np.float64], i0: int) -> list[int]:
    """Oracle: indices of the points other than ``i0`` sorted by an exact Fraction comparator (cross
    product about ``p0``, then squared distance, then index), keeping the first of equal points."""
    x0, y0 = (Fraction(v) for v in points[i0])
    rel = {i: (Fraction(x) - x0, Fraction(y) - y0) for i, (x, y) in enumerate(points.tolist()) if i != i0}
    rel = {i: d for i, d in rel.items() if d != (0, 0)}

    def cmp(i: int, j: int) -> int:
        (ax, ay), (bx, by) = rel[i], rel[j]
        cross = ax * by - ay * bx
        if cross:
            return -1 if cross > 0 else 1
        da, db = ax * ax + ay * ay, bx * bx + by * by
        return (da > db) - (da < db) or (i > j) - (i < j)

    order = sorted(rel, key=functools.cmp_to_key(cmp))
    return [i for k, i in enumerate(order) if k == 0 or rel[i] != rel[order[k - 1]]]


@given(
    st.lists(st.tuples(st.integers(-3, 3), st.integers(0, 6), st.integers(0, 4)), min_size=1, max_size=60),
    st.sampled_from([1.0, 2.0**-1000, 2.0**600, 3.0e-310]),
    st.floats(0.25, 4.0),
)
def test_exact_sort_matches_fraction_comparator(cells, scale: float, base: float) -> None:
    # nearly tied angles: rays a few ulps apart, points repeated along and on each ray
    pts = np.array([(base + a * 2.0**-52, b * 2.0**-50 + c) for a, b, c in cells] + [(0.0, 0.0)])
    pts = pts * scale
    pts[:, 1] = np.abs(pts[:, 1])  # p0 = (0, 0) stays the lowest point
    i0 = hull._lowest(pts[:, 0], pts[:, 1])
    others = np.flatnonzero((pts[:, 0] != pts[i0, 0]) | (pts[:, 1] != pts[i0, 1]))
    got = hull._exact_sort(pts[:, 0], pts[:, 1], *pts[i0], others[::-1].copy()).tolist()
    # _exact_sort keeps equal points (in index order); dedupe like _polar_order does
    got = [i for k, i in enumerate(got) if k == 0 or tuple(pts[i]) != tuple(pts[got[k - 1]])]
    assert got == exact_polar_order(pts, i0)
    assert hull._polar_order(pts[:, 0], pts[:, 1], i0).tolist() == exact_polar_order(pts, i0)
