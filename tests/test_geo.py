"""nfz.geo: the local frame against pyproj's geodesics, planning in lon/lat (margins in metres, the
antimeridian, refusals), and the real routes with every planner, checked in lon/lat, in the planning frame
and in an independent UTM projection."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from pyproj import Geod, Transformer
from shapely.geometry import LineString

import nfz
from nfz import (
    EndpointInZoneError,
    LocalFrame,
    NoPathError,
    ProjectionError,
    Zone,
    filter_zones,
    plan_lonlat,
    read_zones,
    validate_route,
)

GEOD = Geod(ellps="WGS84")
#: Centres where projections go wrong (the antimeridian, the equator, near a pole) and the two test maps;
#: a frame costs ~50 ms to build, so hypothesis draws among these and varies the points around them.
CENTRES = st.sampled_from(
    [(6.57, 46.52), (-0.2, 51.5), (180.0, -17.0), (-179.99, 0.0), (0.0, 0.0), (45.0, 85.0)]
)
frame_at = functools.cache(lambda centre: LocalFrame(*centre))


def offsets(max_km):
    return st.tuples(st.floats(0, 360), st.floats(0, max_km * 1e3))


def moved(centre, azimuth, dist):
    lon, lat, _ = GEOD.fwd(centre[0], centre[1], azimuth, dist)
    return float(lon), float(lat)


@given(CENTRES, st.lists(offsets(1000), min_size=1, max_size=5))
def test_forward_inverse_round_trip(centre, offs):
    frame = frame_at(centre)
    pts = np.array([moved(centre, a, d) for a, d in offs])
    back = frame.inverse(frame.forward(pts))
    dlon = (back[:, 0] - pts[:, 0] + 180) % 360 - 180
    assert np.all(np.abs(dlon) < 1e-8) and np.all(np.abs(back[:, 1] - pts[:, 1]) < 1e-8)
    assert np.all(np.abs(back[:, 0] - frame.centre[0]) <= 180)  # unwrapped around the centre


@given(CENTRES, offsets(1000))
def test_distances_from_the_centre_are_exact(centre, off):
    frame = frame_at(centre)
    p = moved(centre, *off)
    # PROJ's aeqd snaps points within 1e-10 rad (0.6 mm) of the centre onto it.
    assert math.hypot(*frame.forward(p)[0]) == pytest.approx(off[1], rel=1e-9, abs=1e-3)


@given(CENTRES, offsets(900), offsets(900))
def test_planar_distances_are_bounded_by_the_scale_bound(centre, a, b):
    """1 <= planar / geodesic <= scale_bound(r) for any two points within r of the centre: the reason a
    planar clearance of margin * k is a true clearance of at least margin."""
    frame = frame_at(centre)
    p, q = moved(centre, *a), moved(centre, *b)
    true = GEOD.inv(p[0], p[1], q[0], q[1])[2]
    if true < 1.0:
        return
    planar = float(np.hypot(*(frame.forward(p)[0] - frame.forward(q)[0])))
    r = max(a[1], b[1])
    slack = 1e-3  # metres: PROJ snaps points within 0.6 mm of the centre onto it
    assert true * (1 - 1e-9) - slack <= planar <= true * LocalFrame.scale_bound(r) + slack


def box(lon0, lat0, lon1, lat1, name):
    return Zone(shapely.box(lon0, lat0, lon1, lat1), name=name)


def utm_clearance(route, zones):
    """Smallest distance from the lon/lat route to the zones, in a UTM projection (scale error < 1e-3 within
    3 degrees of its central meridian), computed independently of the planning frame."""
    lon, lat = route.waypoints.mean(axis=0)
    zone = int((lon + 180) // 6) + 1
    utm = Transformer.from_crs(
        "EPSG:4326", f"EPSG:{32600 + zone if lat >= 0 else 32700 + zone}", always_xy=True
    )
    project = functools.partial(
        shapely.transform, transformation=lambda c: np.column_stack(utm.transform(*c.T))
    )
    line = project(LineString(route.waypoints))
    return min(float(shapely.distance(line, project(shapely.segmentize(z.geometry, 0.01)))) for z in zones)


def test_plan_lonlat_keeps_the_margin_in_metres():
    zones = [box(6.60, 46.50, 6.62, 46.52, "box"), box(6.64, 46.49, 6.65, 46.53, "wall")]
    route = plan_lonlat((6.59, 46.51), (6.67, 46.51), zones, margin=200.0)
    assert isinstance(route, nfz.GeoRoute) and route.planner == "visibility"
    assert tuple(route.waypoints[0]) == (6.59, 46.51) and tuple(route.waypoints[-1]) == (6.67, 46.51)
    assert validate_route(route.waypoints, zones) == []
    assert validate_route(route.metric, route.info["metric_zones"], margin=200.0) == []
    assert utm_clearance(route, zones) >= 200.0 * (1 - 1e-3)
    straight = GEOD.inv(6.59, 46.51, 6.67, 46.51)[2]
    assert straight < route.geodesic_length == pytest.approx(route.length, rel=1e-4)
    assert np.all(np.hypot(*np.diff(route.frame.forward(route.waypoints), axis=0).T) <= 1000.0 + 1e-6)


@given(CENTRES, st.floats(0.01, 3.0), st.floats(0.01, 1.0), st.floats(-2, 2), st.floats(-2, 2))
def test_straighten_bounds_the_sag_and_keeps_the_shape(centre, width, height, dx, dy):
    """Splitting bent edges keeps the lon/lat polygon (same area, every old vertex, valid) and its sag
    within the tolerance; a 0.8 degree edge at 51 N bends by 76 m in a frame 20 km away."""
    frame = frame_at(centre)
    lon, lat = centre[0] + dx, max(-85.0, min(85.0 - height, centre[1] + dy))
    poly = shapely.box(lon, lat, lon + width, lat + height)
    fine = frame.straighten(poly, tolerance=1.0)
    assert fine.is_valid and fine.area == pytest.approx(poly.area, rel=1e-12)
    assert set(map(tuple, np.asarray(poly.exterior.coords))) <= set(
        map(tuple, np.asarray(fine.exterior.coords))
    )
    assert frame.edge_sag(fine) <= 1.0


def test_antimeridian():
    """Fiji: a zone split at 180 degrees, as RFC 7946 asks, and a route across it."""
    east = box(179.9, -17.1, 180.0, -16.9, "east half")
    west = box(-180.0, -17.1, -179.9, -16.9, "west half")
    route = plan_lonlat((179.8, -17.0), (-179.8, -17.0), [east, west], margin=500.0)
    lon = route.waypoints[:, 0]
    assert np.all(np.abs(np.diff(lon)) < 0.1) and lon.max() > 180.0  # continuous, over the line
    assert route.waypoints[-1, 0] == pytest.approx(180.2) and route.waypoints[-1, 1] == -17.0
    assert validate_route(route.metric, route.info["metric_zones"], margin=500.0) == []
    shifted = [east, Zone(shapely.affinity.translate(west.geometry, 360.0), name="west half")]
    assert validate_route(route.waypoints, shifted) == []
    straight = GEOD.inv(179.8, -17.0, -179.8, -17.0)[2]
    assert straight < route.geodesic_length < straight * 1.3  # up and over the 22 km tall box


def test_antimeridian_multipolygon_zone():
    """One zone whose MultiPolygon parts meet at 180 degrees (a GeoJSON feature split as RFC 7946 asks):
    projected, the parts share an edge, which made the zone invalid and the plan fail."""
    both = Zone(
        shapely.MultiPolygon(
            [shapely.box(179.9, -17.1, 180.0, -16.9), shapely.box(-180.0, -17.1, -179.9, -16.9)]
        ),
        name="split",
    )
    route = plan_lonlat((179.8, -17.0), (-179.8, -17.0), [both], margin=0.0)
    assert validate_route(route.metric, route.info["metric_zones"]) == []
    shifted = Zone(shapely.box(179.9, -17.1, 180.1, -16.9), name="whole")
    assert validate_route(route.waypoints, [shifted]) == []


def test_a_zone_around_the_whole_region_is_kept():
    """A 12-gon of 300 km circumradius: every vertex far outside the planning region, edges shorter than
    that distance, the trip inside it."""
    centre = (6.6, 46.5)
    ring = [moved(centre, az, 300_000.0) for az in range(0, 360, 30)]
    with pytest.raises(EndpointInZoneError, match="lies inside zone 'huge'"):
        plan_lonlat((6.5, 46.5), (6.7, 46.5), [Zone(ring, name="huge")])


def test_long_routes_are_refused_clearly():
    with pytest.raises(ProjectionError, match=r"radius of \d+ km .* more than `max_radius` 1000 km"):
        plan_lonlat((-0.1, 51.5), (151.2, -33.9), [])
    with pytest.raises(ProjectionError, match="max_radius"):
        plan_lonlat((6.0, 46.0), (8.0, 46.0), [], max_radius=50_000.0)
    route = plan_lonlat((6.0, 46.0), (8.0, 46.0), [])  # 155 km: fine
    assert route.length == pytest.approx(GEOD.inv(6.0, 46.0, 8.0, 46.0)[2], rel=1e-6)


def test_endpoint_errors_speak_lon_lat():
    zone = box(6.60, 46.50, 6.62, 46.52, "airfield")
    with pytest.raises(
        EndpointInZoneError, match=r"`start` \(6.61, 46.51\) lies inside zone 'airfield'"
    ) as info:
        plan_lonlat((6.61, 46.51), (6.7, 46.51), [zone])
    assert info.value.zone is zone and info.value.endpoint == "start"
    with pytest.raises(EndpointInZoneError, match=r"`goal` \(6.623, 46.51\) lies within the 500 m margin"):
        plan_lonlat((6.5, 46.51), (6.623, 46.51), [zone], margin=500)


def test_enclosed_goal_reports_the_region():
    """Two half-annuli enclose the goal (a zone's hole is filled, so one annulus would cover it)."""
    annulus = shapely.difference(shapely.Point(6.6, 46.5).buffer(0.1), shapely.Point(6.6, 46.5).buffer(0.05))
    halves = [
        Zone(annulus.intersection(shapely.box(6.4, y0, 6.8, y1)), name=name)
        for y0, y1, name in [(46.3, 46.5, "south"), (46.5, 46.7, "north")]
    ]
    with pytest.raises(NoPathError, match=r"no route inside the .* km planning region with margin 0 m"):
        plan_lonlat((6.3, 46.5), (6.6, 46.5), halves, planner="furthest-vertex-robust")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"start": (0, 91)}, "start"),
        ({"goal": (np.nan, 0)}, "goal"),
        ({"margin": -1}, "margin"),
        ({"region": 10.0}, "region"),
        ({"densify": 0}, "densify"),
        ({"planner": "a*"}, "planner"),
    ],
)
def test_bad_arguments(kwargs, match):
    args = {"start": (6.0, 46.0), "goal": (6.1, 46.0)} | kwargs
    with pytest.raises(ValueError, match=match):
        plan_lonlat(args.pop("start"), args.pop("goal"), [], **args)


def test_a_given_frame_plans_in_its_disk_with_its_scale_bound():
    """``frame=``: the route is planned in that frame's metres, inside the disk of ``region`` around its
    centre, with the margin grown by that disk's scale bound; the default is centred on the trip."""
    zones = [box(6.60, 46.50, 6.62, 46.52, "box"), box(6.64, 46.49, 6.65, 46.53, "wall")]
    a, b = (6.59, 46.51), (6.67, 46.51)
    frame = LocalFrame(6.2, 46.9)  # about 50 km north-west of the trip
    route = plan_lonlat(a, b, zones, margin=200.0, frame=frame, region=120_000.0)
    assert route.frame is frame and route.info["region_radius"] == 120_000.0
    k = LocalFrame.scale_bound(120_000.0 * 1.01)
    assert route.info["scale_bound"] == k and route.info["planar_margin"] >= 200.0 * k
    assert validate_route(route.metric, route.info["metric_zones"], margin=route.info["planar_margin"]) == []
    assert np.all(np.hypot(*frame.forward(route.turns).T) <= 120_000.0)
    assert utm_clearance(route, zones) >= 200.0 * (1 - 1e-3)
    trip = plan_lonlat(a, b, zones, margin=200.0)
    assert trip.frame.centre == pytest.approx(LocalFrame.between(a, b).centre, abs=1e-12)
    # the same route to the frames' scale (both under 1e-6 here) and the margins' difference
    assert route.geodesic_length == pytest.approx(trip.geodesic_length, rel=1e-4)
    # by default, the disk around the frame's centre holding the trip's own default disk
    default = plan_lonlat(a, b, zones, margin=200.0, frame=frame)
    half = GEOD.inv(*a, *b)[2] / 2
    lon, lat = moved(a, GEOD.inv(*a, *b)[0], half)
    off = GEOD.inv(*frame.centre, lon, lat)[2]
    assert default.info["region_radius"] == pytest.approx(off + half + 20_000.0, rel=1e-12)
    assert "prune" in default.timings  # a default region is pruned to the ellipse, exactly:
    whole = plan_lonlat(a, b, zones, margin=200.0, frame=frame, region=default.info["region_radius"])
    assert "prune" not in whole.timings
    assert default.length == pytest.approx(whole.length, rel=1e-12)


def test_a_given_frame_is_checked():
    frame = LocalFrame(6.2, 46.9)
    with pytest.raises(
        nfz.InvalidTypeError, match=r"`frame` must be a nfz.LocalFrame, but found \(6.2, 46.9\)"
    ):
        plan_lonlat((6.0, 46.0), (6.1, 46.0), [], frame=(6.2, 46.9))
    far = GEOD.inv(6.2, 46.9, 6.0, 46.0)[2]
    with pytest.raises(
        nfz.InvalidArgumentError,
        match=rf"`region` must be a radius in metres larger than {far:.0f} \(the farther endpoint",
    ):
        plan_lonlat((6.0, 46.0), (6.1, 46.0), [], frame=frame, region=90_000.0)
    for bad in (math.nan, "big", True):
        with pytest.raises(nfz.InvalidArgumentError, match="`region` must be a radius"):
            plan_lonlat((6.0, 46.0), (6.1, 46.0), [], frame=frame, region=bad)
    with pytest.raises(ProjectionError, match="max_radius"):
        plan_lonlat((6.0, 46.0), (6.1, 46.0), [], frame=LocalFrame(20.0, 46.0))


# ---------------------------------------------------------------------------------------------------
# The real routes of ../shared/data/README.md with every planner (skipped when the data is absent)

ROUTES = {
    "montreux-le-sentier": (
        "ch_flyland2016.openair.txt",
        (6.9106, 46.4312),
        (6.2300, 46.6100),
        (370.0, 1700.0),
    ),
    "staines-barking": ("uk_london_nats_eaip_20221229.geojson", (-0.5100, 51.4340), (0.0810, 51.5360), None),
}
MARGIN = 150.0


@functools.cache
def _obstacles(filename, ground):
    from tests.conftest import SHARED_DATA

    return filter_zones(read_zones(SHARED_DATA / filename, invalid="repair"), altitude=120.0, ground=ground)


@functools.cache
def _visibility_route(name):
    filename, start, goal, ground = ROUTES[name]
    return plan_lonlat(start, goal, _obstacles(filename, ground), margin=MARGIN, planner="visibility")


def _check(route, start, goal, obstacles):
    """Against every obstacle of the map, not only those the planner was given after pruning."""
    assert set(map(id, route.zones)) <= set(map(id, obstacles))
    assert validate_route(route.waypoints, obstacles) == [], "not valid in lon/lat"
    assert validate_route(route.metric, route.info["metric_zones"], margin=MARGIN) == [], "margin not held"
    assert utm_clearance(route, obstacles) >= MARGIN * (1 - 1e-3)
    assert route.length >= GEOD.inv(*start, *goal)[2]  # the straight line crosses zones on both maps
    assert route.geodesic_length == pytest.approx(route.length, rel=1e-3)


@pytest.mark.parametrize("name", sorted(ROUTES))
@pytest.mark.parametrize("planner", sorted(nfz.planners()))
def test_real_route_with_every_planner(shared_data, name, planner):
    filename, start, goal, ground = ROUTES[name]
    zones = _obstacles(filename, ground)
    options = None
    if planner.startswith("ompl-"):
        pytest.importorskip("ompl")
        options = {"time_limit": 1.0}
    try:
        if planner == "visibility":
            route = _visibility_route(name)
        else:
            route = plan_lonlat(
                start, goal, zones, margin=MARGIN, planner=planner, max_depth=16, options=options
            )
    except NoPathError as err:
        if planner == "furthest-vertex":  # the report's method as published: it may fail, and says why
            assert "max_depth=16" in str(err) or err.route is not None
            return
        if options is None or "time_limit" not in str(err):
            raise
        # A sampling planner that found nothing in its short time gets one longer try.
        route = plan_lonlat(start, goal, zones, margin=MARGIN, planner=planner, options={"time_limit": 3.0})
    _check(route, start, goal, zones)
    assert (
        route.length >= _visibility_route(name).length - 1e-6
    )  # the visibility graph is the exact optimum in the frame
    print(f"{name} {planner}: {route.length / 1e3:.2f} km, {len(route.metric)} turns, {route.timings}")


def test_openair_and_geojson_give_the_same_route(shared_data):
    _, start, goal, ground = ROUTES["montreux-le-sentier"]
    a, b = (
        plan_lonlat(start, goal, _obstacles(f, ground), margin=MARGIN, planner="furthest-vertex-robust")
        for f in ("ch_flyland2016.openair.txt", "ch_flyland2016_openair.geojson")
    )
    assert a.length == pytest.approx(b.length, abs=0.5) and len(a.zones) == len(b.zones)


def test_ellipse_pruning_is_exact(shared_data):
    """The visibility route inside the ellipse bound equals the one planned on the whole disk."""
    filename, start, goal, ground = ROUTES["staines-barking"]
    zones = _obstacles(filename, ground)
    pruned = _visibility_route("staines-barking")
    radius = pruned.info["region_radius"]
    whole = plan_lonlat(start, goal, zones, margin=MARGIN, planner="visibility", region=radius)
    assert "prune" in pruned.timings and "prune" not in whole.timings
    assert len(pruned.zones) < len(whole.zones) == len(zones)
    assert pruned.length == pytest.approx(whole.length, rel=1e-12, abs=1e-6)


def test_hundreds_of_km_on_the_whole_uk_map(shared_data):
    """Staines to the Peak District, 230 km across the 924-zone UK map (ground 0-700 m AMSL)."""
    zones = filter_zones(
        read_zones(shared_data / "uk_nats_eaip_20221229.geojson"), altitude=120.0, ground=(0, 700)
    )
    start, goal = (-0.5100, 51.4340), (-2.0, 53.3)
    route = plan_lonlat(start, goal, zones, margin=MARGIN, planner="visibility")
    _check(route, start, goal, zones)
    assert route.info["region_radius"] > 200_000 and len(route.zones) < len(zones) / 10


# ---------------------------------------------------------------------------------------------------
# Zones with altitudes (issue 11, item 1): the edge-bending step reshaped 3-column rings into pairs

#: The issue's band 0-2 E, 50-50.05 N, with 4, 5 or 6 vertices (extra ones on the long edges).
BAND = {
    4: [(0, 50), (2, 50), (2, 50.05), (0, 50.05)],
    5: [(0, 50), (2, 50), (2, 50.05), (1, 50.05), (0, 50.05)],
    6: [(0, 50), (1, 50), (2, 50), (2, 50.05), (1, 50.05), (0, 50.05)],
}


@pytest.mark.parametrize("n", sorted(BAND))
@pytest.mark.parametrize("altitudes", ["1000", "0-100"])
def test_zones_with_altitudes_plan_like_their_planar_zones(n, altitudes):
    """The issue's run gave a route 118 km inside the zone (4 vertices, alt 1000), an IndexError (5) or a
    reshape ValueError (4, 6 with alt 0-100); each now plans the planar zone's route, clear of the zone."""
    flat = BAND[n]
    alt = [1000.0] * n if altitudes == "1000" else np.linspace(0.0, 100.0, n).tolist()
    xyz = shapely.Polygon([(x, y, a) for (x, y), a in zip(flat, alt, strict=True)])
    start, goal = (-0.3, 49.999), (2.3, 49.999)
    reference = plan_lonlat(start, goal, [Zone(flat)], margin=150.0)
    for zone in (xyz, shapely.MultiPolygon([xyz])):
        route = plan_lonlat(start, goal, [zone], margin=150.0)
        assert np.array_equal(route.waypoints, reference.waypoints)
        assert utm_clearance(route, [Zone(flat)]) >= 150.0 * (1 - 1e-3)
        assert route.waypoints[:, 1].min() < 50.0 - 0.0013  # around the south side, 150 m below 50 N


def test_frame_reads_rings_in_two_dimensions():
    """`edge_sag` and `straighten` of a Polygon Z equal those of its planar polygon; points with three
    columns are refused, naming the shape, instead of being reshaped into wrong pairs."""
    frame = frame_at((-0.2, 51.5))
    flat = [(-1.0, 51.0), (0.5, 51.0), (0.5, 51.8), (-0.3, 51.9), (-1.0, 51.8)]
    xyz = shapely.Polygon([(x, y, 10.0 * i) for i, (x, y) in enumerate(flat)])
    assert frame.edge_sag(xyz) == frame.edge_sag(shapely.Polygon(flat)) > 1.0
    fine = frame.straighten(xyz)
    assert not fine.has_z and shapely.equals_exact(fine, frame.straighten(shapely.Polygon(flat)), 0.0)
    assert not frame.project(xyz).has_z
    for method in (frame.forward, frame.inverse, frame.distance):
        with pytest.raises(
            ValueError, match=r"must be an \(n, 2\) array of points, but found shape \(5, 3\)"
        ):
            method(np.zeros((5, 3)))


# ---------------------------------------------------------------------------------------------------
# The second line of defence: the final lon/lat route against the zones, in a frame of its own

AIRFIELD = ((6.60, 46.50, 6.62, 46.52), "airfield")


def _metres_east(lon, lat, metres):
    return moved((lon, lat), 90.0, metres)[0] if metres >= 0 else moved((lon, lat), 270.0, -metres)[0]


@given(st.floats(-3.0, 3.0), st.sampled_from([0.0, 0.1, 0.5, 1.0]))
def test_check_fails_exactly_beyond_the_tolerance(depth, tolerance):
    """A meridian (a geodesic) ``depth`` metres inside the airfield's west edge (outside if negative)
    fails the check exactly when ``depth`` exceeds the tolerance (up to the 2 % of the buffer's chords and
    1 cm of projection)."""
    zone = box(*AIRFIELD[0], AIRFIELD[1])
    if abs(depth - tolerance) < 0.02 * tolerance + 0.01:
        return
    lon = _metres_east(6.60, 46.51, depth)
    route = [(lon, 46.49), (lon, 46.53)]
    if depth > tolerance:
        with pytest.raises(nfz.geo.UnsafeRouteError, match="enters zone 'airfield'") as info:
            nfz.geo.check_lonlat_route(route, [zone], tolerance=tolerance)
        assert info.value.zone is zone and info.value.depth == pytest.approx(depth, abs=0.01)
        assert 2200 < float(str(info.value).split("m of it inside")[0].split("(")[-1]) < 2250
    else:
        nfz.geo.check_lonlat_route(route, [zone], tolerance=tolerance)


def test_check_reads_zones_as_given_and_over_the_antimeridian():
    """Polygon Z, (n, 3) arrays and a zone split at 180 degrees against an unwrapped route."""
    flat = [(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)]
    through = [(6.59, 46.51), (6.63, 46.51)]
    for zone in ([(x, y, 120.0) for x, y in flat], shapely.Polygon([(x, y, 5.0) for x, y in flat])):
        with pytest.raises(nfz.geo.UnsafeRouteError):
            nfz.geo.check_lonlat_route(through, [zone])
        nfz.geo.check_lonlat_route([(6.59, 46.49), (6.63, 46.49)], [zone])
    split = shapely.MultiPolygon(
        [shapely.box(179.9, -17.1, 180.0, -16.9), shapely.box(-180.0, -17.1, -179.9, -16.9)]
    )
    with pytest.raises(nfz.geo.UnsafeRouteError, match=r"zone 'zones\[1\]' by 5\d\d\d\.\d m"):
        nfz.geo.check_lonlat_route([(180.05, -17.0), (180.3, -17.0)], [box(0, 0, 1, 1, "far"), split])
    nfz.geo.check_lonlat_route([(179.8, -17.2), (180.2, -17.2)], [split])
    huge = box(-60.0, 40.0, 60.0, 60.0, "huge")  # beyond a transverse Mercator's reach: clipped first
    with pytest.raises(nfz.geo.UnsafeRouteError, match=r"zone 'huge' by at least 7\d\d\d\d\.\d m"):
        nfz.geo.check_lonlat_route([(6.0, 50.0), (6.1, 50.0)], [huge])
    nfz.geo.check_lonlat_route([(6.0, 39.9), (6.1, 39.8)], [huge])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"waypoints": np.zeros((3, 3))}, r"`waypoints` must be an \(n, 2\) array of points"),
        ({"waypoints": [(0.0, 95.0)]}, "`waypoints` must be one or more finite"),
        ({"waypoints": np.zeros((0, 2))}, "`waypoints` must be one or more finite"),
        ({"tolerance": -1.0}, "`tolerance` must be a non-negative number of metres, but found -1.0"),
        ({"tolerance": float("nan")}, "`tolerance`"),
    ],
)
def test_check_bad_arguments(kwargs, match):
    args = {"waypoints": [(6.0, 46.0), (6.1, 46.0)], "tolerance": 0.5} | kwargs
    with pytest.raises(ValueError, match=match):
        nfz.geo.check_lonlat_route(args["waypoints"], [], tolerance=args["tolerance"])


def _through_the_airfield():
    zones = [box(*AIRFIELD[0], AIRFIELD[1])]
    return (6.59, 46.51), (6.67, 46.51), zones  # the frame's centre, 6.63 E, is outside the airfield


def test_check_catches_a_projection_fault(monkeypatch):
    """A frame that projects zones 3 km north of where they are: the planner flies the straight line
    through the real airfield, and the check refuses it."""
    start, goal, zones = _through_the_airfield()
    project = LocalFrame.project
    monkeypatch.setattr(
        LocalFrame, "project", lambda self, g: shapely.affinity.translate(project(self, g), 0.0, 3000.0)
    )
    with pytest.raises(nfz.geo.UnsafeRouteError, match=r"enters zone 'airfield' by \d+\.\d m") as info:
        plan_lonlat(start, goal, zones, margin=100.0)
    assert isinstance(info.value, nfz.NFZError) and info.value.depth > 500.0


def test_check_catches_a_bending_fault(monkeypatch):
    """Edge bending that shrinks the zone (as the reshape of 3-column rings scrambled it)."""
    start, goal, zones = _through_the_airfield()
    monkeypatch.setattr(LocalFrame, "edge_sag", lambda self, g: 0.0 if g is not zones[0].geometry else 2.0)
    monkeypatch.setattr(
        LocalFrame, "straighten", lambda self, g, tolerance=1.0: shapely.affinity.scale(g, 0.3, 0.3)
    )
    with pytest.raises(nfz.geo.UnsafeRouteError, match="airfield"):
        plan_lonlat(start, goal, zones, margin=0.0)


def test_check_catches_a_filtering_fault(monkeypatch):
    """Zone selection that wrongly judges every zone far from the region: none is an obstacle."""
    start, goal, zones = _through_the_airfield()
    distance = LocalFrame.distance
    monkeypatch.setattr(
        LocalFrame,
        "distance",
        lambda self, p: distance(self, p) + (1e7 if len(np.atleast_2d(p)) > 1 else 0.0),
    )
    with pytest.raises(nfz.geo.UnsafeRouteError, match="airfield"):
        plan_lonlat(start, goal, zones, margin=150.0)


@pytest.mark.parametrize("name", sorted(ROUTES))
def test_check_passes_the_real_routes_at_margin_0(shared_data, name):
    """With margin 0 the routes touch zones; the check (run inside plan_lonlat) passes them, and even a
    1 cm tolerance does."""
    filename, start, goal, ground = ROUTES[name]
    zones = _obstacles(filename, ground)
    route = plan_lonlat(start, goal, zones, margin=0.0)
    nfz.geo.check_lonlat_route(route.waypoints, zones, tolerance=0.01)
    assert validate_route(route.waypoints, zones) == []
    assert route.info["check_seconds"] < route.timings.get("prune", 0.0) + 10.0  # recorded, not timed
