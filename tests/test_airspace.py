"""nfz.airspace: a prepared airspace plans the routes plan_lonlat plans (bit for bit in a trip frame, and
in a tile's frame and region with ``plan_lonlat(frame=, region=)``; against the trip-centred frame, within
the derived bound between frames), every route keeps the margin in metres in an independent UTM
projection, save/load round-trips and refuses foreign, corrupted and stale files, batches keep every
outcome."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
import shapely
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import nfz
from evaluation.frame_bound import crossing_trips
from nfz import Airspace, AirspaceFileError, EndpointInZoneError, NoPathError, Zone, plan_lonlat
from nfz.airspace import _MAGIC, FORMAT_VERSION
from nfz.geo import _feasible_margin

from .test_geo import utm_clearance

LONDON = "uk_london_nats_eaip_20221229.geojson"
CENTRE = (6.57, 46.52)


def generated_map(seed: int, k: int = 14) -> list[Zone]:
    """``k`` random star-shaped zones, 1-6 km across, within 20 km of Lausanne (lon/lat)."""
    rng = np.random.default_rng(seed)
    zones = []
    for n in range(k):
        c = np.array(CENTRE) + rng.uniform(-0.2, 0.2, 2) * [1.0, 0.5]
        m = int(rng.integers(5, 10))
        t = np.sort(rng.uniform(0, 2 * math.pi, m))
        r = rng.uniform(0.005, 0.03, m)
        ring = c + np.column_stack([r * np.cos(t) / math.cos(math.radians(c[1])), r * np.sin(t)])
        poly = shapely.Polygon(ring).convex_hull if n % 2 else shapely.Polygon(ring)
        if poly.is_valid:
            zones.append(Zone(poly, name=f"z{n}"))
    return zones


def walls(x0, y0, x1, y1, w):
    """Four overlapping boxes enclosing ``(x0 + w, y0 + w, x1 - w, y1 - w)``."""
    boxes = [(x0, y0, x1, y0 + w), (x0, y1 - w, x1, y1), (x0, y0, x0 + w, y1), (x1 - w, y0, x1, y1)]
    return [Zone(shapely.box(*b), name=f"wall{k}") for k, b in enumerate(boxes)]


def free_points(zones, rng, n):
    """``n`` lon/lat points at least 2 km from every zone, alternately west and east of the map."""
    union = shapely.union_all([z.geometry for z in zones])
    out: list[tuple[float, float]] = []
    while len(out) < n:
        side = -1 if len(out) % 2 == 0 else 1
        p = np.array(CENTRE) + np.array([side * rng.uniform(0.15, 0.3), rng.uniform(-0.12, 0.12)])
        if shapely.distance(shapely.Point(p), union) > 0.03:
            out.append(tuple(p))
    return out


def inside(frame, region, lonlat, spare=10.0):
    """Whether the lon/lat points lie in the metric ``region`` of ``frame`` with ``spare`` metres to spare
    (the points are 1 km apart or less: the curve between them bends by millimetres)."""
    xy = frame.forward(lonlat)
    return bool(np.all(shapely.contains_xy(region.buffer(-spare), xy[:, 0], xy[:, 1])))


def frames_bound_each_other(air, a, b):
    """Check the bound between a tile route and plan_lonlat's trip-centred route (Airspace's docstring)
    for one trip: returns how many of its two sides applied (their premises hold), or None when a route
    at the comparison margin does not exist."""
    tiled = air.route(a, b)
    tile = air.tile(tiled.info["tile"])
    trip = plan_lonlat(a, b, air.zones, margin=air.margin)
    assert tiled.info["comparison_margin"] == _feasible_margin(tile.planar_margin, tile.sag)
    assert tiled.info["comparison_margin"] >= air.margin / math.cos(3 * math.pi / 64) + 2 * tile.sag
    try:
        # the trip frame's route keeping what makes it feasible in the tile's planar problem, and back
        trip_plus = plan_lonlat(a, b, air.zones, margin=tiled.info["comparison_margin"])
        tile_plus = plan_lonlat(
            a, b, air.zones, margin=trip.info["comparison_margin"], frame=tile.frame, region=tile.radius
        )
    except (EndpointInZoneError, NoPathError):
        return None  # a corridor or an endpoint's clearance between the two margins: no bound to test
    applied = 0
    for route in (tiled, trip, trip_plus, tile_plus):  # geodesic <= true curve <= planar
        assert route.geodesic_length <= route.length * (1 + 1e-9)
    if inside(tile.frame, tile.region, trip_plus.waypoints):
        assert tiled.length <= tile.scale_bound * trip_plus.length * (1 + 1e-12)
        applied += 1
    disk = shapely.Point(0.0, 0.0).buffer(trip.info["region_radius"], quad_segs=16)
    if inside(trip.frame, disk, tile_plus.waypoints):
        assert trip.length <= trip.info["scale_bound"] * tile_plus.length * (1 + 1e-12)
        applied += 1
    return applied


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_trip_frames_are_plan_lonlat_bit_for_bit(seed):
    zones = generated_map(seed)
    air = Airspace(zones, margin=150, tiles=False)
    a, b = free_points(zones, np.random.default_rng(seed), 2)
    mine, theirs = air.route(a, b), plan_lonlat(a, b, zones, margin=150)
    assert mine.info["frame"] == "trip"
    assert np.array_equal(mine.waypoints, theirs.waypoints)
    assert mine.length == pytest.approx(theirs.length, rel=1e-12)


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2**31 - 1))
@example(175)  # a valid star-shaped zone whose projection into the tile crossed itself (now repaired)
def test_tile_routes_are_the_planar_optimum_and_keep_the_margin(seed):
    zones = generated_map(seed)
    air = Airspace(zones, margin=150)
    a, b = free_points(zones, np.random.default_rng(seed), 2)
    route = air.route(a, b)
    assert route.info["frame"] == "tile"
    tile = air.tile(route.info["tile"])
    s, g = tile.frame.forward(np.array([a, b]))
    # The old path: nfz.plan builds its own visibility graph on the tile's projected zones.
    fresh = nfz.plan(
        s, g, tile.projected, margin=tile.planar_margin, planner="visibility", boundary=tile.region
    )
    assert route.length == pytest.approx(fresh.length, rel=1e-12)
    assert not nfz.validate_route(
        route.metric, tile.projected, margin=tile.planar_margin, boundary=tile.region
    )
    assert utm_clearance(route, zones) >= 150.0 * (1 - 1e-3)
    # plan_lonlat in the tile's frame and disk: the same planar problem, the same route bit for bit
    theirs = plan_lonlat(a, b, air.zones, margin=150, frame=tile.frame, region=tile.radius)
    assert np.array_equal(route.waypoints, theirs.waypoints)
    assert theirs.info["planar_margin"] == tile.planar_margin and theirs.zones == tile.zones
    # Against plan_lonlat in its own frame: the derived bound, both ways (the premises hold on these maps)
    assert frames_bound_each_other(air, a, b) in (None, 2)


#: The real maps: file, how to read it, and the trips' box (lon0, lat0, lon1, lat1), where zones are.
REAL_MAPS = {
    "switzerland": ("ch_flyland2016.openair.txt", {"invalid": "repair"}, (6.0, 46.2, 9.5, 47.7)),
    "uk": ("uk_nats_eaip_20221229.geojson", {}, (-5.0, 50.5, 1.5, 55.0)),
    "london": (LONDON, {}, None),
}


@pytest.mark.parametrize("name", sorted(REAL_MAPS))
def test_real_tile_routes_are_plan_lonlat_in_the_tile_frame(shared_data, name):
    """On the real maps: a tile route is plan_lonlat's in the tile's frame and disk, bit for bit (eager
    tiles; plan_lonlat runs the old graph, nfz.plan, on the tile's projected zones) or to 1e-12 (lazy
    tiles); each keeps the margin exactly in the tile's metres and in an independent UTM projection."""
    file, kwargs, box = REAL_MAPS[name]
    zones = nfz.read_zones(shared_data / file, **kwargs)
    eager, lazy = Airspace(zones, margin=150, graph="eager"), Airspace(zones, margin=150, graph="lazy")
    planned = 0
    for a, b in crossing_trips(zones, np.random.default_rng(11), 6, box):
        try:
            route = eager.route(a, b)
        except (EndpointInZoneError, NoPathError) as err:
            with pytest.raises(type(err)):
                lazy.route(a, b)
            continue
        assert route.info["frame"] == "tile"
        tile = eager.tile(route.info["tile"])
        theirs = plan_lonlat(a, b, eager.zones, margin=150, frame=tile.frame, region=tile.radius)
        assert np.array_equal(route.waypoints, theirs.waypoints)
        assert lazy.route(a, b).length == pytest.approx(route.length, rel=1e-12)
        assert not nfz.validate_route(
            route.metric, tile.projected, margin=tile.planar_margin, boundary=tile.region
        )
        assert utm_clearance(route, route.zones or zones) >= 150.0 * (1 - 1e-3)
        planned += 1
    assert planned >= 3


@pytest.mark.parametrize("name", sorted(REAL_MAPS))
def test_tile_and_trip_frames_bound_each_other(shared_data, name):
    """The derived bound between frames, on the real maps: a tile route T is at most k_T times plan_lonlat's
    trip-centred route at the comparison margin (``_feasible_margin`` of the tile), and plan_lonlat's
    route P at most k_P times the tile's at the trip frame's comparison margin."""
    file, kwargs, box = REAL_MAPS[name]
    zones = nfz.read_zones(shared_data / file, **kwargs)
    air = Airspace(zones, margin=150, graph="eager")
    applied = 0
    for a, b in crossing_trips(zones, np.random.default_rng(12), 4, box):
        try:
            found = frames_bound_each_other(air, a, b)
        except (EndpointInZoneError, NoPathError):
            continue
        applied += found or 0
    assert applied >= 4


def test_one_margin_bounds_nothing(shared_data):
    """Why the bound between frames compares at a larger margin: at the same margin a tile route can be
    longer than k_T times plan_lonlat's trip-centred route (the frames' planar margins differ by their
    stretch and edge bend), as on these trips across Swiss zones."""
    file, kwargs, box = REAL_MAPS["switzerland"]
    zones = nfz.read_zones(shared_data / file, **kwargs)
    air = Airspace(zones, margin=150, graph="eager")
    over = 0
    for a, b in crossing_trips(zones, np.random.default_rng(12), 4, box):
        try:
            tiled, trip = air.route(a, b), plan_lonlat(a, b, air.zones, margin=150)
        except (EndpointInZoneError, NoPathError):
            continue
        over += tiled.length > air.tile(tiled.info["tile"]).scale_bound * trip.length
    assert over >= 1


def corridor(width):
    """Two 1 x 3 km boxes north and south of a 5 km east-west trip near Lausanne, ``width`` metres apart,
    and a 12 km wide strip 40 km north: its long lon/lat edges bend by 0.74 m in a 37.5 km tile's frame,
    but it lies beyond the trip's own 22.5 km disk (so the two frames' planar margins differ by 0.76 m)."""
    lon0, lat0 = CENTRE[0], 46.5
    dlat, dlon = 1 / 111_200.0, 1 / (111_320.0 * math.cos(math.radians(lat0)))
    h = width / 2 * dlat
    zones = [
        Zone(shapely.box(lon0 - 500 * dlon, lat0 + h, lon0 + 500 * dlon, lat0 + h + 3000 * dlat), name="n"),
        Zone(shapely.box(lon0 - 500 * dlon, lat0 - h - 3000 * dlat, lon0 + 500 * dlon, lat0 - h), name="s"),
        Zone(shapely.box(lon0 - 6000 * dlon, lat0 + 0.36, lon0 + 6000 * dlon, lat0 + 0.363), name="far"),
    ]
    return zones, (lon0 - 2500 * dlon, lat0), (lon0 + 2500 * dlon, lat0)


def test_a_corridor_open_in_one_frame_only():
    """Why no bound between frames holds at one margin: a corridor just wide enough for plan_lonlat's
    trip-centred frame is too narrow for the tile's (whose zones bend more), so the tile route detours by
    3.8 km around a box while plan_lonlat's goes straight; the derived bound, at the comparison margin,
    still holds both ways."""
    lo, hi = 300.0, 320.0  # the narrowest corridor plan_lonlat's route passes, to 5 mm
    for _ in range(12):
        mid = (lo + hi) / 2
        zones, a, b = corridor(mid)
        straight = len(plan_lonlat(a, b, zones, margin=150).metric.waypoints) == 2
        lo, hi = (lo, mid) if straight else (mid, hi)
    zones, a, b = corridor(hi + 0.25)
    air = Airspace(zones, margin=150, graph="eager")
    tiled, trip = air.route(a, b), plan_lonlat(a, b, zones, margin=150)
    tile = air.tile(tiled.info["tile"])
    assert tile.planar_margin > trip.info["planar_margin"] + 0.7
    assert len(trip.metric.waypoints) == 2 and tiled.length > trip.length + 3_000.0
    assert tiled.length > 1.5 * tile.scale_bound * trip.length  # the naive bound, far off
    assert frames_bound_each_other(air, a, b) == 2


def test_london_routes_match_plan_lonlat(shared_data):
    zones = nfz.read_zones(shared_data / LONDON)
    tiles, trips = Airspace(zones, margin=150), Airspace(zones, margin=150, tiles=False)
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = zones.bounds
    planned = 0
    for _ in range(12):
        a, b = (tuple(rng.uniform([x0, y0], [x1, y1])) for _ in range(2))
        try:
            theirs = plan_lonlat(a, b, zones, margin=150)
        except EndpointInZoneError:
            with pytest.raises(EndpointInZoneError):
                tiles.route(a, b)
            continue
        exact, tiled = trips.route(a, b), tiles.route(a, b)
        assert np.array_equal(exact.waypoints, theirs.waypoints)
        assert utm_clearance(tiled, zones) >= 150.0 * (1 - 1e-3)
        tile = tiles.tile(tiled.info["tile"])
        framed = plan_lonlat(a, b, zones, margin=150, frame=tile.frame, region=tile.radius)
        assert np.array_equal(tiled.waypoints, framed.waypoints)
        s, g = tile.frame.forward(np.array([a, b]))
        fresh = nfz.plan(
            s, g, tile.projected, margin=tile.planar_margin, planner="visibility", boundary=tile.region
        )
        assert tiled.length == pytest.approx(fresh.length, rel=1e-12)
        planned += 1
    assert planned >= 4


def test_long_trips_plan_in_a_frame_of_their_own():
    zones = generated_map(3)
    air = Airspace(zones, margin=150, tile_radius=20_000)
    a, b = free_points(zones, np.random.default_rng(3), 2)
    route = air.route(a, b)
    assert route.info["frame"] == "trip"
    assert np.array_equal(route.waypoints, plan_lonlat(a, b, zones, margin=150).waypoints)


def test_endpoint_in_a_zone_is_named_in_lonlat():
    box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    air = Airspace([box], margin=100)
    with pytest.raises(EndpointInZoneError, match=r"`goal` \(6\.61, 46\.51\) lies inside zone 'box'") as err:
        air.route((6.5, 46.5), (6.61, 46.51))
    assert err.value.zone is box and err.value.reason == "inside"
    with pytest.raises(EndpointInZoneError, match="within the 100 m margin of zone 'box'"):
        air.route((6.5, 46.5), (6.6 - 0.0005, 46.51))


def test_enclosed_goal_has_no_path():
    air = Airspace(walls(6.50, 46.40, 6.70, 46.60, 0.05), margin=100)
    with pytest.raises(NoPathError, match="not reachable"):
        air.route((6.45, 46.5), (6.6, 46.5))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"margin": -1.0}, "`margin` must be non-negative"),
        ({"tile_radius": 0}, "`tile_radius` must be a positive finite number"),
        ({"tile_radius": 5_000.0}, "`tile_radius` must be between 20 km"),
        ({"densify": math.nan}, "`densify` must be a positive finite number"),
        ({"graph": "fast"}, "`graph` must be one of 'auto', 'eager', 'lazy', but found 'fast'"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(nfz.InvalidArgumentError, match=match):
        Airspace(generated_map(1), **kwargs)


def test_select_must_be_callable_and_is_applied():
    zones = generated_map(2)
    with pytest.raises(nfz.InvalidTypeError, match="`select` must be a callable"):
        Airspace(zones, select="P,R")
    air = Airspace(zones, select=lambda zs: [z for z in zs if z.name != "z0"])
    assert [z.name for z in air.zones] == [z.name for z in zones if z.name != "z0"]


def test_filters_are_applied_once():
    low = Zone(
        [(6.6, 46.5), (6.62, 46.5), (6.62, 46.52)],
        name="low",
        properties={"upper_m": 100.0, "upper_ref": "AGL"},
    )
    assert Airspace([low], altitude=120).zones == ()
    assert Airspace([low], altitude=50).zones == (low,)


def test_save_load_round_trip(tmp_path):
    zones = generated_map(5)
    air = Airspace(zones, margin=150)
    a, b = free_points(zones, np.random.default_rng(5), 2)
    before = air.route(a, b)
    air.save(tmp_path / "air.pavnav")
    loaded = Airspace.load(tmp_path / "air.pavnav")
    assert loaded.prepared == air.prepared and len(loaded.zones) == len(zones)
    after = loaded.route(a, b)
    assert np.array_equal(before.waypoints, after.waypoints)


def test_foreign_corrupted_and_stale_files_are_refused(tmp_path):
    air = Airspace(generated_map(4), margin=150)
    good = tmp_path / "air.pavnav"
    air.save(good)
    data = good.read_bytes()
    foreign = tmp_path / "zones.geojson"
    foreign.write_text('{"type": "FeatureCollection", "features": []}')
    with pytest.raises(AirspaceFileError, match="is not a pavnav airspace file"):
        Airspace.load(foreign)
    flipped = tmp_path / "flipped.pavnav"
    flipped.write_bytes(data[:-10] + bytes(b ^ 0xFF for b in data[-10:]))
    with pytest.raises(AirspaceFileError, match="is corrupted"):
        Airspace.load(flipped)
    truncated = tmp_path / "truncated.pavnav"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(AirspaceFileError, match="is corrupted"):
        Airspace.load(truncated)
    head, payload = data[len(_MAGIC) :].split(b"\n", 1)
    header = __import__("json").loads(head)
    for key, value, match in [
        ("format", FORMAT_VERSION + 1, "has airspace format"),
        ("code", "0" * 64, "stale"),
    ]:
        stale = tmp_path / f"{key}.pavnav"
        stale.write_bytes(
            _MAGIC + __import__("json").dumps({**header, key: value}).encode() + b"\n" + payload
        )
        with pytest.raises(AirspaceFileError, match=match):
            Airspace.load(stale)
    other = tmp_path / "other.pavnav"
    blob = pickle.dumps([1, 2])
    other.write_bytes(
        _MAGIC
        + __import__("json")
        .dumps({**header, "sha256": __import__("hashlib").sha256(blob).hexdigest()})
        .encode()
        + b"\n"
        + blob
    )
    with pytest.raises(AirspaceFileError, match="holds a list, not an Airspace"):
        Airspace.load(other)
    assert issubclass(AirspaceFileError, nfz.NFZError) and issubclass(AirspaceFileError, ValueError)


def test_a_batch_keeps_every_outcome():
    box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    air = Airspace([box, *walls(6.40, 46.40, 6.48, 46.48, 0.02)], margin=100)
    pairs = [
        ((6.59, 46.51), (6.63, 46.51)),  # around the box
        ((6.59, 46.51), (6.61, 46.51)),  # goal inside the box
        ((math.nan, 46.5), (6.63, 46.51)),  # bad input
        ((6.35, 46.44), (6.44, 46.44)),  # goal enclosed by the ring
        "not a pair",
        ((0.0, 0.0), (100.0, 10.0)),  # too far for one frame
        ((6.59, 46.49), (6.63, 46.49)),  # south of the box
    ]
    out = air.routes(pairs, ids=list("abcdefg"))
    assert [o.id for o in out] == list("abcdefg")
    assert [o.reason for o in out] == [
        None,
        "endpoint-in-zone",
        "bad-input",
        "no-path",
        "bad-input",
        "too-far",
        None,
    ]
    assert out[0].ok and out[-1].ok and not out[1].ok
    assert "lies inside zone 'box'" in out[1].message
    assert out[0].route.length == pytest.approx(air.route(*pairs[0]).length, rel=0, abs=0)
    with pytest.raises(nfz.InvalidArgumentError, match="`ids` must be unique"):
        air.routes(pairs[:2], ids=["x", "x"])
    with pytest.raises(nfz.InvalidArgumentError, match="`ids` must have one id per trip"):
        air.routes(pairs[:2], ids=["x"])
    with pytest.raises(nfz.InvalidArgumentError, match="`workers` must be a positive integer"):
        air.routes(pairs[:2], workers=0)


def test_profiles_and_authorisations_decide_the_obstacles(shared_data):
    zones = nfz.read_zones(shared_data / "ch_flyland2016.openair.txt", invalid="repair")
    zurich, bern = (8.5402, 47.3782), (7.4391, 46.9488)
    with pytest.raises(EndpointInZoneError, match="DUEBENDOR CTR"):
        Airspace(zones, margin=150).route(zurich, bern)
    atc = Airspace(zones, margin=150, profile="pav-atc", tiles=False)
    assert len(atc.zones) == len(nfz.obstacles(zones, profile="pav-atc"))
    theirs = plan_lonlat(zurich, bern, zones, margin=150, profile="pav-atc")
    ours = atc.route(zurich, bern)
    assert np.array_equal(ours.waypoints, theirs.waypoints)
    nfz.check_lonlat_route(ours.waypoints, nfz.obstacles(zones, profile="pav-atc"), tolerance=0.0)
    # an authorisation by name makes one zone passable; one the filters left out is no error
    ctr = "BERN CTR 121.025"
    some = Airspace(zones, margin=150, authorised=[ctr])
    assert len(some.zones) == len(Airspace(zones, margin=150).zones) - 1
    assert all(z.name != ctr for z in some.zones)
    with pytest.raises(nfz.InvalidArgumentError, match="BERN CTR"):
        Airspace(zones, margin=150, authorised=["BERN CTR 121.02"])
    with pytest.raises(nfz.InvalidArgumentError, match="profile"):
        Airspace(zones, margin=150, profile="jet")


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
@example(seed=15664)
def test_lazy_tiles_give_the_eager_tiles_routes(tmp_path_factory, seed):
    """``graph="lazy"`` tiles (OnDemandGraph) plan the eager tiles' lengths, pass the same checks, and
    survive save/load (without their visibility cache)."""
    zones = generated_map(seed)
    eager, lazy = Airspace(zones, margin=150, graph="eager"), Airspace(zones, margin=150, graph="lazy")
    rng = np.random.default_rng(seed)
    trips = []
    for a, b in zip(*[iter(free_points(zones, rng, 6))] * 2, strict=True):
        want, got = eager.route(a, b), lazy.route(a, b)
        assert got.info["tile"] == want.info["tile"]
        assert got.length == pytest.approx(want.length, rel=1e-12)
        assert utm_clearance(got, zones) >= 150.0 * (1 - 1e-3)
        trips.append((len(got.metric.waypoints), a, b, want, got))
    # the trip with the most turns: one with a node-to-node leg has filled its tile's visibility cache (a
    # straight trip tests no node pair; seed 15664 ended on one)
    turns, a, b, want, got = max(trips, key=lambda t: t[0])
    assume(turns > 3)
    tile = lazy.tile(got.info["tile"])
    assert isinstance(tile.graph, nfz.OnDemandGraph) and tile.graph._tables.cache
    path = tmp_path_factory.mktemp("air") / "lazy.pavnav"
    lazy.save(path)
    loaded = Airspace.load(path)
    assert not loaded.tile(got.info["tile"]).graph._tables.cache
    assert loaded.route(a, b).length == pytest.approx(want.length, rel=1e-12)


def test_auto_graph_is_lazy_only_on_dense_tiles(monkeypatch):
    from nfz import airspace

    zones = generated_map(3)
    a, b = free_points(zones, np.random.default_rng(3), 2)
    air = Airspace(zones, margin=150)
    route = air.route(a, b)
    assert type(air.tile(route.info["tile"]).graph) is nfz.VisibilityGraph
    monkeypatch.setattr(airspace, "_LAZY_MIN_NODES", 10)
    dense = Airspace(zones, margin=150)
    assert dense.route(a, b).length == pytest.approx(route.length, rel=1e-12)
    assert type(dense.tile(route.info["tile"]).graph) is nfz.OnDemandGraph
