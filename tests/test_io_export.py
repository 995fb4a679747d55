"""Routes out (nfz.io.export): GeoJSON, GPX and KML read back by independent parsers (ElementTree, and
GDAL through pyogrio when installed), turn points and densified line, altitude as Z, precision."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely.geometry

from nfz import Zone, check_lonlat_route, plan_lonlat
from nfz.io import export_format, route_to_geojson, route_to_gpx, route_to_kml, write_route

BOX = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
GPX = "{http://www.topografix.com/GPX/1/1}"
KML = "{http://www.opengis.net/kml/2.2}"


@pytest.fixture(scope="module")
def route():
    return plan_lonlat((6.59, 46.51), (6.63, 46.512), [BOX], margin=100, densify=200.0)


def test_turns_are_the_planners_turns_with_exact_endpoints(route):
    turns = route.turns
    assert len(turns) == len(route.metric.waypoints) >= 3  # it goes round the box
    assert np.array_equal(turns[0], route.waypoints[0]) and np.array_equal(turns[-1], route.waypoints[-1])
    # every turn is a point of the densified line (up to the rounding of one more inverse projection)
    gap = np.min(np.hypot(*(route.waypoints[None, :, :] - turns[:, None, :]).transpose(2, 0, 1)), axis=1)
    assert np.all(gap < 1e-9)
    assert len(route.waypoints) > len(turns)
    check_lonlat_route(turns, [BOX])  # here the turns alone, flown as geodesic legs, stay out too


def test_geo_interface_is_read_by_shapely(route):
    line = shapely.geometry.shape(route)
    assert line.equals(route.linestring)
    assert route.__geo_interface__["properties"]["planner"] == "visibility"
    planar = shapely.geometry.shape(route.metric)
    assert np.array_equal(np.asarray(planar.coords), route.metric.waypoints)


def test_gpx_holds_the_turns_as_route_and_the_line_as_track(route):
    root = ET.fromstring(route_to_gpx(route, altitude=120.0))
    rte = root.findall(f"{GPX}rte/{GPX}rtept")
    trk = root.findall(f"{GPX}trk/{GPX}trkseg/{GPX}trkpt")
    as_xy = lambda pts: np.array([[float(p.get("lon")), float(p.get("lat"))] for p in pts])  # noqa: E731
    assert np.array_equal(as_xy(rte), route.turns)  # full precision: bit for bit
    assert np.array_equal(as_xy(trk), route.waypoints)
    assert {p.find(f"{GPX}ele").text for p in rte + trk} == {"120.0"}
    assert "120 m AGL" in root.find(f"{GPX}metadata/{GPX}desc").text
    only = ET.fromstring(route_to_gpx(route, geometry="line"))
    assert only.find(f"{GPX}rte") is None and only.find(f"{GPX}trk/{GPX}trkseg/{GPX}trkpt/{GPX}ele") is None


def test_kml_line_and_points_with_altitude_mode(route):
    root = ET.fromstring(route_to_kml(route, altitude=400.0, altitude_ref="AMSL", precision=6))
    marks = root.findall(f"{KML}Document/{KML}Placemark")
    line = marks[0].find(f"{KML}LineString")
    assert line.find(f"{KML}altitudeMode").text == "absolute"
    xyz = np.array([[float(v) for v in c.split(",")] for c in line.find(f"{KML}coordinates").text.split()])
    assert np.all(xyz[:, 2] == 400.0)
    assert np.allclose(xyz[:, :2], route.waypoints, rtol=0, atol=5e-7 + 1e-12)
    points = [m.find(f"{KML}Point/{KML}coordinates").text for m in marks[1:]]
    assert len(points) == len(route.turns)
    agl = ET.fromstring(route_to_kml(route, altitude=120.0))
    assert agl.find(f".//{KML}altitudeMode").text == "relativeToGround"
    assert ET.fromstring(route_to_kml(route)).find(f".//{KML}altitudeMode").text == "clampToGround"


def test_geojson_geometries_precision_and_z(route):
    line = route_to_geojson(route)
    assert line["type"] == "Feature" and np.array_equal(line["geometry"]["coordinates"], route.waypoints)
    turns = route_to_geojson(route, geometry="turns", altitude=120.0)
    assert np.array_equal(np.array(turns["geometry"]["coordinates"])[:, :2], route.turns)
    assert {c[2] for c in turns["geometry"]["coordinates"]} == {120.0}
    assert turns["properties"]["altitude_m"] == 120.0 and turns["properties"]["altitude_ref"] == "AGL"
    both = route_to_geojson(route, geometry="both", precision=5)
    assert both["type"] == "FeatureCollection"
    dense = np.array(both["features"][0]["geometry"]["coordinates"])
    assert np.all(np.abs(dense - route.waypoints) <= 5e-6 + 1e-12)
    assert np.all(np.abs(dense * 1e5 - np.round(dense * 1e5)) < 1e-6)  # five decimals
    pts = [f["geometry"]["coordinates"] for f in both["features"][1:]]
    assert [f["properties"]["turn"] for f in both["features"][1:]] == list(range(len(route.turns)))
    assert np.allclose(pts, route.turns, rtol=0, atol=5e-6 + 1e-12)
    json.dumps(both, allow_nan=False)


@pytest.mark.parametrize(
    ("name", "fmt"),
    [("r.geojson", "geojson"), ("R.JSON", "geojson"), ("r.gpx", "gpx"), ("r.kml", "kml"), ("-", "geojson")],
)
def test_export_format_from_the_suffix(name, fmt):
    assert export_format(name) == fmt


def test_write_route_to_files_and_streams(route, tmp_path, capsys):
    for name in ("r.geojson", "r.gpx", "r.kml"):
        write_route(route, tmp_path / name)
    assert json.loads((tmp_path / "r.geojson").read_text())["geometry"]["type"] == "LineString"
    ET.fromstring((tmp_path / "r.gpx").read_text())
    buf = io.StringIO()
    assert write_route(route, buf, format="kml") == "kml"
    assert buf.getvalue() == route_to_kml(route)
    write_route(route, "-")
    assert json.loads(capsys.readouterr().out) == route_to_geojson(route)


def test_gdal_reads_the_gpx_and_kml(route, tmp_path):
    pyogrio = pytest.importorskip("pyogrio", reason="the optional `gis` extra is not installed")
    write_route(route, tmp_path / "r.gpx", altitude=50.0)
    meta, _, wkb, fields = pyogrio.raw.read(tmp_path / "r.gpx", layer="track_points")
    assert np.array_equal(shapely.get_coordinates(shapely.from_wkb(wkb)), route.waypoints)
    assert np.all(fields[list(meta["fields"]).index("ele")] == 50.0)  # GDAL reads <ele> as a field
    _, _, wkb, _ = pyogrio.raw.read(tmp_path / "r.gpx", layer="route_points")
    assert np.array_equal(shapely.get_coordinates(shapely.from_wkb(wkb)), route.turns)
    write_route(route, tmp_path / "r.kml", geometry="line", altitude=50.0)
    _, _, wkb, _ = pyogrio.raw.read(tmp_path / "r.kml")
    line = shapely.from_wkb(wkb)[0]
    assert line.geom_type == "LineString" and line.has_z
    assert np.allclose(shapely.get_coordinates(line), route.waypoints, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"geometry": "points"},
            r"`geometry` must be one of \['line', 'turns', 'both'\], but found 'points'",
        ),
        ({"precision": -1}, r"`precision` must be an integer number of decimals in \[0, 15\], but found -1"),
        ({"precision": 2.5}, r"`precision` .* but found 2.5"),
        ({"precision": True}, r"`precision` .* but found True"),
        ({"altitude": float("nan")}, r"`altitude` must be a finite number of metres, but found nan"),
        ({"altitude": "120"}, r"`altitude` must be a finite number of metres, but found '120'"),
        ({"altitude_ref": "MSL"}, r"`altitude_ref` must be one of \['AGL', 'AMSL'\], but found 'MSL'"),
    ],
)
def test_bad_options_raise(route, kwargs, message):
    for writer in (route_to_gpx, route_to_kml, route_to_geojson):
        with pytest.raises(ValueError, match=message):
            writer(route, **kwargs)


def test_bad_format_or_suffix_raises(route, tmp_path):
    with pytest.raises(
        ValueError, match=r"`format` must be one of \['geojson', 'gpx', 'kml'\], but found 'shp'"
    ):
        export_format("r.gpx", format="shp")
    with pytest.raises(ValueError, match=r"`path` must end in one of .*'.gpx'.* but found '.*r.txt'"):
        write_route(route, tmp_path / "r.txt")
    assert not (tmp_path / "r.txt").exists()


def test_trip_profile_authorisations_and_crossed_zones_are_recorded_in_every_format():
    """A trip under a profile records its profile, authorisations, obstacle count and the zones it
    crosses (with category and why passable) in GeoJSON properties, the GPX <desc> and the KML
    <description>; a route planned without a profile records none of it."""
    ctr = Zone(
        [(6.55, 46.45), (6.65, 46.45), (6.65, 46.55), (6.55, 46.55)],
        name="TEST CTR",
        properties={"class": "D"},
    )
    danger = Zone(
        [(6.58, 46.49), (6.59, 46.49), (6.59, 46.50)], name="D1", properties={"class": "Danger", "type": "D"}
    )
    far = Zone([(7.0, 46.0), (7.1, 46.0), (7.1, 46.1)], name="FAR", properties={"type": "R"})
    trip = plan_lonlat(
        (6.5, 46.5), (6.7, 46.5), [ctr, danger, far], margin=100, profile="pav-atc", authorised=["FAR"]
    )
    props = route_to_geojson(trip)["properties"]
    assert props["profile"] == "pav-atc" and props["authorised"] == ["FAR"] and props["obstacles"] == 1
    assert props["crossed"] == [
        {
            "name": "TEST CTR",
            "category": "controlled",
            "airspace_class": "D",
            "kind": "CTR",
            "passable": "profile",
        }
    ]  # FAR is authorised but not on the way; D1 is an obstacle, and avoided
    assert shapely.geometry.shape(trip).intersects(ctr.geometry)
    assert not shapely.geometry.shape(trip).intersects(danger.geometry)
    desc = ET.fromstring(route_to_gpx(trip)).find(f"{GPX}metadata/{GPX}desc").text
    assert "profile pav-atc, authorised FAR, crosses TEST CTR (controlled, profile)" in desc
    kml = ET.fromstring(route_to_kml(trip)).find(f".//{KML}description").text
    assert kml == desc
    assert trip.__geo_interface__["properties"]["crossed"][0]["name"] == "TEST CTR"
    plain = plan_lonlat((6.5, 46.5), (6.7, 46.5), [danger], margin=100)
    assert "profile" not in route_to_geojson(plain)["properties"] and "profile" not in route_to_gpx(plain)
