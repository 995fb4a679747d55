"""nfz.io.geojson: round trips, properties, what is not an area, malformed documents, and the real files."""

from __future__ import annotations

import copy
import json
from datetime import UTC, datetime, time

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPolygon, Polygon

from nfz import Applicability, DailyWindow, Zone, ZoneFileError
from nfz.io import read_geojson, write_geojson, zones_to_geojson


def feature(coords, kind="Polygon", **props):
    return {"type": "Feature", "properties": props, "geometry": {"type": kind, "coordinates": coords}}


def collection(*features):
    return {"type": "FeatureCollection", "features": list(features)}


SQUARE = [[[6.0, 46.0], [6.1, 46.0], [6.1, 46.1], [6.0, 46.1], [6.0, 46.0]]]


def test_round_trip_keeps_geometry_and_properties(tmp_path):
    weekend = DailyWindow(frozenset({5, 6}), time(17), time(23, 59, 59))
    zones = [
        Zone(
            Polygon(SQUARE[0]),
            name="square",
            properties={
                "type": "R",
                "lower_m": 0.0,
                "lower_ref": "AGL",
                "upper_m": 120.0,
                "upper_ref": "AGL",
                "note": [1, 2],
            },
        ),
        Zone(
            MultiPolygon(
                [Polygon([(7, 46), (7.1, 46), (7.05, 46.1)]), Polygon([(7.2, 46), (7.3, 46), (7.25, 46.1)])]
            ),
            name="two parts",
            properties={
                "restriction": "PROHIBITED",
                "upper_m": np.inf,
                "upper_ref": "AMSL",
                "applicability": (
                    Applicability(start=datetime(2026, 1, 1, tzinfo=UTC), schedule=(weekend,)),
                ),
            },
        ),
    ]
    path = tmp_path / "zones.geojson"
    write_geojson(zones_to_geojson(zones), path)
    back = read_geojson(path)
    assert [z.name for z in back] == ["square", "two parts"] and back.format == "geojson"
    for a, b in zip(zones, back, strict=True):
        assert shapely.equals_exact(a.geometry, b.geometry, tolerance=0.0)
    assert back[0].properties["note"] == [1, 2] and back[0].properties["restriction"] == "R"
    assert back[0].properties["upper_m"] == 120.0 and back[0].properties["upper_ref"] == "AGL"
    assert "upper_m" not in back[1].properties  # unlimited is written as null: no ceiling
    assert back[1].properties["applicability"] == zones[1].properties["applicability"]


def test_limits_parsed_from_strings_and_refs_normalised():
    doc = collection(
        feature(SQUARE, name="a", lower="SFC", upper="400 ft AGL"),
        feature(
            SQUARE, name="b", lower_m=0.0, lower_ref="GND", upper_m=2895.6, upper_ref="FL", **{"class": "C"}
        ),
    )
    a, b = read_geojson(json.dumps(doc), text=True)
    assert (a.properties["lower_m"], a.properties["lower_ref"]) == (0.0, "AGL")
    assert a.properties["upper_m"] == pytest.approx(121.92) and a.properties["upper_ref"] == "AGL"
    assert (b.properties["lower_ref"], b.properties["upper_ref"], b.properties["restriction"]) == (
        "AGL",
        "AMSL",
        "C",
    )


def test_other_geometries_are_reported_not_dropped():
    doc = collection(
        feature(SQUARE, name="zone"),
        feature([6.0, 46.0], "Point", name="mast"),
        {"type": "Feature", "properties": {"name": "nothing"}, "geometry": None},
    )
    zf = read_geojson(json.dumps(doc), text=True)
    assert [z.name for z in zf] == ["zone"]
    assert [(i.kind, i.name, i.reason) for i in zf.issues] == [
        ("not-an-area", "mast", "geometry is Point"),
        ("not-an-area", "nothing", "geometry is None"),
    ]


def test_single_feature_and_invalid_policy():
    bow = feature([[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]], name="bow")
    with pytest.raises(ZoneFileError, match=r"feature #0 'bow'.*Self-intersection\[1 1\]") as info:
        read_geojson(json.dumps(bow), text=True)
    assert info.value.feature == "#0 'bow'"
    zf = read_geojson(json.dumps(bow), text=True, invalid="repair")
    assert zf.zones[0].area == pytest.approx(2.0) and zf.issues[0].kind == "repaired"
    assert len(read_geojson(json.dumps(bow), text=True, invalid="skip")) == 0


@pytest.mark.parametrize(
    ("text", "match", "where"),
    [
        (json.dumps(collection(feature(SQUARE)))[:-25], "malformed JSON", {"line": 1}),
        ('{"type": "FeatureCollection",\n "features": [\n', "malformed JSON", {"line": 3}),
        (json.dumps({"type": "Topology"}), "expected a GeoJSON FeatureCollection", {}),
        (json.dumps([1, 2]), "expected a GeoJSON FeatureCollection", {}),
        (json.dumps({"type": "FeatureCollection"}), "no 'features' list", {}),
        (json.dumps(collection({"type": "Polygon"})), "not a GeoJSON Feature", {"feature": "#0"}),
        (
            json.dumps(collection(feature([[[0, 0], [1, 1], [0, 0]]], name="two"))),
            "2 distinct points, but needs at least 3",
            {"feature": "#0 'two'"},
        ),
        (
            json.dumps(collection(feature([[[0, 0], [1, 1], [1, 1], [0, 0]]], name="two"))),
            "2 distinct points",
            {"feature": "#0 'two'"},
        ),
        (
            json.dumps(collection(feature(SQUARE), feature([[[0, 0], [float("nan"), 1], [1, 0], [0, 0]]]))),
            "non-finite",
            {"feature": "#1"},
        ),
        (
            json.dumps(collection(feature([[[0, 0], [1], [1, 0], [0, 0]]]))),
            "malformed Polygon",
            {"feature": "#0"},
        ),
        (
            json.dumps(collection(feature([[[0, 0], [0, 95], [1, 0], [0, 0]]]))),
            "outside longitude/latitude",
            {},
        ),
        (  # the example shown is the coordinate out of range (it was the one of largest |lat|)
            json.dumps(collection(feature([[[0, 0], [600, 1], [1, 80], [0, 0]]]))),
            r"outside longitude/latitude range, e.g. \(600.0, 1.0\)",
            {"feature": "#0"},
        ),
        (
            json.dumps(collection(feature(SQUARE, name="when", applicability=[{"permanent": "SOMETIMES"}]))),
            "permanent must be",
            {"feature": "#0 'when'"},
        ),
        # These raised TypeError / AttributeError (a traceback from pavnav) when read or filtered.
        (
            json.dumps(collection({**feature(SQUARE), "properties": [1]})),
            r"properties must be an object or null, but found \[1\]",
            {"feature": "#0"},
        ),
        (
            json.dumps(collection(feature(SQUARE, name="m", lower_m=[1], lower_ref="AGL"))),
            r"lower_m must be a number of metres, but found \[1\]",
            {"feature": "#0 'm'"},
        ),
        (
            json.dumps(collection(feature(SQUARE, name="a", applicability={"permanent": "NO"}))),
            "applicability must be a list",
            {"feature": "#0 'a'"},
        ),
        (
            json.dumps(collection({"type": "Feature", "properties": {}, "geometry": {"type": "Polygon"}})),
            "the Polygon geometry has no 'coordinates'",
            {"feature": "#0"},
        ),
        (collection(feature([{"a": 1}], kind="MultiPolygon")), "malformed MultiPolygon", {"feature": "#0"}),
        (
            collection(feature(SQUARE, name="up", lower="400 ft AGL", upper="100 ft AGL")),
            "floor '400 ft AGL' above its ceiling '100 ft AGL'",
            {"feature": "#0 'up'"},
        ),
        ({**collection(), "crs": "EPSG:2056"}, r"WGS84 .* crs is 'EPSG:2056'", {}),
        ({**collection(), "crs": {"properties": "x"}}, r"WGS84 .* crs is \{'properties': 'x'\}", {}),
        ({**collection(), "crs": [1]}, r"WGS84 .* crs is \[1\]", {}),
        (
            json.dumps({**collection(), "crs": {"type": "name", "properties": {"name": "EPSG:2056"}}}),
            "WGS84",
            {},
        ),
    ],
)
def test_malformed_documents_raise_zone_file_error(text, match, where):
    text = text if isinstance(text, str) else json.dumps(text)
    with pytest.raises(ZoneFileError, match=match) as info:
        read_geojson(text, text=True)
    for key, value in where.items():
        assert getattr(info.value, key) == value


def test_file_path_in_error(tmp_path):
    path = tmp_path / "cut.geojson"
    path.write_text(json.dumps(collection(feature(SQUARE)))[:40])
    with pytest.raises(ZoneFileError, match=r"cut\.geojson, line 1: malformed JSON") as info:
        read_geojson(path)
    assert info.value.path == str(path)


# ---------------------------------------------------------------------------------------------------
# Real files (skipped when ../shared/data is absent)


@pytest.mark.parametrize(
    ("filename", "count", "invalid"),
    [
        ("uk_london_nats_eaip_20221229.geojson", 39, 0),
        ("uk_nats_eaip_20221229.geojson", 924, 0),
        ("ch_lake_geneva_flyland2016.geojson", 22, 1),
        ("ch_flyland2016_openair.geojson", 315, 7),
    ],
)
def test_real_files(shared_data, filename, count, invalid):
    path = shared_data / filename
    if invalid:
        with pytest.raises(ZoneFileError, match="is invalid"):
            read_geojson(path)
    zf = read_geojson(path, invalid="repair")
    assert len(zf) == count and len(zf.issues_of("repaired")) == invalid and len(zf.issues) == invalid
    assert all(z.properties["lower_ref"] in ("AGL", "AMSL") for z in zf)
    ground = [z for z in zf if z.properties["ground_level"]]
    assert all(z.properties["lower_m"] == 0.0 and z.properties["lower_ref"] == "AGL" for z in ground)
    assert zf.metadata["metadata"]["source_repo"]


def test_crs_as_a_plain_wgs84_name_is_accepted():
    assert len(read_geojson(json.dumps({**collection(feature(SQUARE)), "crs": "EPSG:4326"}), text=True)) == 1


# ---------------------------------------------------------------------------------------------------
# Malformed JSON values (issue 11 item 4): every one a ZoneFileError naming the feature, never a TypeError


@pytest.mark.parametrize(
    ("props", "match"),
    [
        ({"applicability": [{"permanent": "NO", "schedule": [{"day": 5}]}]}, r"schedule day .* found 5"),
        ({"applicability": [{"permanent": "NO", "schedule": [{"day": [5]}]}]}, r"schedule day .*\[5\]"),
        ({"applicability": [{"permanent": "NO", "schedule": [{"day": None}]}]}, "schedule day"),
        ({"applicability": [{"permanent": "NO", "schedule": "MON"}]}, "schedule must be a list"),
        ({"applicability": [{"permanent": "NO", "schedule": 0}]}, "schedule must be a list"),
        ({"applicability": [{"permanent": True}]}, "permanent must be 'YES' or 'NO'"),
        ({"applicability": [{"permanent": "NO", "startDateTime": 5}]}, "startDateTime must be"),
        ({"applicability": [5]}, "applicability entry must be an object"),
        ({"applicability": {"permanent": "YES"}}, "applicability must be a list"),
        ({"lower_m": True}, r"lower_m must be a number of metres, but found True"),
        ({"upper_m": "high"}, r"upper_m must be a number of metres, but found 'high'"),
        ({"upper_m": [1]}, r"upper_m must be a number"),
        ({"upper_m": float("nan")}, r"upper_m must be a number"),
        ({"upper_m": 120, "upper_ref": 5}, r"upper_ref must be one of .* found 5"),
        ({"upper_m": 120, "upper_ref": "ABOVE"}, r"upper_ref must be one of .* found 'ABOVE'"),
        ({"type": ["R"]}, r"type must be a string, but found \['R'\]"),
        ({"restriction": {"x": 1}}, r"restriction must be a string"),
        ({"name": 5}, r"name must be a string, but found 5"),
        ([], r"properties must be an object or null, but found \[\]"),  # read as no properties before
        (0, r"properties must be an object or null, but found 0"),
    ],
)
def test_malformed_property_values_name_the_feature(props, match):
    bad = feature(SQUARE, **props) if isinstance(props, dict) else {**feature(SQUARE), "properties": props}
    doc = json.dumps(collection(feature(SQUARE), bad))
    with pytest.raises(ZoneFileError, match=match) as info:
        read_geojson(doc, text=True)
    assert info.value.feature is not None and info.value.feature.startswith("#1")


def test_schedule_with_a_non_list_day_is_a_usage_error_in_the_cli(tmp_path, capsys):
    """The issue's reproducer: ``pavnav zones`` printed a TypeError traceback."""
    from nfz.cli import main

    path = tmp_path / "s.geojson"
    props = {"name": "A", "applicability": [{"permanent": "NO", "schedule": [{"day": 5}]}]}
    path.write_text(json.dumps(collection(feature(SQUARE, **props))))
    code = main(["zones", str(path)])
    err = capsys.readouterr().err
    assert code != 0 and "schedule day" in err and "feature #0 'A'" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("coords", "match"),
    [
        ([[[6.0, 46.0], [6.1, 46.0], [6.1], [6.0, 46.0]]], r"at least 2 numbers, but found \[6.1\]"),
        ([[[6.0, 46.0], [6.1, 46.0], [6.1, True], [6.0, 46.0]]], "at least 2 numbers"),
        ([[[6.0, 46.0], [6.1, 46.0], ["6.1", "46.1"], [6.0, 46.0]]], "at least 2 numbers"),
        ([[[6.0, 46.0], [6.1, 46.0], [6.1, 46.1, 5.0], [6.0, 46.0]]], r"mixes positions of \[2, 3\]"),
        ([[6.0, 46.0, 6.1, 46.0]], "at least 2 numbers"),
        ([[[6.0, 46.0, 1.0], [6.1, 46.0, 1.0], [6.1, 46.1, 1.0], [6.0, 46.0, 1.0]], SQUARE[0]], "mixes"),
        ([], "non-empty list"),
        ({"a": 1}, "non-empty list"),
        ([[]], "distinct points"),
        ([[[6.0, 46.0], [6.1, 46.0], [6.1, 46.1], [6.0, 46.0]], 5], "a ring must be a list of positions"),
    ],
)
def test_malformed_positions_name_the_feature(coords, match):
    doc = json.dumps(collection(feature(coords, name="bad")))
    with pytest.raises(ZoneFileError, match=match) as info:
        read_geojson(doc, text=True)
    assert info.value.feature == "#0 'bad'"


def _json_values():
    scalars = st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=5)
    return st.recursive(
        scalars,
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
        max_leaves=8,
    )


def _paths(value, prefix=()):
    """Every path into a JSON value, the value itself first."""
    yield prefix
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, child in items:
        yield from _paths(child, (*prefix, key))


def replaced(doc, path, value):
    if not path:
        return value
    out = copy.deepcopy(doc)
    target = out
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return out


RICH = collection(
    feature(
        [[[6.0, 46.0, 5.0], [6.1, 46.0, 5.0], [6.1, 46.1, 5.0], [6.0, 46.0, 5.0]]],
        name="rich",
        type="R",
        lower="GND",
        upper_m=120.0,
        upper_ref="AGL",
        applicability=[
            {
                "permanent": "NO",
                "startDateTime": "2026-01-01T00:00:00Z",
                "schedule": [{"day": ["MON"], "startTime": "08:00:00Z", "endTime": "17:00:00Z"}],
            }
        ],
    ),
    feature([SQUARE, SQUARE], kind="MultiPolygon"),
)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_any_value_anywhere_reads_or_is_a_zone_file_error(data):
    """Each value of a rich document replaced by any JSON value: the reader returns zones or raises a
    ZoneFileError (never a TypeError, AttributeError, KeyError or a numpy/shapely error)."""
    path = data.draw(st.sampled_from(list(_paths(RICH))))
    doc = replaced(RICH, path, data.draw(_json_values()))
    try:
        zf = read_geojson(json.dumps(doc), text=True)
    except ZoneFileError as err:
        assert isinstance(err, ValueError) and str(err)
    else:
        for z in zf:
            assert not z.geometry.has_z and (z.name is None or isinstance(z.name, str))


# ---------------------------------------------------------------------------------------------------
# Z coordinates


def test_constant_z_is_recorded_not_taken_as_a_limit():
    ring = [[6.0, 46.0, 1000], [6.1, 46.0, 1000], [6.1, 46.1, 1000], [6.0, 46.0, 1000]]
    zf = read_geojson(json.dumps(collection(feature([ring], name="flat"))), text=True)
    z = zf.zones[0]
    assert not z.geometry.has_z
    assert z.geometry.equals(Polygon([p[:2] for p in ring]))
    assert z.properties["z_values_m"] == (1000.0,) and z.properties["z_range_m"] == (1000.0, 1000.0)
    assert "lower_m" not in z.properties and "upper_m" not in z.properties
    assert zf.issues == ()


def test_varying_z_or_limits_keep_only_the_range():
    sloped = [[6.0, 46.0, 1], [6.1, 46.0, 2], [6.1, 46.1, 3], [6.0, 46.0, 1]]
    flat = [[6.0, 46.0, 7], [6.1, 46.0, 7], [6.1, 46.1, 7], [6.0, 46.0, 7]]
    zf = read_geojson(
        json.dumps(collection(feature([sloped], name="s"), feature([flat], name="l", upper="400 ft AGL"))),
        text=True,
    )
    s, limited = zf.zones
    assert s.properties["z_range_m"] == (1.0, 3.0) and "z_values_m" not in s.properties
    assert limited.properties["z_range_m"] == (7.0, 7.0) and "z_values_m" not in limited.properties
    assert limited.properties["upper_m"] == pytest.approx(121.92)


def test_multipolygon_z_and_extra_coordinates():
    """A MultiPolygon with one Z per part gives both values; a 4th coordinate (GeoJSON allows more) is
    dropped and the 3rd still read as Z."""
    a = [[6.0, 46.0, 10, 99], [6.1, 46.0, 10, 99], [6.1, 46.1, 10, 99], [6.0, 46.0, 10, 99]]
    b = [[7.0, 46.0, 20, 99], [7.1, 46.0, 20, 99], [7.1, 46.1, 20, 99], [7.0, 46.0, 20, 99]]
    z = read_geojson(json.dumps(collection(feature([[a], [b]], kind="MultiPolygon"))), text=True).zones[0]
    assert isinstance(z.geometry, MultiPolygon) and not z.geometry.has_z
    assert z.properties["z_values_m"] == (10.0, 20.0)
    assert np.array_equal(np.sort(shapely.get_coordinates(z.geometry), axis=0)[0], [6.0, 46.0])


def test_non_finite_z_names_the_feature():
    ring = [[6.0, 46.0, 1], [6.1, 46.0, float("nan")], [6.1, 46.1, 1], [6.0, 46.0, 1]]
    with pytest.raises(ZoneFileError, match="non-finite Z") as info:
        read_geojson(json.dumps(collection(feature([ring], name="n"))), text=True)
    assert info.value.feature == "#0 'n'"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[" * 100_000, "nested too deeply"),  # a RecursionError before
        ('{"type": "FeatureCollection", "features": [' + "1" * 5000 + "]}", "4300 digits"),  # a ValueError
        (
            json.dumps(collection(feature(SQUARE, lower_m=10**400))),
            "lower_m must be a number",  # an OverflowError
        ),
        (
            json.dumps(collection(feature([[[6.0, 46.0], [10**400, 46.0], [6.1, 46.1], [6.0, 46.0]]]))),
            "too large",
        ),
    ],
)
def test_json_beyond_python_limits_is_a_zone_file_error(text, match):
    with pytest.raises(ZoneFileError, match=match):
        read_geojson(text, text=True)


def test_unreadable_file_is_a_zone_file_error(tmp_path):
    with pytest.raises(ZoneFileError, match="cannot read the file"):
        read_geojson(tmp_path)
