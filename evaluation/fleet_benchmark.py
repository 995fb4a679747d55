"""Fleets of routes on one prepared airspace: :meth:`nfz.Airspace.routes` on local processes and on Dask.

Run ``python -m evaluation.fleet_benchmark`` from the repository root (needs ``../shared/data``;
``--tiny`` for a quick check).  In one process, on the London NATS file (margin 150 m):

1. ``--trips`` random trips, ends uniform in the file's bounding box (``--seed``);
2. prepare-once against per call: the first ``--compare`` trips through :meth:`Airspace.route` and through
   :func:`nfz.plan_lonlat` on the whole file (what ``pavnav plan`` does per trip), with the ratio;
3. the whole batch through ``.routes(workers=--workers)`` (process start, shipping and preparation
   included), then on a Dask ``LocalCluster`` (client) and through a scheduler address (a ``dask
   scheduler`` and ``dask worker`` processes started here), each checked identical to the first;
4. the whole UK file: read and filtered once, indexed, then ``--uk-trips`` random 5-40 km trips through
   ``.routes(workers=--workers)``, the tiles they need prepared on the workers (``--uk-trips 0`` skips).

``--write-trips trips.csv`` only writes the London trips as a ``pavnav batch`` trips file.
"""

from __future__ import annotations

import argparse
import collections
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import nfz

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
LONDON = "uk_london_nats_eaip_20221229.geojson"
UK = "uk_nats_eaip_20221229.geojson"


def random_trips(bounds: tuple[float, float, float, float], n: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = bounds
    ends = rng.uniform([x0, y0], [x1, y1], (n, 2, 2))
    return [(tuple(a), tuple(b)) for a, b in ends.tolist()]


def short_trips(bounds: tuple[float, float, float, float], n: int, seed: int) -> list:
    """Trips 5-40 km long in a random direction from a point uniform in ``bounds``."""
    from pyproj import Geod

    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = bounds
    a = rng.uniform([x0, y0], [x1, y1], (n, 2))
    lon, lat, _ = Geod(ellps="WGS84").fwd(a[:, 0], a[:, 1], rng.uniform(0, 360, n), rng.uniform(5e3, 40e3, n))
    return [((float(p[0]), float(p[1])), (float(q), float(r))) for p, q, r in zip(a, lon, lat, strict=True)]


def same(a: list[nfz.TripOutcome], b: list[nfz.TripOutcome]) -> bool:
    return all(
        x.id == y.id
        and x.reason == y.reason
        and (not x.ok or np.array_equal(x.route.waypoints, y.route.waypoints))
        for x, y in zip(a, b, strict=True)
    ) and len(a) == len(b)


def summary(out: list[nfz.TripOutcome]) -> str:
    counts = collections.Counter(o.reason or "planned" for o in out)
    return ", ".join(f"{k} {v}" for k, v in counts.most_common())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_by_address(air: nfz.Airspace, pairs: list, workers: int) -> tuple[float, list[nfz.TripOutcome]]:
    """``.routes`` through the address of a scheduler and workers started as their own processes."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    path = [str(Path(nfz.__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p)}  # the workers import this nfz
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port)]
    worker = ["distributed.cli.dask_worker", address, "--nworkers", str(workers), "--nthreads", "1"]
    procs = [subprocess.Popen([sys.executable, "-m", *scheduler, "--dashboard-address", ":0"], **quiet)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", *worker, "--no-dashboard"], **quiet))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        t0 = time.perf_counter()
        out = air.routes(pairs, scheduler=address)
        return time.perf_counter() - t0, out
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=30)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trips", type=int, default=10_000, help="London trips (10000)")
    parser.add_argument("--workers", type=int, default=2, help="local processes and Dask workers (2)")
    parser.add_argument("--compare", type=int, default=100, help="trips timed against plan_lonlat (100)")
    parser.add_argument("--uk-trips", type=int, default=1000, help="UK trips whose tiles are prepared (1000)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--graph", default="auto", choices=nfz.airspace.GRAPHS, help="tiles' planner (auto)")
    parser.add_argument("--no-dask", action="store_true", help="skip the two Dask runs")
    parser.add_argument("--tiny", action="store_true", help="60 trips, 10 compared, 20 UK trips")
    parser.add_argument("--write-trips", metavar="CSV", help="only write the London trips for pavnav batch")
    args = parser.parse_args(argv)
    if args.tiny:
        args.trips, args.compare, args.uk_trips = 60, 10, 20
    if not DATA.is_dir():
        print(f"shared data not found at {DATA}", file=sys.stderr)
        return 2
    if args.write_trips:
        pairs = random_trips(nfz.read_zones(DATA / LONDON).bounds, args.trips, args.seed)
        with open(args.write_trips, "w") as f:
            f.write("id,from_lon,from_lat,to_lon,to_lat\n")
            f.writelines(f"t{k},{a[0]!r},{a[1]!r},{b[0]!r},{b[1]!r}\n" for k, (a, b) in enumerate(pairs))
        print(f"{len(pairs)} random London trips -> {args.write_trips}")
        return 0
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    t0 = time.perf_counter()
    london = nfz.read_zones(DATA / LONDON)
    air = nfz.Airspace(london, margin=150, graph=args.graph)
    pairs = random_trips(london.bounds, args.trips, args.seed)
    t_index = time.perf_counter() - t0
    print(f"London: {len(london)} zones read and indexed in {t_index:.2f} s; {len(pairs)} random trips")

    # Prepare once against per call, on the same trips in this process.
    sample = pairs[: args.compare]
    t0 = time.perf_counter()
    air.prepare(sample)
    t_prep = time.perf_counter() - t0
    per_call, prepared = [], []
    for a, b in sample:
        t = time.perf_counter()
        try:
            nfz.plan_lonlat(a, b, london, margin=150)
        except nfz.NFZError:
            pass
        per_call.append(time.perf_counter() - t)
        t = time.perf_counter()
        air.outcome(None, a, b)
        prepared.append(time.perf_counter() - t)
    ratio = sum(per_call) / sum(prepared)
    print(
        f"per trip, {len(sample)} trips: plan_lonlat median {statistics.median(per_call) * 1e3:.1f} ms, "
        f"Airspace.route median {statistics.median(prepared) * 1e3:.1f} ms "
        f"(p95 {np.percentile(prepared, 95) * 1e3:.1f} ms; tiles prepared in {t_prep:.2f} s): "
        f"plan_lonlat / Airspace = {ratio:.1f}x"
    )

    t0 = time.perf_counter()
    local = air.routes(pairs, workers=args.workers)
    t_local = time.perf_counter() - t0
    tiles = collections.Counter(k[0] for k in air.prepared)
    cpu = sum(o.cpu_seconds for o in local)
    t_tiles = sum(t.seconds for t in air._tiles.values())
    print(
        f"{len(pairs)} trips on {args.workers} local processes: {t_local:.1f} s "
        f"({len(pairs) / t_local:.0f} trips/s; {summary(local)}; {len(air.prepared)} tiles by level "
        f"{dict(sorted(tiles.items()))} prepared in {t_tiles:.1f} s); the workers' CPU time on the trips "
        f"{cpu:.1f} s, {cpu / args.workers:.1f} s per worker"
    )
    if not args.no_dask:
        from distributed import Client, LocalCluster

        with (
            LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None) as cluster,
            Client(cluster) as client,
        ):
            t0 = time.perf_counter()
            on_cluster = air.routes(pairs, scheduler=client)
            t_cluster = time.perf_counter() - t0
        print(
            f"Dask LocalCluster ({args.workers} workers): {t_cluster:.1f} s, "
            f"identical to local: {same(local, on_cluster)}"
        )
        t_addr, by_address = dask_by_address(air, pairs, args.workers)
        print(
            f"Dask scheduler address (scheduler + {args.workers} worker processes): {t_addr:.1f} s, "
            f"identical to local: {same(local, by_address)}"
        )

    if args.uk_trips:
        t0 = time.perf_counter()
        uk_file = nfz.read_zones(DATA / UK, invalid="repair")
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        uk = nfz.Airspace(uk_file, margin=150, altitude=120.0, ground=(0.0, 700.0), graph=args.graph)
        t_idx = time.perf_counter() - t0
        trips = short_trips(uk_file.bounds, args.uk_trips, args.seed)
        t0 = time.perf_counter()
        out = uk.routes(trips, workers=args.workers)
        t_batch = time.perf_counter() - t0
        times = sorted(t.seconds for t in uk._tiles.values())
        planned = [o.seconds for o in out if o.ok]
        print(
            f"UK: {len(uk_file)} zones read in {t_read:.2f} s, {len(uk.zones)} obstacles at 120 m AGL "
            f"indexed in {t_idx:.2f} s; {len(trips)} trips of 5-40 km on {args.workers} local processes in "
            f"{t_batch:.1f} s, preparation included: {len(times)} tiles (each median "
            f"{statistics.median(times):.2f} s, max {times[-1]:.2f} s, {sum(times):.1f} s in all); "
            f"{summary(out)}; planned median {statistics.median(planned) * 1e3:.1f} ms"
            if times and planned
            else f"UK: {len(uk.zones)} obstacles; nothing planned ({summary(out)})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
