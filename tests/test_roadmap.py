"""Properties of :mod:`nfz.roadmap`: the robust planner on nearly degenerate scenes, and its exact entries."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.typing import NDArray

import nfz
from nfz import (
    EndpointInZoneError,
    InvalidZoneError,
    NoPathError,
    furthest_vertex_robust,
    graham_scan,
    roadmap,
)
from nfz.predicates import segment_crosses_convex_interior

ULP_UP = 1.0000000000000002  # 1 + 2^-52

# --------------------------------------------------------------------------------------------------
# The reproducers of issue 11, item 2: GEOS finds no intersection where the exact predicate finds a crossing


def sliver_scene(scale: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    zone = np.array([(0.0, 1.0), (6.0, 1.0), (3.0, ULP_UP)]) * scale
    return np.array([-1.0, 1.0]) * scale, np.array([7.0, ULP_UP]) * scale, zone


@pytest.mark.parametrize("scale", [1.0, 2.0**-400, 2.0**450])
def test_crossing_with_empty_geos_intersection(scale: float) -> None:
    start, goal, zone = sliver_scene(scale)
    assert segment_crosses_convex_interior(start, goal, graham_scan(zone))
    route = nfz.plan(start, goal, [zone], planner="furthest-vertex-robust")
    assert nfz.validate_route(route, [zone]) == []
    assert route.waypoints[0].tolist() == start.tolist() and route.waypoints[-1].tolist() == goal.tolist()
    assert clear_of_convex(route.waypoints, [zone])


@pytest.mark.parametrize("scale", [1e300, 2.0**1000])
def test_crossing_with_empty_geos_intersection_huge(scale: float) -> None:
    # plan() may refuse coordinates this large with a typed error; the planner itself must still work
    start, goal, zone = sliver_scene(scale)
    route = furthest_vertex_robust(start, goal, nfz.as_zones([zone]))
    assert route[0].tolist() == start.tolist() and route[-1].tolist() == goal.tolist()
    assert len(route) > 2 and clear_of_convex(route, [zone])


def test_two_clusters_ordered_by_exact_entry() -> None:
    # two thin slivers crossed by one segment: the detour must handle the nearer one first, and both
    # entries are decided without any GEOS construction
    first = np.array([(0.0, 1.0), (2.0, 1.0), (1.0, ULP_UP)])
    second = first + np.array([3.0, 0.0])
    start, goal = np.array([-1.0, 1.0]), np.array([6.0, ULP_UP])
    hulls = [graham_scan(z) for z in (first, second)]
    t1, t2 = (roadmap._entry(start, goal, h) for h in hulls)
    assert 0 < t1 < t2 < 1
    route = nfz.plan(start, goal, [second, first], planner="furthest-vertex-robust")
    assert nfz.validate_route(route, [first, second]) == []


def fraction_hull(points: NDArray[np.float64]) -> list[tuple[Fraction, Fraction]]:
    """Andrew's monotone chain in Fractions, counter-clockwise (independent of nfz)."""
    pts = sorted({(Fraction(x), Fraction(y)) for x, y in np.asarray(points).tolist()})

    def turn(o, a, b) -> Fraction:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(seq):
        out: list[tuple[Fraction, Fraction]] = []
        for p in seq:
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    return chain(pts)[:-1] + chain(reversed(pts))[:-1]


def meets_open_convex(p: NDArray[np.float64], q: NDArray[np.float64], hull: list) -> bool:
    """Fraction oracle: the closed segment ``p q`` meets the open interior of the CCW convex ``hull``.

    Clips ``t`` in ``[0, 1]`` by every edge's open half-plane ``f(t) > 0``; it meets iff ``lo < hi``
    (or, for ``p == q``, iff every ``f(0) > 0``).
    """
    px, py, qx, qy = (Fraction(v) for v in (*p.tolist(), *q.tolist()))
    lo, hi = Fraction(0), Fraction(1)
    for (ux, uy), (vx, vy) in zip(hull, hull[1:] + hull[:1], strict=True):
        fp = (vx - ux) * (py - uy) - (vy - uy) * (px - ux)
        fq = (vx - ux) * (qy - uy) - (vy - uy) * (qx - ux)
        if fp == fq:
            if fp <= 0:
                return False
        elif fq > fp:
            lo = max(lo, -fp / (fq - fp))
        else:
            hi = min(hi, -fp / (fq - fp))
    return lo < hi or (p.tolist() == q.tolist() and lo <= hi)


def clear_of_convex(route: NDArray[np.float64], zones: list[NDArray[np.float64]]) -> bool:
    """No segment of ``route`` meets the open interior of any (convex) zone, by the Fraction oracle."""
    hulls = [fraction_hull(z) for z in zones]
    return not any(meets_open_convex(p, q, h) for p, q in itertools.pairwise(route) for h in hulls)


def entry_oracle_check(
    a: NDArray[np.float64], b: NDArray[np.float64], hull: NDArray[np.float64], t: Fraction
) -> None:
    """``p(t)`` is in the closed hull, and ``t = 0`` or points just before ``p(t)`` are outside it."""
    ha = [(Fraction(x), Fraction(y)) for x, y in hull.tolist()]
    ax, ay, bx, by = (Fraction(v) for v in (*a.tolist(), *b.tolist()))

    def at(s: Fraction) -> tuple[Fraction, Fraction]:
        return ax + s * (bx - ax), ay + s * (by - ay)

    def sides(p: tuple[Fraction, Fraction]) -> list[Fraction]:
        return [
            (vx - ux) * (p[1] - uy) - (vy - uy) * (p[0] - ux)
            for (ux, uy), (vx, vy) in zip(ha, ha[1:] + ha[:1], strict=True)
        ]

    assert 0 <= t < 1
    assert min(sides(at(t))) >= 0
    if t > 0:
        assert min(sides(at(t - Fraction(1, 2**3000)))) < 0


@given(
    st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=3, max_size=8),
    st.tuples(st.integers(-9, 9), st.integers(-9, 9)),
    st.tuples(st.integers(-9, 9), st.integers(-9, 9)),
    st.integers(-2, 2),
    st.sampled_from([1.0, 2.0**-600, 2.0**600]),
)
def test_entry_exact(cells, a, b, nudge: int, scale: float) -> None:
    hull = graham_scan(np.array(cells, dtype=float) * scale)
    assume(len(hull) >= 3)
    a = np.array(a, dtype=float) * scale
    b = np.array(b, dtype=float) * scale
    b[1] = b[1] + nudge * math.ulp(b[1])  # a few ulps off a grid line, where GEOS and the predicates split
    assume(segment_crosses_convex_interior(a, b, hull))
    entry_oracle_check(a, b, hull, roadmap._entry(a, b, hull))


# --------------------------------------------------------------------------------------------------
# Nearly degenerate scenes: a valid route or a documented typed error, never a crash


def _ulps(draw, values: NDArray[np.float64], k: int = 1) -> NDArray[np.float64]:
    """Each value moved by up to ``k`` ulps, the steps drawn."""
    steps = draw(st.lists(st.integers(-k, k), min_size=values.size, max_size=values.size))
    out = values.ravel().copy()
    for i, s in enumerate(steps):
        for _ in range(abs(s)):
            out[i] = np.nextafter(out[i], math.copysign(math.inf, s))
    return out.reshape(values.shape)


# plan() refuses coordinates above 2**500, and zones.py refuses zones below about 1e-160 as having zero
# area (their GEOS area underflows), so these are the scales plan() is meant for
PLAN_SCALES = (1.0, 2.0**-250, 1e-150, 2.0**450, 1e120, 7.7e6)
HUGE_SCALES = (1e300, 2.0**600, 2.0**1000)


@st.composite
def near_degenerate_scenes(draw, *, scales=PLAN_SCALES, kinds=("sliver", "chain", "box")):
    """``(start, goal, zones)`` with slivers, collinear chains and 1-ulp perturbations at one scale."""
    scale = draw(st.sampled_from(scales))
    zones = []
    for _ in range(draw(st.integers(1, 3))):
        x0, y0 = draw(st.integers(-8, 8)), draw(st.integers(-8, 8))
        w, h = draw(st.integers(1, 6)), draw(st.integers(1, 6))
        kind = draw(st.sampled_from(kinds))
        if kind == "sliver":  # a triangle of height 1 ulp above its base
            ring = np.array([(x0, y0), (x0 + w, y0), (x0 + w / 2, y0 * ULP_UP if y0 else 2.0**-52)])
        elif kind == "chain":  # a box whose bottom edge is a chain of nearly collinear vertices
            n = draw(st.integers(2, 6))
            bottom = [(x0 + w * i / n, float(y0)) for i in range(n + 1)]
            ring = np.array([*bottom, (x0 + w, y0 + h), (x0, y0 + h)], dtype=float)
            ring[1:n] = _ulps(draw, ring[1:n])
        else:
            ring = np.array([(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)], dtype=float)
            ring = _ulps(draw, ring)
        zones.append(ring * scale)
    # endpoints on the grid, beside a zone's vertex, or across one zone level with two of its vertices
    # (the reproducer: start level with a sliver's base, goal level with its apex), maybe ulps off
    pts = []
    across = draw(st.booleans())
    z = zones[draw(st.integers(0, len(zones) - 1))] / scale
    for end in (-1, 1):
        if not across:
            z = zones[draw(st.integers(0, len(zones) - 1))] / scale
        v = z[draw(st.integers(0, len(z) - 1))]
        how = "across" if across else draw(st.sampled_from(["grid", "beside"]))
        if how == "grid":
            p = np.array([draw(st.integers(-12, 12)), draw(st.integers(-12, 12))], dtype=float)
        elif how == "beside":
            p = np.array([v[0] + draw(st.sampled_from([-3, -1, 1, 3])), v[1]])
        else:
            p = np.array([(z[:, 0].min() - 1) if end < 0 else (z[:, 0].max() + 1), v[1]])
        pts.append(_ulps(draw, p * scale, 2) if draw(st.booleans()) else p * scale)
    return pts[0], pts[1], zones


@given(near_degenerate_scenes())
def test_robust_valid_or_typed_error(scene) -> None:
    check_robust(*scene)


@given(near_degenerate_scenes(kinds=("sliver",)))
def test_robust_slivers_valid_or_typed_error(scene) -> None:
    # slivers crossed level with their base and apex: where GEOS found no intersection (about 4% of these
    # examples crashed the old planner)
    check_robust(*scene)


def check_robust(start: NDArray[np.float64], goal: NDArray[np.float64], zones: list) -> None:
    """The robust planner's route is valid (validate_route and, for convex zones, the Fraction oracle)
    and joins the endpoints, or plan() raised one of its documented typed errors."""
    try:
        route = nfz.plan(start, goal, zones, planner="furthest-vertex-robust")
    except (EndpointInZoneError, InvalidZoneError):
        return  # documented: an endpoint inside a zone, or a zone without area
    except NoPathError as err:
        # documented only when the goal is unreachable; a route that fails verification is a bug
        assert err.route is None, str(err)
        with pytest.raises(NoPathError):
            nfz.plan(start, goal, zones, planner="visibility")
        return
    assert nfz.validate_route(route, zones) == []
    assert route.waypoints[0].tolist() == start.tolist() and route.waypoints[-1].tolist() == goal.tolist()
    assert np.isfinite(route.waypoints).all()
    convex = [z for z in zones if len(fraction_hull(z)) == len(z)]  # and no vertex on a straight angle
    assert clear_of_convex(route.waypoints, convex)


@given(near_degenerate_scenes())
def test_report_planner_typed_error_only(scene) -> None:
    # the report's method may fail (that is the point of the robust variant), but only with a typed error
    start, goal, zones = scene
    try:
        route = nfz.plan(start, goal, zones, planner="furthest-vertex")
    except nfz.NFZError:
        return
    assert nfz.validate_route(route, zones) == []


@given(near_degenerate_scenes(scales=HUGE_SCALES, kinds=("sliver", "box")))
def test_robust_huge_coordinates_clear(scene) -> None:
    # near the float limit, on convex zones, checked by the Fraction oracle alone (no nfz predicate)
    start, goal, zones = scene
    hulls = [fraction_hull(z) for z in zones]
    assume(not any(meets_open_convex(p, p, h) for p in (start, goal) for h in hulls))
    try:
        zs = nfz.as_zones(zones)
    except InvalidZoneError:
        return
    try:
        route = furthest_vertex_robust(start, goal, zs)
    except NoPathError:
        return  # an endpoint enclosed by overlapping zones
    assert route[0].tolist() == start.tolist() and route[-1].tolist() == goal.tolist()
    assert np.isfinite(route).all() and clear_of_convex(route, zones)
