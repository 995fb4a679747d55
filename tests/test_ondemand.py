"""nfz.ondemand: the on-demand (lazy A*) graph gives the eager VisibilityGraph's lengths on every scene,
exactly, and the same endpoint rules and errors."""

from __future__ import annotations

import contextlib
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

import nfz
from evaluation import prepare_scaling, scenes
from nfz import EndpointInZoneError, NoPathError, VisibilityGraph, _bitangents, _lazy
from nfz._lazy import NodeGrid
from nfz.ondemand import OnDemandGraph

from .helpers import oracle_route_ok, oracle_shortest_length, validate_path
from .strategies import scenes as scene_strategy

SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]
WALLS = [
    [(-5, -5), (5, -5), (5, -4), (-5, -4)],
    [(4, -5), (5, -5), (5, 5), (4, 5)],
    [(-5, 4), (5, 4), (5, 5), (-5, 5)],
    [(-5, -5), (-4, -5), (-4, 5), (-5, 5)],
]


def _same_answer(eager, lazy, start, goal) -> None:
    """Both graphs give the same length (1e-12 relative) or both raise the same error."""
    try:
        want = eager.shortest_path(start, goal)
    except (NoPathError, EndpointInZoneError) as err:
        with pytest.raises(type(err)):
            lazy.shortest_path(start, goal)
        return
    got = lazy.shortest_path(start, goal)
    assert got.length == pytest.approx(want.length, rel=1e-12, abs=1e-12), (want.waypoints, got.waypoints)
    assert np.array_equal(got.waypoints[0], want.waypoints[0])
    assert np.array_equal(got.waypoints[-1], want.waypoints[-1])


@contextlib.contextmanager
def _candidates(source):
    """Force every closed node's candidates to come from its bitangent list (``"lists"``) or from the
    grid's ellipses (``"ellipses"``), whatever its distance to the goal."""
    old = _lazy._LIST_FROM, _lazy._LIST_MAX
    _lazy._LIST_FROM, _lazy._LIST_MAX = (0.0, np.inf) if source == "lists" else (np.inf, 0.0)
    try:
        yield
    finally:
        _lazy._LIST_FROM, _lazy._LIST_MAX = old


# ---------------------------------------------------------------------------------------------------
# Same lengths as the eager graph and the exact oracle


@settings(max_examples=40)
@given(scene_strategy(max_zones=5))
def test_length_equals_oracle(scene):
    start, goal, polys = scene
    route = OnDemandGraph(polys).shortest_path(start, goal)
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys)
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, polys), rel=1e-9, abs=1e-9)


@settings(max_examples=20)
@given(
    scene_strategy(min_zones=2, max_zones=6),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=8),
    st.sampled_from([0.0, 0.5, 2.0]),
)
def test_every_query_matches_the_eager_graph(scene, points, margin):
    """Many queries on one map (the visibility cache shared between them), with margins: the eager
    graph's length or its error, every time."""
    start, goal, polys = scene
    eager, lazy = VisibilityGraph(polys, margin=margin), OnDemandGraph(polys, margin=margin)
    pts = [start, goal, *(np.array(p, float) for p in points)]
    for a, b in zip(pts, pts[::-1], strict=True):
        _same_answer(eager, lazy, a, b)


@settings(max_examples=25)
@given(
    scene_strategy(min_zones=2, max_zones=6),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=6),
    st.sampled_from([0.0, 0.5, 2.0]),
    st.sampled_from(["lists", "ellipses"]),
)
def test_list_and_ellipse_candidates_match_the_eager_graph(scene, points, margin, source):
    """Candidates from the bitangent lists only, or from the ellipses only: the eager graph's lengths
    (small maps never reach the lists' distance by themselves)."""
    start, goal, polys = scene
    eager, lazy = VisibilityGraph(polys, margin=margin), OnDemandGraph(polys, margin=margin)
    pts = [start, goal, *(np.array(p, float) for p in points)]
    with _candidates(source):
        for a, b in zip(pts, pts[::-1], strict=True):
            _same_answer(eager, lazy, a, b)


@pytest.mark.parametrize("source", ["default", "lists", "ellipses"])
@pytest.mark.parametrize("family", sorted(scenes.FAMILIES))
def test_benchmark_scenes_match_the_eager_graph(family, source):
    sc = scenes.scene(family, seed=3, k=12, pairs=6)
    kw = {"margin": sc["margin"], "boundary": sc.get("boundary")}
    eager, lazy = VisibilityGraph(sc["zones"], **kw), OnDemandGraph(sc["zones"], **kw)
    with contextlib.nullcontext() if source == "default" else _candidates(source):
        for s, g in sc["pairs"]:
            _same_answer(eager, lazy, s, g)


def test_random_map_matches_the_eager_graph():
    sc = prepare_scaling.scaled_map(60, 25, seed=7)
    zones = nfz.as_zones(sc["zones"])
    eager, lazy = VisibilityGraph(zones), OnDemandGraph(zones)
    for s, g in sc["pairs"]:
        _same_answer(eager, lazy, s, g)
    # The cache holds only edges of the eager graph.
    assert len(lazy.edges) and set(map(tuple, lazy.edges.tolist())) <= set(map(tuple, eager.edges.tolist()))


@settings(max_examples=15)
@given(
    scene_strategy(max_zones=3, overlapping=False),
    st.sampled_from([2.0**-400, 2.0**-30, 2.0**40, 2.0**390]),
    st.sampled_from([0, 10**6]),
)
def test_exact_rescaling_and_shift_give_the_same_length(scene, scale, offset):
    start, goal, polys = scene
    base = OnDemandGraph(polys).shortest_path(start, goal)
    moved = [Polygon((np.asarray(p.exterior.coords) + offset) * scale) for p in polys]
    route = OnDemandGraph(moved).shortest_path((start + offset) * scale, (goal + offset) * scale)
    assert route.length == pytest.approx(base.length * scale, rel=1e-12)
    assert oracle_route_ok(route.waypoints / scale - offset, polys)


# ---------------------------------------------------------------------------------------------------
# Degenerate contacts, boundaries, no path


def test_route_through_a_shared_corner_and_along_a_shared_edge():
    a = Polygon([(0, 0), (2, 0), (2, 2), (0, 2)])
    b = Polygon([(2, 2), (4, 2), (4, 4), (2, 4)])
    assert OnDemandGraph([a, b]).shortest_path((1, 3), (3, 1)).waypoints.tolist() == [[1.0, 3.0], [3.0, 1.0]]
    c = Polygon([(2, 0), (4, 0), (4, 2), (2, 2)])
    route = OnDemandGraph([a, c]).shortest_path((2, -1), (2, 3))
    assert len(route) == 2 and not nfz.validate_route(route, [a, c])


def test_collinear_contacts_and_endpoints_on_a_boundary():
    tri = Polygon([(1, 0), (2, 1), (3, 0)])
    box = Polygon([(4, 1), (6, 1), (6, 3), (4, 3)])
    assert OnDemandGraph([tri, box]).shortest_path((0, 1), (8, 1)).waypoints.tolist() == [
        [0.0, 1.0],
        [8.0, 1.0],
    ]
    g = OnDemandGraph([SQUARE])
    assert g.shortest_path((2, 1), (5, 1)).length == 3.0
    assert g.shortest_path((0, 0), (2, 2)).length == pytest.approx(4.0)
    assert g.shortest_path((0, 0), (0, 0)).waypoints.tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_corridor_boundaries():
    corridor = Polygon([(0, 0), (10, 0), (10, 10), (8, 10), (8, 2), (0, 2)])
    route = OnDemandGraph([], boundary=corridor).shortest_path((1, 1), (9, 9))
    assert route.waypoints.tolist() == [[1.0, 1.0], [8.0, 2.0], [9.0, 9.0]]
    box = Polygon([(-5, -2), (15, -2), (15, 8), (-5, 8)])
    zone = Polygon([(2, -3), (4, -3), (4, 6), (2, 6)])
    route = OnDemandGraph([zone], boundary=box).shortest_path((0, 0), (10, 0))
    assert route.waypoints.tolist() == [[0.0, 0.0], [2.0, 6.0], [4.0, 6.0], [10.0, 0.0]]


def test_no_path_raises_from_either_end():
    """An enclosed goal, an enclosed start, and a corridor cut by a wall: NoPathError, as the eager
    graph (the search from the enclosed end runs dry)."""
    g = OnDemandGraph(WALLS)
    with pytest.raises(NoPathError, match="not reachable"):
        g.shortest_path((-10, 0), (0, 0))
    with pytest.raises(NoPathError, match="not reachable"):
        g.shortest_path((0, 0), (-10, 0))
    corridor = Polygon([(0, 0), (10, 0), (10, 4), (0, 4)])
    wall = Polygon([(4, -1), (5, -1), (5, 5), (4, 5)])
    with pytest.raises(NoPathError):
        OnDemandGraph([wall], boundary=corridor).shortest_path((1, 1), (9, 1))


def test_no_path_on_a_large_map_is_decided_by_the_small_side():
    """A goal walled in among many zones: the search from the goal runs dry after a handful of nodes,
    long before the start's side of the map is explored."""
    sc = prepare_scaling.scaled_map(160, 1, seed=2)
    side = sc["side"]
    cx = cy = side + 20e3
    walls = [(np.array(w) * 100 + (cx, cy)).tolist() for w in WALLS]  # a closed pen around (cx, cy)
    zones = [*sc["zones"], *walls]
    g = OnDemandGraph(zones)
    with pytest.raises(NoPathError):
        g.shortest_path(sc["pairs"][0][0], (cx, cy))
    assert len(g.nodes) > 4 * _lazy._BUDGET
    assert g.work["expanded"] < _lazy._BUDGET + 20  # one slice from the start, then the pen's few nodes


def test_bad_input_raises_as_the_eager_graph():
    g = OnDemandGraph([nfz.Zone(SQUARE, name="tower")], margin=0.5)
    with pytest.raises(EndpointInZoneError, match="inside zone 'tower'"):
        g.shortest_path((1, 1), (5, 5))
    with pytest.raises(EndpointInZoneError, match="safety margin"):
        g.shortest_path((5, 5), (2.2, 1))
    with pytest.raises(ValueError, match="start"):
        g.shortest_path((np.nan, 0), (5, 5))
    with pytest.raises(ValueError, match="margin"):
        OnDemandGraph([SQUARE], margin=-1)
    with pytest.raises(nfz.InvalidZoneError):
        OnDemandGraph([[(0, 0), (1, 1), (0, 1), (1, 0)]])


def test_empty_map_and_public_name():
    g = nfz.OnDemandGraph([])
    assert g.shortest_path((0, 0), (3, 4)).length == 5.0
    assert isinstance(g, VisibilityGraph) and "OnDemandGraph" in repr(g)


# ---------------------------------------------------------------------------------------------------
# The node grid


@settings(max_examples=30)
@given(
    st.lists(st.tuples(st.integers(-50, 50), st.integers(-50, 50)), min_size=1, max_size=60),
    st.tuples(st.integers(-60, 60), st.integers(-60, 60)),
    st.tuples(st.integers(-60, 60), st.integers(-60, 60)),
    st.floats(0, 200),
    st.floats(0, 200),
)
def test_ellipse_cells_hold_every_node_of_the_ellipse_ring(points, u, t, a, b):
    xy = np.array(points, float) * 1.37
    u, t = np.array(u, float), np.array(t, float)
    inner, outer = min(a, b), max(a, b)
    got, more = NodeGrid(xy).ellipse_cells(u, t, inner, outer)
    key = np.hypot(*(xy - u).T) + np.hypot(*(xy - t).T)
    want = np.flatnonzero((key > inner) & (key <= outer))
    assert set(want.tolist()) <= set(got.tolist())
    assert len(set(got.tolist())) == len(got)
    if np.any(key > outer):
        assert more


# ---------------------------------------------------------------------------------------------------
# The bitangent lists


def _bitangents_brute(nodes, u):
    """Every node v != u with the line uv tangent at both ends, by the scalar exact test."""
    xy = nodes.nodes
    others = np.array([v for v in range(len(xy)) if v != u], np.intp)
    if not others.size:
        return set()
    at_v = nodes.tangent_at(np.broadcast_to(xy[u], (len(others), 2)), others)
    at_u = nodes.tangent_at(xy[others], np.full(len(others), u))
    return set(others[at_v & at_u].tolist())


@settings(max_examples=30)
@given(scene_strategy(min_zones=1, max_zones=6), st.sampled_from([0.0, 0.3, 2.0]), st.sampled_from([1, 8]))
def test_bitangent_lists_are_every_exact_bitangent(scene, margin, quad_segs):
    """The line bins keep every bitangent: each node's list is exactly the brute-force set (shared
    corners, sharp and wide corners, rounded margins with many narrow arcs)."""
    _, _, polys = scene
    g = OnDemandGraph(polys, margin=margin, quad_segs=quad_segs)
    nodes, bit = g._nodes, g._tables.bitangents
    for u in range(len(g.nodes)):
        got, d = bit.of(u)
        assert set(got.tolist()) == _bitangents_brute(nodes, u)
        assert np.array_equal(d, np.hypot(*(g.nodes[got] - g.nodes[u]).T))


def test_bitangent_lists_built_together_equal_the_brute_force_sets():
    """Inflated zones give narrow arcs: many lists built in one pass still equal the brute-force sets,
    and a list is an exact subset of the tangency test of the module's own pair function."""
    sc = prepare_scaling.scaled_map(30, 1, seed=4)
    g = OnDemandGraph(sc["zones"], margin=300.0)
    bit = g._tables.bitangents
    assert bit.wide.mean() < 0.1 and bit.reach < np.pi / 16
    bit.build(list(range(0, len(g.nodes), 7)))  # many nodes in one pass
    for u in range(0, len(g.nodes), 7):
        got = bit.of(u)[0]
        assert set(got.tolist()) == _bitangents_brute(g._nodes, u)
        assert _bitangents.tangent_pairs(g._nodes, np.full(len(got), u), got).all()


# ---------------------------------------------------------------------------------------------------
# Small visibility batches


@settings(max_examples=30)
@given(
    scene_strategy(min_zones=1, max_zones=6),
    st.sampled_from([0.0, 0.5]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_small_batch_visibility_equals_the_rings_test(scene, margin, corridor, seed):
    """The dense ring filter of small batches gives the same visibility as :meth:`Rings.visible`, on
    node-to-node segments (tangent and not), free points and a boundary."""
    _, _, polys = scene
    boundary = Polygon([(-120, -120), (120, -120), (120, 120), (-120, 120)]) if corridor else None
    g = OnDemandGraph(polys, margin=margin, boundary=boundary)
    n = len(g.nodes)
    if n < 2:
        return
    rng = np.random.default_rng(seed)
    m = 40
    i, j = rng.integers(0, n, m), rng.integers(0, n, m)
    p, q = g.nodes[i].copy(), g.nodes[j].copy()
    p_own, q_own = g._nodes.owner[i].copy(), g._nodes.owner[j].copy()
    # A quarter of the ends are free points instead (grid points: on edges and vertices now and then).
    free = rng.random(m) < 0.25
    pts = rng.integers(-60, 61, (m, 2)).astype(float)
    ok = g._rings.free_points(pts)
    use = free & ok
    p[use], p_own[use] = pts[use], -2
    small = _lazy.SmallBatchRings(g._rings)
    assert small.n_rings * m <= _lazy._DENSE_MAX  # the dense path is the one tested
    for k in (1, 7, m):
        assert np.array_equal(
            small.visible(p[:k], q[:k], p_own[:k], q_own[:k]),
            g._rings.visible(p[:k], q[:k], p_own[:k], q_own[:k]),
        )


@settings(max_examples=40)
@given(
    scene_strategy(min_zones=1, max_zones=6),
    st.sampled_from([0.0, 0.5]),
    st.lists(st.tuples(st.integers(-60, 60), st.integers(-60, 60)), min_size=1, max_size=6),
)
def test_goal_tangency_equals_the_exact_test(scene, margin, goals):
    """The scalar filtered test of the goal's tangency gives :meth:`Nodes.tangent_at` at every node (grid
    goals: on ring edges' lines and at vertices now and then); false where the goal is the node."""
    _, _, polys = scene
    g = OnDemandGraph(polys, margin=margin)
    nodes = g._nodes
    n = len(g.nodes)
    for goal in [*map(tuple, g.nodes[:3].tolist()), *goals]:
        goal = (float(goal[0]), float(goal[1]))
        want = nodes.tangent_at(np.tile(goal, (n, 1)), np.arange(n))
        want &= ~np.all(g.nodes == goal, axis=1)
        got = [_lazy.goal_tangent_at(nodes, goal, u) for u in range(n)]
        assert got == want.tolist()


@settings(max_examples=30)
@given(scene_strategy(min_zones=1, max_zones=6), st.sampled_from([0.0, 0.5]))
def test_tangent_both_equals_the_exact_test_at_both_ends(scene, margin):
    """The filtered test at the near end, then the exact one at the far ends: :meth:`Nodes.tangent_at`
    at both ends for every node pair, and at the far end only from a free point."""
    start, _, polys = scene
    g = OnDemandGraph(polys, margin=margin)
    nodes, n = g._nodes, len(g.nodes)
    for u in range(n):
        idx = np.array([v for v in range(n) if v != u], np.intp)
        want = nodes.tangent_at(np.broadcast_to(g.nodes[u], (len(idx), 2)), idx)
        want &= nodes.tangent_at(g.nodes[idx], np.full(len(idx), u))
        assert np.array_equal(_lazy._tangent_both(nodes, u, g.nodes[u], idx), want)
    idx = np.arange(n)
    want = nodes.tangent_at(np.broadcast_to(start, (n, 2)), idx)
    assert np.array_equal(_lazy._tangent_both(nodes, -1, np.asarray(start, float), idx), want)


def test_pickled_graph_answers_alike_and_ships_no_caches():
    """A graph pickled after queries (as Airspace ships and saves its tiles) carries no lists, no
    visibility cache and a fresh small-batch view of its own rings, and answers with the same lengths."""
    sc = prepare_scaling.scaled_map(40, 8, seed=3)
    g = OnDemandGraph(sc["zones"], margin=20.0)
    with _candidates("lists"):
        want = [g.shortest_path(s, t).length for s, t in sc["pairs"]]
        assert g._tables._bitangents.lists and g._tables.cache
        h = pickle.loads(pickle.dumps(g))
        assert h._tables._bitangents is None and not h._tables.cache
        assert h._tables.small.__dict__ is h._tables.rings.__dict__
        assert [h.shortest_path(s, t).length for s, t in sc["pairs"]] == want
