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
    assert [z.name for z in zf] == ["tri"] and zf.zones[0].properties == {"restriction": "R"}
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
    with pytest.raises(ValueError, match="`format` must be one of"):
        read_zones(unknown, format="kml")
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
