"""The scalable preparation of nfz.VisibilityGraph: its spatial index and pruning against brute force."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shapely.geometry import LineString, Polygon

import nfz
from nfz import NoPathError, _rings, _shadow, orient2d, visibility
from nfz._grid import BoxGrid
from nfz._rings import Rings
from nfz._shadow import BINS, Shadows, exit_radii
from nfz._tangency import Nodes
from nfz.validation import leaves_boundary

from .helpers import assert_ring_filter_sound, oracle_route_ok, oracle_shortest_length, validate_path
from .strategies import scenes, small_scenes, star_polygons

BOXES = st.integers(1, 40).flatmap(
    lambda n: st.tuples(
        arrays(np.float64, (n, 2), elements=st.floats(-100, 100)),
        arrays(np.float64, (n, 2), elements=st.floats(0, 30)),
    )
)


def _tables(polys) -> tuple[Rings, Nodes]:
    rings = Rings(nfz.as_zones(polys), None)
    return rings, Nodes(rings)


@settings(max_examples=60)
@given(BOXES, BOXES)
def test_grid_pairs_are_a_superset_of_overlapping_boxes(items, queries):
    """Every (query, item) pair of intersecting closed boxes is found, each pair once (brute force)."""
    lo, size = items
    qlo, qsize = queries
    grid = BoxGrid(lo, lo + size)
    k, r = grid.pairs(qlo, qlo + qsize)
    found = list(zip(k.tolist(), r.tolist(), strict=True))
    assert len(found) == len(set(found))
    want = {
        (a, b)
        for a in range(len(qlo))
        for b in range(len(lo))
        if np.all(qlo[a] <= lo[b] + size[b]) and np.all(lo[b] <= qlo[a] + qsize[a])
    }
    assert want <= set(found)


def test_grid_of_no_items_answers_nothing():
    grid = BoxGrid(np.empty((0, 2)), np.empty((0, 2)))
    k, r = grid.pairs(np.zeros((3, 2)), np.ones((3, 2)))
    assert k.size == 0 and r.size == 0


def _near(table, p, q, p_own, q_own):
    blocked = np.zeros(len(p), bool)
    k, r = table.near_rings(p, q, p_own, q_own, blocked)
    return blocked, set(zip(k.tolist(), r.tolist(), strict=True))


@settings(max_examples=30)
@given(scenes(max_zones=6), st.sampled_from([1.0, 1e5, 2.0**-400]))
def test_grid_and_dense_ring_filters_agree_and_are_sound(scene, scale):
    """Forcing every segment through the grid gives a ring filter that is still sound (GEOS) and that
    blocks the same segments as the dense matrix filter."""
    start, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    table, nodes = _tables(polys)
    n = len(nodes.nodes)
    i, j = np.triu_indices(n, 1)
    p = np.concatenate((nodes.nodes[i], np.broadcast_to(start * scale, (n, 2))))
    q = np.concatenate((nodes.nodes[j], nodes.nodes))
    p_own = np.concatenate((nodes.owner[i], np.full(n, -1)))
    q_own = np.concatenate((nodes.owner[j], nodes.owner))
    dense_blocked, dense = _near(table, p, q, p_own, q_own)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_rings, "_GRID_COST", 0)
        grid_blocked, grid = _near(table, p, q, p_own, q_own)
    assert np.array_equal(grid_blocked, dense_blocked)
    assert grid <= dense
    assert_ring_filter_sound(table, p, q, p_own, q_own, grid_blocked, grid)


def test_grid_path_keeps_the_prepared_graph():
    """On a map of many zones both ring filters give the same visibility graph."""
    rng = np.random.default_rng(3)
    polys = [shapely.Point(rng.uniform(0, 100, 2)).buffer(rng.uniform(1, 4), quad_segs=2) for _ in range(40)]
    polys = [p for k, p in enumerate(polys) if not any(p.intersects(o) for o in polys[:k])]
    dense = nfz.VisibilityGraph(polys)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_rings, "_GRID_COST", 0)
        grid = nfz.VisibilityGraph(polys)
    assert np.array_equal(grid.edges, dense.edges)


# ---------------------------------------------------------------------------------------------------
# Candidate pruning (nfz._shadow): sound against GEOS, and the same graph and routes as the dense path


def _pruned(polys, **options):
    """A VisibilityGraph that takes the pruned path however small the map (and tests its candidates in
    small blocks)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(visibility, "_PRUNE_MIN_NODES", 0)
        mp.setattr(visibility, "_BLOCK", 97)
        vg = nfz.VisibilityGraph(polys, **options)
    assert vg._pruned is not None
    return vg


def _brute_edges(vg, polys):
    """Node pairs tangent at both (simple) ends whose segment meets no zone interior (GEOS relate)."""
    _, nodes = _tables(polys)
    v, pv, nv = vg.nodes, nodes.prev, nodes.next
    simple = nodes.simple

    def tangent(i, j):
        return not simple[j] or orient2d(v[i], v[j], pv[j]) * orient2d(v[i], v[j], nv[j]) >= 0

    want = set()
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            if tangent(i, j) and tangent(j, i):
                seg = LineString([v[i], v[j]])
                if not any(seg.relate_pattern(p, "T********") for p in polys):
                    want.add((i, j))
    return want


@settings(max_examples=40, deadline=None)
@given(scenes(max_zones=6), st.sampled_from([1.0, 1e5, 2.0**-30]), st.sampled_from([0, 10**4]))
def test_pruned_graph_is_every_visible_bitangent(scene, scale, offset):
    """With pruning forced on, the edges are exactly the visible bitangent pairs (brute force, GEOS)."""
    _, _, polys = scene
    polys = [Polygon((np.asarray(p.exterior.coords) + offset) * scale) for p in polys]
    vg = _pruned(polys)
    assert {tuple(e) for e in vg.edges.tolist()} == _brute_edges(vg, polys)


@settings(max_examples=100, deadline=None)
@given(
    st.integers(0, BINS - 1),
    st.sampled_from([0.0, 1e-12, -1e-12, 3e-10, -3e-10, 0.5]),
    st.floats(1e-3, 1e6),
    st.floats(-1e6, 1e6),
    st.floats(-1e6, 1e6),
)
def test_opposite_bins_hold_the_reversed_direction(edge, nudge, dist, x, y):
    """The bins :func:`nfz._shadow._check_pairs` takes towards ``pi`` (those towards ``pj`` turned by
    half a turn) hold every bin of the reversed float direction pushed by a tenth of the angular
    slack, for directions on, next to and between bin edges."""
    theta = (edge + nudge) * _shadow._W
    pi = np.array([[x, y]])
    pj = pi + dist * np.array([[np.cos(theta), np.sin(theta)]])
    rel = pj[0] - pi[0]
    if not np.hypot(*rel) > 1e-6 * max(abs(x), abs(y), 1.0):
        return  # the ends' rounding moved the direction (such pairs are never pruned)
    back = np.mod(np.arctan2(-rel[1], -rel[0]), 2 * np.pi)
    want = {int(np.floor((back + s * _shadow._ANGLE_SLACK / 10) / _shadow._W)) % BINS for s in (-1, 1)}
    got = set()
    for b in range(BINS):  # the bins that let the pair through: all infinite but b
        rj = np.zeros((1, BINS), np.float32)
        rj[0, b] = np.inf
        ri = np.full((1, BINS), np.inf, np.float32)
        zero = np.zeros(1, np.intp)
        if _shadow._check_pairs(zero, zero, pi, pj, ri, rj, 1e-300)[0]:
            got.add(b)
    assert want <= got


@pytest.mark.parametrize("wedge", [0, 1, 15, 16, 31, 32, 47, 63])
@pytest.mark.parametrize("offset", [0.0, 0.5])
def test_pruned_graph_keeps_bitangents_along_wedge_edges(wedge, offset):
    """Rows of squares turned so that their bitangents run along a wedge edge of the candidate
    enumeration (on the half-plane's edge for wedges 0 and 32), or half a wedge off it, up to rounding:
    the pruned graph has exactly the dense reference path's edges.  (GEOS's relate is not the oracle
    here: on such nearly collinear segments it misses crossings that exact arithmetic finds.)"""
    angle = (wedge + offset) * 2 * np.pi / _shadow.WEDGES
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    unit = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    polys = [Polygon((unit + np.array([3.0 * a, 3.0 * b])) @ rot.T) for a in range(4) for b in range(3)]
    vg = _pruned(polys)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(visibility, "_PRUNE_MIN_NODES", 10**9)
        dense = nfz.VisibilityGraph(polys)
    assert dense._pruned is None
    assert np.array_equal(vg.edges, dense.edges)
    assert len(vg.edges) > 100


@settings(max_examples=30, deadline=None)
@given(scenes(max_zones=5))
def test_pruned_queries_give_the_oracle_length(scene):
    start, goal, polys = scene
    route = _pruned(polys).shortest_path(start, goal)
    validate_path(route, start, goal)
    assert oracle_route_ok(route.waypoints, polys)
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, polys), rel=1e-9, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    scenes(max_zones=6), st.lists(st.tuples(st.floats(-90, 90), st.floats(-90, 90)), min_size=1, max_size=8)
)
def test_shadowed_segments_are_blocked(scene, points):
    """A segment from a free point in a bin of finite shadow radius, longer than that radius, meets a
    zone interior (GEOS relate)."""
    _, _, polys = scene
    union = shapely.union_all(polys)
    pts = np.array([p for p in points if not union.intersects(shapely.Point(p))], float).reshape(-1, 2)
    rings, _ = _tables(polys)
    shadows = Shadows(rings)
    if not (shadows.usable and len(pts)):
        return
    rel = pts - rings.origin
    radii = shadows.radii(rel, np.ones((len(pts), BINS), bool), np.full((len(pts), BINS), np.inf))
    rng = np.random.default_rng(0)
    width = 2 * np.pi / BINS
    event("shadowed bins" if np.isfinite(radii).any() else "no shadowed bin")
    for k, b in zip(*np.nonzero(np.isfinite(radii)), strict=True):
        for theta in (b * width, (b + 1) * width, (b + rng.uniform()) * width):
            end = pts[k] + float(radii[k, b]) * np.array([np.cos(theta), np.sin(theta)])
            seg = LineString([pts[k], end])
            assert any(seg.relate_pattern(p, "T********") for p in polys), (k, b)


@settings(max_examples=40)
@given(arrays(np.float64, (5, 2), elements=st.floats(-50, 50)), st.floats(0, 2 * np.pi, exclude_max=True))
def test_exit_radii_bound_the_box_in_each_bin(points, theta):
    """No point of the box lies farther in a bin than its exit radius (brute force along a ray)."""
    lo, hi = np.array([-50.0, -50.0]), np.array([50.0, 50.0])
    bound = exit_radii(points, lo, hi)
    b = int(theta // (2 * np.pi / BINS)) % BINS
    d = np.array([np.cos(theta), np.sin(theta)])
    for k, p in enumerate(points):
        ts = [(e - p[i]) / d[i] for i in (0, 1) for e in (lo[i], hi[i]) if abs(d[i]) > 1e-12]
        t = min(x for x in ts if x >= 0)
        assert t <= bound[k, b]


def _random_map(seed, k, *, spread=400.0):
    """``k`` disjoint circles and stars (seeded)."""
    rng = np.random.default_rng(seed)
    polys = []
    while len(polys) < k:
        c, r = rng.uniform(0, spread, 2), rng.uniform(5, 20)
        n = int(rng.integers(5, 14))
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = r * (np.ones(n) if len(polys) % 2 else rng.uniform(0.4, 1.0, n))
        p = Polygon(np.column_stack((c[0] + radii * np.cos(t), c[1] + radii * np.sin(t))))
        if len(polys) % 2:
            p = p.convex_hull
        if p.is_valid and p.area > 1 and not any(p.intersects(o) for o in polys):
            polys.append(p)
    return polys, rng


@pytest.mark.parametrize("level", [1.01, 4.0, 1e30])
@pytest.mark.parametrize("group", [1.05, 2**0.5, 1e30])
def test_pruned_edges_do_not_depend_on_the_enumeration_levels(monkeypatch, level, group):
    """A dense cluster of zones beside a sparse row (long open bins beside short ones): whatever the
    query groups and the nested target trees of the enumeration from each pair's end of smaller reach,
    the pruned graph has exactly the dense path's edges."""
    rng = np.random.default_rng(5)
    centres = [*rng.uniform(0, 60, (40, 2)), *((150.0 + 40 * k, 30.0 + 3 * k) for k in range(6))]
    polys = []
    for c in centres:
        p = shapely.Point(c).buffer(float(rng.uniform(1, 4)), quad_segs=2)
        if not any(p.intersects(o) for o in polys):
            polys.append(p)
    monkeypatch.setattr(visibility, "_PRUNE_MIN_NODES", 10**9)
    dense = nfz.VisibilityGraph(polys)
    monkeypatch.setattr(_shadow, "_LEVEL", level)
    monkeypatch.setattr(_shadow, "_GROUP", group)
    pruned = _pruned(polys)
    assert np.array_equal(pruned.edges, dense.edges)


@pytest.mark.parametrize(("seed", "margin"), [(1, 0.0), (2, 3.0)])
def test_pruned_and_dense_paths_agree_on_generated_maps(monkeypatch, seed, margin):
    """Identical edges, and identical route lengths for random queries, on a map of 150 zones."""
    polys, rng = _random_map(seed, 150)
    monkeypatch.setattr(visibility, "_PRUNE_MIN_NODES", 10**9)
    dense = nfz.VisibilityGraph(polys, margin=margin)
    pruned = _pruned(polys, margin=margin)
    assert dense._pruned is None
    assert np.array_equal(pruned.edges, dense.edges)
    assert len(pruned._pruned.pairs[0]) < len(dense.nodes) ** 2 / 20  # the pruning prunes
    union = shapely.union_all(polys).buffer(margin * 1.01)
    ends = [p for p in rng.uniform(-20, 420, (80, 2)) if not union.intersects(shapely.Point(p))]
    for a, b in zip(ends[::2], ends[1::2], strict=False):
        want, got = dense.shortest_path(a, b), pruned.shortest_path(a, b)
        assert got.length == want.length
        assert np.array_equal(got.waypoints, want.waypoints)


# ---------------------------------------------------------------------------------------------------
# Touching segments (shared vertices, collinear runs, endpoints on edges): the vectorised exact decision


def _nudged(x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``x`` moved by ``steps`` ulps along each coordinate (nearly-degenerate copies of vertices)."""
    out = x.copy()
    for axis in (0, 1):
        for _ in range(int(abs(steps[axis]))):
            out[axis] = np.nextafter(out[axis], np.inf if steps[axis] > 0 else -np.inf)
    return out


@settings(max_examples=30, deadline=None)
@given(
    small_scenes(max_zones=3, max_vertices=6, span=12),
    st.lists(st.tuples(st.integers(-14, 14), st.integers(-14, 14)), max_size=4),
    st.lists(st.tuples(st.integers(0, 40), st.integers(-2, 2), st.integers(-2, 2)), max_size=4),
    st.sampled_from([1.0, 2.0**-400, 1e6]),
)
def test_touching_segments_are_decided_as_the_scalar_test(scene, extra, nudges, scale):
    """Segments between zone vertices, grid points and vertices nudged by an ulp or two, with endpoints
    not known to be nodes (so every contact goes to the exact decision of touching segments): each is
    visible exactly when it meets no zone interior by the scalar :func:`nfz.predicates.segment_sides`,
    and on the unnudged points at unit scale or more, by GEOS relate (whose answers at 2**-400 are not
    reliable)."""
    _, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    table, _ = _tables(polys)
    verts = np.unique(table.verts, axis=0)
    grid = np.array(extra, float).reshape(-1, 2) * scale
    nudged = np.array([_nudged(verts[i % len(verts)], np.array(s)) for i, *s in nudges]).reshape(-1, 2)
    pts = np.unique(np.concatenate((verts, grid, nudged)), axis=0)
    i, j = np.triu_indices(len(pts), 1)
    p, q = pts[i], pts[j]
    flag = np.full(len(p), -1, np.intp)
    got = table.visible(p, q, flag, flag)
    want = [
        not any(table.index.enters(a, b, z) for z in range(len(polys))) for a, b in zip(p, q, strict=True)
    ]
    assert got.tolist() == want
    exact = {tuple(x) for x in np.concatenate((verts, grid))}
    for s in range(len(p) if scale >= 1 else 0):
        if tuple(p[s]) in exact and tuple(q[s]) in exact:
            seg = LineString([p[s], q[s]])
            assert got[s] == (not any(seg.relate_pattern(z, "T********") for z in polys)), s


def _reference_radii(shadows, points, needed, cap):
    """Shadow radii the plain way: every round recomputes every occluder's intervals within its radius
    (no annulus, no carried or dropped intervals) and scans each open bin against the merged runs."""
    width, slack = 2 * np.pi / BINS, _shadow._ANGLE_SLACK
    out = np.full((len(points), BINS), np.inf)
    for k in range(len(points)):
        d = np.hypot(*(shadows.centre - points[k]).T)
        inner, r = -np.inf, _shadow._FIRST_SEARCH * shadows.spacing
        while r < _shadow._MAX_SEARCH * shadows.spacing:
            open_ = needed[k] & np.isinf(out[k]) & (cap[k] > inner)
            if not open_.any():
                break
            ring = np.flatnonzero(d <= r)
            _, mid, half, reach = shadows._intervals(points, np.full(len(ring), k), ring)
            spans = []
            for a, h in zip(mid[reach < r], half[reach < r], strict=True):
                lo = (a - h) % (2 * np.pi)
                hi = lo + 2 * h
                spans += [(lo, min(hi, 2 * np.pi))] + ([(0.0, hi - 2 * np.pi)] if hi > 2 * np.pi else [])
            runs = []
            for lo, hi in sorted(spans):
                if runs and lo <= runs[-1][1]:
                    runs[-1][1] = max(runs[-1][1], hi)
                else:
                    runs.append([lo, hi])
            for b in np.flatnonzero(open_):
                if any(lo + slack <= b * width and (b + 1) * width <= hi - slack for lo, hi in runs):
                    out[k, b] = np.float32(r * (1 + 1e-6))
            inner, r = r, r * _shadow._GROWTH
    return out


@settings(max_examples=25, deadline=None)
@given(
    scenes(min_zones=3, max_zones=8),
    st.lists(st.tuples(st.floats(-90, 90), st.floats(-90, 90)), min_size=1, max_size=5),
    st.integers(0, 2**32 - 1),
)
def test_incremental_radii_match_the_plain_search(scene, points, seed):
    """The rounds of :meth:`Shadows.radii` (annulus look-ups, intervals kept only while they meet an open
    bin, told bin by bin or by a table, covers run by run) give every needed bin the radius of the plain
    search, for random needed bins and caps."""
    _, _, polys = scene
    rings, nodes = _tables(polys)
    shadows = Shadows(rings)
    if not shadows.usable:
        return
    pts = np.concatenate((np.array(points, float), nodes.nodes[:30])) - rings.origin
    rng = np.random.default_rng(seed)
    needed = rng.uniform(size=(len(pts), BINS)) < rng.uniform(0.05, 1.0)
    cap = rng.choice([np.inf, 20.0, 60.0], size=(len(pts), BINS))
    got = shadows.radii(pts, needed, cap)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_shadow, "_RADII_BLOCK", 3)
        assert np.array_equal(shadows.radii(pts, needed, cap), got)
    for by_bin in (0.0, np.inf):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(_shadow, "_BY_BIN", by_bin)
            assert np.array_equal(shadows.radii(pts, needed, cap), got)
    want = _reference_radii(shadows, pts, needed, cap)
    event("some bin shadowed" if np.isfinite(want[needed]).any() else "no bin shadowed")
    assert np.array_equal(got[needed], want[needed].astype(np.float32))
    assert np.isinf(got[~needed]).all()


#: Many tiny boxes: grid cells much smaller than the growth of the segments.
TINY_BOXES = st.integers(50, 200).flatmap(
    lambda n: st.tuples(
        arrays(np.float64, (n, 2), elements=st.floats(-100, 100)),
        arrays(np.float64, (n, 2), elements=st.floats(0, 0.5)),
    )
)


@settings(max_examples=80)
@given(
    st.one_of(BOXES, TINY_BOXES),
    arrays(np.float64, (6, 4), elements=st.floats(-150, 150)),
    st.sampled_from([0.0, 1e-9, 2.5, 12.0, 30.0]),
    st.sampled_from([None, 0.0, 1e-3, -0.7]),
)
def test_grid_cells_along_a_segment_find_every_box_it_meets(items, ends, pad, steep):
    """Every item whose closed box meets a segment grown by ``pad`` (a box around each of its points)
    is found among the cells along it (brute force: the box grown by ``pad`` against the segment)."""
    lo, size = items
    grid = BoxGrid(lo, lo + size)
    a, b = ends[:, :2], ends[:, 2:].copy()
    if steep is not None:  # vertical or nearly vertical segments
        b[:3, 0] = a[:3, 0] + steep
    k, r = grid.along(a, b, np.full(len(a), pad))
    found = set(zip(k.tolist(), r.tolist(), strict=True))
    for s in range(len(a)):
        seg = LineString([a[s], b[s]]) if np.any(a[s] != b[s]) else shapely.Point(a[s])
        for t in range(len(lo)):
            box = shapely.box(*(lo[t] - pad), *(lo[t] + size[t] + pad))
            if box.intersects(seg):
                assert (s, t) in found, (s, t)


@settings(max_examples=30, deadline=None)
@given(scenes(max_zones=6), st.sampled_from([1.0, 1e5, 2.0**-400]))
def test_line_and_dense_ring_filters_agree_and_are_sound(scene, scale):
    """Forcing every segment through the cells along it gives a ring filter that is still sound (GEOS),
    blocks the same segments as the dense matrices and keeps no pair twice."""
    start, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    table, nodes = _tables(polys)
    n = len(nodes.nodes)
    i, j = np.triu_indices(n, 1)
    p = np.concatenate((nodes.nodes[i], np.broadcast_to(start * scale, (n, 2))))
    q = np.concatenate((nodes.nodes[j], nodes.nodes))
    p_own = np.concatenate((nodes.owner[i], np.full(n, -1)))
    q_own = np.concatenate((nodes.owner[j], nodes.owner))
    dense_blocked, dense = _near(table, p, q, p_own, q_own)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(BoxGrid, "incidences", lambda self, lo, hi: np.full(len(lo), np.inf))
        mp.setattr(BoxGrid, "along_incidences", lambda self, a, b, pad: np.zeros(len(a)))
        line_blocked = np.zeros(len(p), bool)
        k, r = table.near_rings(p, q, p_own, q_own, line_blocked)
    line = set(zip(k.tolist(), r.tolist(), strict=True))
    assert len(line) == len(k)
    assert np.array_equal(line_blocked, dense_blocked)
    assert line <= dense
    assert_ring_filter_sound(table, p, q, p_own, q_own, line_blocked, line)


def _exact_orientation(a, b, c) -> int:
    ax, ay, bx, by, cx, cy = (Fraction(float(x)) for x in (*a, *b, *c))
    det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return (det > 0) - (det < 0)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e3, 1e3),
            st.floats(-1e3, 1e3),
            st.floats(-1e3, 1e3),
            st.floats(-1e3, 1e3),
            st.floats(-2.0, 3.0),
            st.integers(-3, 3),
            st.sampled_from([1.0, 2.0**-600, 2.0**500, 1e-300]),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_vectorised_orientation_is_exact(triples):
    """:func:`nfz._rings._orient` (the float filter in place, exact fallback) gives the exact (Fraction)
    sign on points on, next to (a few ulps off) and away from the line, at any scale, and 0 where the
    third point is one of the first two."""
    a, b, c = [], [], []
    for ax, ay, bx, by, t, ulps, scale in triples:
        pa, pb = np.array([ax, ay]) * scale, np.array([bx, by]) * scale
        pc = pa + t * (pb - pa)  # on the line up to rounding
        pc = _nudged(pc, np.array([ulps, -ulps]))
        a.append(pa)
        b.append(pb)
        c.append(pc if t != 0.0 else pa)
    # Kettner et al.'s classroom example: a 256 x 256 ulp grid near (0.5, 0.5) against (12, 12) and
    # (24, 24), where the float determinant is often 0 and at (41, 49) and (44, 49) of the wrong sign.
    step = np.spacing(0.5)
    for i, j in ((0, 0), (3, 7), (17, 5), (128, 129), (255, 1), (40, 40), (41, 49), (44, 49)):
        a.append(np.array([0.5 + i * step, 0.5 + j * step]))
        b.append(np.array([12.0, 12.0]))
        c.append(np.array([24.0, 24.0]))
    a, b, c = np.array(a), np.array(b), np.array(c)
    got = _rings._orient(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1])
    assert got.tolist() == [_exact_orientation(*x) for x in zip(a, b, c, strict=True)]


def _line_distance_exceeds(c, sp, d, radius) -> bool:
    """Exactly (Fraction): whether the line through ``sp`` along ``d`` passes farther than ``radius`` from
    ``c`` (all float values taken as they are)."""
    cx, cy, px, py, dx, dy = (Fraction(float(x)) for x in (*c, *sp, *d))
    cross = dx * (cy - py) - dy * (cx - px)
    return cross * cross > Fraction(float(radius)) ** 2 * (dx * dx + dy * dy)


@settings(max_examples=30, deadline=None)
@given(
    scenes(max_zones=6),
    st.sampled_from([1.0, 1e5, 3e-7]),
    st.lists(st.tuples(st.integers(0, 5), st.sampled_from([-1.0, 1.0]), st.floats(0.1, 50)), max_size=8),
)
def test_dense_lateral_filter_drops_only_circles_the_line_misses(scene, scale, tangent):
    """The dense path's lateral filter (one matrix product per block) drops a (segment, ring) pair only
    when the segment's line passes exactly (Fraction) farther than the ring's bounding radius from its
    centre; the pairs it keeps get the pair filters, and the result is sound (GEOS) and blocks the same
    segments as the pair filters applied to every (segment, ring) pair.  Segments along lines tangent to
    a bounding circle (up to the rounding of their ends) are included."""
    start, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    table, nodes = _tables(polys)
    n = len(nodes.nodes)
    i, j = np.triu_indices(n, 1)
    p = [nodes.nodes[i], np.broadcast_to(start * scale, (n, 2))]
    q = [nodes.nodes[j], nodes.nodes]
    for ring, side, length in tangent:  # horizontal lines at the bounding radius above or below a centre
        ring %= table.n_rings
        c, radius = table.ring_centre[ring] + table.origin, table.ring_radius[ring]
        p.append([[c[0] - length * radius, c[1] + side * radius]])
        q.append([[c[0] + length * radius, c[1] + side * radius]])
    p, q = np.concatenate(p), np.concatenate(q)
    p_own = np.concatenate((nodes.owner[i], np.full(len(p) - len(i), -1)))
    q_own = np.concatenate((nodes.owner[j], np.full(len(q) - len(j), -1)))
    kept = []
    pair_filter = Rings._near_pairs

    def spy(self, g, rr, seg, blocked):
        kept.append((g, rr, seg))
        return pair_filter(self, g, rr, seg, blocked)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_rings, "_GRID_COST", 1e300)  # every segment takes the dense path
        mp.setattr(Rings, "_near_pairs", spy)
        blocked, dense = _near(table, p, q, p_own, q_own)
    seg = kept[0][2] if kept else None
    lateral = {(int(a), int(b)) for g, rr, _ in kept for a, b in zip(g, rr, strict=True)}
    for s in range(len(p) if seg is not None else 0):
        if not seg.dl[s] > 0:
            continue
        for t in range(table.n_rings):
            if (s, t) not in lateral:
                assert _line_distance_exceeds(
                    table.ring_centre[t], seg.sp[s], seg.d[s], table.ring_radius[t]
                ), (s, t)
    every = np.zeros(len(p), bool)
    g, rr = np.repeat(np.arange(len(p)), table.n_rings), np.tile(np.arange(table.n_rings), len(p))
    if seg is not None:
        pair_filter(table, g, rr, seg, every)
        assert np.array_equal(blocked, every)
    assert_ring_filter_sound(table, p, q, p_own, q_own, blocked, dense)


@pytest.mark.parametrize(
    ("a", "b", "pad"),
    [
        ((50.3, 0.0), (50.301, 99.0), 3.0),  # nearly vertical, up
        ((50.3, 99.0), (50.299, 0.0), 3.0),  # nearly vertical, down
        ((0.0, 40.2), (99.0, 40.2005), 2.5),  # nearly horizontal
        ((50.3, 10.0), (50.3, 90.0), 3.0),  # vertical
        ((3.0, 97.0), (96.0, 1.0), 1.5),  # diagonal
    ],
)
def test_grid_cells_along_steep_segments_find_every_box_within_the_growth(a, b, pad):
    """On a lattice of point boxes with cells smaller than the growth, every box within the grown
    segment is found (brute force)."""
    xs, ys = np.meshgrid(np.arange(0, 100, 2.0), np.arange(0, 100, 2.0))
    lo = np.column_stack((xs.ravel(), ys.ravel()))
    grid = BoxGrid(lo, lo)
    assert grid.cell < pad
    _, r = grid.along(np.array([a]), np.array([b]), np.array([pad]))
    seg = LineString([a, b])
    want = {t for t in range(len(lo)) if shapely.box(*(lo[t] - pad), *(lo[t] + pad)).intersects(seg)}
    assert want <= set(r.tolist())


# ---------------------------------------------------------------------------------------------------
# Ring chunks: the exact test looks only at the chunks of a ring near a segment


@settings(max_examples=20, deadline=None)
@given(scenes(max_zones=5), st.sampled_from([1.0, 1e5, 2.0**-400]), st.sampled_from([1, 3, 8]))
def test_near_chunks_hold_every_edge_a_segment_meets(scene, scale, size):
    """For every near ring of a segment, each of the ring's edges that meets the closed segment (GEOS)
    lies in a chunk :meth:`Rings.near_chunks` keeps, whatever the chunk size."""
    start, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_rings, "_CHUNK_EDGES", size)
        table, nodes = _tables(polys)
    assert np.all(table.chunk_len <= size) and table.chunk_len.sum() == table.n_zone_edges
    n = len(nodes.nodes)
    i, j = np.triu_indices(n, 1)
    p = np.concatenate((nodes.nodes[i], np.broadcast_to(start * scale, (n, 2))))
    q = np.concatenate((nodes.nodes[j], nodes.nodes))
    own = np.full(len(p), -1)
    k, r = table.near_rings(p, q, own, own, np.zeros(len(p), bool))
    kc, c = table.near_chunks(p, q, k, r)
    kept = set(zip(kc.tolist(), c.tolist(), strict=True))
    v, nxt = table.verts, table.vnext
    for s, ring in zip(k.tolist(), r.tolist(), strict=True):
        seg = LineString([p[s], q[s]])
        for chunk in np.flatnonzero(table.chunk_ring == ring):
            for e in range(table.chunk_off[chunk], table.chunk_off[chunk] + table.chunk_len[chunk]):
                if LineString([v[e], v[nxt[e]]]).intersects(seg):
                    assert (s, chunk) in kept, (s, ring, e)


@settings(max_examples=25, deadline=None)
@given(scenes(max_zones=5), st.sampled_from([1.0, 2.0**-400]))
def test_visibility_does_not_depend_on_the_chunk_size(scene, scale):
    """Rings.visible gives the same answers with chunks of 1, 3 and 8 edges and with whole rings, for
    node pairs (simple ends) and for segments from a point on no node (touching contacts)."""
    start, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    answers = []
    for size in (1, 3, 8, 10**6):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(_rings, "_CHUNK_EDGES", size)
            table, nodes = _tables(polys)
        n = len(nodes.nodes)
        i, j = np.triu_indices(n, 1)
        p = np.concatenate((nodes.nodes[i], np.broadcast_to(start * scale, (n, 2)), nodes.nodes[i]))
        q = np.concatenate((nodes.nodes[j], nodes.nodes, nodes.nodes[j]))
        p_own = np.concatenate((nodes.owner[i], np.full(n, -2), np.full(len(i), -1)))
        q_own = np.concatenate((nodes.owner[j], nodes.owner, np.full(len(i), -1)))
        answers.append(table.visible(p, q, p_own, q_own))
    for got in answers[1:]:
        assert np.array_equal(got, answers[0])


# ---------------------------------------------------------------------------------------------------
# The boundary: only segments touching it go to the scalar test


@settings(max_examples=30, deadline=None)
@given(
    small_scenes(max_zones=2, max_vertices=6, span=10),
    star_polygons(center=(0, 0), radius=14, min_vertices=3, max_vertices=9),
    st.lists(st.tuples(st.integers(-16, 16), st.integers(-16, 16)), max_size=5),
    st.sampled_from([1.0, 2.0**-400, 1e6]),
)
def test_segments_meet_the_boundary_exterior_as_the_scalar_test(scene, corridor, extra, scale):
    """Segments among a map's nodes (with their rings, as the preparation asks), its free points and
    any grid points (not known to be nodes): each is visible exactly when it meets no zone interior and
    does not leave the boundary, by the scalar tests; segments clear of the boundary's edges need no
    scalar test."""
    _, _, polys = scene
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    boundary = nfz.Zone(Polygon(np.asarray(corridor.exterior.coords) * scale))
    table = Rings(nfz.as_zones(polys), boundary)
    nodes = Nodes(table)
    grid = np.unique(np.array(extra, float).reshape(-1, 2) * scale, axis=0)
    corners = np.unique(boundary.vertices, axis=0)
    corners = corners[~(corners[:, None] == nodes.nodes[None]).all(axis=2).any(axis=1)]
    grid = grid[~(grid[:, None] == np.concatenate((nodes.nodes, corners))[None]).all(axis=2).any(axis=1)]
    pts = np.concatenate((nodes.nodes, grid, corners))
    own = np.concatenate((nodes.owner, np.where(table.free_points(grid), -2, -1), np.full(len(corners), -1)))
    i, j = np.triu_indices(len(pts), 1)
    p, q = pts[i], pts[j]
    n = len(nodes.nodes)
    # An end's ring is given only where the segment is tangent there (as the preparation checks first).
    own_i, own_j = own[i].copy(), own[j].copy()
    at_i, at_j = np.flatnonzero(i < n), np.flatnonzero(j < n)
    own_i[at_i[~nodes.tangent_at(q[at_i], i[at_i])]] = -1
    own_j[at_j[~nodes.tangent_at(p[at_j], j[at_j])]] = -1
    got = table.visible(p, q, own_i, own_j)
    want = [
        not (any(table.index.enters(a, b, z) for z in range(len(polys))) or leaves_boundary(a, b, boundary))
        for a, b in zip(p, q, strict=True)
    ]
    assert got.tolist() == want
    if scale == 1.0:  # GEOS: only the segments touching the boundary or outside it needed the scalar test
        lines = shapely.linestrings(np.stack((p, q), axis=1))
        corridor = shapely.Polygon(boundary.rings[0])
        needs = shapely.intersects(lines, corridor.exterior) | ~shapely.covered_by(lines, corridor)
        assert table.scalar_checks <= int(np.count_nonzero(needs))


@pytest.mark.parametrize("flag", [-2, -1])
def test_segment_through_a_notch_of_the_boundary_is_blocked(flag):
    """A segment between free points that passes through two corners of a notch of the boundary, and
    between them outside it, touches the boundary without crossing an edge: it is blocked, and the
    route bends round the notch."""
    corridor = [(0, 0), (10, 0), (10, 10), (7, 10), (7, 4), (5, 3), (3, 4), (3, 10), (0, 10)]
    boundary = nfz.Zone(corridor)
    zone = [(8, 1), (9, 1), (9, 2)]
    table = Rings(nfz.as_zones([zone]), boundary)
    p, q = np.array([[1.0, 4.0], [1.0, 4.0]]), np.array([[9.0, 4.0], [2.0, 5.0]])
    assert table.visible(p, q, np.full(2, flag), np.full(2, flag)).tolist() == [False, True]
    route = nfz.VisibilityGraph([zone], boundary=boundary).shortest_path((1, 4), (9, 4))
    assert route.length == pytest.approx(2 * 17**0.5, rel=1e-12)
    assert oracle_route_ok(route.waypoints, [Polygon(zone)], boundary=Polygon(corridor))


# ---------------------------------------------------------------------------------------------------
# Point location by slabs


@settings(max_examples=40, deadline=None)
@given(
    st.lists(star_polygons(min_vertices=3, max_vertices=70), min_size=1, max_size=3),
    st.lists(st.tuples(st.integers(-75, 75), st.integers(-75, 75)), max_size=30),
    st.lists(st.tuples(st.integers(0, 300), st.integers(-2, 2), st.integers(-2, 2)), max_size=8),
    st.sampled_from([1.0, 2.0**-400, 1e6]),
    st.sampled_from([1, 4]),
)
def test_slabs_locate_points_as_every_edge_does(polys, extra, nudges, scale, per_slab):
    """Locating points (ring vertices, points on edges and grid points on horizontal edges' heights,
    vertices nudged by an ulp or two) against rings of up to 70 vertices through the slabs gives the
    plain answer over every edge and that of the scalar :func:`nfz.point_in_rings`."""
    polys = [Polygon(np.asarray(p.exterior.coords) * scale) for p in polys]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_rings, "_SLAB_EDGES", per_slab)
        mp.setattr(_rings, "_SLAB_MIN", 2)
        table = Rings(nfz.as_zones(polys), None)
        table.slabs  # noqa: B018 (built with the patched sizes)
    verts = table.verts
    mid = 0.5 * (verts + verts[table.vnext])
    grid = np.array(extra, float).reshape(-1, 2) * scale
    nudged = np.array([_nudged(verts[i % len(verts)], np.array(s)) for i, *s in nudges]).reshape(-1, 2)
    pts = np.concatenate((verts, mid, grid, nudged))
    pi, ri = np.meshgrid(np.arange(len(pts)), np.arange(table.n_rings), indexing="ij")
    pi, ri = pi.ravel(), ri.ravel()
    got = table.locate(pi, ri, points=pts)
    assert np.array_equal(got, table.locate(pi, ri, points=pts, verts=table.verts))
    want = [nfz.point_in_rings(pts[a], [table.zone_rings[b]]) for a, b in zip(pi, ri, strict=True)]
    assert got.tolist() == want
    event(f"slabs used: {bool(table.slabs.count.any())}")


# ---------------------------------------------------------------------------------------------------
# Queries: a first pass within the ellipse of routes up to _FIRST_LIMIT times the straight distance


def _full_search(vg, a, b):
    """The route without the first pass (its limit 0 admits no candidate node)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(visibility, "_FIRST_LIMIT", 0.0)
        return vg.shortest_path(a, b)


@settings(max_examples=25, deadline=None)
@given(
    scenes(min_zones=2, max_zones=6),
    st.lists(st.tuples(st.integers(-80, 80), st.integers(-80, 80)), max_size=5),
    st.sampled_from([1.0, 1.0001, 1.5]),
    st.booleans(),
    st.booleans(),
)
def test_first_pass_finds_the_full_search_route(scene, points, first_limit, all_pairs, pruned):
    """Routes found by the first pass (however tight its ellipse) or after it have the full search's
    length and the oracle's, with pruning and all-pairs tables or without."""
    start, goal, polys = scene
    union = shapely.union_all(polys)
    free = [np.array(p, float) for p in points if not union.intersects(shapely.Point(p))]
    vg = _pruned(polys, all_pairs=all_pairs) if pruned else nfz.VisibilityGraph(polys, all_pairs=all_pairs)
    for a, b in zip([start, *free], [goal, *free[::-1]], strict=True):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(visibility, "_FIRST_LIMIT", first_limit)
            try:
                route = vg.shortest_path(a, b)
            except NoPathError:
                with pytest.raises(NoPathError):
                    _full_search(vg, a, b)
                continue
        full = _full_search(vg, a, b)
        assert route.length == pytest.approx(full.length, rel=1e-12)
        assert oracle_route_ok(route.waypoints, polys)
        if len(free) <= 2:
            want = oracle_shortest_length(a, b, polys)
            assert route.length == pytest.approx(want, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("all_pairs", [False, True])
def test_route_far_longer_than_the_straight_line_is_found_after_the_first_pass(all_pairs):
    """From the inside of a cup to just below its bottom, the route climbs out of the cup: far longer
    than ``_FIRST_LIMIT`` times the straight distance, so the first pass finds nothing and the full
    search the oracle's route."""
    cup = [(0, 0), (10, 0), (10, 20), (9, 20), (9, 1), (1, 1), (1, 20), (0, 20)]
    start, goal = (5.0, 2.0), (5.0, -1.0)
    vg = nfz.VisibilityGraph([cup], all_pairs=all_pairs)
    route = vg.shortest_path(start, goal)
    assert route.length > 5 * visibility._FIRST_LIMIT * 3.0  # straight: 3
    assert route.length == pytest.approx(oracle_shortest_length(start, goal, [Polygon(cup)]), rel=1e-12)
    assert oracle_route_ok(route.waypoints, [Polygon(cup)])


@pytest.mark.parametrize("all_pairs", [False, True])
def test_search_refuses_a_route_beyond_its_limit(all_pairs):
    """The graph search with a limit returns the optimum when it is within the limit, and nothing when
    it is longer, even where a node it ends on is within the limit."""
    cup = [(0, 0), (10, 0), (10, 20), (9, 20), (9, 1), (1, 1), (1, 20), (0, 20)]
    start, goal = np.array([5.0, 2.0]), np.array([5.0, -1.0])
    vg = nfz.VisibilityGraph([cup], all_pairs=all_pairs)
    length = vg.shortest_path(start, goal).length

    def at(*points):
        return np.array([int(np.flatnonzero((vg.nodes == p).all(axis=1))[0]) for p in points])

    s_idx, g_idx = at((1, 20), (9, 20)), at((0, 0), (10, 0))
    s_dist, g_dist = (np.hypot(*(vg.nodes[i] - e).T) for i, e in ((s_idx, start), (g_idx, goal)))
    assert length - g_dist.max() < 0.99 * length  # the route's last node is within the tighter limit
    assert vg._search(s_idx, g_idx, s_dist, g_dist, 0.99 * length) is None
    chain = vg._search(s_idx, g_idx, s_dist, g_dist, length)
    waypoints = np.concatenate((start[None], vg.nodes[chain], goal[None]))
    assert np.hypot(*np.diff(waypoints, axis=0).T).sum() == pytest.approx(length, rel=1e-12)


@pytest.mark.parametrize("all_pairs", [False, True])
@pytest.mark.parametrize("pruned", [False, True])
def test_endpoints_seeing_nodes_of_separate_parts_have_no_path(all_pairs, pruned):
    """Start and goal in two disjoint parts of the boundary, each seeing the nodes of a zone in its
    part: neither pass finds a route, and the query says there is no path."""
    boundary = shapely.MultiPolygon([shapely.box(0, 0, 10, 10), shapely.box(20, 0, 30, 10)])
    zones = [shapely.box(4, 4, 6, 6), shapely.box(24, 4, 26, 6)]
    options = {"boundary": boundary, "all_pairs": all_pairs}
    vg = _pruned(zones, **options) if pruned else nfz.VisibilityGraph(zones, **options)
    with pytest.raises(NoPathError):
        vg.shortest_path((2.0, 5.0), (28.0, 5.0))
    assert vg.shortest_path((2.0, 5.0), (8.0, 5.0)).length == pytest.approx(2 + 2 * 5**0.5, rel=1e-12)
