"""__geo_interface__ on Zone, and GeoDataFrames accepted wherever zones are (nfz.as_zones, plan,
VisibilityGraph, plan_lonlat, check_lonlat_route), attributes kept, reprojected for lon/lat planning."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
import shapely.geometry

from nfz import (
    InvalidZoneError,
    UnsafeRouteError,
    VisibilityGraph,
    Zone,
    as_zones,
    check_lonlat_route,
    plan,
    plan_lonlat,
)
from nfz.io import read_zones

PLANAR = [
    Zone(shapely.box(2, -3, 4, 3), name="a", properties={"kind": "R", "upper_m": 120.0}),
    Zone([(6, -1), (9, -4), (10, 2), (8, 1), (7, 5)], name="b", properties={"kind": "P", "upper_m": 60.0}),
]
BOX = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box", properties={"n": 1})


def test_zone_geo_interface_is_read_by_shapely():
    for z in PLANAR:
        assert shapely.geometry.shape(z).equals(z.geometry)
        feature = z.__geo_interface__
        assert feature["type"] == "Feature" and feature["properties"]["name"] == z.name
        assert feature["properties"]["kind"] == z.properties["kind"]


def test_zone_geo_interface_is_json_safe_for_real_zones(shared_data):
    zf = read_zones(shared_data / "ch_interuss_geo_awareness_synthetic.ed269.json", invalid="repair")
    for z in zf:
        json.dumps(z.__geo_interface__, allow_nan=False)  # schedules and infinite limits included
        assert shapely.geometry.shape(z).equals(z.geometry)


@pytest.fixture
def gpd():
    return pytest.importorskip("geopandas", reason="the optional `gis` extra is not installed")


def test_geodataframe_round_trip_keeps_geometry_and_attributes(gpd):
    frame = gpd.GeoDataFrame.from_features(PLANAR)
    zones = as_zones(frame)
    assert [z.name for z in zones] == ["a", "b"]
    for got, want in zip(zones, PLANAR, strict=True):
        assert shapely.equals_exact(got.geometry, want.geometry, tolerance=0.0)
        assert got.properties["kind"] == want.properties["kind"]
        assert got.properties["upper_m"] == want.properties["upper_m"]
        assert type(got.properties["upper_m"]) is float  # numpy scalars become Python numbers


def test_unnamed_rows_missing_values_and_missing_geometry(gpd):
    frame = gpd.GeoDataFrame({"h": [1.0, math.nan]}, geometry=[PLANAR[0].geometry, PLANAR[1].geometry])
    zones = as_zones(frame)
    assert [z.name for z in zones] == ["zones[0]", "zones[1]"]
    assert zones[1].properties["h"] is None
    frame = gpd.GeoDataFrame({"name": ["a", "gone"]}, geometry=[PLANAR[0].geometry, None])
    with pytest.raises(InvalidZoneError, match=r"zone 'gone' \(feature 1 of `zones`\) has no geometry"):
        as_zones(frame)
    assert len(as_zones(gpd.GeoSeries([PLANAR[0].geometry]))) == 1


def test_plan_and_visibility_graph_take_a_geodataframe(gpd):
    frame = gpd.GeoDataFrame.from_features(PLANAR)
    start, goal = (0.0, 0.5), (12.0, -0.5)
    want = plan(start, goal, PLANAR, planner="visibility", margin=0.2)
    got = plan(start, goal, frame, planner="visibility", margin=0.2)
    assert np.array_equal(got.waypoints, want.waypoints)
    graph = VisibilityGraph(frame, margin=0.2)
    assert np.array_equal(graph.shortest_path(start, goal).waypoints, want.waypoints)


def test_plan_lonlat_reprojects_a_projected_frame(gpd):
    start, goal = (6.59, 46.51), (6.63, 46.51)
    want = plan_lonlat(start, goal, [BOX], margin=100)
    lv95 = gpd.GeoDataFrame.from_features([BOX], crs=4326).to_crs(2056)
    got = plan_lonlat(start, goal, lv95, margin=100)
    assert got.zones[0].name == "box" and got.zones[0].properties["n"] == 1
    assert np.allclose(got.waypoints, want.waypoints, rtol=0, atol=1e-7)  # PROJ's LV95 round trip: ~1 mm
    assert abs(got.length - want.length) < 0.05
    with pytest.raises(UnsafeRouteError, match="enters zone 'zones\\[0\\]'"):
        check_lonlat_route([(6.59, 46.51), (6.63, 46.51)], lv95)
