"""nfz.VisibilityGraph: optimal against an independent oracle, exact on degenerate contacts, scale-free."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import given, note, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

import nfz
from nfz import EndpointInZoneError, NoPathError, VisibilityGraph, orient2d, plan
from nfz._rings import Rings
from nfz._tangency import Nodes
from nfz.visibility import shortest_path_brute, shortest_waypoints

from .helpers import assert_ring_filter_sound, oracle_route_ok, oracle_shortest_length, validate_path
from .strategies import scenes, star_polygons

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]
COORD = st.integers(-80, 80)
WALLS = [
    [(-5, -5), (5, -5), (5, -4), (-5, -4)],
    [(4, -5), (5, -5), (5, 5), (4, 5)],
    [(-5, 4), (5, 4), (5, 5), (-5, 5)],
    [(-5, -5), (-4, -5), (-4, 5), (-5, 5)],
]


# ---------------------------------------------------------------------------------------------------
# Optimality and validity on random scenes (overlapping and touching zones included)


@settings(max_examples=40)
@given(scenes(max_zones=5))
def test_length_equals_oracle(scene):
    start, goal, polys = scene
    route = VisibilityGraph(polys).shortest_path(start, goal)
    note(f"route {route.waypoints.tolist()}")
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys)
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, polys), rel=1e-9, abs=1e-9)


@settings(max_examples=25)
@given(scenes(max_zones=4))
def test_never_longer_than_other_planners(scene):
    start, goal, polys = scene
    best = plan(start, goal, polys, planner="visibility").length
    for name in ("furthest-vertex", "furthest-vertex-robust"):
        try:
            other = plan(start, goal, polys, planner=name)
        except NoPathError:
            continue
        assert best <= other.length * (1 + 1e-12)


@settings(max_examples=15)
@given(
    scenes(min_zones=2, max_zones=5),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=6),
)
def test_one_map_many_queries_match_one_off_plans(scene, points):
    """A prepared map answers every query as ``plan`` does from scratch."""
    start, goal, polys = scene
    union = shapely.union_all(polys)
    free = [np.array(p, float) for p in points if not union.contains(shapely.Point(p))]
    vg = VisibilityGraph(polys)
    for a, b in zip([start, *free], [goal, *free[::-1]], strict=True):
        assert vg.shortest_path(a, b).length == pytest.approx(plan(a, b, polys, planner="visibility").length)


@settings(max_examples=15)
@given(scenes(max_zones=3), st.sampled_from([0.5, 2.0]))
def test_margin_routes_keep_the_margin(scene, margin):
    start, goal, polys = scene
    try:
        route = VisibilityGraph(polys, margin=margin).shortest_path(start, goal)
    except (EndpointInZoneError, NoPathError):
        return
    assert oracle_route_ok(route.waypoints, polys, margin=margin * (1 - 1e-9))
    assert not nfz.validate_route(route, polys, margin=margin)


@settings(max_examples=20)
@given(scenes(max_zones=3, overlapping=False), st.sampled_from([1e3, 1e-3, 2.0**-20, 1e5, 1 / 111_320]))
def test_scale_invariance(scene, scale):
    """The same scene in metres, kilometres or degrees gives the same route, scaled."""
    start, goal, polys = scene
    base = VisibilityGraph(polys).shortest_path(start, goal)
    scaled_polys = [shapely.affinity.scale(p, scale, scale, origin=(0, 0)) for p in polys]
    scaled = VisibilityGraph(scaled_polys).shortest_path(start * scale, goal * scale)
    assert scaled.length == pytest.approx(base.length * scale, rel=1e-9)
    assert oracle_route_ok(scaled.waypoints, scaled_polys)


@settings(max_examples=20)
@given(
    scenes(max_zones=3, overlapping=False),
    st.sampled_from([2.0**-400, 2.0**-30, 2.0**40, 2.0**390]),
    st.sampled_from([0, 10**6]),
)
def test_exact_rescaling_and_shift_give_the_same_route(scene, scale, offset):
    """Scaling by a power of two and shifting integer coordinates change no float decision, so the route
    is the same: also where the float filters switch off (coordinates near 1e-120 or 1e117) and where a
    large offset leaves them little precision."""
    start, goal, polys = scene
    base = VisibilityGraph(polys).shortest_path(start, goal)
    moved = [Polygon((np.asarray(p.exterior.coords) + offset) * scale) for p in polys]
    route = VisibilityGraph(moved).shortest_path((start + offset) * scale, (goal + offset) * scale)
    assert route.length == pytest.approx(base.length * scale, rel=1e-12)
    assert np.array_equal(route.waypoints[0], (start + offset) * scale)
    assert oracle_route_ok(route.waypoints / scale - offset, polys)


# ---------------------------------------------------------------------------------------------------
# Degenerate contacts: zones are open sets


def test_route_through_a_shared_corner():
    a = Polygon([(0, 0), (2, 0), (2, 2), (0, 2)])
    b = Polygon([(2, 2), (4, 2), (4, 4), (2, 4)])
    route = VisibilityGraph([a, b]).shortest_path((1, 3), (3, 1))
    assert route.waypoints.tolist() == [[1.0, 3.0], [3.0, 1.0]]


def test_route_along_a_shared_edge():
    a = Polygon([(0, 0), (2, 0), (2, 2), (0, 2)])
    b = Polygon([(2, 0), (4, 0), (4, 2), (2, 2)])
    route = VisibilityGraph([a, b]).shortest_path((-1, 0), (5, 0))
    assert route.length == 6.0 and len(route) == 2
    # Along the edge the two zones share: it lies in neither open zone, as validate_route agrees.
    route = VisibilityGraph([a, b]).shortest_path((2, -1), (2, 3))
    assert len(route) == 2 and not nfz.validate_route(route, [a, b])


def test_segment_grazing_a_vertex_and_collinear_edges():
    tri = Polygon([(1, 0), (2, 1), (3, 0)])  # apex (2, 1) on the line y = 1
    box = Polygon([(4, 1), (6, 1), (6, 3), (4, 3)])  # bottom edge on the line y = 1
    route = VisibilityGraph([tri, box]).shortest_path((0, 1), (8, 1))
    assert route.waypoints.tolist() == [[0.0, 1.0], [8.0, 1.0]]


def test_overlapping_zones_block_their_union():
    a = Polygon([(0, 0), (4, 0), (4, 2), (0, 2)])
    b = Polygon([(3, -1), (5, -1), (5, 3), (3, 3)])
    start, goal = np.array([-1.0, 1.0]), np.array([6.0, 1.0])
    route = VisibilityGraph([a, b]).shortest_path(start, goal)
    assert oracle_route_ok(route.waypoints, [a, b])
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, [a, b]))


def test_endpoints_on_a_zone_boundary_are_valid():
    vg = VisibilityGraph([SQUARE])
    assert vg.shortest_path((2, 1), (5, 1)).length == 3.0
    assert vg.shortest_path((0, 0), (2, 2)).length == pytest.approx(4.0)  # around, not through


def test_corridor_boundary_bends_at_its_reflex_corner():
    corridor = Polygon([(0, 0), (10, 0), (10, 10), (8, 10), (8, 2), (0, 2)])  # an L, reflex corner (8, 2)
    route = VisibilityGraph([], boundary=corridor).shortest_path((1, 1), (9, 9))
    assert route.waypoints.tolist() == [[1.0, 1.0], [8.0, 2.0], [9.0, 9.0]]
    assert oracle_route_ok(route.waypoints, [], boundary=corridor)


def test_corridor_with_zone():
    corridor = Polygon([(-5, -2), (15, -2), (15, 8), (-5, 8)])
    zone = Polygon([(2, -3), (4, -3), (4, 6), (2, 6)])
    route = VisibilityGraph([zone], boundary=corridor).shortest_path((0, 0), (10, 0))
    assert oracle_route_ok(route.waypoints, [zone], boundary=corridor)
    assert route.waypoints.tolist() == [[0.0, 0.0], [2.0, 6.0], [4.0, 6.0], [10.0, 0.0]]


# ---------------------------------------------------------------------------------------------------
# Failure modes and errors


def test_enclosed_goal_has_no_path():
    with pytest.raises(NoPathError, match="not reachable") as info:
        VisibilityGraph(WALLS).shortest_path((-10, 0), (0, 0))
    assert not isinstance(info.value.__cause__, nx.NetworkXException)
    with pytest.raises(NoPathError):
        plan((-10, 0), (0, 0), WALLS, planner="visibility")


def test_goal_cut_off_by_the_boundary():
    corridor = Polygon([(0, 0), (10, 0), (10, 4), (0, 4)])
    wall = Polygon([(4, -1), (5, -1), (5, 5), (4, 5)])
    with pytest.raises(NoPathError):
        VisibilityGraph([wall], boundary=corridor).shortest_path((1, 1), (9, 1))


def test_bad_endpoints_raise():
    vg = VisibilityGraph([nfz.Zone(SQUARE, name="tower")], margin=0.5)
    with pytest.raises(EndpointInZoneError, match="inside zone 'tower'"):
        vg.shortest_path((1, 1), (5, 5))
    with pytest.raises(EndpointInZoneError, match="safety margin"):
        vg.shortest_path((5, 5), (2.2, 1))
    with pytest.raises(ValueError, match="start"):
        vg.shortest_path((np.nan, 0), (5, 5))
    with pytest.raises(ValueError, match="margin"):
        VisibilityGraph([SQUARE], margin=-1)


def test_planner_options_are_checked():
    with pytest.raises(ValueError, match="takes no options"):
        plan((-1, 1), (3, 1), [SQUARE], planner="visibility", options={"time_limit": 1})


# ---------------------------------------------------------------------------------------------------
# The graph object


@settings(max_examples=20)
@given(st.lists(star_polygons(), min_size=1, max_size=4))
def test_graph_edges_are_visible_and_weighted(polys):
    vg = VisibilityGraph(polys)
    g = vg.graph
    assert isinstance(g, nx.Graph) and g.number_of_nodes() == len(vg.nodes)
    for i, j, w in g.edges(data="weight"):
        a, b = g.nodes[i]["pos"], g.nodes[j]["pos"]
        assert w == pytest.approx(np.hypot(b[0] - a[0], b[1] - a[1]))
        assert not any(LineString([a, b]).relate_pattern(p, "T********") for p in polys)
    assert vg.edges.shape == (g.number_of_edges(), 2)


def test_shortest_waypoints_and_its_deprecated_alias():
    zones = nfz.as_zones([SQUARE])
    wp = shortest_waypoints(np.array([-1.0, 1.5]), np.array([3.0, 1.5]), zones)
    assert wp.tolist() == [[-1.0, 1.5], [0.0, 2.0], [2.0, 2.0], [3.0, 1.5]]
    with pytest.warns(DeprecationWarning, match="shortest_waypoints"):
        old = shortest_path_brute(np.array([-1.0, 1.5]), np.array([3.0, 1.5]), zones)
    assert old.tolist() == wp.tolist()


def test_waypoints_query_checks_endpoints_and_matches_shortest_path():
    vg = VisibilityGraph([SQUARE], margin=0.5)
    assert (
        vg.waypoints((-1, 1.5), (3, 1.5)).tolist() == vg.shortest_path((-1, 1.5), (3, 1.5)).waypoints.tolist()
    )
    with pytest.raises(EndpointInZoneError, match="start"):
        vg.waypoints((1, 1), (3, 1.5))
    with pytest.raises(EndpointInZoneError, match="margin"):
        vg.waypoints((-1, 1.5), (2.2, 1.0))
    with pytest.raises(ValueError, match="goal"):
        vg.waypoints((-1, 1.5), (np.nan, 1.0))


def test_planner_registry_lists_every_planner():
    reg = nfz.planners()
    expected = {"visibility", "ompl-rrtstar", "ompl-prmstar", "ompl-bitstar", "ompl-informedrrtstar"}
    assert expected <= set(reg) and all(reg.values())
    with pytest.raises(ValueError, match="ompl-rrtstar"):
        plan((-1, 1), (3, 1), [SQUARE], planner="rrt")


# ---------------------------------------------------------------------------------------------------
# The fast paths against exact scalar predicates and GEOS


def _tables(polys) -> tuple[Rings, Nodes]:
    """The private ring and node tables a VisibilityGraph of ``polys`` (no margin, no boundary) uses."""
    rings = Rings(nfz.as_zones(polys), None)
    return rings, Nodes(rings)


def _oracle_simple(v, polys) -> bool:
    """A node is simple when exactly one zone's boundary passes through it (GEOS)."""
    return sum(bool(p.exterior.intersects(shapely.Point(v))) for p in polys) == 1


@settings(max_examples=25)
@given(scenes(max_zones=4))
def test_tangency_matrix_matches_exact_orientations(scene):
    """The filtered dense tangency matrix equals the one from exact scalar orientations."""
    _, _, polys = scene
    _, nodes = _tables(polys)
    v, pv, nv = nodes.nodes, nodes.prev, nodes.next
    assert np.array_equal(v, VisibilityGraph(polys).nodes)
    got = nodes.tangent_rows(v)
    for j in range(len(v)):
        assert nodes.simple[j] == _oracle_simple(v[j], polys)
        for i in range(len(v)):
            want = not nodes.simple[j] or orient2d(v[i], v[j], pv[j]) * orient2d(v[i], v[j], nv[j]) >= 0
            assert got[i, j] == want, (i, j)


@settings(max_examples=25)
@given(scenes(max_zones=4))
def test_graph_is_every_visible_bitangent(scene):
    """The prepared edges are exactly the node pairs tangent at both (simple) ends whose segment meets
    no zone interior (GEOS relate), so the filters drop nothing they should keep."""
    _, _, polys = scene
    vg, (_, nodes) = VisibilityGraph(polys), _tables(polys)
    v, pv, nv = vg.nodes, nodes.prev, nodes.next
    assert np.array_equal(v, nodes.nodes)
    simple = [_oracle_simple(x, polys) for x in v]

    def tangent(i, j):
        return not simple[j] or orient2d(v[i], v[j], pv[j]) * orient2d(v[i], v[j], nv[j]) >= 0

    want = set()
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            if tangent(i, j) and tangent(j, i):
                seg = LineString([v[i], v[j]])
                if not any(seg.relate_pattern(p, "T********") for p in polys):
                    want.add((i, j))
    assert {tuple(e) for e in vg.edges.tolist()} == want


@settings(max_examples=25)
@given(
    scenes(max_zones=5),
    st.sampled_from([1.0, 1e-3, 1e5, 2.0**-400, 2.0**390]),
    st.sampled_from([0, 10**6]),
)
def test_ring_filter_is_sound(scene, scale, offset):
    """A ring the float filter drops is missed by the segment, and a segment it blocks meets a zone
    interior (GEOS relate), at every magnitude and offset."""
    start, goal, polys = scene
    polys = [Polygon((np.asarray(p.exterior.coords) + offset) * scale) for p in polys]
    start, goal = (start + offset) * scale, (goal + offset) * scale
    table, nodes = _tables(polys)
    n = len(nodes.nodes)
    i, j = np.triu_indices(n, 1)
    p = np.concatenate((nodes.nodes[i], np.broadcast_to(start, (n, 2)), start[None]))
    q = np.concatenate((nodes.nodes[j], nodes.nodes, goal[None]))
    p_own = np.concatenate((nodes.owner[i], np.full(n + 1, -1)))
    q_own = np.concatenate((nodes.owner[j], nodes.owner, [-1]))
    blocked = np.zeros(len(p), bool)
    k, r = table.near_rings(p, q, p_own, q_own, blocked)
    near = set(zip(k.tolist(), r.tolist(), strict=True))
    assert_ring_filter_sound(table, p, q, p_own, q_own, blocked, near)


@settings(max_examples=15)
@given(
    scenes(min_zones=2, max_zones=5),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=6),
)
def test_all_pairs_table_answers_as_dijkstra(scene, points):
    """Queries through the precomputed all-pairs table give Dijkstra's lengths and valid routes."""
    start, goal, polys = scene
    union = shapely.union_all(polys)
    free = [np.array(x, float) for x in points if not union.contains(shapely.Point(x))]
    vg, table = VisibilityGraph(polys), VisibilityGraph(polys, all_pairs=True)
    assert table.all_pairs and not vg.all_pairs and "distances" in table.timings
    for a, b in zip([start, *free], [goal, *free[::-1]], strict=True):
        try:
            want = vg.shortest_path(a, b)
        except NoPathError:
            with pytest.raises(NoPathError):
                table.shortest_path(a, b)
            continue
        got = table.shortest_path(a, b)
        validate_path(got, a, b)
        assert got.length == pytest.approx(want.length, rel=1e-12)
        assert oracle_route_ok(got.waypoints, polys)


def test_all_pairs_table_reports_unreachable_goals():
    with pytest.raises(NoPathError, match="not reachable"):
        VisibilityGraph(WALLS, all_pairs=True).shortest_path((-10, 0), (0, 0))


@settings(max_examples=25)
@given(
    scenes(max_zones=5),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=20),
    st.sampled_from([1.0, 2.0**-400, 1e5]),
)
def test_simple_points_are_off_every_zone(scene, points, scale):
    """A query point counts as simple exactly when no zone (boundary included) holds it (GEOS)."""
    _, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    vertices = [tuple(c) for p in polys for c in np.asarray(p.exterior.coords)[:3]]
    pts = np.array([(x * scale, y * scale) for x, y in points] + vertices, float)
    got = _tables(polys)[0].free_points(pts)
    want = [not any(p.intersects(shapely.Point(x)) for p in polys) for x in pts]
    assert got.tolist() == want
