"""Interoperability measurements (issue 14): reading the same zones from GDAL formats against pavnav's own
GeoJSON reader and geopandas, what exporting only the turn points costs in clearance, and seeded OMPL runs.

Run ``python -m evaluation.interop_benchmark`` from the repository root (needs the ``gis`` extra, and the
``ompl`` extra for the last table; the data is read from ``../shared/data``).

1. Reading: the whole UK NATS file (GeoJSON) is written once as GeoPackage, FlatGeobuf, Shapefile and KML
   with geopandas; each file is then read by :func:`nfz.read_zones` (validated zones) and, as the peer,
   by ``geopandas.read_file`` (a frame, nothing validated), best of ``--repeat``, in this process.  Ratios
   are against :func:`nfz.read_zones` on the GeoJSON.
2. Turn points: a GPX ``<rte>`` or the ``turns`` geometry is flown as geodesic legs between the planner's
   turns, not along the densified line.  For real trips this reports how far those legs stray from the
   planned line and the smallest clearance they keep from the obstacles, against the margin.
3. Seeds: the OMPL planners with ``seed`` and ``iterations`` (reproducible) against a 1 s time limit.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely
from pyproj import Geod

import nfz
from evaluation.hull_benchmark import best_time

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
GEOD = Geod(ellps="WGS84")
#: (name, file, start, goal, read options, filter options) of the trips of table 2 and 3.
TRIPS = [
    ("Staines-Barking", "uk_london_nats_eaip_20221229.geojson", (-0.51, 51.434), (0.081, 51.536), {}, {}),
    (
        "Montreux-Yverdon",
        "ch_flyland2016.openair.txt",
        (6.9106, 46.4312),
        (6.23, 46.61),
        {"invalid": "repair"},
        {"altitude": 120, "ground": (370, 1700)},
    ),
    ("Staines-Peak", "uk_nats_eaip_20221229.geojson", (-0.51, 51.434), (-1.8, 53.3), {}, {}),
]


def reading(repeat: int) -> None:
    import geopandas

    source = DATA / "uk_nats_eaip_20221229.geojson"
    zones = nfz.read_zones(source)
    frame = geopandas.GeoDataFrame.from_features(zones, crs=4326)
    scalar = lambda v: v is None or isinstance(v, str | int | float | bool)  # noqa: E731
    frame = frame[[c for c in frame.columns if c == "geometry" or frame[c].map(scalar).all()]]
    base = best_time(lambda: nfz.read_zones(source), repeat)
    print(
        f"1. reading {len(zones)} zones of {source.name} ({frame.shape[1] - 1} attributes), best of {repeat}"
    )
    print(f"{'format':<12}{'read_zones ms':>14}{'vs GeoJSON':>12}{'geopandas ms':>14}{'vs geopandas':>14}")
    print(f"{'GeoJSON':<12}{base * 1e3:>14.1f}{1.0:>12.2f}", end="")
    peer = best_time(lambda: geopandas.read_file(source), repeat)
    print(f"{peer * 1e3:>14.1f}{peer / base:>14.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, suffix, driver in [
            ("GeoPackage", ".gpkg", "GPKG"),
            ("FlatGeobuf", ".fgb", "FlatGeobuf"),
            ("Shapefile", ".shp", "ESRI Shapefile"),
            ("KML", ".kml", "KML"),
        ]:
            path = Path(tmp) / f"uk{suffix}"
            frame.to_file(path, driver=driver)
            got = nfz.read_zones(path)
            assert len(got) == len(zones), (label, len(got))
            t = best_time(lambda path=path: nfz.read_zones(path), repeat)
            peer = best_time(lambda path=path: geopandas.read_file(path), repeat)
            print(f"{label:<12}{t * 1e3:>14.1f}{base / t:>12.2f}{peer * 1e3:>14.1f}{peer / t:>14.2f}")
    print("(ratios above 1: faster than pavnav's GeoJSON reader / than geopandas.read_file)")


def _trip(name: str, file: str, start, goal, read: dict, keep: dict, **plan):  # type: ignore[no-untyped-def]
    zf = nfz.read_zones(DATA / file, **read)
    obstacles = nfz.filter_zones(zf, **keep)
    return obstacles, nfz.plan_lonlat(start, goal, obstacles, margin=150.0, **plan)


def turn_points() -> None:
    print("\n2. flying the turn points as geodesic legs instead of the densified line (margin 150 m)")
    print(
        f"{'trip':<18}{'km':>7}{'turns':>7}{'points':>8}{'max stray m':>13}{'min clearance m':>17}"
        f"{'check':>7}"
    )
    for name, file, start, goal, read, keep in TRIPS:
        obstacles, route = _trip(name, file, start, goal, read, keep)
        legs = [route.turns[:1]]
        for a, b in zip(route.turns[:-1], route.turns[1:], strict=True):
            n = max(1, int(GEOD.inv(a[0], a[1], b[0], b[1])[2] // 20))  # a point every 20 m
            legs += [np.array(GEOD.npts(a[0], a[1], b[0], b[1], n)).reshape(-1, 2), b[None]]
        flown = route.frame.forward(np.concatenate(legs))
        stray = float(np.max(shapely.distance(shapely.points(flown), route.metric.linestring)))
        path = shapely.LineString(flown)
        metric = route.info["metric_zones"]
        clearance = min(float(shapely.distance(path, z.geometry)) for z in metric) if metric else float("inf")
        try:
            nfz.check_lonlat_route(route.turns, obstacles)
            ok = "pass"
        except nfz.UnsafeRouteError:
            ok = "FAIL"
        print(
            f"{name:<18}{route.geodesic_length / 1e3:>7.1f}{len(route.turns):>7}{len(route.waypoints):>8}"
            f"{stray:>13.3f}{clearance:>17.2f}{ok:>7}"
        )
    print("(clearance: in the trip's planning frame, whose distances are true within its scale bound)")


def seeds(iterations: int) -> None:
    try:
        import ompl  # noqa: F401
    except ImportError:
        print("\n3. OMPL not installed: skipped")
        return
    name, file, start, goal, read, keep = TRIPS[0]
    print(f"\n3. OMPL on {name}: seed 1 with {iterations} iterations (twice) against a 1 s time limit")
    print(f"{'planner':<22}{'budget':<16}{'s':>7}{'km':>8}{'same route':>12}")
    for planner in ("ompl-rrtstar", "ompl-informedrrtstar", "ompl-bitstar"):
        for label, options in [
            (f"{iterations} it", {"seed": 1, "iterations": iterations}),
            ("1 s", {"time_limit": 1.0}),
        ]:
            runs = []
            t = time.perf_counter()
            for _ in range(2):
                try:
                    runs.append(
                        _trip(name, file, start, goal, read, keep, planner=planner, options=options)[1]
                    )
                except nfz.NoPathError:
                    runs.append(None)
            dt = (time.perf_counter() - t) / 2
            if any(r is None for r in runs):
                found = sum(r is not None for r in runs)
                print(f"{planner:<22}{label:<16}{dt:>7.2f}{'no route':>9}  ({found} of 2 runs found one)")
                continue
            same = np.array_equal(runs[0].waypoints, runs[1].waypoints)
            print(f"{planner:<22}{label:<16}{dt:>7.2f}{runs[0].length / 1e3:>8.2f}{same!s:>12}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.interop_benchmark", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=2000)
    args = parser.parse_args(argv)
    reading(args.repeat)
    turn_points()
    seeds(args.iterations)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
