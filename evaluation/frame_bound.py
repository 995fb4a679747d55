"""Tile routes against plan_lonlat's trip-centred routes on the real maps: the bound between frames.

Run ``python -m evaluation.frame_bound`` from the repository root (needs ``../shared/data``; ``--tiny``
for a quick check).  For each real map (London, Switzerland, the UK file; margin 150 m) and ``--trips``
random trips across its zones (through the centre of a zone at most 5 km in radius, from 0.5-2.5 km
beyond it on one side to as far on the other, both ends outside every zone; ``--seed``), on an eager
:class:`nfz.Airspace`:

- T, the tile route, and P, :func:`nfz.plan_lonlat`'s trip-centred route; ``T/P - 1`` (planar lengths,
  and geodesic lengths);
- the derived bound of :mod:`nfz.airspace`: ``len(T) <= k_T len(P+)`` and ``len(P) <= k_P len(T+)`` with
  ``P+``, ``T+`` planned at the other frame's ``info["comparison_margin"]``, when their premises hold
  (the route at the comparison margin inside the other frame's disk, 10 m to spare); the largest
  ``len(T) / (k_T len(P+)) - 1`` and ``len(P) / (k_P len(T+)) - 1`` (negative: the bound holds);
- how often the naive bound at one margin, ``len(T) <= k_T len(P)``, fails.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import shapely
from pyproj import Geod

import nfz

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
#: name: (file, read_zones arguments, box of the crossed zones' centres or None for anywhere).
MAPS = {
    "london": ("uk_london_nats_eaip_20221229.geojson", {}, None),
    "switzerland": ("ch_flyland2016.openair.txt", {"invalid": "repair"}, (6.0, 46.2, 9.5, 47.7)),
    "uk": ("uk_nats_eaip_20221229.geojson", {}, (-5.0, 50.5, 1.5, 55.0)),
}
_GEOD = Geod(ellps="WGS84")


def crossing_trips(zones, rng: np.random.Generator, n: int, box=None) -> list:
    """``n`` trips across zones of at most 5 km radius centred in ``box``, both ends outside every zone."""
    union = shapely.union_all([z.geometry for z in zones])
    shapely.prepare(union)
    x0, y0, x1, y1 = box or (-180.0, -90.0, 180.0, 90.0)
    small = []
    for z in zones:
        c = z.geometry.centroid
        lon, lat = z.vertices.T
        r = float(np.max(_GEOD.inv(np.full(len(lon), c.x), np.full(len(lon), c.y), lon, lat)[2]))
        if r <= 5_000.0 and x0 <= c.x <= x1 and y0 <= c.y <= y1:
            small.append((c.x, c.y, r))
    out: list = []
    while len(out) < n:
        cx, cy, r = small[rng.integers(len(small))]
        az = rng.uniform(0, 360)
        ends = [_GEOD.fwd(cx, cy, az + turn, r + rng.uniform(500, 2_500))[:2] for turn in (0.0, 180.0)]
        a, b = ((float(lon), float(lat)) for lon, lat in ends)
        if not (shapely.intersects_xy(union, *a) or shapely.intersects_xy(union, *b)):
            out.append((a, b))
    return out


def _inside(frame: nfz.LocalFrame, region, lonlat) -> bool:
    xy = frame.forward(lonlat)
    return bool(np.all(shapely.contains_xy(region.buffer(-10.0), xy[:, 0], xy[:, 1])))


def compare(air: nfz.Airspace, a, b) -> dict[str, float] | None:
    """The figures of one trip (``nan`` where a premise fails or no route exists at the comparison
    margin), or None when it is refused at the margin itself."""
    try:
        tiled = air.route(a, b)
        trip = nfz.plan_lonlat(a, b, air.zones, margin=air.margin)
    except (nfz.EndpointInZoneError, nfz.NoPathError):
        return None
    tile = air.tile(tiled.info["tile"])
    out = {
        "rel": tiled.length / trip.length - 1,
        "geodesic": tiled.geodesic_length / trip.geodesic_length - 1,
        "naive": tiled.length / (tile.scale_bound * trip.length) - 1,
        "turns": len(tiled.metric.waypoints) - 2,
        "tile_side": math.nan,
        "trip_side": math.nan,
    }
    try:
        trip_plus = nfz.plan_lonlat(a, b, air.zones, margin=tiled.info["comparison_margin"])
        tile_plus = nfz.plan_lonlat(
            a, b, air.zones, margin=trip.info["comparison_margin"], frame=tile.frame, region=tile.radius
        )
    except (nfz.EndpointInZoneError, nfz.NoPathError):
        return out
    if _inside(tile.frame, tile.region, trip_plus.waypoints):
        out["tile_side"] = tiled.length / (tile.scale_bound * trip_plus.length) - 1
    disk = shapely.Point(0.0, 0.0).buffer(trip.info["region_radius"], quad_segs=16)
    if _inside(trip.frame, disk, tile_plus.waypoints):
        out["trip_side"] = trip.length / (trip.info["scale_bound"] * tile_plus.length) - 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trips", type=int, default=30, help="trips per map (30)")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--tiny", action="store_true", help="3 trips per map")
    args = parser.parse_args(argv)
    if not DATA.is_dir():
        print(f"shared data not found at {DATA}", file=sys.stderr)
        return 2
    n = 3 if args.tiny else args.trips
    head = ["map", "trips (turning)", "T/P - 1, planar", "T/P - 1, geodesic", "bound, tile side"]
    print("| " + " | ".join([*head, "bound, trip side", "naive bound fails"]) + " |")
    print("|---|---|---|---|---|---|---|")
    for name, (file, kwargs, box) in MAPS.items():
        zones = nfz.read_zones(DATA / file, **kwargs)
        air = nfz.Airspace(zones, margin=150.0, graph="eager")
        trips = crossing_trips(zones, np.random.default_rng(args.seed), n, box)
        rows = [compare(air, a, b) for a, b in trips]
        got = [r for r in rows if r is not None]
        if not got:
            print(f"| {name} | 0 of {n} planned | | | | | |")
            continue

        def col(key: str, got: list = got) -> np.ndarray:
            return np.array([r[key] for r in got], dtype=np.float64)

        def side(key: str) -> str:
            v = col(key)
            ok = np.isfinite(v)
            return f"max {np.max(v[ok]):.2e} ({ok.sum()} applied)" if ok.any() else "not applied"

        print(
            f"| {name} | {len(got)} ({int(np.sum(col('turns') > 0))}) "
            f"| {col('rel').min():.2e} .. {col('rel').max():.2e} "
            f"| {col('geodesic').min():.2e} .. {col('geodesic').max():.2e} "
            f"| {side('tile_side')} | {side('trip_side')} | {int(np.sum(col('naive') > 0))} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
