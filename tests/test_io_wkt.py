"""nfz.io.wkt and the format dispatch of nfz.io: WKT lines, shapely objects, read_zones / guess_format."""

from __future__ import annotations

import json

import pytest
import shapely
from shapely.geometry import LineString, Polygon

from nfz import ZoneFileError, read_zones
from nfz.io import from_shapely, guess_format, read_wkt

WKT = """\
# two zones and a line, written for the tests
POLYGON ((6.0 46.0, 6.1 46.0, 6.1 46.1, 6.0 46.1, 6.0 46.0))

MULTIPOLYGON (((7 46, 7.1 46, 7.05 46.1, 7 46)), ((7.2 46, 7.3 46, 7.25 46.1, 7.2 46)))
LINESTRING (6 46, 7 47)
"""


def test_read_wkt_lines():
    zf = read_wkt(WKT, text=True)
    assert [z.name for z in zf] == ["line 2", "line 4"] and zf.format == "wkt"
    assert [(i.kind, i.where) for i in zf.issues] == [("not-an-area", "line 5")]
    assert len(zf.zones[1].rings) == 2


def test_wkt_round_trip():
    polys = [Polygon([(6.5, 46.5), (6.6, 46.5), (6.55, 46.6)]), shapely.box(-0.2, 51.4, -0.1, 51.5)]
    back = read_wkt("\n".join(p.wkt for p in polys), text=True)
    for a, b in zip(polys, back, strict=True):
        assert shapely.equals(a, b.geometry)


@pytest.mark.parametrize(
    ("text", "line", "match"),
    [
        ("POLYGON ((0 0, 1 0, 1 1, 0 0))\nPOLYGON ((0 0, 1 0", 2, "not WKT"),
        ("POLYGON ((0 0, 2 2, 2 0, 0 2, 0 0))", 1, "Self-intersection"),
        ("POLYGON ((0 0, 1 0, 0 0, 0 0))", 1, "zero area|distinct|invalid"),
        ("POLYGON ((0 0, 1 0, NaN 1, 0 0))", 1, "non-finite"),
    ],
)
def test_wkt_errors_name_the_line(text, line, match):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_wkt(text, text=True)
    assert info.value.line == line


def test_from_shapely():
    zf = from_shapely(
        [Polygon([(0, 0), (1, 0), (1, 1)]), LineString([(0, 0), (1, 1)])],
        names=["tri", "wire"],
        properties=[{"restriction": "R"}, {}],
    )
    assert [z.name for z in zf] == ["tri"] and zf.zones[0].properties == {
        "restriction": "R",
        "category": "restricted",
        "airspace_class": None,
        "kind": None,
    }
    assert [(i.kind, i.name) for i in zf.issues] == [("not-an-area", "wire")]
    with pytest.raises(TypeError, match=r"`geoms\[0\]` must be a shapely geometry"):
        from_shapely([[(0, 0), (1, 0), (1, 1)]])


@pytest.mark.parametrize(
    ("name", "content", "expected"),
    [
        ("a.geojson", "{}", "geojson"),
        ("zones.ed269.json", "{}", "ed269"),
        ("b.json", json.dumps({"type": "FeatureCollection", "features": []}), "geojson"),
        ("c.json", json.dumps({"features": []}), "ed269"),
        ("d.txt", "* comment\nAC R\nAN X\n", "openair"),
        ("e.air", "", "openair"),
        ("f.wkt", "", "wkt"),
        ("g.txt", "POLYGON ((0 0, 1 0, 1 1, 0 0))\n", "wkt"),
    ],
)
def test_guess_format(tmp_path, name, content, expected):
    path = tmp_path / name
    path.write_text(content)
    assert guess_format(path) == expected


def test_read_zones_errors(tmp_path):
    with pytest.raises(ZoneFileError, match="no such file") as info:
        read_zones(tmp_path / "missing.geojson")
    assert info.value.path.endswith("missing.geojson")
    with pytest.raises(ZoneFileError, match="a directory, not a file"):  # it said "no such file"
        read_zones(tmp_path)
    unknown = tmp_path / "notes.txt"
    unknown.write_text("hello\n")
    with pytest.raises(ZoneFileError, match="cannot tell the format"):
        read_zones(unknown)
    with pytest.raises(ValueError, match="`format` must be one of"):  # kml is read (by GDAL) since issue 14
        read_zones(unknown, format="kmz")
    binary = tmp_path / "x.geojson"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(ZoneFileError, match=r"not a text file|malformed JSON"):
        read_zones(binary)
    wkt = tmp_path / "z.wkt"
    wkt.write_text("POLYGON ((0 0, 1 0, 1 1, 0 0))\n")
    assert len(read_zones(wkt)) == 1 and len(read_zones(wkt, format="wkt")) == 1


@pytest.mark.parametrize(
    ("filename", "fmt"),
    [
        ("ch_flyland2016.openair.txt", "openair"),
        ("ch_flyland2016_openair.geojson", "geojson"),
        ("uk_london_nats_eaip_20221229.geojson", "geojson"),
        ("ch_interuss_geo_awareness_synthetic.ed269.json", "ed269"),
    ],
)
def test_real_files_are_recognised(shared_data, filename, fmt):
    assert guess_format(shared_data / filename) == fmt


# ---------------------------------------------------------------------------------------------------
# Z and M coordinates (issue 11 item 1: a POLYGON Z was scrambled and flown through)


def test_polygon_z_reads_as_its_lon_lat_polygon():
    """The issue's zone: the 50.0-50.05 band, with its constant altitude recorded, not taken as a limit."""
    text = "POLYGON Z ((0 50 1000, 2 50 1000, 2 50.05 1000, 0 50.05 1000, 0 50 1000))"
    z = read_wkt(text, text=True).zones[0]
    assert not z.geometry.has_z and z.geometry.bounds == (0.0, 50.0, 2.0, 50.05)
    assert z.geometry.equals(shapely.box(0, 50, 2, 50.05))
    assert z.properties == {"z_range_m": (1000.0, 1000.0), "z_values_m": (1000.0,)}


@pytest.mark.parametrize(
    ("text", "props"),
    [
        ("POLYGON M ((0 0 7, 1 0 7, 1 1 7, 0 0 7))", {}),  # M is a measure, not a height: dropped
        (
            "POLYGON ZM ((0 0 5 7, 1 0 5 8, 1 1 5 9, 0 0 5 7))",
            {"z_range_m": (5.0, 5.0), "z_values_m": (5.0,)},
        ),
        ("POLYGON Z ((0 0 1, 1 0 2, 1 1 3, 0 0 1))", {"z_range_m": (1.0, 3.0)}),
        (
            "POLYGON Z ((0 0 1, 4 0 1, 4 4 1, 0 4 1, 0 0 1), (1 1 2, 2 1 2, 2 2 2, 1 1 2))",
            {"z_range_m": (1.0, 2.0), "z_values_m": (1.0, 2.0)},
        ),
        (
            "MULTIPOLYGON Z (((0 0 1, 1 0 1, 1 1 1, 0 0 1)), ((5 5 2, 6 5 2, 6 6 2, 5 5 2)))",
            {"z_range_m": (1.0, 2.0), "z_values_m": (1.0, 2.0)},
        ),
    ],
)
def test_z_and_m_are_dropped_from_the_geometry(text, props):
    """Read as the same zone as the geometry written without Z/M (zones fill holes, so compare zones)."""
    z = read_wkt(text, text=True).zones[0]
    flat = read_wkt(shapely.force_2d(shapely.from_wkt(text)).wkt, text=True).zones[0]
    assert not z.geometry.has_z and z.geometry.equals_exact(flat.geometry, 0.0) and z.properties == props


def test_z_beside_limits_is_not_a_value():
    z = from_shapely(
        shapely.from_wkt("POLYGON Z ((0 0 9, 1 0 9, 1 1 9, 0 0 9))"), properties=[{"upper_m": 120.0}]
    ).zones[0]
    assert z.properties == {"upper_m": 120.0, "z_range_m": (9.0, 9.0)}


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("POLYGON Z ((0 0 NaN, 1 0 1, 1 1 1, 0 0 1))", "non-finite Z coordinate nan"),
        ("POLYGON ((0 0, 1 0 5, 1 1, 0 0))", "not WKT"),  # mixed dimensions
        ("POLYGON ((0, 1 0, 1 1, 0 0))", "not WKT"),  # a position with one coordinate
        ("POLYGON Z ((0 0, 1 0, 1 1, 0 0))", "not WKT"),  # Z declared, positions without it
    ],
)
def test_bad_z_names_the_line(text, match):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_wkt("POLYGON ((0 0, 1 0, 1 1, 0 0))\n" + text, text=True)
    assert info.value.line == 2
