"""nfz.trips: real city pairs on the bundled Swiss, UK and ED-269 files, endpoints inside zones, flight
windows, and the sanity checks (swapped or out-of-coverage endpoints, lon/lat given to nfz.plan)."""

from __future__ import annotations

import functools
import json
import shlex
import warnings
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import Transformer
from shapely.geometry import LineString

import nfz
from nfz import (
    Applicability,
    EndpointInZoneError,
    InvalidArgumentError,
    OutsideCoverageError,
    Zone,
    check_lonlat_route,
)
from nfz.cli import main
from nfz.io import read_geojson, read_zones, zones_to_geojson
from nfz.trips import LonLatWarning, check_coverage

from .conftest import SHARED_DATA

CITY = {
    "Zurich": (8.5402, 47.3782),
    "Bern": (7.4391, 46.9488),
    "Basel": (7.5886, 47.5596),
    "EPFL": (6.5668, 46.5191),
    "Geneva": (6.1432, 46.2044),
    "Lausanne": (6.6323, 46.5197),
    "Luzern": (8.3093, 47.0502),
    "Winterthur": (8.7241, 47.5001),
    "St. Gallen": (9.3767, 47.4245),
    "Solothurn": (7.5372, 47.2088),
    "Yverdon": (6.6411, 46.7785),
    "Fribourg": (7.1620, 46.8065),
    "Lugano": (8.9511, 46.0037),
    "Locarno": (8.7957, 46.1709),
    "Sion": (7.3606, 46.2331),
    "Martigny": (7.0717, 46.1028),
    "Bulle": (7.0573, 46.6193),
    "Heathrow": (-0.4543, 51.4700),
    "London City": (0.0553, 51.5048),
    "Staines": (-0.5100, 51.4340),
    "Barking": (0.0810, 51.5360),
    "Manchester": (-2.2426, 53.4808),
    "Manchester Airport": (-2.2750, 53.3588),
    "Birmingham": (-1.8904, 52.4862),
    "Coventry": (-1.5197, 52.4068),
    "Gatwick": (-0.1821, 51.1537),
    "Brighton": (-0.1372, 50.8225),
    "Edinburgh": (-3.1883, 55.9533),
    "Glasgow": (-4.2518, 55.8642),
    "Ouchy": (6.6267, 46.5076),
    "Montreux": (6.9106, 46.4312),
    "Vevey": (6.8419, 46.4628),
}
CH, UK, LDN, ED = (
    "ch_flyland2016.openair.txt",
    "uk_nats_eaip_20221229.geojson",
    "uk_london_nats_eaip_20221229.geojson",
    "ch_interuss_geo_awareness_synthetic.ed269.json",
)
MONDAY = datetime(2023, 1, 9, 10, tzinfo=UTC)  # within the ED-269 file's validity (2022-06-15 .. 2023-06-15)
SATURDAY_EVENING = datetime(2023, 1, 7, 17, 30, tzinfo=UTC)
#: (file, from, to, profile, authorised, options): with the authorisations, each trip plans; without them
#: (when there are some) it is refused, naming the first of them.  ``low`` is a 120 m AGL flight over ground
#: between 400 and 900 m AMSL (the Swiss plateau), so TMAs with higher floors are not obstacles.
PAIRS = [
    (CH, "Zurich", "Bern", "pav-atc", (), {}),
    (CH, "Zurich", "Basel", "pav-atc", (), {}),
    (CH, "Luzern", "Zurich", "pav-atc", (), {}),
    (CH, "Basel", "Bern", "pav-atc", (), {}),
    (CH, "Solothurn", "Bern", "pav-atc", (), {}),
    (CH, "Fribourg", "Bern", "pav-atc", (), {}),
    (CH, "Lugano", "Locarno", "pav-atc", (), {}),
    (CH, "Sion", "Martigny", "pav-atc", (), {}),
    (CH, "Bern", "EPFL", "pav-atc", ("LAUSANNE LA  FF 123.2",), {}),
    (CH, "Geneva", "Lausanne", "pav-atc", ("LAUSANNE LA  FF 123.2",), {}),
    (CH, "Winterthur", "Zurich", "pav-atc", ("WINTERTHUR FF 134.975",), {}),
    (CH, "St. Gallen", "Winterthur", "pav-atc", ("WINTERTHUR FF 134.975",), {}),
    (CH, "Yverdon", "Lausanne", "pav-atc", ("YVERDON LE FF 131.125", "LAUSANNE LA  FF 123.2"), {}),
    (CH, "Bulle", "Fribourg", "pav-atc", ("GRUYERES FF 124.675",), {}),
    (
        CH,
        "Zurich",
        "Bern",
        "drone-open",
        ("DUEBENDOR CTR 118.975", "ZURICH 1 CTR 118.1", "BERN CTR 121.025"),
        {"low": True},
    ),
    (LDN, "Staines", "Barking", "drone-open", (), {}),
    (LDN, "Heathrow", "London City", "pav-atc", ("EG RU128A LONDON HEATHROW", "EG RU135A LONDON CITY"), {}),
    (UK, "Manchester", "Birmingham", "pav-atc", (), {}),
    (UK, "Manchester Airport", "Manchester", "pav-atc", ("EG RU308A MANCHESTER",), {}),
    (UK, "Birmingham", "Coventry", "drone-open", (), {}),
    (UK, "Gatwick", "Brighton", "pav-atc", ("EG RU132A LONDON GATWICK",), {}),
    (UK, "Edinburgh", "Glasgow", "pav-atc", (), {}),
    (ED, "Vevey", "Lausanne", "drone-open", (), {}),
    (ED, "Ouchy", "Montreux", "drone-open", ("MONTREUX Wildlife Preserve",), {"departure": MONDAY}),
    (ED, "EPFL", "Vevey", "strict", (), {"departure": MONDAY}),
]


@functools.cache
def _zones(name: str) -> nfz.ZoneFile:
    return read_zones(SHARED_DATA / name, invalid="repair")


def assert_clear(route: nfz.GeoRoute, zones: tuple[Zone, ...], margin: float) -> None:
    """The route keeps ``margin`` metres from every zone, measured in an azimuthal equidistant frame of
    its own (centred on the route's mean, not the planner's frame) with GEOS distances, zone edges
    straight in degrees (split every 0.005 degree); and it never enters one (check_lonlat_route, tm)."""
    wp = route.waypoints
    lon0, lat0 = wp.mean(axis=0)
    crs = f"+proj=aeqd +lat_0={float(lat0)!r} +lon_0={float(lon0)!r} +datum=WGS84 +units=m +no_defs"
    tr = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    line = LineString(np.column_stack(tr.transform(wp[:, 0], wp[:, 1])))
    box = shapely.box(*wp.min(axis=0) - 0.05, *wp.max(axis=0) + 0.05)
    near = [z for z in zones if z.geometry.intersects(box)]
    for z in near:
        metric = shapely.transform(
            shapely.segmentize(z.geometry, 0.005), lambda c: np.column_stack(tr.transform(c[:, 0], c[:, 1]))
        )
        assert metric.distance(line) >= margin * (1 - 2e-3), (z.name, metric.distance(line))
    check_lonlat_route(wp, zones, tolerance=0.0)


@pytest.mark.parametrize(
    ("file", "a", "b", "profile", "authorised", "extra"), PAIRS, ids=[f"{p[1]}-{p[2]}-{p[3]}" for p in PAIRS]
)
def test_city_pairs_plan_and_keep_clear_of_the_remaining_obstacles(
    shared_data, file, a, b, profile, authorised, extra
):
    zf = _zones(file)
    zones = nfz.filter_zones(zf, altitude=120, ground=(400, 900)) if extra.get("low") else zf
    departure = extra.get("departure")
    kw = {"margin": 150.0, "profile": profile, "departure": departure}
    if authorised:
        with pytest.raises(EndpointInZoneError) as info:
            nfz.plan_lonlat(CITY[a], CITY[b], zones, **kw)
        assert authorised[0] in str(info.value) and "authorised=" in str(info.value)
    route = nfz.plan_lonlat(CITY[a], CITY[b], zones, authorised=authorised, **kw)
    window = None if departure is None else route.info["window"]
    remaining = nfz.obstacles(zones, profile=profile, authorised=authorised, window=window)
    assert route.info["obstacles"] >= len(remaining) > 0  # a window as long as the flight, or longer
    assert_clear(route, remaining, 150.0)
    straight = nfz.LocalFrame.between(CITY[a], CITY[b]).distance([CITY[b]])[0] * 2
    assert straight * 0.999 <= route.geodesic_length <= straight * 1.6


def test_the_profile_changes_the_obstacles(shared_data):
    """Zurich to Bern: under ``strict`` the start lies within the margin of a class D CTR; ``pav-atc``
    lets the route cross the CTRs; the danger areas and airfields stay obstacles."""
    zf = _zones(CH)
    with pytest.raises(EndpointInZoneError, match=r"DUEBENDOR CTR 118.975' \(controlled: class D CTR\)"):
        nfz.plan_lonlat(CITY["Zurich"], CITY["Bern"], zf, margin=150, profile="strict")
    kept = {nfz.describe(z).category for z in nfz.obstacles(zf, profile="pav-atc")}
    assert kept == {"prohibited", "restricted", "danger", "requires-authorisation"}


def test_window_mid_flight_zone_is_avoided_and_an_inactive_one_is_not():
    """A box on the straight line, active only from 5 to 10 minutes after departure, is reached about 8
    minutes into a 16-minute flight: avoided.  The same box active only before departure, or only after
    arrival, is not an obstacle, and the route goes straight through."""
    start, goal = (6.50, 46.50), (6.70, 46.50)  # 15.3 km, 17 minutes at 15 m/s
    box = [(6.59, 46.49), (6.61, 46.49), (6.61, 46.51), (6.59, 46.51)]
    t = datetime(2026, 12, 14, 12, tzinfo=UTC)

    def zone(lo, hi):
        period = Applicability(start=t + timedelta(minutes=lo), end=t + timedelta(minutes=hi))
        return Zone(box, name="event", properties={"restriction": "PROHIBITED", "applicability": (period,)})

    mid = nfz.plan_lonlat(start, goal, [zone(5, 10)], margin=100, departure=t)
    assert mid.geodesic_length > 15_400 and mid.info["obstacles"] == 1
    assert_clear(mid, (zone(5, 10),), 100.0)
    for lo, hi in ((-30, -1), (40, 60)):
        free = nfz.plan_lonlat(start, goal, [zone(lo, hi)], margin=100, departure=t)
        assert free.info["obstacles"] == 0 and len(free.metric) == 2  # straight through
    # Without a departure the zone's times are ignored: it is an obstacle.
    assert nfz.plan_lonlat(start, goal, [zone(40, 60)], margin=100, profile="strict").info["obstacles"] == 1


def test_window_grows_until_route_and_window_agree():
    """A permanent wall forces a detour; a second zone on the detour becomes active after the straight
    flight would have landed but before the detour lands: the first round misses it, the second avoids
    it, and the route's own window lies inside the window its obstacles were chosen for."""
    start, goal = (6.50, 46.50), (6.70, 46.50)
    t = datetime(2026, 12, 14, 12, tzinfo=UTC)
    wall = Zone([(6.595, 46.44), (6.605, 46.44), (6.605, 46.56), (6.595, 46.56)], name="wall")
    late = Applicability(start=t + timedelta(minutes=17, seconds=30))
    north = Zone(
        [(6.58, 46.555), (6.62, 46.555), (6.62, 46.60), (6.58, 46.60)],
        name="late",
        properties={"restriction": "PROHIBITED", "applicability": (late,)},
    )
    straight = nfz.plan_lonlat(start, goal, [wall], margin=100)  # around the north end of the wall
    assert straight.waypoints[:, 1].max() > 46.56 and straight.geodesic_length / 15 > 17.5 * 60
    route = nfz.plan_lonlat(start, goal, [wall, north], margin=100, departure=t)
    assert route.info["window_rounds"] >= 2 and route.info["obstacles"] == 2
    assert_clear(route, (wall, north), 100.0)
    assert route.info["window"][1] == t + timedelta(seconds=route.geodesic_length / 15.0)


def test_sun_events_of_an_ed269_file_are_read_and_evaluated(tmp_path):
    """A zone active from sunset to sunrise (ED-269 events): an obstacle for an evening flight in
    December at Lausanne (sunset near 15:45 UTC), not for a midday one."""
    doc = {
        "features": [
            {
                "identifier": "NIGHT",
                "restriction": "PROHIBITED",
                "applicability": [
                    {"permanent": "NO", "schedule": [{"day": "ANY", "startEvent": "SS", "endEvent": "SR"}]}
                ],
                "geometry": [
                    {
                        "uomDimensions": "M",
                        "lowerLimit": 0,
                        "lowerVerticalReference": "AGL",
                        "upperLimit": 120,
                        "upperVerticalReference": "AGL",
                        "horizontalProjection": {"type": "Circle", "center": [6.6, 46.5], "radius": 1000},
                    }
                ],
            }
        ]
    }
    path = tmp_path / "night.ed269.json"
    path.write_text(json.dumps(doc))
    zf = read_zones(path)
    (z,) = zf.zones
    noon, evening = datetime(2026, 12, 14, 12, tzinfo=UTC), datetime(2026, 12, 14, 17, tzinfo=UTC)
    assert not nfz.active_at(z, noon) and nfz.active_at(z, evening)
    base = ["plan", str(path), "--from", "6.55,46.5", "--to", "6.65,46.5", "--margin", "50"]
    for when in (noon, evening):
        assert main([*base, "--time", when.isoformat()]) == 0
    routes = {
        when: nfz.plan_lonlat((6.55, 46.5), (6.65, 46.5), zf, margin=50, departure=when)
        for when in (noon, evening)
    }
    assert routes[noon].info["obstacles"] == 0 and routes[evening].info["obstacles"] == 1
    # Written as GeoJSON and read back, the events survive.
    again = read_geojson(json.dumps(zones_to_geojson(zf)), text=True).zones[0]
    assert again.properties["applicability"] == z.properties["applicability"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_cli_endpoint_in_zone_names_zone_category_and_flag(shared_data, capsys):
    code, out, err = run(
        capsys, "plan", str(shared_data / CH), "--invalid", "repair", "--from", "7.4391,46.9488",
        "--to", "7.5372,47.2088",
    )  # fmt: skip
    assert code == 2 and out == ""
    assert "--from (7.4391, 46.9488) lies inside zone 'BERN CTR 121.025' (controlled: class D CTR)" in err
    assert "add --authorised 'BERN CTR 121.025'" in err and "(or --profile pav-atc)" in err
    code, out, err = run(
        capsys, "plan", str(shared_data / CH), "--invalid", "repair", "--from", "7.4391,46.9488",
        "--to", "7.5372,47.2088", "--profile", "pav-atc",
    )  # fmt: skip
    assert code == 0 and "obstacles of 315 zones" in out, err


def test_cli_swapped_coordinates_are_refused(shared_data, capsys):
    """The issue's case: lat,lon given on the London file planned 66 km with exit 0."""
    code, out, err = run(
        capsys, "plan", str(shared_data / LDN), "--from", "51.434,-0.51", "--to", "51.536,0.081"
    )
    assert code == 2 and out == ""
    assert "--from (51.434, -0.51) looks like LAT,LON" in err and "(-0.51, 51.434) lies inside" in err


def test_latitude_beyond_90_suggests_the_swap():
    with pytest.raises(
        OutsideCoverageError, match=r"`start` must be \(lon, lat\).*did you mean \(91.4, -0.51\)"
    ):
        check_coverage({"start": (-0.51, 91.4)}, None)


def test_cli_outside_coverage_refused_unless_allowed(shared_data, capsys):
    """Munich to Augsburg on the Swiss file: refused (exit 2); with --allow-outside a warning, exit 0."""
    base = [
        "plan",
        str(shared_data / CH),
        "--invalid",
        "repair",
        "--from",
        "11.576,48.137",
        "--to",
        "10.898,48.371",
    ]
    code, out, err = run(capsys, *base)
    assert (
        code == 2
        and out == ""
        and "lies outside the zone file's coverage" in err
        and "--allow-outside" in err
    )
    code, out, err = run(capsys, *base, "--allow-outside")
    assert code == 0 and "pavnav: warning: --from (11.576, 48.137) lies outside" in err and "km" in out


def test_cli_unknown_authorisation_and_profile(shared_data, capsys):
    base = [
        "plan",
        str(shared_data / CH),
        "--invalid",
        "repair",
        "--from",
        "7.4391,46.9488",
        "--to",
        "7.5372,47.2088",
    ]
    code, _, err = run(capsys, *base, "--authorised", "BERN CTR")
    assert code == 2 and "--authorised 'BERN CTR' matches no zone" in err and "'BERN CTR 121.025'" in err
    code, _, err = run(capsys, *base, "--time", "2026-12-14T12:00Z", "--speed", "0")
    assert code == 2 and "--speed must be a positive number of m/s, but found 0.0" in err
    with pytest.raises(SystemExit) as info:
        main([*base, "--profile", "drone"])
    assert info.value.code == 2 and "invalid choice: 'drone'" in capsys.readouterr().err


def test_plan_warns_on_lonlat_with_a_metric_margin():
    box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)])
    with pytest.warns(LonLatWarning, match="use nfz.plan_lonlat"), pytest.raises(EndpointInZoneError):
        nfz.plan((6.59, 46.51), (6.63, 46.51), [box], margin=150)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LonLatWarning)
        nfz.plan((0, 5), (3000, 5), [[(1000, 0), (2000, 0), (2000, 10)]], margin=150)  # metres: no warning
        nfz.plan_lonlat((6.59, 46.51), (6.63, 46.51), [box], margin=150)


def test_bad_speed_and_departure():
    box = [Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52)])]
    with pytest.raises(InvalidArgumentError, match=r"`speed` must be a positive number of m/s, but found 0"):
        nfz.plan_lonlat((6.5, 46.5), (6.7, 46.5), box, departure=MONDAY, speed=0)
    with pytest.raises(InvalidArgumentError, match=r"`start` must be a \(lon, lat\) point, but found 'Bern'"):
        nfz.plan_lonlat("Bern", (6.7, 46.5), box, departure=MONDAY)
    with pytest.raises(InvalidArgumentError, match="`departure` must be timezone-aware"):
        nfz.plan_lonlat((6.5, 46.5), (6.7, 46.5), box, departure=datetime(2026, 1, 1))


def test_readme_zurich_to_bern_command_runs(shared_data, capsys):
    """The README's one-command trip, as written (the data path rewritten to this checkout's)."""
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    found = [ln for ln in text.splitlines() if ln.startswith("pavnav plan") and "8.5402,47.3782" in ln]
    assert found, "the README has no Zurich to Bern command"
    argv = shlex.split(found[0].split("#")[0])[1:]
    argv = [str(shared_data / Path(a).name) if a.endswith(".openair.txt") else a for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 0 and "--profile" in argv and "km" in out, err


def test_cli_restrictions_by_category(shared_data, capsys):
    """`--restrictions P,R,D` on the Swiss file keeps the class D control zones (raw code D), and says
    so; the categories select by meaning: Zurich to Bern then plans, clear of every kept zone."""
    base = ["plan", str(shared_data / CH), "--invalid", "repair", "--from", "8.5402,47.3782"]
    base += ["--to", "7.4391,46.9488"]
    code, out, err = run(capsys, *base, "--restrictions", "P,R,D")
    assert code == 2 and "zone 'DUEBENDOR CTR 118.975' (controlled: class D CTR)" in err
    assert (
        "--restrictions 'D' selects the zones whose raw code is D, here of categories ['controlled']" in err
    )
    code, out, err = run(capsys, *base, "--restrictions", "prohibited,restricted,danger")
    assert code == 0 and "km" in out and "--restrictions" not in err, err
    kept = nfz.filter_zones(_zones(CH), restrictions=["prohibited", "restricted", "danger"])
    assert {nfz.semantics.describe(z).category for z in kept} == {"prohibited", "restricted", "danger"}
    route = nfz.plan_lonlat(CITY["Zurich"], CITY["Bern"], kept, margin=150)
    assert f"{route.length / 1e3:.2f} km" in out
    assert_clear(route, kept, 150.0)
    code, _, err = run(capsys, *base, "--restrictions", "forbidden")
    assert code == 2 and "its categories ['prohibited', 'restricted', 'danger'," in err


def test_api_swapped_coordinates_are_refused():
    """nfz.plan_lonlat (with or without a profile) refuses lat,lon endpoints whose swap lies among the
    zones: the issue's London case planned 66 km in the Indian Ocean through the API."""
    zones = _zones(LDN)
    for extra in ({}, {"profile": "drone-open"}, {"authorised": ["danger"]}):
        with pytest.raises(OutsideCoverageError, match=r"`start` \(51.434, -0.51\) looks like LAT,LON"):
            nfz.plan_lonlat((51.434, -0.51), (51.536, 0.081), zones, margin=150, **extra)
    far = nfz.plan_lonlat((11.576, 48.137), (11.6, 48.2), tuple(zones), margin=150)  # outside: plans
    assert len(far.turns) == 2  # nothing in the way


def test_geodataframe_in_another_crs_with_a_profile_is_reprojected():
    """A GeoDataFrame in British National Grid with `profile=`: the zones were read in metres as
    degrees, so the route flew straight through London's zones (42.59 km instead of 44.53 km)."""
    gpd = pytest.importorskip("geopandas", reason="the optional `gis` extra is not installed")
    zones = _zones(LDN)
    frame = gpd.GeoDataFrame.from_features(zones, crs="EPSG:4326").to_crs("EPSG:27700")
    start, goal = CITY["Staines"], CITY["Barking"]
    plain = nfz.plan_lonlat(start, goal, zones, margin=150, profile="drone-open")
    route = nfz.plan_lonlat(start, goal, frame, margin=150, profile="drone-open")
    assert route.length == pytest.approx(plain.length, rel=1e-6) and route.info["obstacles"] == 39
    assert_clear(route, tuple(zones), 150.0)


def test_cli_written_obstacles_are_those_planned_around(shared_data, tmp_path, capsys):
    """With --time the GeoJSON said 9 obstacles (the zones before the flight window) while the summary
    said 8; both are now the zones the route was planned around, and the zones crossed are recorded."""
    out_path = tmp_path / "r.geojson"
    code, out, err = run(
        capsys, "plan", str(shared_data / ED), "--from", "6.8430,46.4628", "--to", "6.6323,46.5197",
        "--profile", "drone-open", "--time", "2023-01-09T10:00Z", "-o", str(out_path),
    )  # fmt: skip
    assert code == 0, err
    props = json.loads(out_path.read_text())["properties"]
    zones = _zones(ED)
    window = tuple(datetime.fromisoformat(t) for t in props["window"])
    expected = nfz.obstacles(zones, profile="drone-open", window=window)
    assert props["obstacles"] == len(expected) and f" {len(expected)} obstacles of 10 zones" in out
    assert len(expected) < len(nfz.obstacles(zones, profile="drone-open"))  # the window matters here
    assert props["profile"] == "drone-open" and props["time"] == "2023-01-09T10:00:00+00:00"


def test_cli_quiet_silences_the_outside_coverage_warning(shared_data, capsys):
    code, out, err = run(
        capsys, "plan", str(shared_data / CH), "--invalid", "repair", "--from", "11.576,48.137",
        "--to", "10.898,48.371", "--allow-outside", "-q",
    )  # fmt: skip
    assert code == 0 and out == "" and err == ""


def test_plot_draws_only_the_obstacles_as_walls(shared_data, tmp_path, capsys):
    """The --plot map filled every zone red, so a pav-atc route seemed to fly through the control zones
    it may cross; those are now outlines (the passable set: every controlled zone, no obstacle)."""
    from nfz._clitrips import passable_zones

    zones = _zones(CH)
    route = nfz.plan_lonlat(CITY["Zurich"], CITY["Bern"], zones, margin=150, profile="pav-atc")
    passable = passable_zones(route, list(zones))
    controlled = {id(z) for z in zones if nfz.semantics.describe(z).category == "controlled"}
    assert passable == controlled and len(passable) == len(zones) - route.info["obstacles"]
    assert not passable & {id(z) for z in route.zones}
    assert passable_zones(nfz.plan_lonlat(CITY["Zurich"], CITY["Bern"], [], margin=150), list(zones)) == set()
    png = tmp_path / "map.png"
    code, out, err = run(
        capsys, "plan", str(shared_data / CH), "--invalid", "repair", "--profile", "pav-atc", "-q",
        "--from", "8.5402,47.3782", "--to", "7.4391,46.9488", "--plot", str(png),
    )  # fmt: skip
    assert code == 0 and out == "" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", err


def test_a_bad_speed_is_refused_even_without_a_departure(shared_data, capsys):
    """`--speed nan` (or speed=-1 in the API) without a departure was silently ignored."""
    box = [Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52)])]
    for speed in (-1.0, float("nan"), 0):
        with pytest.raises(InvalidArgumentError, match=r"`speed` must be a positive number of m/s"):
            nfz.plan_lonlat((6.5, 46.5), (6.7, 46.5), box, speed=speed)
        with pytest.raises(InvalidArgumentError, match=r"`speed` must be a positive number of m/s"):
            nfz.plan_lonlat((6.5, 46.5), (6.7, 46.5), box, profile="strict", speed=speed)
    code, out, err = run(
        capsys,
        "plan",
        str(shared_data / LDN),
        "--from",
        "-0.51,51.434",
        "--to",
        "0.081,51.536",
        "--speed",
        "nan",
    )
    assert code == 2 and out == "" and "--speed must be a positive number of m/s, but found nan" in err


def test_no_route_is_told_in_lonlat_with_the_profile(shared_data, capsys):
    """Zurich to Bern as an open-category drone with the control zones authorised but no --altitude:
    the TMAs wall it off.  The message showed the local frame's metres ("goal (-41743.50..., ...)");
    it now shows the endpoints as given, the profile's obstacle count and the --altitude hint."""
    ctrs = ["DUEBENDOR CTR 118.975", "ZURICH 1 CTR 118.1", "BERN CTR 121.025", "ZURICH 4C TMA 118.1"]
    ctrs.append("BERN 1 TMA 121.025")
    with pytest.raises(nfz.NoPathError) as info:
        nfz.plan_lonlat(
            CITY["Zurich"], CITY["Bern"], _zones(CH), margin=150, profile="drone-open", authorised=ctrs
        )
    text = str(info.value)
    assert "`goal` (7.4391, 46.9488) is not reachable from `start` (8.5402, 47.3782)" in text
    assert "under profile 'drone-open' 300 of 315 zones are obstacles" in text
    argv = ["plan", str(shared_data / CH), "--invalid", "repair", "-q", "--profile", "drone-open"]
    argv += ["--from", "8.5402,47.3782", "--to", "7.4391,46.9488", *(f"--authorised={c}" for c in ctrs)]
    code, out, err = run(capsys, *argv)
    assert code == 1 and out == "" and "(7.4391, 46.9488) is not reachable" in err
    assert err.rstrip().endswith("--altitude (with --ground) leaves out the zones above or below the flight")


def test_cli_authorisation_of_a_zone_left_out_by_altitude_is_no_error(shared_data, tmp_path, capsys):
    """'BALE PART L CTR 118.3' is in the file but above a 120 m flight over 370-1700 m ground: the
    command said it "matches no zone" (exit 2, with the API's `authorised`); it is now simply not needed.
    A mistyped name is still refused against the whole file."""
    assert any(z.name == "BALE PART L CTR 118.3" for z in _zones(CH))
    base = ["plan", str(shared_data / CH), "--invalid", "repair", "-q", "--from", "6.9106,46.4312"]
    base += ["--to", "6.2300,46.6100", "--altitude", "120", "--ground", "370,1700"]
    out_path = tmp_path / "r.geojson"
    code, _, err = run(capsys, *base, "--authorised", "BALE PART L CTR 118.3", "-o", str(out_path))
    assert code == 0, err
    props = json.loads(out_path.read_text())["properties"]
    assert props["authorised"] == ["BALE PART L CTR 118.3"]  # as given
    route = nfz.plan_lonlat(
        (6.9106, 46.4312), (6.23, 46.61), nfz.filter_zones(_zones(CH), altitude=120, ground=(370, 1700)),
        margin=150,
    )  # fmt: skip
    assert props["length_m"] == pytest.approx(route.length, abs=1e-3)  # the same trip
    code, _, err = run(capsys, *base, "--authorised", "BALE PART L CTR 118")
    assert code == 2 and "--authorised 'BALE PART L CTR 118' matches no zone" in err


def test_api_outside_the_files_coverage_warns():
    """nfz.plan_lonlat on a whole ZoneFile from Munich to Augsburg planned without a word; it now warns
    (the command line refuses it unless --allow-outside).  A filtered zone list says nothing of the
    data's extent: no warning."""
    from nfz.trips import OutsideCoverageWarning

    zones = _zones(CH)
    munich, augsburg = (11.576, 48.137), (10.898, 48.371)
    for extra in ({}, {"profile": "pav-atc"}):
        with pytest.warns(OutsideCoverageWarning, match=r"lies outside the zone file's coverage") as record:
            nfz.plan_lonlat(munich, augsburg, zones, margin=150, **extra)
        texts = sorted(str(w.message)[:25] for w in record)
        assert texts == ["`goal` (10.898, 48.371) l", "`start` (11.576, 48.137) "]  # once each
    with warnings.catch_warnings():
        warnings.simplefilter("error", OutsideCoverageWarning)
        nfz.plan_lonlat(munich, augsburg, tuple(zones), margin=150)
        nfz.plan_lonlat(CITY["Zurich"], CITY["Bern"], zones, margin=150, profile="pav-atc")
