"""nfz.io.openair: records, arcs and circles, altitudes, reports of what is not an area, errors, and the real
Swiss file against its GeoJSON conversion."""

from __future__ import annotations

import collections

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod
from shapely.geometry import Polygon

from nfz import ZoneFileError
from nfz.io import parse_altitude, read_geojson, read_openair

GEOD = Geod(ellps="WGS84")
NM = 1852.0


def dms(value: float, pos: str, neg: str, width: int) -> str:
    """Degrees as OpenAir's DDD:MM:SS.ss H (the fixture writer: the project makes its own files)."""
    hemi = pos if value >= 0 else neg
    hundredths = round(abs(value) * 360_000)  # rounded before splitting, so seconds never print as 60.00
    d, rest = divmod(hundredths, 360_000)
    m, s = divmod(rest, 6000)
    return f"{d:0{width}d}:{m:02d}:{s // 100:02d}.{s % 100:02d} {hemi}"


def coord(lon: float, lat: float) -> str:
    return f"{dms(lat, 'N', 'S', 2)} {dms(lon, 'E', 'W', 3)}"


def openair_polygon(name: str, points, cls: str = "R", lower: str = "GND", upper: str = "3000 ft") -> str:
    lines = [f"AC {cls}", f"AN {name}", f"AL {lower}", f"AH {upper}"]
    lines += [f"DP {coord(lon, lat)}" for lon, lat in points]
    return "\n".join(lines) + "\n"


FIXTURE = """\
* A small OpenAir file written for the tests
AC R
AN SQUARE R1
AL GND
AH 984 ft AGL
SP 0,1,0,0,255
SB -1,-1,-1
DP 46:30:00 N 006:30:00 E
DP 46:30:00 N 006:40:00 E
DP 46:36:00 N 006:40:00 E
DP 46:36:00 N 006:30:00 E
AT 46:33:00 N 006:35:00 E

AC Q
AN AIRFIELD CIRCLE
AL 1500 m
AH FL95
V X=46:45:00 N 007:00:00 E
DC 2.7

AC D
AN HALF DISK
AL FL 50
AH UNL
V X=46:00:00 N 007:00:00 E
V D=-
DA 3, 270, 90
DP 46:00:00 N 007:00:00 E

AC CTR
AN ARC BETWEEN POINTS
AL 2000 ft
AH 5000 ft
V X=46:10:00 N 006:10:00 E
V D=+
DB 46:12:00 N 006:10:00 E, 46:10:00 N 006:12:53.3 E
DP 46:10:00 N 006:10:00 E

AC P
AN KABEL Hinderniss
AL GND
AH 300 ft AGL
DP 46:50:00 N 007:10:00 E
DP 46:51:00 N 007:11:00 E
"""


def test_fixture_zones_and_report():
    zf = read_openair(FIXTURE, text=True)
    names = [z.name for z in zf]
    assert names == ["SQUARE R1", "AIRFIELD CIRCLE", "HALF DISK", "ARC BETWEEN POINTS"]
    assert [(i.kind, i.name) for i in zf.issues] == [("not-an-area", "KABEL Hinderniss")]
    assert "2 points" in zf.issues[0].reason and zf.issues[0].where.startswith("line ")
    square = zf.zones[0]
    assert square.properties["restriction"] == "R"
    assert (square.properties["lower_m"], square.properties["lower_ref"]) == (0.0, "AGL")
    assert square.properties["upper_m"] == pytest.approx(984 * 0.3048)
    assert square.properties["upper_ref"] == "AGL"
    assert shapely.equals(square.geometry, shapely.box(6.5, 46.5, 6.5 + 1 / 6, 46.6))


def test_circle_is_geodesic_with_64_vertices():
    circle = read_openair(FIXTURE, text=True).zones[1]
    ring = np.asarray(circle.geometry.exterior.coords)[:-1]
    assert len(ring) == 64
    _, _, dist = GEOD.inv(np.full(64, 7.0), np.full(64, 46.75), ring[:, 0], ring[:, 1])
    np.testing.assert_allclose(dist, 2.7 * NM, rtol=0, atol=1e-6)
    assert circle.properties["lower_m"] == 1500.0 and circle.properties["upper_m"] == pytest.approx(2895.6)


def test_arc_direction_and_radius():
    """V D=- runs counter-clockwise: from azimuth 270 (west) through 180 (south) to 90 (east)."""
    half = read_openair(FIXTURE, text=True).zones[2]
    ring = np.asarray(half.geometry.exterior.coords)[:-1]
    arc = ring[np.abs(ring[:, 1] - 46.0) + np.abs(ring[:, 0] - 7.0) > 1e-9]
    _, _, dist = GEOD.inv(np.full(len(arc), 7.0), np.full(len(arc), 46.0), arc[:, 0], arc[:, 1])
    np.testing.assert_allclose(dist, 3 * NM, atol=1e-6)
    assert ring[:, 1].max() <= 46.0 + 1e-9 and ring[:, 1].min() < 45.951  # 3 NM south of the centre
    assert half.area == pytest.approx(np.pi * (3 / 60) ** 2 / 2 / np.cos(np.radians(46)), rel=0.01)
    assert half.properties["upper_m"] == np.inf and half.properties["lower_m"] == pytest.approx(1524.0)


def test_db_arc_keeps_its_endpoints():
    zone = read_openair(FIXTURE, text=True).zones[3]
    ring = [tuple(p) for p in np.asarray(zone.geometry.exterior.coords)]
    assert (6 + 10 / 60, 46 + 12 / 60) in ring and (6 + 12 / 60 + 53.3 / 3600, 46 + 10 / 60) in ring
    # Clockwise from north to east: the quarter disk's vertices lie north-east of the centre.
    assert all(x >= 6 + 10 / 60 - 1e-12 and y >= 46 + 10 / 60 - 1e-12 for x, y in ring)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("GND", (0.0, "AGL")),
        ("SFC", (0.0, "AGL")),
        ("12959 ft", (12959 * 0.3048, "AMSL")),
        ("984 ft AGL", (984 * 0.3048, "AGL")),
        ("1000ft ASFC", (304.8, "AGL")),
        ("FL95", (9500 * 0.3048, "AMSL")),
        ("FL 125", (12500 * 0.3048, "AMSL")),
        ("1500 m", (1500.0, "AMSL")),
        ("600m AGL", (600.0, "AGL")),
        ("2500 ft MSL", (762.0, "AMSL")),
        ("3000 AMSL", (914.4, "AMSL")),
        ("UNL", (np.inf, "AMSL")),
        ("3500 ft ASL", (3500 * 0.3048, "AMSL")),
    ],
)
def test_parse_altitude(text, expected):
    value, ref = parse_altitude(text)
    assert ref == expected[1] and value == pytest.approx(expected[0])


@pytest.mark.parametrize("text", ["", "high", "12 parsecs", "FL", "ft 300"])
def test_parse_altitude_rejects(text):
    with pytest.raises(ValueError, match="not an altitude"):
        parse_altitude(text)


@given(
    st.lists(
        st.tuples(st.floats(-179.0, 179.0), st.floats(-80.0, 80.0)),
        min_size=3,
        max_size=12,
        unique=True,
    )
)
def test_round_trip_through_openair_text(points):
    """A polygon written as DP records (to 1/100 arc-second) reads back to within that rounding."""
    hull = Polygon(points).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 1e-4:
        return
    pts = np.asarray(hull.exterior.coords)[:-1]
    zf = read_openair(openair_polygon("P", pts), text=True)
    got = zf.zones[0].geometry
    assert shapely.hausdorff_distance(got, hull) <= 0.006 / 3600 * np.sqrt(2)


@pytest.mark.parametrize(
    ("text", "line", "match"),
    [
        ("AC R\nAN X\nXX what\n", 3, "unknown record 'XX'"),
        ("AC R\nAN X\nDP 46:30 N 6:30\n", 3, "not a coordinate"),
        ("AC R\nAN X\nAL high\n", 3, "not an altitude"),
        ("AC R\nAN X\nDC 2.7\n", 3, r"without a centre \(V X=\)"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC two\n", 4, "positive number of nautical miles.*'two'"),
        ("AC R\nAN X\nV D=*\n", 3, "V D= must be"),
        ("AC R\nAN X\nV Q=1\n", 3, "unknown variable"),
        ("AN X\nAC R\n", 1, "before the first AC"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDA 3, 10\n", 4, "DA"),
        ("AC R\nAN X\nDY 46:00:00 N 007:00:00 E\n", 3, "airway"),
        # Radii must be positive and finite (a negative one drew a circle; NaN, inf crashed in shapely).
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC -1\n", 4, "positive number of nautical miles.*'-1'"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC 0\n", 4, "positive number of nautical miles"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC nan\n", 4, "positive number of nautical miles"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC inf\n", 4, "positive number of nautical miles"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDA -2, 0, 90\n", 4, "positive number of nautical"),
        # Coordinates out of range (a centre at 95 N crashed in shapely; 75 minutes was read as 1.25 deg).
        ("AC R\nAN X\nV X=95:00:00 N 007:00:00 E\nDC 1\n", 3, "out of range.*95:00:00 N"),
        ("AC R\nAN X\nDP 46:00:00 N 540:00:00 E\n", 3, "out of range"),
        ("AC R\nAN X\nDP 46:75:00 N 007:00:00 E\n", 3, "less than 60.*46:75:00"),
        # A floor above the ceiling (same reference) made a zone that applied at no altitude.
        (
            "AC R\nAN X\nAL FL100\nAH 5000ft\nV X=46:00:00 N 007:00:00 E\nDC 1\n",
            1,
            "floor 'FL100' above its ceiling",
        ),
        # One shape per airspace: a circle with points was dropped silently, and so was a first circle.
        ("AC R\nAN X\nDP 46:00:00 N 007:00:00 E\nV X=46:00:00 N 007:00:00 E\nDC 1\n", 5, "DC circle after"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC 1\nDC 2\n", 5, "DC after a DC circle"),
        ("AC R\nAN X\nV X=46:00:00 N 007:00:00 E\nDC 1\nDP 46:00:00 N 007:00:00 E\n", 5, "DP after a DC"),
    ],
)
def test_malformed_records_name_the_line(text, line, match):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_openair(text, text=True)
    assert info.value.line == line and f"line {line}" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_tabs_separate_records_from_values():
    """``AC<tab>R`` was read as a record named 'AC\tR' ("before the first AC record")."""
    zf = read_openair("AC\tR\nAN\tTAB ZONE\nAL\tGND\nV X=46:30:00 N 006:30:00 E\nDC\t1\n", text=True)
    assert [z.name for z in zf] == ["TAB ZONE"] and zf.zones[0].properties["lower_ref"] == "AGL"


def test_circle_and_arc_over_the_antimeridian_stay_small():
    """Geodesic points near 180 E came back wrapped to -180, making a 2 NM circle span the globe."""
    zf = read_openair(
        "AC R\nAN C\nV X=00:00:00 N 179:59:00 E\nDC 2\n"
        "AC R\nAN A\nV X=10:00:00 S 179:59:00 W\nDA 2,0,180\nDP 10:00:00 S 179:59:00 W\n",
        text=True,
    )
    for z in zf:
        x0, _, x1, _ = z.geometry.bounds
        assert x1 - x0 < 0.1
    assert zf.zones[0].geometry.bounds[2] > 180.0  # continuous longitudes around the centre
    assert zf.zones[0].geometry.area == pytest.approx(np.pi * (2 * 1852 / 111_320) ** 2, rel=0.02)


BOW_TIE = [(6.0, 46.0), (6.1, 46.1), (6.1, 46.0), (6.0, 46.1)]


def test_invalid_polygon_raise_repair_skip():
    text = openair_polygon("BOW", BOW_TIE) + openair_polygon("OK", [(7, 46), (7.1, 46), (7.1, 46.1)])
    with pytest.raises(ZoneFileError, match=r"zone 'BOW' is invalid: Self-intersection") as info:
        read_openair(text, text=True)
    assert info.value.line == 1
    repaired = read_openair(text, text=True, invalid="repair")
    assert [z.name for z in repaired] == ["BOW", "OK"]
    assert [(i.kind, i.name) for i in repaired.issues] == [("repaired", "BOW")]
    assert "Self-intersection" in repaired.issues[0].reason and repaired.zones[0].geometry.is_valid
    skipped = read_openair(text, text=True, invalid="skip")
    assert [z.name for z in skipped] == ["OK"]
    assert [(i.kind, i.name) for i in skipped.issues] == [("rejected", "BOW")]
    with pytest.raises(ValueError, match=r"`invalid` must be one of \['raise', 'repair', 'skip'\]"):
        read_openair(text, text=True, invalid="ignore")


# ---------------------------------------------------------------------------------------------------
# The real Swiss file (skipped when ../shared/data is absent)


def test_swiss_openair_report(shared_data):
    path = shared_data / "ch_flyland2016.openair.txt"
    with pytest.raises(ZoneFileError, match=r"BALE PART 0 TMA 118\.3.*invalid") as info:
        read_openair(path)
    assert info.value.path == str(path) and info.value.line == 1502
    zf = read_openair(path, invalid="repair")
    kinds = collections.Counter(i.kind for i in zf.issues)
    assert len(zf) == 315 and kinds == {"repaired": 7, "not-an-area": 19}
    assert all(i.name.startswith("KABEL") for i in zf.issues_of("not-an-area"))
    assert collections.Counter(z.properties["restriction"] for z in zf)["R"] == 22


def test_swiss_openair_equals_its_geojson_conversion(shared_data):
    """Same names, limits and shapes.  Tolerance: the conversion rounded coordinates to 1e-7 degrees (at most
    0.8 cm) and drew DC circles as 64-vertex geodesic polygons starting north, as the reader does, so
    shapes agree to 2 cm (a 64-gon phased differently would differ by up to r(1 - cos(pi/64)) = 6 m at the
    airfields' 5 km); limits were rounded to 0.1 m."""
    ours = read_openair(shared_data / "ch_flyland2016.openair.txt", invalid="repair")
    theirs = read_geojson(shared_data / "ch_flyland2016_openair.geojson", invalid="repair")
    assert sorted(z.name for z in ours) == sorted(z.name for z in theirs)
    by_name = collections.defaultdict(list)
    for z in theirs:
        by_name[z.name].append(z)
    for z in ours:
        candidates = by_name[z.name]
        dist = [shapely.hausdorff_distance(z.geometry, w.geometry) for w in candidates]
        match = candidates.pop(int(np.argmin(dist)))
        assert min(dist) * 111_320 <= 0.02, z.name  # degrees to metres (an upper bound at these latitudes)
        for key in ("lower_m", "upper_m"):
            assert z.properties[key] == pytest.approx(match.properties[key], abs=0.06), (z.name, key)
        assert (z.properties["lower_ref"], z.properties["upper_ref"]) == (
            match.properties["lower_ref"],
            match.properties["upper_ref"],
        )
        assert (match.properties["lower_m"] == 0.0) == match.properties["ground_level"]
    assert {i.name for i in ours.issues_of("repaired")} == {i.name for i in theirs.issues_of("repaired")}


# ---------------------------------------------------------------------------------------------------
# Coordinates parsed by their grammar, not searched for (issue 11 item 5)

CENTRE = "V X=46:00:00 N 007:00:00 E\n"


@pytest.mark.parametrize(
    ("record", "match"),
    [
        ("DP 46:35:00.5.5 N 006:35:00 E", "not a coordinate"),  # was read as latitude 5.5
        ("DP 46:30:00 N 006:30:00 E 46:31:00 N 006:31:00 E", "not a coordinate"),  # second pair dropped
        ("DP x46:30:00 N 006:30:00 E", "not a coordinate"),
        ("DP 46:30:00 N 006:30:00 E garbage", "not a coordinate"),
        ("DP 46:30:00 N 006:30:00 E,", "not a coordinate"),
        ("DP 46:30:00 N 006:30:00", "not a coordinate"),
        ("DP 46:30:00 E 006:30:00 N", "not a coordinate"),
        ("DP 46 N 6 E", "not a coordinate"),  # degrees alone are not OpenAir
        ("DP 46:30:00:00 N 006:30:00 E", "not a coordinate"),
        ("DP 46:30.5:00 N 006:30:00 E", "not a coordinate"),
        ("DP -46:30:00 N 006:30:00 E", "not a coordinate"),
        ("DP 46:30:60 N 006:30:00 E", "less than 60.*'46:30:60'"),
        ("DP 46:60 N 006:30 E", "less than 60.*'46:60'"),
        ("DP 46:30:00 N 006:59:60.0 E", "less than 60"),
        ("DP 90:00:01 N 006:30:00 E", "out of range"),
        ("DP 46:30:00 N 180:00:00.1 E", "out of range"),
        ("V X=46:00:00 N 007:00:00 E extra", "not a coordinate"),
        ("V X=46:00:00 N", "not a coordinate"),
        ("DB 46:30:00 N 006:30:00 E, 46:31:00 N 006:31:00 E, 46:32:00 N 006:32:00 E", "DB needs two"),
        ("DB 46:30:00 N 006:30:00 E", "DB needs two"),
        ("DB 46:30:00 N 006:30:00 E 46:31:00 N 006:31:00 E", "DB needs two"),
        ("DB 46:30:00 N 006:30:00 E, 46:31:00 N 006:31:60 E", "less than 60"),
        ("DA 2, 0, 90 x", "DA needs a radius and two angles"),
        ("DA 2, 0, 90, 180", "DA needs a radius and two angles"),
        ("DA 2, nan, 90", "DA needs a radius and two angles"),
        ("DA 1e1, 0, 90", "DA needs a radius and two angles"),
        ("DC 1 NM", "positive number of nautical miles"),
        ("DC 1e1", "positive number of nautical miles"),
        ("DC 1_0", "positive number of nautical miles"),
    ],
)
def test_coordinate_records_must_match_their_grammar(record, match):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_openair(f"AC R\nAN X\n{CENTRE}{record}\n", text=True)
    assert info.value.line == 4 and record in str(info.value)


@pytest.mark.parametrize(
    "spelling",
    [
        "46:30:00 N 006:30:00 E",
        "46:30:00N 006:30:00E",
        "46:30:00N006:30:00E",
        "46:30:00 N, 006:30:00 E",
        "46:30:00 N,006:30:00 E",
        "46:30 N 6:30 E",
        "46:30.0 N 006:30.00 E",
        "46:30:00.000 n 006:30:00 e",
        "46:30:00\tN\t006:30:00\tE",
    ],
)
def test_coordinate_spellings_read_the_same_vertex(spelling):
    text = f"AC R\nAN X\nDP {spelling}\nDP 46:30:00 N 006:40:00 E\nDP 46:35:00 N 006:35:00 E\n"
    ring = shapely.get_coordinates(read_openair(text, text=True).zones[0].geometry)
    assert (6.5, 46.5) in [tuple(p) for p in ring.tolist()]


@given(
    st.integers(0, 89),
    st.integers(0, 59),
    st.integers(0, 5999),
    st.integers(0, 179),
    st.integers(0, 59),
    st.integers(0, 5999),
    st.sampled_from("NS"),
    st.sampled_from("EW"),
)
def test_coordinates_equal_an_exact_oracle(lat_d, lat_m, lat_s, lon_d, lon_m, lon_s, ns, ew):
    """D:M:S.ss against Fraction arithmetic (the reader's float sum is within 2 ulp of degrees < 180)."""
    from fractions import Fraction

    def exact(d, m, hundredths, neg):
        return (-1 if neg else 1) * (d + Fraction(m, 60) + Fraction(hundredths, 360_000))

    lat = f"{lat_d:02d}:{lat_m:02d}:{lat_s // 100:02d}.{lat_s % 100:02d} {ns}"
    lon = f"{lon_d:03d}:{lon_m:02d}:{lon_s // 100:02d}.{lon_s % 100:02d} {ew}"
    from nfz.io.openair import _parse_coord, _parse_two_coords  # the parsers every record uses

    got = _parse_coord(f"{lat} {lon}")
    assert _parse_two_coords(f"{lat} {lon}, {lat} {lon}") == (got, got)
    want = (exact(lon_d, lon_m, lon_s, ew == "W"), exact(lat_d, lat_m, lat_s, ns == "S"))
    for g, w in zip(got, want, strict=True):
        assert abs(Fraction(g) - w) <= 2 * Fraction(np.spacing(180.0))


def test_swiss_openair_reads_as_before(shared_data):
    """The bundled real file reads exactly as before the grammar check.  The stored numbers were computed
    with the searching reader (commit 3238028): 315 zones, 7 repairs, 19 cables, its bbox and vertex count;
    and every DP vertex, parsed here independently (split on blanks, integers, Fraction), is a vertex of
    its zone or of a reported cable."""
    from fractions import Fraction

    path = shared_data / "ch_flyland2016.openair.txt"
    zf = read_openair(path, invalid="repair")
    kinds = collections.Counter(i.kind for i in zf.issues)
    assert len(zf) == 315 and kinds == {"repaired": 7, "not-an-area": 19}
    assert zf.bounds == (5.466388888888889, 45.620555555555555, 10.078333333333333, 47.86611111111111)
    coords = np.concatenate([shapely.get_coordinates(z.geometry) for z in zf])
    assert coords.shape == (10428, 2)
    assert coords.sum(axis=0).tolist() == pytest.approx([86025.65672164984, 488320.48417514167], rel=1e-13)

    def angle(text):
        d, m, s = (int(p) for p in text.split(":"))
        return Fraction(d) + Fraction(m, 60) + Fraction(s, 3600)

    ours = {tuple(np.round(p, 9)) for p in coords.tolist()}
    names, cables = [], {i.name for i in zf.issues_of("not-an-area")}
    missing = 0
    for raw in path.read_text(encoding="utf-8-sig").splitlines():
        parts = raw.split()
        if parts[:1] == ["AN"]:
            names.append(raw[3:].strip())
        if parts[:1] == ["DP"] and names[-1] not in cables:
            lat, ns, lon, ew = parts[1:]
            assert (ns, ew) == ("N", "E")
            missing += (round(float(angle(lon)), 9), round(float(angle(lat)), 9)) not in ours
    assert len(names) == 334 and missing == 0


@pytest.mark.parametrize(
    ("record", "match"),
    [
        ("DC 99999999999999", "up to 5400.0"),  # drew a self-intersecting 'circle' around the antipode
        ("DA 1, 1" + "0" * 400 + ", 5", "DA angles must be finite"),  # a NaN sweep: 'cannot convert'
    ],
)
def test_numbers_out_of_range_name_the_line(record, match):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_openair(f"AC R\nAN X\n{CENTRE}{record}\n", text=True)
    assert info.value.line == 4


def test_unreadable_file_is_a_zone_file_error(tmp_path):
    with pytest.raises(ZoneFileError, match="cannot read the file") as info:
        read_openair(tmp_path / "absent.txt")
    assert info.value.path == str(tmp_path / "absent.txt")


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_mutated_lines_read_or_name_the_line(data):
    """A character inserted, deleted or replaced anywhere in the fixture: zones (never a vertex of a
    malformed coordinate: each DP that still reads is a coordinate of the grammar), or a ZoneFileError
    naming a line of the file."""
    lines = FIXTURE.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    line = lines[i]
    j = data.draw(st.integers(0, len(line)))
    char = data.draw(st.sampled_from(list("0123456789:.,NSEW -+*x\t")))
    how = data.draw(st.sampled_from(["insert", "delete", "replace"]))
    mutated = line[:j] + ("" if how == "delete" else char) + line[j + (how != "insert") :]
    text = "\n".join([*lines[:i], mutated, *lines[i + 1 :]]) + "\n"
    try:
        zf = read_openair(text, text=True)
    except ZoneFileError as err:
        assert err.line is not None and 1 <= err.line <= len(lines)
    else:
        from nfz.io.openair import _COORD

        for raw in text.splitlines():
            record, _, rest = raw.strip().partition(" ")
            if record.upper() == "DP":
                assert _COORD.fullmatch(rest.strip())
        assert all(-90 <= y <= 90 for z in zf for _, y in shapely.get_coordinates(z.geometry))
