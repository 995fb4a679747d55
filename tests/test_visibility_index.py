"""The scalable preparation of nfz.VisibilityGraph: its spatial index and pruning against brute force."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shapely.geometry import LineString, Polygon

import nfz
from nfz import _rings
from nfz._grid import BoxGrid
from nfz._rings import Rings
from nfz._tangency import Nodes

from .strategies import scenes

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
    rings = [Polygon(x) for x in table.zone_rings]
    for s in range(len(p)):
        seg = LineString([p[s], q[s]])
        if grid_blocked[s]:
            assert any(seg.relate_pattern(z, "T********") for z in rings), s
            continue
        for t, z in enumerate(rings):
            own = (p_own[s] == t or q_own[s] == t) and table.ring_convex[t]
            if (s, t) not in grid and not own:
                assert not seg.relate_pattern(z, "T********"), (s, t)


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
