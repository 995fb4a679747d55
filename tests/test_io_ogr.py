"""GDAL formats through pyogrio (nfz.io.ogr) and GeoDataFrames: round trips that keep geometry and
attributes, reprojection, streams, not-an-area features, and the error naming the missing extra."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from nfz import InvalidTypeError, Zone, ZoneFileError
from nfz.io import from_geodataframe, read_ogr, read_zones

pyogrio = pytest.importorskip("pyogrio", reason="the optional `gis` extra is not installed")
gpd = pytest.importorskip("geopandas", reason="the optional `gis` extra is not installed")

ZONES = [
    Zone(
        shapely.Polygon([(6.5 + 0.1 * k, 46.5), (6.56 + 0.1 * k, 46.5), (6.53 + 0.1 * k, 46.57)]),
        name=f"zone {k}",
        properties={"type": "R" if k else "P", "lower": "GND", "upper": "400 ft AGL", "n": k},
    )
    for k in range(3)
]


def frame(zones=ZONES, crs=4326):
    return gpd.GeoDataFrame.from_features(zones, crs=4326).to_crs(crs)


def same_zones(read, zones, *, tol=0.0):
    """Matched by name (FlatGeobuf reorders features): equal geometry (up to ``tol``) and attributes."""
    by_name = {z.name: z for z in read}
    assert sorted(by_name) == sorted(z.name for z in zones)
    for z in zones:
        got = by_name[z.name]
        a, b = shapely.normalize(got.geometry), shapely.normalize(z.geometry)
        assert shapely.equals_exact(a, b, tolerance=tol), (got.geometry, z.geometry)
        assert got.properties["restriction"] == z.properties["type"]
        assert got.properties["upper_m"] == 121.92 and got.properties["upper_ref"] == "AGL"
        assert int(got.properties["n"]) == z.properties["n"]


@pytest.mark.parametrize(
    ("suffix", "driver", "tol"),
    [
        (".gpkg", "GPKG", 0.0),
        (".fgb", "FlatGeobuf", 0.0),
        (".shp", "ESRI Shapefile", 0.0),
        (".kml", "KML", 1e-12),
    ],
)
def test_round_trip_through_gdal_formats(tmp_path, suffix, driver, tol):
    path = tmp_path / f"zones{suffix}"
    frame().to_file(path, driver=driver)
    zf = read_zones(path)
    assert zf.format.startswith("ogr:") and not zf.issues
    same_zones(zf, ZONES, tol=tol)


@settings(max_examples=10, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-170, 170), st.floats(-80, 80), st.floats(1e-4, 1.0), st.floats(1e-4, 1.0)),
        min_size=1,
        max_size=4,
    )
)
def test_geopackage_round_trip_is_exact(tmp_path_factory, boxes):
    zones = [
        Zone(
            shapely.box(x, y, x + w, y + h),
            name=f"b{i}",
            properties={"type": "R", "upper": "400 ft AGL", "n": i},
        )
        for i, (x, y, w, h) in enumerate(boxes)
    ]
    path = tmp_path_factory.mktemp("gpkg") / "z.gpkg"
    frame(zones).to_file(path, driver="GPKG")
    same_zones(read_zones(path), zones)


def test_projected_layers_are_reprojected_to_lonlat(tmp_path):
    path = tmp_path / "lv95.gpkg"
    frame(crs=2056).to_file(path, driver="GPKG")
    same_zones(read_zones(path), ZONES, tol=1e-7)  # PROJ's LV95 round trip: ~1 mm


def test_streams_are_read_by_content(tmp_path):
    path = tmp_path / "zones.gpkg"
    frame().to_file(path, driver="GPKG")
    with path.open("rb") as f:
        zf = read_zones(f)
    assert zf.path == str(path)
    same_zones(zf, ZONES)
    kml = tmp_path / "zones.kml"
    frame().to_file(kml, driver="KML")
    same_zones(read_zones(io.BytesIO(kml.read_bytes())), ZONES, tol=1e-12)  # sniffed: <kml
    geojson = frame().to_json().encode()
    same_zones(read_zones(io.BytesIO(geojson)), ZONES)
    openair = b"AC R\nAN TEST\nAL GND\nAH 400 ft AGL\nDP 46:30:00 N 006:30:00 E\nDP 46:31:00 N 006:30:00 E\n"
    openair += b"DP 46:31:00 N 006:31:00 E\n"
    assert read_zones(io.BytesIO(openair)).zones[0].name == "TEST"
    latin = read_zones(io.BytesIO(openair.replace(b"TEST", b"Z\xfcrich")))  # Latin-1, as OpenAir often is
    assert latin.zones[0].name == "Z\ufffdrich"
    with pytest.raises(ZoneFileError, match=r"<stream>: not a geojson text file \(not UTF-8\)"):
        read_zones(io.BytesIO(b"{\xff"))


def test_features_that_are_not_areas_are_reported(tmp_path):
    path = tmp_path / "mixed.gpkg"
    rows = gpd.GeoDataFrame(
        {"name": ["area", "mast"]}, geometry=[ZONES[0].geometry, shapely.Point(6.5, 46.5)], crs=4326
    )
    rows.to_file(path, driver="GPKG")
    zf = read_zones(path)
    assert [z.name for z in zf] == ["area"]
    assert [(i.kind, i.name) for i in zf.issues] == [("not-an-area", "mast")]


def test_invalid_polygons_follow_the_policy(tmp_path):
    path = tmp_path / "bow.gpkg"
    bow = shapely.Polygon([(6.5, 46.5), (6.6, 46.6), (6.6, 46.5), (6.5, 46.6)])
    gpd.GeoDataFrame({"name": ["bow"]}, geometry=[bow], crs=4326).to_file(path, driver="GPKG")
    with pytest.raises(ZoneFileError, match=r"zone 'bow' is invalid: Self-intersection"):
        read_zones(path)
    assert read_zones(path, invalid="repair").issues_of("repaired")[0].name == "bow"
    assert len(read_zones(path, invalid="skip")) == 0


def test_unreadable_files_raise_zone_file_errors(tmp_path):
    path = tmp_path / "junk.gpkg"
    path.write_bytes(b"not a geopackage at all")
    with pytest.raises(ZoneFileError, match=r"junk.gpkg: GDAL cannot read it"):
        read_zones(path)


def test_missing_extra_names_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyogrio", None)  # `import pyogrio` raises ImportError
    with pytest.raises(ImportError, match=r"pip install pavnav\[gis\]"):
        read_ogr(tmp_path / "zones.gpkg")


def test_from_geodataframe_validates_and_normalises():
    zf = from_geodataframe(frame(crs=2056))
    same_zones(zf, ZONES, tol=1e-7)
    rows = gpd.GeoDataFrame({"name": ["a", "none"]}, geometry=[ZONES[0].geometry, None], crs=4326)
    zf = from_geodataframe(rows)
    assert [z.name for z in zf] == ["a"] and zf.issues[0].reason == "no geometry"
    with pytest.raises(InvalidTypeError, match=r"`frame` must be a GeoDataFrame .* but found list"):
        from_geodataframe(ZONES)


def test_layers_of_a_geopackage_are_all_read(tmp_path):
    path = tmp_path / "two.gpkg"
    frame(ZONES[:1]).to_file(path, layer="first", driver="GPKG")
    frame(ZONES[1:]).to_file(path, layer="second", driver="GPKG")
    assert sorted(z.name for z in read_zones(path)) == [z.name for z in ZONES]
    assert [z.name for z in read_ogr(path, layer="second")] == ["zone 1", "zone 2"]
    assert np.isclose(read_zones(path)[0].area, ZONES[0].area)


@pytest.mark.filterwarnings("ignore:Field n of type Integer64:RuntimeWarning")
def test_a_file_geodatabase_folder_is_read(tmp_path):
    path = tmp_path / "zones.gdb"  # a folder, not a file
    frame().to_file(path, driver="OpenFileGDB")
    assert path.is_dir()
    same_zones(read_zones(path), ZONES, tol=1e-8)  # FileGDB snaps coordinates to its grid (1e-9 degree)
    with pytest.raises(ZoneFileError, match="a directory, not a file"):
        read_zones(tmp_path)  # any other folder is still refused


def test_ed269_times_survive_a_geodataframe_and_a_geopackage(tmp_path):
    """The ED-269 file's schedules through GeoDataFrame.from_features(zones) and a GeoPackage (the
    periods as ED-269 JSON text): the same zones are obstacles in the same flight windows.  Both used
    to fail: a traceback in the filters, and 'applicability must be a list' for the text."""
    import json
    from datetime import UTC, datetime, timedelta

    from nfz import obstacles

    from .conftest import SHARED_DATA

    path = SHARED_DATA / "ch_interuss_geo_awareness_synthetic.ed269.json"
    if not path.exists():
        pytest.skip("the shared data is absent")
    zones = read_zones(path)
    df = gpd.GeoDataFrame.from_features(zones, crs=4326)
    df["applicability"] = [json.dumps(a) if isinstance(a, list) else None for a in df["applicability"]]
    for col in df.columns:  # other list values (reason) as text too: GeoPackage columns are scalars
        if df[col].map(lambda v: isinstance(v, list)).any():
            df[col] = df[col].map(lambda v: json.dumps(v) if isinstance(v, list) else v)
    df.to_file(tmp_path / "ed.gpkg")
    from_gpkg = read_zones(tmp_path / "ed.gpkg")
    frame = gpd.GeoDataFrame.from_features(zones, crs=4326)
    saturday = datetime(2023, 1, 14, 16, 30, tzinfo=UTC)  # the evening zone opens at 17:00 on weekends
    for window in (saturday, (saturday, saturday + timedelta(hours=1)), datetime(2023, 1, 9, 10, tzinfo=UTC)):
        names = sorted(z.name for z in obstacles(zones, window=window))
        assert sorted(z.name for z in obstacles(frame, window=window)) == names
        assert sorted(z.name for z in obstacles(from_gpkg, window=window)) == names
    assert len(obstacles(zones, window=saturday)) < len(
        obstacles(zones, window=(saturday, saturday + timedelta(hours=1)))
    )
