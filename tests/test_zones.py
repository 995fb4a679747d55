"""Zones: validation, repair, holes, and the margin's outer approximation."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import MultiPolygon, Polygon

from nfz import InvalidZoneError, NFZError, Zone, as_zones, inflate, plan, validate_route

from .strategies import star_polygons


def test_from_array_and_polygon_agree():
    coords = [(0, 0), (4, 0), (4, 3), (0, 3)]
    a, b = Zone(coords, name="a"), Zone(Polygon(coords), name="b")
    assert a.area == b.area == 12.0
    assert np.array_equal(a.hull, b.hull)
    assert a.is_convex


def test_rings_are_counter_clockwise():
    z = Zone([(0, 0), (0, 3), (4, 3), (4, 0)])  # given clockwise
    (ring,) = z.rings
    assert Polygon(ring).exterior.is_ccw


@pytest.mark.parametrize(
    ("geometry", "match"),
    [
        ([(0, 0), (2, 2), (2, 0), (0, 2)], "Self-intersection"),
        ([(0, 0), (1, 1), (2, 2)], "zero area|invalid"),
        ([(0, 0), (1, 0)], "at least 3 distinct"),
        ([(0, 0), (1, np.nan), (1, 1)], "non-finite"),
        (
            [(0, 0, 0, 0), (1, 0, 0, 0), (1, 1, 0, 0)],
            r"shape \(n, 2\), or \(n, 3\) with altitudes, but found shape \(3, 4\)",
        ),
        ([[(0, 0), (1, 0), (1, 1)]], r"found shape \(1, 3, 2\)"),
        (Polygon(), "empty"),
        (shapely.Point(0, 0), "polygonal"),
        ("not a zone", "must be"),
    ],
)
def test_invalid_raises(geometry, match):
    with pytest.raises(InvalidZoneError, match=match) as info:
        Zone(geometry, name="bad")
    assert "'bad'" in str(info.value) or "bad" in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, NFZError)


def test_repair_is_explicit():
    bowtie = [(0, 0), (2, 2), (2, 0), (0, 2)]
    z = Zone(bowtie, name="bow", repair=True)
    assert z.geometry.is_valid and z.area == pytest.approx(2.0)
    assert len(z.rings) == 2


def test_holes_do_not_make_a_zone_passable():
    donut = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(3, 3), (7, 3), (7, 7), (3, 7)]])
    z = Zone(donut)
    assert z.area == 100.0
    assert z.geometry.contains(shapely.Point(5, 5))


def test_multipolygon_zone():
    mp = MultiPolygon([Polygon([(0, 0), (1, 0), (1, 1)]), Polygon([(5, 5), (6, 5), (6, 6)])])
    z = Zone(mp)
    assert len(z.rings) == 2 and len(z.hull) == 4 and not z.is_convex


def test_as_zones_names_unnamed_by_position():
    zs = as_zones([[(0, 0), (1, 0), (1, 1)], Zone([(5, 5), (6, 5), (6, 6)], name="x")])
    assert [z.name for z in zs] == ["zones[0]", "x"]
    with pytest.raises(InvalidZoneError, match=r"zones\[1\]"):
        as_zones([[(0, 0), (1, 0), (1, 1)], [(0, 0), (1, 1), (2, 2)]])
    with pytest.raises(TypeError, match="zones"):
        as_zones(3)


@pytest.mark.parametrize("margin", [-1.0, float("nan"), float("inf"), "wide"])
def test_bad_margin_raises(margin):
    with pytest.raises(ValueError, match="margin"):
        inflate(Zone([(0, 0), (1, 0), (1, 1)]), margin)


@given(
    star_polygons(),
    st.floats(0.01, 30),
    st.sampled_from([1, 2, 4, 8, 16]),
)
def test_inflate_is_an_outer_approximation(poly, margin, quad_segs):
    """Every point on or outside the inflated zone keeps at least ``margin`` from the original."""
    z = Zone(poly)
    big = inflate(z, margin, quad_segs=quad_segs)
    assert big.geometry.contains(z.geometry)
    # The closest a route touching the inflated boundary can come: the ring's distance to the zone.
    for ring in big.rings:
        assert shapely.distance(shapely.LinearRing(ring), z.geometry) >= margin
    # A plain buffer's chords cut inside the offset curve: the guarantee is not vacuous.
    plain = shapely.buffer(z.geometry, margin, quad_segs=quad_segs)
    assert shapely.distance(plain.exterior, z.geometry) <= margin * (1 + 1e-12)


def test_inflate_zero_is_identity():
    z = Zone([(0, 0), (1, 0), (1, 1)])
    assert inflate(z, 0.0) is z


# ---------------------------------------------------------------------------------------------------
# A third coordinate (altitude) is dropped where zones enter, never paired up (issue 11, item 1)


def _with_altitudes(coords, rng):
    """(n, 2) vertices with an altitude column varying over 0-100 (as a GeoJSON [lon, lat, alt] ring)."""
    coords = np.asarray(coords, dtype=np.float64)
    return np.column_stack([coords, rng.uniform(0.0, 100.0, len(coords))])


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7])
def test_altitude_is_dropped_from_arrays_and_polygon_z(n):
    """Arrays (n, 3), Polygon Z and MultiPolygon Z give the zone of their first two columns, for odd and
    even vertex counts alike (a reshape into pairs would fail or, worse, succeed)."""
    rng = np.random.default_rng(n)
    t = np.arange(n) * (2 * np.pi / n)
    flat = np.column_stack([3 + 2 * np.cos(t), 1 + np.sin(t)])
    xyz = _with_altitudes(flat, rng)
    far = _with_altitudes(flat + 10.0, rng)
    cases = [
        (xyz, Zone(flat)),
        (xyz.tolist(), Zone(flat)),
        (Polygon(xyz), Zone(flat)),
        (
            MultiPolygon([Polygon(xyz), Polygon(far)]),
            Zone(MultiPolygon([Polygon(flat), Polygon(far[:, :2])])),
        ),
    ]
    for given_as, expected in cases:
        z = Zone(given_as, name="z")
        assert not z.geometry.has_z and shapely.equals(z.geometry, expected.geometry)
        assert len(z.rings) == len(expected.rings)
        assert all(np.array_equal(a, b) for a, b in zip(z.rings, expected.rings, strict=True))
        assert np.array_equal(z.hull, expected.hull)
    assert [z.name for z in as_zones([Polygon(xyz), xyz])] == ["zones[0]", "zones[1]"]


@given(star_polygons(), st.lists(st.floats(-1e4, 1e4), min_size=20, max_size=20))
def test_altitude_never_changes_the_planar_zone(poly, altitudes):
    ring = np.asarray(poly.exterior.coords)[:-1]
    xyz = np.column_stack([ring, np.resize(np.asarray(altitudes), len(ring))])
    assert shapely.equals(Zone(xyz).geometry, Zone(ring).geometry)
    assert np.array_equal(Zone(Polygon(xyz)).hull, Zone(ring).hull)


def test_polygon_z_plans_validates_and_inflates_like_its_planar_zone():
    """`nfz.plan` and `validate_route` with a Polygon Z raised numpy broadcast errors."""
    flat = [(0, 0), (4, 0), (4, 3), (0, 3)]
    xyz = Polygon([(x, y, 50.0 * i) for i, (x, y) in enumerate(flat)])
    both = MultiPolygon([xyz, Polygon([(6, 0, 1), (8, 0, 1), (8, 3, 1)])])
    start, goal = (-1.0, 1.0), (5.0, 1.0)
    route = plan(start, goal, [xyz], margin=0.5)
    assert np.array_equal(route.waypoints, plan(start, goal, [Polygon(flat)], margin=0.5).waypoints)
    assert validate_route(route, [xyz], margin=0.5) == []
    kinds = [v.kind for v in validate_route([start, goal], [xyz])]
    assert kinds == [v.kind for v in validate_route([start, goal], [Polygon(flat)])] == ["interior"]
    assert [v.kind for v in validate_route([(7.0, -1.0), (7.0, 4.0)], [both])] == ["interior"]
    grown = inflate(Zone(xyz), 1.0)
    assert not grown.geometry.has_z
    assert shapely.equals(grown.geometry, inflate(Zone(flat), 1.0).geometry)
