"""nfz.io.ed269: polygons and circles, units and references, applicability, errors naming the feature, and
the real InterUSS file."""

from __future__ import annotations

import copy
import json
from datetime import UTC, datetime, time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from nfz import Applicability, DailyWindow, ZoneFileError, active_at, filter_zones
from nfz.io import read_ed269, read_geojson, zones_to_geojson

GEOD = Geod(ellps="WGS84")


def limits(lower=0, upper=120, uom="M", lref="AGL", uref="AGL"):
    return {
        "uomDimensions": uom,
        "lowerLimit": lower,
        "lowerVerticalReference": lref,
        "upperLimit": upper,
        "upperVerticalReference": uref,
    }


DOC = {
    "title": "test zones made for pavnav",
    "features": [
        {
            "identifier": "CONCERT",
            "name": "evening concert",
            "type": "COMMON",
            "restriction": "PROHIBITED",
            "reason": ["OTHER"],
            "applicability": [
                {
                    "permanent": "NO",
                    "startDateTime": "2026-06-01T00:00:00.00Z",
                    "endDateTime": "2027-06-01T00:00:00.00Z",
                    "schedule": [
                        {"day": ["SAT", "SUN"], "startTime": "17:00:00.00Z", "endTime": "23:00:00.00Z"}
                    ],
                }
            ],
            "geometry": [
                {
                    **limits(0, 6259, lref="AGL", uref="AMSL"),
                    "horizontalProjection": {"type": "Circle", "center": [6.913, 46.431], "radius": 3000},
                }
            ],
        },
        {
            "identifier": "AIRPORT",
            "restriction": "REQ_AUTHORISATION",
            "applicability": [{"permanent": "YES"}],
            "geometry": [
                {
                    **limits(0, 400, uom="FT"),
                    "horizontalProjection": {
                        "type": "Polygon",
                        "coordinates": [
                            [[6.60, 46.53], [6.62, 46.53], [6.62, 46.55], [6.60, 46.55], [6.60, 46.53]]
                        ],
                    },
                },
                {
                    **limits(30, 120),
                    "horizontalProjection": {"type": "Circle", "center": [6.61, 46.54], "radius": 2500},
                },
            ],
        },
        {
            "identifier": "OPEN",
            "restriction": "NO_RESTRICTION",
            "geometry": [
                {
                    **limits(),
                    "horizontalProjection": {
                        "type": "Polygon",
                        "coordinates": [[[7.0, 46.0], [7.1, 46.0], [7.1, 46.1], [7.0, 46.0]]],
                    },
                }
            ],
        },
    ],
}


def test_read_fixture():
    zf = read_ed269(json.dumps(DOC), text=True)
    assert [z.name for z in zf] == ["CONCERT", "AIRPORT[0]", "AIRPORT[1]", "OPEN"] and zf.format == "ed269"
    concert, square, disk, _ = zf
    ring = np.asarray(concert.geometry.exterior.coords)[:-1]
    _, _, dist = GEOD.inv(np.full(len(ring), 6.913), np.full(len(ring), 46.431), ring[:, 0], ring[:, 1])
    np.testing.assert_allclose(dist, 3000.0, atol=1e-6)
    assert len(ring) == 64
    assert (concert.properties["upper_m"], concert.properties["upper_ref"]) == (6259.0, "AMSL")
    assert (
        square.properties["upper_m"] == pytest.approx(121.92) and square.properties["uomDimensions"] == "FT"
    )
    assert (disk.properties["lower_m"], disk.properties["part"], disk.properties["restriction"]) == (
        30.0,
        1,
        "REQ_AUTHORISATION",
    )
    assert square.properties["applicability"] == () and zf.metadata["title"] == "test zones made for pavnav"
    (period,) = concert.properties["applicability"]
    assert period == Applicability(
        start=datetime(2026, 6, 1, tzinfo=UTC),
        end=datetime(2027, 6, 1, tzinfo=UTC),
        schedule=(DailyWindow(frozenset({5, 6}), time(17), time(23)),),
    )


@pytest.mark.parametrize(
    ("when", "active"),
    [
        (datetime(2026, 12, 12, 17, 0, tzinfo=UTC), True),  # a Saturday, 17:00Z
        (datetime(2026, 12, 13, 22, 59, tzinfo=UTC), True),  # Sunday
        (datetime(2026, 12, 12, 16, 59, tzinfo=UTC), False),
        (datetime(2026, 12, 14, 18, 0, tzinfo=UTC), False),  # Monday
        (datetime(2027, 6, 5, 18, 0, tzinfo=UTC), False),  # a Saturday after the end date
    ],
)
def test_schedule(when, active):
    concert = read_ed269(json.dumps(DOC), text=True).zones[0]
    assert active_at(concert, when) is active
    assert active_at(read_ed269(json.dumps(DOC), text=True).zones[1], when)  # permanent


def test_round_trip_through_geojson():
    zf = read_ed269(json.dumps(DOC), text=True)
    back = read_geojson(json.dumps(zones_to_geojson(zf)), text=True)
    for a, b in zip(zf, back, strict=True):
        assert a.geometry.equals_exact(b.geometry, tolerance=0.0) and a.name == b.name
        for key in ("lower_m", "lower_ref", "upper_m", "upper_ref", "restriction"):
            assert a.properties[key] == b.properties[key]
        assert a.properties["applicability"] == b.properties.get("applicability", ())


def test_restriction_filter_default_leaves_out_no_restriction():
    zf = read_ed269(json.dumps(DOC), text=True)
    assert [z.name for z in filter_zones(zf)] == ["CONCERT", "AIRPORT[0]", "AIRPORT[1]"]
    assert [z.name for z in filter_zones(zf, restrictions=["prohibited"])] == ["CONCERT"]
    assert [z.name for z in filter_zones(zf, restrictions=["NO_RESTRICTION"])] == ["OPEN"]


def broken(path, value):
    doc = copy.deepcopy(DOC)
    target = doc
    for key in path[:-1]:
        target = target[key]
    if value is None:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return json.dumps(doc)


@pytest.mark.parametrize(
    ("text", "match", "feature"),
    [
        (json.dumps(DOC)[:-40], "malformed JSON", None),
        (json.dumps({"title": "x"}), "'features'", None),
        (broken(["features", 1, "geometry"], []), "non-empty 'geometry'", "#1 'AIRPORT'"),
        (broken(["features", 1, "geometry", 0, "uomDimensions"], "NM"), "uomDimensions", "#1 'AIRPORT'"),
        (
            broken(["features", 1, "geometry", 0, "upperVerticalReference"], "WGS84"),
            "upperVertical",
            "#1 'AIRPORT'",
        ),
        (broken(["features", 1, "geometry", 0, "lowerLimit"], None), "lowerLimit", "#1 'AIRPORT'"),
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "radius"], -5),
            "positive radius",
            "#0 'CONCERT'",
        ),
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "type"], "Ellipse"),
            "Ellipse",
            "#0 'CONCERT'",
        ),
        (
            broken(
                ["features", 1, "geometry", 0, "horizontalProjection", "coordinates"],
                [[[6.6, 46.5], [6.7, 46.5]]],
            ),
            "2 distinct points",
            "#1 'AIRPORT'",
        ),
        (
            broken(
                ["features", 1, "geometry", 0, "horizontalProjection", "coordinates"],
                [[[6.6, 46.5], [6.7, float("nan")], [6.7, 46.6], [6.6, 46.5]]],
            ),
            "non-finite",
            "#1 'AIRPORT'",
        ),
        (
            broken(["features", 0, "applicability", 0, "schedule", 0, "day"], ["FUNDAY"]),
            "FUNDAY",
            "#0 'CONCERT'",
        ),
        (
            broken(["features", 0, "applicability", 0, "schedule", 0, "startEvent"], "NOON"),
            "startEvent must be one of",
            "#0 'CONCERT'",
        ),
        (broken(["features", 0, "applicability", 0, "endDateTime"], "soon"), "endDateTime", "#0 'CONCERT'"),
        (broken(["features", 0, "applicability", 0, "permanent"], "MAYBE"), "permanent", "#0 'CONCERT'"),
        # These crashed in shapely (centre off the globe, infinite radius) or were kept silently (NaN
        # limit: the zone then applied at no altitude; floor above ceiling).
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "center"], [6.6, 95.0]),
            r"\|lat\| <= 90.*95.0",
            "#0 'CONCERT'",
        ),
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "radius"], float("inf")),
            "positive radius",
            "#0 'CONCERT'",
        ),
        (
            broken(["features", 1, "geometry", 0, "lowerLimit"], float("nan")),
            "lowerLimit must be",
            "#1 'AIRPORT'",
        ),
        (broken(["features", 1, "geometry", 0, "lowerLimit"], 5000), "is above upperLimit", "#1 'AIRPORT'"),
        # AttributeError and GEOSException (tracebacks) before: a schedule entry that is not an object, and
        # a hole whose first vertex is NaN (GEOS: not a closed ring).
        (
            broken(["features", 0, "applicability", 0, "schedule"], ["SAT"]),
            "schedule must be a list",
            "#0 'CONCERT'",
        ),
        (
            broken(
                ["features", 1, "geometry", 0, "horizontalProjection", "coordinates"],
                [
                    [[6.6, 46.5], [6.7, 46.5], [6.7, 46.6], [6.6, 46.5]],
                    [[float("nan"), 46.51], [6.62, 46.51], [6.62, 46.52], [6.61, 46.52]],
                ],
            ),
            "LinearRing",
            "#1 'AIRPORT'",
        ),
        # Unchecked JSON types (issue 11 item 4): a TypeError or a silent True == 1 before.
        (
            broken(["features", 0, "applicability", 0, "schedule", 0, "day"], 5),
            "schedule day",
            "#0 'CONCERT'",
        ),
        (broken(["features", 0, "applicability"], {"permanent": "YES"}), "must be a list", "#0 'CONCERT'"),
        (
            broken(["features", 1, "geometry", 0, "upperLimit"], True),
            "upperLimit must be a number",
            "#1 'AIRPORT'",
        ),
        (
            broken(["features", 1, "geometry", 0, "upperLimit"], [400]),
            "upperLimit must be a number",
            "#1 'AIRPORT'",
        ),
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "radius"], True),
            "radius must be a number",
            "#0 'CONCERT'",
        ),
        (
            broken(["features", 0, "geometry", 0, "horizontalProjection", "center"], [6.6]),
            "Circle center: a position must be a list of at least 2 numbers",
            "#0 'CONCERT'",
        ),
        (broken(["features", 1, "restriction"], ["NO"]), r"restriction must be a string", "#1 'AIRPORT'"),
        (broken(["features", 1, "identifier"], 7), "identifier .* must be a string, but found 7", "#1 7"),
        # Positions of mixed dimension (with and without an altitude).
        (
            broken(
                ["features", 1, "geometry", 0, "horizontalProjection", "coordinates"],
                [[[6.6, 46.5], [6.7, 46.5, 10.0], [6.7, 46.6], [6.6, 46.5]]],
            ),
            r"mixes positions of \[2, 3\]",
            "#1 'AIRPORT'",
        ),
        (
            broken(
                ["features", 1, "geometry", 0, "horizontalProjection", "coordinates"],
                [
                    [[6.6, 46.5, 1.0], [6.7, 46.5, 1.0], [6.7, 46.6, 1.0], [6.6, 46.5, 1.0]],
                    [[6.61, 46.51]] * 4,
                ],
            ),
            "mix positions with and without an altitude",
            "#1 'AIRPORT'",
        ),
    ],
)
def test_malformed_documents_name_the_feature(text, match, feature):
    with pytest.raises(ZoneFileError, match=match) as info:
        read_ed269(text, text=True)
    assert info.value.feature == feature


def test_real_interuss_file(shared_data):
    zf = read_ed269(shared_data / "ch_interuss_geo_awareness_synthetic.ed269.json")
    assert len(zf) == 10 and not zf.issues
    by = {z.name: z for z in zf}
    assert by["Flugplatz Reichenbach[2]"].properties["lower_m"] == 100.0
    assert by["Gantrisch Nature Park"].properties["upper_m"] == pytest.approx(250 * 0.3048)
    concert = by["Montreux Concert Area"]
    assert active_at(concert, datetime(2022, 12, 10, 18, tzinfo=UTC))  # Saturday evening, in the date range
    assert not active_at(concert, datetime(2026, 12, 12, 18, tzinfo=UTC))  # its date range has ended
    # The airport's three layers: only the 0-120 m one applies to a flight at 20 m AGL.
    low = filter_zones([z for z in zf if z.name.startswith("Lausanne")], altitude=20)
    assert [z.name for z in low] == ["Lausanne Airport[0]"]


def test_circle_over_the_antimeridian_stays_small():
    """Geodesic points past 180 came back wrapped to -180: a 1 km circle spanned the globe."""
    doc = broken(["features", 0, "geometry", 0, "horizontalProjection", "center"], [179.999, -17.0])
    z = read_ed269(doc, text=True).zones[0]
    x0, _, x1, _ = z.geometry.bounds
    assert x1 - x0 < 0.1 and x1 > 180.0


def test_altitudes_in_the_geometry_are_dropped_not_taken_as_limits():
    """ED-269 limits come from lowerLimit/upperLimit; a third coordinate is kept only as ``z_range_m``."""
    ring = [
        [6.60, 46.53, 500],
        [6.62, 46.53, 500],
        [6.62, 46.55, 510],
        [6.60, 46.55, 500],
        [6.60, 46.53, 500],
    ]
    doc = json.loads(broken(["features", 1, "geometry", 0, "horizontalProjection", "coordinates"], [ring]))
    doc["features"][0]["geometry"][0]["horizontalProjection"]["center"] = [6.913, 46.431, 372.0]
    zf = read_ed269(json.dumps(doc), text=True)
    plain = read_ed269(json.dumps(DOC), text=True)
    for z, p in zip(zf, plain, strict=True):
        assert not z.geometry.has_z and z.geometry.equals_exact(p.geometry, 0.0)
        assert (z.properties["lower_m"], z.properties["upper_m"]) == (
            p.properties["lower_m"],
            p.properties["upper_m"],
        )
        assert "z_values_m" not in z.properties  # ED-269 zones always have limits
    assert zf.zones[0].properties["z_range_m"] == (372.0, 372.0)
    assert zf.zones[1].properties["z_range_m"] == (500.0, 510.0)
    assert "z_range_m" not in zf.zones[2].properties


def _paths(value, prefix=()):
    yield prefix
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, child in items:
        yield from _paths(child, (*prefix, key))


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=8,
)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(list(_paths(DOC))[1:]), JSON_VALUES)
def test_any_value_anywhere_reads_or_is_a_zone_file_error(path, value):
    """Each value of the fixture replaced by any JSON value: zones, or a ZoneFileError, nothing else."""
    doc = copy.deepcopy(DOC)
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    try:
        zf = read_ed269(json.dumps(doc), text=True)
    except ZoneFileError as err:
        assert isinstance(err, ValueError) and str(err)
    else:
        assert all(not z.geometry.has_z for z in zf)
