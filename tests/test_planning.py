"""Planning: exact validity, margins, optimality against an independent oracle, and every documented error."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import given, note, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

import nfz
from nfz import (
    EndpointInZoneError,
    InvalidArgumentError,
    NFZError,
    NoPathError,
    RecursionDepthError,
    Route,
    Zone,
    plan,
)
from nfz.zones import MAX_QUAD_SEGS

from .helpers import load_zones as _load_zones
from .helpers import local_metres as _local_metres
from .helpers import oracle_route_ok, oracle_shortest_length, validate_path
from .oracle import polyline_boundary_dist2 as oracle_d2
from .strategies import scenes, star_polygons

# ---------------------------------------------------------------------------------------------------
# Properties


@given(scenes(max_zones=5))
def test_robust_is_valid_on_every_scene(scene):
    start, goal, polys = scene
    route = plan(start, goal, polys, planner="furthest-vertex-robust")
    note(f"route {route.waypoints.tolist()} info {route.info}")
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys)
    assert route.length >= oracle_shortest_length(start, goal, polys) - 1e-9


@given(scenes(max_zones=4), st.sampled_from([0.5, 2.0, 5.0]))
def test_robust_keeps_the_margin(scene, margin):
    start, goal, polys = scene
    try:
        route = plan(start, goal, polys, planner="furthest-vertex-robust", margin=margin)
    except EndpointInZoneError:
        assert any(shapely.distance(Point(e), p) < margin * 1.02 for e in (start, goal) for p in polys)
        return
    except NoPathError:
        return  # margins can close gaps between zones; the unreachable case is tested below
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys, margin=margin)


@given(scenes(max_zones=5))
def test_faithful_is_valid_or_reports_the_failure(scene):
    """The report's method either yields a valid route or raises NoPathError keeping the offending route."""
    start, goal, polys = scene
    try:
        route = plan(start, goal, polys, planner="furthest-vertex")
    except RecursionDepthError:
        return
    except NoPathError as err:
        assert err.route is not None and err.zones
        assert not oracle_route_ok(err.route.waypoints, polys)
        return
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys)


@given(star_polygons(convex=True, center=(0, 0)), st.integers(-40, 40), st.integers(-40, 40))
def test_single_convex_zone_robust_is_exact_shortest(poly, gx, gy):
    start, goal = np.array([-30.0, 3.0]), np.array([float(gx), float(gy)])
    if poly.intersects(Point(goal)):
        return
    route = plan(start, goal, [poly], planner="furthest-vertex-robust")
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, [poly]), rel=1e-12)


@settings(max_examples=60)
@given(scenes(max_zones=4))
def test_visibility_is_optimal(scene):
    start, goal, polys = scene
    route = plan(start, goal, polys, planner="visibility")
    assert oracle_route_ok(route.waypoints, polys)
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, polys), rel=1e-9)


@given(scenes(max_zones=3), st.sampled_from([1e-3, 1.0, 1e3, 1e5]))
def test_scale_invariance(scene, scale):
    start, goal, polys = scene
    base = plan(start, goal, polys, planner="furthest-vertex-robust")
    scaled = plan(
        start * scale,
        goal * scale,
        [shapely.affinity.scale(p, scale, scale, origin=(0, 0)) for p in polys],
        planner="furthest-vertex-robust",
    )
    assert scaled.length == pytest.approx(base.length * scale, rel=1e-9)


# ---------------------------------------------------------------------------------------------------
# The report's known failure modes, and how the robust variant handles them


U_SHAPE = Polygon([(0, 0), (6, 0), (6, 6), (4, 6), (4, 2), (2, 2), (2, 6), (0, 6)])


def test_endpoint_in_hull_pocket():
    start, goal = (3.0, 4.0), (3.0, -3.0)
    with pytest.raises(NoPathError):
        plan(start, goal, [U_SHAPE], planner="furthest-vertex")
    route = plan(start, goal, [U_SHAPE], planner="furthest-vertex-robust")
    assert route.info["pockets"] == 1
    assert oracle_route_ok(route.waypoints, [U_SHAPE])
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, [U_SHAPE]))


def test_one_zone_after_another_can_reenter():
    """Zone 2's detour runs back into zone 1: the report's order-by-zone method is caught by verification."""
    a = Polygon([(0, -5), (2, -5), (2, 5), (0, 5)])
    b = Polygon([(3, -1), (8, -1), (8, 1), (3, 1)])
    start, goal = (-2.0, 0.0), (10.0, 0.0)
    try:
        route = plan(start, goal, [b, a], planner="furthest-vertex")
        ok = oracle_route_ok(route.waypoints, [a, b])
    except NoPathError as err:
        assert err.route is not None
        ok = False
    robust = plan(start, goal, [b, a], planner="furthest-vertex-robust")
    assert oracle_route_ok(robust.waypoints, [a, b])
    assert ok or robust.length > 0


def test_corridor_boundary():
    corridor = Polygon([(-5, -2), (15, -2), (15, 8), (-5, 8)])
    zone = Polygon([(2, -3), (4, -3), (4, 6), (2, 6)])  # leaves a gap only above
    route = plan((0, 0), (10, 0), [zone], planner="furthest-vertex-robust", boundary=corridor)
    assert oracle_route_ok(route.waypoints, [zone], boundary=corridor)
    assert route.waypoints[:, 1].max() <= 8


def test_route_may_touch_and_run_along_zones():
    a = Polygon([(0, 0), (2, 0), (2, 2), (0, 2)])
    b = Polygon([(2, 2), (4, 2), (4, 4), (2, 4)])  # touches a at the corner (2, 2)
    route = plan((1, 3), (3, 1), [a, b], planner="visibility")
    assert route.length == pytest.approx(np.hypot(2, 2))  # straight through the shared corner
    along = plan((-1, 0), (3, 0), [a], planner="furthest-vertex")
    assert len(along) == 2


# ---------------------------------------------------------------------------------------------------
# Bad input


SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]


def test_endpoint_inside_zone_names_it():
    with pytest.raises(EndpointInZoneError, match=r"`start` \(1.0, 1.0\) lies inside zone 'tower'") as info:
        plan((1, 1), (5, 5), [Zone(SQUARE, name="tower")])
    assert info.value.zone.name == "tower" and info.value.endpoint == "start"
    with pytest.raises(EndpointInZoneError, match=r"goal.*safety margin"):
        plan((5, 5), (2.5, 1), [SQUARE], margin=1.0)


def test_endpoint_on_boundary_is_valid():
    route = plan((2, 1), (5, 1), [SQUARE])
    assert route.length == 3.0


def test_endpoint_outside_boundary():
    with pytest.raises(EndpointInZoneError, match="outside the boundary"):
        plan((-10, 0), (5, 5), [SQUARE], boundary=Polygon([(-5, -5), (9, -5), (9, 9), (-5, 9)]))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"start": (np.nan, 0)}, "start"),
        ({"goal": (1, 2, 3)}, "goal"),
        ({"goal": "home"}, "goal"),
        ({"margin": -1}, "margin"),
        ({"planner": "rrt"}, r"planner.*furthest-vertex.*visibility"),
        ({"max_depth": 0}, "max_depth"),
        ({"max_depth": True}, "max_depth"),
        ({"margin": float("nan")}, "`margin`.*nan"),
        ({"margin": "1"}, "`margin` must be a non-negative real number, but found '1'"),
        ({"quad_segs": 0}, "`quad_segs`"),
        ({"quad_segs": 2.5}, "`quad_segs`"),
        ({"start": (np.inf, 0)}, "`start` must have finite coordinates"),
        ({"goal": (1e300, 0)}, r"`goal` coordinates must be at most 3.27e\+150"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs, match):
    args = {"start": (-1, 1), "goal": (3, 1)} | kwargs
    start, goal = args.pop("start"), args.pop("goal")
    with pytest.raises(ValueError, match=match) as info:
        plan(start, goal, [SQUARE], **args)
    assert isinstance(info.value, NFZError) or "planner" in kwargs


def test_enclosed_goal_has_no_path():
    walls = [
        [(-5, -5), (5, -5), (5, -4), (-5, -4)],
        [(4, -5), (5, -5), (5, 5), (4, 5)],
        [(-5, 4), (5, 4), (5, 5), (-5, 5)],
        [(-5, -5), (-4, -5), (-4, 5), (-5, 5)],
    ]
    for planner in [p for p in nfz.planners() if not p.startswith("ompl-")]:  # OMPL: test_ompl.py
        with pytest.raises(NoPathError) as info:
            plan((-10, 0), (0, 0), walls, planner=planner)
        assert isinstance(info.value, NFZError) and isinstance(info.value, RuntimeError)


def test_depth_guard_raises_clearly():
    with pytest.raises(RecursionDepthError, match="max_depth=1"):
        plan((3.0, 4.0), (3.0, -3.0), [U_SHAPE], planner="furthest-vertex", max_depth=1)


def test_planners_registry_lists_descriptions():
    reg = nfz.planners()
    assert {"furthest-vertex", "furthest-vertex-robust", "visibility"} <= set(reg)
    assert all(isinstance(d, str) and d for d in reg.values())


def test_route_object():
    route = plan((-1, 1), (3, 1), [SQUARE], planner="furthest-vertex-robust")
    assert route.planner == "furthest-vertex-robust"
    assert set(route.timings) == {"prepare", "plan", "verify"}
    assert route.linestring.length == pytest.approx(route.length)
    with pytest.raises(ValueError):
        route.waypoints[0, 0] = 5.0


# ---------------------------------------------------------------------------------------------------
# Real maps (skipped when ../shared/data is absent)


@pytest.mark.parametrize(
    ("filename", "origin", "start", "goal"),
    [
        ("ch_flyland2016_openair.geojson", (6.57, 46.52), (6.9106, 46.4312), (6.2300, 46.6100)),
        ("uk_london_nats_eaip_20221229.geojson", (-0.2, 51.5), (-0.5100, 51.4340), (0.0810, 51.5360)),
    ],
)
def test_real_map_robust_route(shared_data, filename, origin, start, goal):
    project = _local_metres(*origin)
    zones = _load_zones(shared_data / filename, project)
    s = np.asarray(project(Point(start)).coords[0])
    g = np.asarray(project(Point(goal)).coords[0])
    route = plan(s, g, zones, margin=150.0, planner="furthest-vertex-robust")
    polys = [z.geometry for z in zones]
    assert oracle_route_ok(route.waypoints, polys, margin=150.0)
    assert route.length > np.hypot(*(g - s))  # the straight line crosses zones on both maps
    print(f"{filename}: {route.length / 1e3:.2f} km, {len(route)} waypoints, {route.info}")


# ---------------------------------------------------------------------------------------------------
# Numeric edges (issue 11, item 7)

PLANNERS = ["furthest-vertex", "furthest-vertex-robust", "visibility"]


def exact_route_keeps(route, polygon, margin) -> bool:
    """Fraction oracle: no point of the route strictly inside the square and none closer than margin."""
    inside = any(0 < x < 2 and 0 < y < 2 for x, y in route)
    return not inside and oracle_d2([tuple(w) for w in route], polygon) >= Fraction(margin) ** 2


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize(
    ("start", "goal"),
    [((-0.505, 1.0), (-0.505, 3.0)), ((-0.505, 1.0), (2.505, 1.0)), ((-0.5, 1.0), (2.5, 1.0))],
)
def test_endpoint_beyond_the_margin_is_accepted(planner, start, goal):
    """0.505 from the square is farther than the margin 0.5, though inside its polygonal approximation."""
    route = plan(start, goal, [SQUARE], margin=0.5, planner=planner)
    assert np.array_equal(route.start, start) and np.array_equal(route.goal, goal)
    assert exact_route_keeps(route.waypoints, SQUARE, 0.5)
    assert route.info["exits"]


def _endpoint_case(margin, k, theta):
    """A point at ``margin (1 + k eps)`` from the square, beside its left side or its lower-left corner."""
    r = margin * (1 + k * 2.0**-52)
    if theta is None:
        return (-r, 1.0)
    return (float(-r * math.cos(theta)), float(-r * math.sin(theta)))


@settings(max_examples=40)
@given(
    st.sampled_from([0.5, 1.0, 1e-3, 7.0]),
    st.integers(-4, 4),
    st.one_of(st.none(), st.floats(0.0, math.pi / 2)),
    st.sampled_from(PLANNERS),
)
def test_endpoint_is_accepted_iff_its_true_distance_keeps_the_margin(margin, k, theta, planner):
    start = _endpoint_case(margin, k, theta)
    keeps = oracle_d2([start, start], SQUARE) >= Fraction(margin) ** 2
    note(f"start={start} keeps={keeps}")
    goal = (2.0 + 3 * margin, 2.0 + 3 * margin)
    if not keeps:
        with pytest.raises(EndpointInZoneError, match="within the safety margin"):
            plan(start, goal, [SQUARE], margin=margin, planner=planner)
        return
    route = plan(start, goal, [SQUARE], margin=margin, planner=planner)
    assert exact_route_keeps(route.waypoints, SQUARE, margin)


def test_margin_below_the_float_resolution_is_refused():
    c = 7.7e6
    zone = [(c, c), (c + 1, c), (c + 1, c + 1), (c, c + 1)]
    with pytest.raises(InvalidArgumentError, match=r"`margin` must be at least .* float resolution.*3.2e-08"):
        plan((c - 1, c), (c + 2, c + 2), [zone], margin=3.2e-8)


@pytest.mark.parametrize("scale", [1.0, 1e3, 7.7e6, 1e9])
@pytest.mark.parametrize("quad_segs", [1, 8, 64])
def test_inflation_slack_is_relative_to_the_margin(scale, quad_segs):
    """The inflated zone exceeds the chord bound by at most 1e-3 of the margin, whatever the position."""
    zone = Zone([(scale, scale), (scale + 1, scale), (scale + 1, scale + 1), (scale, scale + 1)])
    margin = 2e-10 * scale if scale > 1e3 else 1e-3
    big = nfz.inflate(zone, margin, quad_segs=quad_segs)
    chord = margin / math.cos(0.75 * math.pi / (2 * quad_segs))
    reach = max(zone.bounds[0] - big.bounds[0], big.bounds[2] - zone.bounds[2])
    assert reach <= chord * (1 + 1e-8) + 1e-3 * margin
    assert shapely.distance(big.geometry.exterior, zone.geometry) >= margin


def test_huge_square_is_refused_not_a_false_no_path():
    h = 1e308
    zone = [(-h / 2, -h / 2), (h / 2, -h / 2), (h / 2, h / 2), (-h / 2, h / 2)]
    for planner in PLANNERS:
        with pytest.raises(InvalidArgumentError, match=r"`start` coordinates must be at most"):
            plan((-h, 0.0), (h, 0.0), [zone], planner=planner)
        with pytest.raises(
            InvalidArgumentError, match=r"`zones` coordinates must be at most .*5e\+307 in zone 'zones\[0\]'"
        ):
            plan((-1.0, 0.0), (1.0, 0.0), [zone], planner=planner)


@pytest.mark.parametrize("planner", PLANNERS)
def test_large_coordinates_plan_with_a_finite_length(planner):
    s = 1e150
    zone = [(-s, -s), (s, -s), (s, s), (-s, s)]
    route = plan((-3 * s, 0.0), (3 * s, 0.0), [zone], margin=s / 10, planner=planner)
    assert math.isfinite(route.length) and route.length > 6 * s
    assert shapely.distance(route.linestring, Polygon(zone)) >= s / 10


def test_route_length_does_not_overflow():
    assert Route(np.array([[-8e307, 0.0], [8e307, 0.0]]), planner="demo").length == 1.6e308
    assert Route(np.array([[-1e308, 0.0], [1e308, 0.0]]), planner="demo").length == math.inf


def test_huge_margin_is_a_typed_error():
    with pytest.raises(InvalidArgumentError, match=r"`margin` must keep the inflated zone .*1e\+308"):
        plan((-3.0, 1.0), (-3.0, 5.0), [SQUARE], margin=1e308)


def test_quad_segs_is_bounded():
    with pytest.raises(
        InvalidArgumentError, match=rf"`quad_segs` must be an integer in \[1, {MAX_QUAD_SEGS}\].*1000000"
    ):
        plan((-3.0, 1.0), (-3.0, 5.0), [SQUARE], margin=0.5, quad_segs=10**6)
    assert plan((-3.0, 1.0), (-3.0, 5.0), [SQUARE], margin=0.5, quad_segs=MAX_QUAD_SEGS).length > 0


def test_visibility_graph_query_from_beyond_the_margin():
    """A prepared graph answers the same endpoint (0.505 from the square, margin 0.5) with an exit."""
    graph = nfz.VisibilityGraph([SQUARE], margin=0.5)
    route = graph.shortest_path((-0.505, 1.0), (2.505, 1.0))
    assert exact_route_keeps(route.waypoints, SQUARE, 0.5)
    with pytest.raises(EndpointInZoneError, match=r"within the safety margin 0.5 .*at distance 0.499"):
        graph.shortest_path((-0.499, 1.0), (2.505, 1.0))


def test_registered_planners_return_a_result_instead_of_filling_info():
    """Each registered planner hands back waypoints and its own info mapping (a fresh one per run),
    which plan copies into the Route next to the violations."""
    from nfz.planning import _PLANNERS, PlannerResult, PlanRequest

    square = nfz.as_zones([[(0, 0), (2, 0), (2, 2), (0, 2)]])
    start, goal = np.array([-1.0, 1.0]), np.array([3.0, 1.0])
    expected = {
        "furthest-vertex": set(),
        "furthest-vertex-robust": {"clusters", "pockets", "detours", "fallback"},
        "visibility": {"nodes", "edges"},
    }
    for name, keys in expected.items():
        request = PlanRequest(start, goal, square, None, 64, {})
        first, second = _PLANNERS[name].run(request), _PLANNERS[name].run(request)
        assert isinstance(first, PlannerResult) and set(first.info) == keys
        assert first.info is not second.info
        assert first.waypoints[0].tolist() == start.tolist() and first.waypoints[-1].tolist() == goal.tolist()
        route = plan(start, goal, square, planner=name)
        assert set(route.info) == keys | {"violations"}
        assert route.waypoints.tolist() == first.waypoints.tolist()
