"""nfz.ZoneSet: vectorised queries against scalar exact predicates and GEOS brute force."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

import nfz
from nfz import InvalidZoneError, ZoneSet, point_in_rings, segment_sides

from .strategies import star_polygons

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
coords = st.tuples(st.floats(-80, 80, allow_nan=False), st.floats(-80, 80, allow_nan=False))
zone_lists = st.lists(star_polygons(), min_size=1, max_size=4)


def probe_points(polys, extra) -> np.ndarray:
    """Random points, every vertex and every edge midpoint (exact on the integer grid), and points a
    hair beside the midpoints."""
    out = [np.array(extra, dtype=float).reshape(-1, 2)]
    for p in polys:
        v = np.asarray(p.exterior.coords)[:-1]
        mid = (v + np.roll(v, -1, axis=0)) / 2
        out += [v, mid, mid + 1e-9, mid - 1e-9]
    return np.concatenate(out)


@settings(max_examples=25, deadline=None)
@given(zone_lists, st.lists(coords, max_size=30))
def test_containing_matches_point_in_rings(polys, extra):
    """Exact containment of many points equals the scalar exact point_in_rings, vertices and edges
    included (they are outside: zones are open)."""
    zs = ZoneSet(polys)
    pts = probe_points(polys, extra)
    got = set(map(tuple, zs.containing(pts).T.tolist()))
    zones = nfz.as_zones(polys)
    want = {
        (k, z)
        for k, x in enumerate(pts)
        for z, zone in enumerate(zones)
        if point_in_rings(x, list(zone.rings)) > 0
    }
    assert got == want


@settings(max_examples=25, deadline=None)
@given(zone_lists, st.lists(st.tuples(coords, coords), max_size=20), st.data())
def test_crossed_matches_segment_sides_and_geos(polys, extra, data):
    """The (segment, zone) pairs are those whose segment meets the zone's open interior, by the scalar
    exact segment_sides on every zone (no bounding-box shortcut) and by GEOS relate on grid segments."""
    zs = ZoneSet(polys)
    verts = np.concatenate([np.asarray(p.exterior.coords)[:-1] for p in polys])
    # segments between vertices (along edges, through vertices, diagonals) and random ones
    i = data.draw(st.lists(st.integers(0, len(verts) - 1), min_size=1, max_size=20))
    j = data.draw(st.lists(st.integers(0, len(verts) - 1), min_size=len(i), max_size=len(i)))
    p = np.concatenate([verts[i], np.array([a for a, _ in extra], float).reshape(-1, 2)])
    q = np.concatenate([verts[j], np.array([b for _, b in extra], float).reshape(-1, 2)])
    got = zs.crossed(p, q)
    assert np.array_equal(got, got[:, np.lexsort((got[1], got[0]))])  # sorted
    got_set = set(map(tuple, got.T.tolist()))
    zones = nfz.as_zones(polys)
    want = {
        (k, z)
        for k in range(len(p))
        for z, zone in enumerate(zones)
        if segment_sides(p[k], q[k], list(zone.rings))[0]
    }
    assert got_set == want
    for k in range(len(i)):  # grid segments: GEOS decides exactly too
        geom = LineString([p[k], q[k]]) if not np.array_equal(p[k], q[k]) else Point(p[k])
        for z, poly in enumerate(polys):
            assert ((k, z) in got_set) == geom.relate_pattern(poly, "T********"), (k, z)
    for k, z in got_set:
        assert zs.enters(p[k], q[k], z)


@settings(max_examples=25, deadline=None)
@given(zone_lists, st.lists(coords, min_size=1, max_size=30), st.floats(1.0, 40.0))
@example([Polygon([(0, 0), (10, 0), (10, 10), (5, 1), (0, 10)])], [(5.3, 0.8)], 5.0)  # narrow reflex wedge
def test_nearest_boundary_matches_shapely(polys, extra, within):
    """Every (point, zone) pair closer than `within` is found with GEOS's distance, its foot on the
    boundary, `inside` as GEOS says, and `outward` leading out of the zone (or along its boundary)."""
    zs = ZoneSet(polys, piece=within / 3)
    pts = probe_points(polys, extra)
    found = zs.nearest_boundary(pts, within=within)
    shells = np.array([p.exterior for p in polys])
    # GEOS distances from every point to every zone's boundary, (n, z)
    gap = shapely.distance(shapely.points(pts)[:, None], shells[None, :])
    hit = np.zeros(gap.shape, bool)
    hit[found.point, found.zone] = True
    assert hit.sum() == len(found.point)  # one row per pair
    assert hit[gap < within - 1e-9].all() and not hit[gap > within + 1e-9].any()
    assert found.distance == pytest.approx(gap[found.point, found.zone], abs=1e-9)
    assert (shapely.distance(shapely.points(found.foot), shells[found.zone]) < 1e-9).all()
    held = shapely.contains_xy(np.array(polys)[found.zone], pts[found.point, 0], pts[found.point, 1])
    assert np.array_equal(found.inside, held)
    assert np.hypot(*found.outward.T) == pytest.approx(1.0)
    # outward leads out of the zone at the foot (or along its boundary) ...
    away = found.distance > 1e-9
    step = shapely.points(found.foot[away] + 1e-6 * found.outward[away])
    zone_of = np.array(polys)[found.zone[away]]
    assert (
        ~shapely.contains(zone_of, step) | (shapely.distance(shapely.boundary(zone_of), step) < 1e-9)
    ).all()
    # ... and a step along it makes a point inside less deep
    deep = found.inside & (found.distance > 1e-6)
    moved = shapely.points(pts[found.point[deep]] + 1e-3 * found.distance[deep, None] * found.outward[deep])
    assert (shapely.distance(moved, shells[found.zone[deep]]) < found.distance[deep]).all()


@settings(max_examples=30, deadline=None)
@given(st.lists(star_polygons(), min_size=1, max_size=3), st.lists(coords, min_size=1, max_size=30))
def test_nearest_exit_and_distance_to_boundary_match_shapely(polys, extra):
    """Every point inside a zone, however deep, is found with its nearest boundary point (disjoint zones),
    and the distance to a given zone's boundary is GEOS's."""
    kept = []
    for p in polys:  # nearest_exit's guarantee is for disjoint zones
        if not any(p.intersects(k) for k in kept):
            kept.append(p)
    zs = ZoneSet(kept)
    pts = probe_points(kept, extra)
    found = zs.nearest_exit(pts)
    inside = [k for k, x in enumerate(pts) if any(p.contains(Point(x)) for p in kept)]
    assert found.point.tolist() == inside and found.inside.all()
    for a, z, foot, dist in zip(found.point, found.zone, found.foot, found.distance, strict=True):
        assert kept[z].contains(Point(pts[a]))
        assert dist == pytest.approx(kept[z].exterior.distance(Point(pts[a])), abs=1e-9)
        assert kept[z].exterior.distance(Point(foot)) < 1e-9
    zone = np.arange(len(pts)) % len(kept)
    want = [kept[z].exterior.distance(Point(x)) for z, x in zip(zone, pts, strict=True)]
    assert zs.distance_to_boundary(pts, zone) == pytest.approx(want, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(zone_lists, st.lists(coords, max_size=30))
def test_in_bounds_is_the_envelope_query(polys, extra):
    """The bounding-box candidates are those of a shapely STR-tree over the zones' envelopes."""
    zs = ZoneSet(polys)
    pts = probe_points(polys, extra)
    tree = shapely.STRtree([p.envelope for p in polys])
    want = tree.query(shapely.points(pts), predicate="intersects")
    assert np.array_equal(zs.in_bounds(pts), want[:, np.lexsort((want[1], want[0]))])


def test_from_rings_orients_and_groups_rings():
    clockwise = [*SQUARE[::-1], SQUARE[-1]]  # clockwise, closed
    zs = ZoneSet.from_rings([clockwise, [(20, 0), (30, 0), (25, 5)]], zone=[0, 0])
    assert zs.n_zones == 1 and len(zs.rings) == 2 and zs.rings[0].tolist() == [list(v) for v in SQUARE]
    assert zs.bounds.tolist() == [[0.0, 0.0, 30.0, 10.0]]
    assert zs.containing([[5, 5], [25, 2], [15, 2]]).tolist() == [[0, 1], [0, 0]]
    assert repr(zs) == "ZoneSet(1 zones, 7 edges)"


def test_empty_zone_set_answers_nothing():
    zs = ZoneSet([])
    assert zs.containing([[0.0, 0.0]]).shape == (2, 0)
    assert zs.crossed([0.0, 0.0], [1.0, 1.0]).shape == (2, 0)
    assert len(zs.nearest_boundary([[0.0, 0.0]], within=1.0).point) == 0
    assert len(zs.nearest_exit([[0.0, 0.0]]).point) == 0


def test_bad_arguments_raise_naming_them():
    zs = ZoneSet([SQUARE])
    with pytest.raises(ValueError, match=r"`points` must be finite, but found \[nan, 1.0\] at row 0"):
        zs.containing([[np.nan, 1.0]])
    with pytest.raises(
        ValueError, match=r"`points` must be an \(n, dim >= 2\) array, but found shape \(3,\)"
    ):
        zs.nearest_boundary([1.0, 2.0, 3.0], within=1.0)
    with pytest.raises(ValueError, match=r"`within` must be a positive real, but found -1\.0"):
        zs.nearest_boundary([[1.0, 1.0]], within=-1.0)
    with pytest.raises(ValueError, match="`within`"):
        zs.nearest_boundary([[1.0, 1.0]], within="1")
    with pytest.raises(ValueError, match="`p` and `q` must hold as many points"):
        zs.crossed([[0.0, 0.0], [1.0, 1.0]], [[2.0, 2.0]])
    with pytest.raises(ValueError, match=r"`zone` must hold indices in \[0, 1\), but found 3"):
        zs.distance_to_boundary([[1.0, 1.0]], [3])
    with pytest.raises(ValueError, match="`piece`"):
        ZoneSet([SQUARE], piece=0.0)
    with pytest.raises(InvalidZoneError, match=r"`rings\[1\]` must have at least 3 distinct vertices"):
        ZoneSet.from_rings([SQUARE, [(0, 0), (1, 1), (0, 0)]])
    with pytest.raises(InvalidZoneError, match="zones"):
        ZoneSet([[(0, 0), (1, 1)]])


def test_nearest_exit_finds_points_beside_another_edge():
    """Regression: a point a hair inside, whose nearest edge piece belongs to another edge that says
    'outside', was dropped by a float pre-filter before the exact test; containment now picks them."""
    poly = Polygon([(5, 0), (7, 0), (3, 4), (-3, -4), (16, -1)])
    found = ZoneSet([poly]).nearest_exit([[6 + 1e-9, 1e-9], [2.0, 0.5]])
    assert found.point.tolist() == [0, 1] and all(
        poly.contains(Point(x)) for x in [(6 + 1e-9, 1e-9), (2.0, 0.5)]
    )
    assert found.distance[0] == pytest.approx(1e-9, abs=1e-12)
