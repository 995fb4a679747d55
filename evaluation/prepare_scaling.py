"""Preparation that scales: the visibility graph's preparation and query time against map size.

Run ``python -m evaluation.prepare_scaling`` from the repository root (``--tiny`` for a seconds-long
smoke run).

Maps: random maps of K = 80 ... 5,000 disjoint zones (:func:`evaluation.scenes.random_zone`, half convex,
half star-shaped, 6-30 vertices, radius 2-7 km) at the density of the planner benchmark's K = 80 map (the
square's side grows as ``sqrt(K / 80)`` from 100 km; the K = 80 map is the benchmark's own), and the whole
UK file (every one of its zones, projected to one :class:`nfz.LocalFrame` at its centroid, margin 150 m),
with ``--pairs`` random free start/goal pairs each.  Every preparation runs in a fresh process (spawned),
so that its peak resident memory is its own; each is timed in wall-clock and CPU seconds.

A third kind of map is the densest 150 km tile of :class:`nfz.Airspace` on the UK file (Manchester: its
zones in the tile's frame, the tile's planar margin and disk boundary), with ``--pairs`` trips of
5-40 km inside it.

Rows: ``pruned`` is :class:`nfz.VisibilityGraph` as shipped (candidate pruning by shadow radii on maps of
at least 2,000 nodes); ``dense`` is its reference path (every node pair's tangency, then the same exact
visibility test), run up to ``--dense-max-nodes``; ``ondemand`` is :class:`nfz.OnDemandGraph` (edges
found per query by lazy A*; its "preparation" is only rings, nodes and a grid, so its queries carry the
cost: compare query medians and p95 too, and ``even at``, the query count below which it costs less CPU
in all than ``pruned``); extremitypathfinder and pyvisgraph run in their own
venv (:func:`evaluation.planner_benchmark.ensure_peers_venv`) under a time cap of ``--peer-cap`` seconds
per map, and are not tried on larger maps once they exceeded it.  Every pavnav route is checked exactly
(:func:`nfz.validate_route`, margin held); ``dense``, ``ondemand`` and peer lengths are compared with
``pruned``'s.
The machine's load average is printed with each row, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import multiprocessing
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import shapely

import nfz
from nfz import visibility

from . import scenes
from .planner_benchmark import PEERS_DIR, ensure_peers_venv
from .real_maps import data_dir

__all__ = ["IMPLS", "fit_exponent", "local_pairs", "main", "measure", "scaled_map", "uk_map", "uk_tile_map"]

UK_FILE = "uk_nats_eaip_20221229.geojson"
UK_MARGIN = 150.0  # metres
DEFAULT_ZONES = (80, 320, 1000, 2000, 5000)
#: The pavnav planners measured: the eager graph as shipped, its dense reference, the on-demand graph.
IMPLS = ("pruned", "dense", "ondemand")
#: The densest 150 km tile of the UK file (its grid point nearest Manchester).
UK_TILE = (-2.2426, 53.4808)
OUT = Path(__file__).resolve().parent.parent / "docs" / "results"


def scaled_map(k: int, pairs: int, seed: int) -> dict[str, Any]:
    """``k`` disjoint :func:`evaluation.scenes.random_zone` zones (alternately convex and star-shaped) in a
    square of side ``100 km * sqrt(k / 80)``, and ``pairs`` free start/goal pairs; for ``k = 80`` the
    zones of :func:`evaluation.scenes.random_map` (same draws), in general the same density.

    Returns the scene dict ``{"name", "k", "zones", "pairs", "margin", "side"}``.
    """
    rng = np.random.default_rng(seed)
    side = scenes.SIDE * math.sqrt(k / 80)
    cell = 15e3  # > the largest zone's diameter: a new zone can only meet zones in the 3 x 3 cells around
    grid: dict[tuple[int, int], list[shapely.Polygon]] = {}
    zones: list[shapely.Polygon] = []
    while len(zones) < k:
        z = scenes.random_zone(rng, convex=len(zones) % 2 == 0, side=side)
        cx, cy = (int(c // cell) for c in z.centroid.coords[0])
        near = [o for i in (-1, 0, 1) for j in (-1, 0, 1) for o in grid.get((cx + i, cy + j), [])]
        if not any(z.intersects(o) for o in near):
            zones.append(z)
            grid.setdefault((cx, cy), []).append(z)
    tree = shapely.STRtree(zones)
    ends: list[list[float]] = []
    while len(ends) < 2 * pairs:
        p = rng.uniform(0, side, size=2)
        if not len(tree.query(shapely.Point(p), predicate="intersects")):
            ends.append(p.tolist())
    return {
        "name": f"random K={k}",
        "k": k,
        "side": side,
        "margin": 0.0,
        "zones": [np.asarray(z.exterior.coords)[:-1].tolist() for z in zones],
        "pairs": [[ends[2 * i], ends[2 * i + 1]] for i in range(pairs)],
    }


def uk_map(pairs: int, seed: int) -> dict[str, Any] | None:
    """Every zone of the UK file in one local frame at its centroid (margin 150 m), with ``pairs`` random
    start/goal pairs clear of every zone by twice the margin; None when the file is absent."""
    path = data_dir() / UK_FILE
    if not path.is_file():
        return None
    lonlat = list(nfz.read_zones(path, invalid="repair"))
    frame = nfz.LocalFrame(*shapely.union_all([z.geometry for z in lonlat]).centroid.coords[0])
    zones = [frame.project(z.geometry) for z in lonlat]
    rings = [np.asarray(p.exterior.coords)[:-1].tolist() for z in zones for p in getattr(z, "geoms", [z])]
    rng = np.random.default_rng([seed, 15])
    region = shapely.box(*shapely.union_all(zones).bounds)
    ends = scenes.free_points(rng, 2 * pairs, zones, clearance=2 * UK_MARGIN, region=region)
    return {
        "name": f"UK ({len(lonlat)} zones)",
        "k": len(lonlat),
        "margin": UK_MARGIN,
        "zones": rings,
        "pairs": [[ends[2 * i], ends[2 * i + 1]] for i in range(pairs)],
    }


def uk_tile_map(pairs: int, seed: int) -> dict[str, Any] | None:
    """The 150 km :class:`nfz.Airspace` tile of the UK file nearest Manchester (margin 150 m): its
    projected zones, planar margin and disk, with ``pairs`` trips of 5-40 km between points of the disk
    clear of every zone by twice the margin; None when the file is absent."""
    path = data_dir() / UK_FILE
    if not path.is_file():
        return None
    air = nfz.Airspace(nfz.read_zones(path, invalid="repair"), margin=UK_MARGIN, graph="lazy")
    tile = air.tile(air._key(0, *UK_TILE))
    parts = [p for z in tile.projected for p in getattr(z.geometry, "geoms", [z.geometry])]
    rings = [np.asarray(p.exterior.coords)[:-1].tolist() for p in parts]
    rng = np.random.default_rng([seed, 16])
    region = tile.region.buffer(-45e3)  # trips of up to 40 km keep to the tile's disk
    ends: list[list[float]] = []
    while len(ends) < 2 * pairs:
        a = scenes.free_points(rng, 1, parts, clearance=2 * UK_MARGIN, region=region)[0]
        d, th = rng.uniform(5e3, 40e3), rng.uniform(0, 2 * math.pi)
        b = [a[0] + d * math.cos(th), a[1] + d * math.sin(th)]
        if not len(tile.tree.query(shapely.Point(b), predicate="dwithin", distance=2 * UK_MARGIN)):
            ends += [a, b]
    return {
        "name": f"UK tile ({len(tile.projected)} zones)",
        "k": len(tile.projected),
        "margin": tile.planar_margin,
        "boundary": np.asarray(tile.region.exterior.coords)[:-1].tolist(),
        "zones": rings,
        "pairs": [[ends[2 * i], ends[2 * i + 1]] for i in range(pairs)],
    }


@contextlib.contextmanager
def _path(name: str) -> Iterator[None]:
    """Force the visibility graph's preparation path: ``"pruned"`` (whatever the map's size) or
    ``"dense"`` (every node pair, the reference); ``"ondemand"`` builds no edges at all."""
    old = visibility._PRUNE_MIN_NODES
    visibility._PRUNE_MIN_NODES = 10**12 if name == "dense" else 0
    try:
        yield
    finally:
        visibility._PRUNE_MIN_NODES = old


def measure(scene: dict[str, Any], path: str, budget: float = math.inf) -> dict[str, Any]:
    """Prepare ``scene`` on one path and answer its pairs and its ``"local"`` pairs, if any (meant for
    a fresh process): wall and CPU seconds of the preparation, peak resident memory (MiB, after the
    queries), graph size, query times and lengths, and how many routes failed the exact check.  Each
    pair list stops once its queries took ``budget`` CPU seconds (``answered`` says how many ran; the
    pairs are in random order, so those are a fair sample)."""
    zones = nfz.as_zones(scene["zones"])
    boundary = scene.get("boundary")
    kw = {"margin": scene["margin"], "boundary": boundary}
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    planner = nfz.OnDemandGraph if path == "ondemand" else nfz.VisibilityGraph
    with _path(path):
        t0, c0 = time.perf_counter(), time.process_time()
        vg = planner(zones, **kw)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    peak_prepared = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    answers = _answer(vg, scene["pairs"], zones, kw, budget)
    local = _answer(vg, scene.get("local", []), zones, kw, budget)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    pruned = getattr(vg, "_pruned", None)
    return {
        "path": path,
        "prepare_s": wall,
        "prepare_cpu_s": cpu,
        "peak_mib": peak,
        "peak_prepared_mib": peak_prepared,
        "base_mib": base,
        "nodes": len(vg.nodes),
        "edges": len(vg.edges),
        "candidates": None if pruned is None else int(pruned.pairs.shape[1]),
        **{k: v for k, v in answers.items()},
        **{f"local_{k}": v for k, v in local.items() if k != "lengths"},
        "local_lengths": local["lengths"],
        "invalid": answers["invalid"] + local["invalid"],
        "load": os.getloadavg()[0],
    }


def _answer(
    vg: nfz.VisibilityGraph, pairs: list, zones: Any, kw: dict[str, Any], budget: float
) -> dict[str, Any]:
    """Plan ``pairs`` on ``vg`` until their CPU time exceeds ``budget``: wall and CPU medians and p95
    (ms), lengths (None for no path or not run), routes failing :func:`nfz.validate_route`."""
    times, cpu_times, lengths, invalid = [], [], [], 0
    for s, g in pairs:
        if sum(cpu_times) > budget:
            lengths.append(None)
            continue
        t, c = time.perf_counter(), time.process_time()
        try:
            route = vg.shortest_path(s, g)
        except nfz.NoPathError:
            route = None
        times.append(time.perf_counter() - t)
        cpu_times.append(time.process_time() - c)
        lengths.append(None if route is None else route.length)
        if route is not None and nfz.validate_route(route, zones, **kw):
            invalid += 1

    def ms(x: list[float], q: float) -> float:
        return 1e3 * float(np.percentile(x, q)) if x else math.nan

    return {
        "query_median_ms": ms(times, 50),
        "query_p95_ms": ms(times, 95),
        "query_cpu_median_ms": ms(cpu_times, 50),
        "query_cpu_p95_ms": ms(cpu_times, 95),
        "query_cpu_total_s": float(np.sum(cpu_times)),
        "answered": len(times),
        "lengths": lengths,
        "invalid": invalid,
    }


def local_pairs(scene: dict[str, Any], count: int, seed: int) -> list[list[list[float]]]:
    """``count`` trips of 10-30 km on ``scene``'s map between points clear of every zone by twice its
    margin (plus 1 m): the queries whose ellipse stays small whatever the map's size."""
    polys = [shapely.Polygon(z) for z in scene["zones"]]
    tree = shapely.STRtree(polys)
    lo, hi = np.min([p.bounds[:2] for p in polys], axis=0), np.max([p.bounds[2:] for p in polys], axis=0)
    rng = np.random.default_rng([seed, 17])
    clear = 2 * scene["margin"] + 1.0
    out: list[list[list[float]]] = []
    while len(out) < count:
        a = rng.uniform(lo, hi)
        d, th = rng.uniform(10e3, 30e3), rng.uniform(0, 2 * math.pi)
        b = a + d * np.array([math.cos(th), math.sin(th)])
        if not len(tree.query(shapely.points([a, b]), predicate="dwithin", distance=clear)[0]):
            out.append([a.tolist(), b.tolist()])
    return out


def _in_fresh_process(scene: dict[str, Any], path: str, budget: float = math.inf) -> dict[str, Any]:
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply(measure, (scene, path, budget))


def run_peer(scene: dict[str, Any], peer: str, cap: float) -> dict[str, Any] | None:
    """One peer's preparation and query times and routes on ``scene`` (its zones inflated by pavnav's
    margin), or None when it did not finish within ``cap`` seconds."""
    python = ensure_peers_venv()
    zones = [
        np.asarray(z.rings[0]).tolist()
        for z in (nfz.inflate(z, scene["margin"]) for z in nfz.as_zones(scene["zones"]))
    ]
    xy = np.concatenate([np.asarray(z) for z in zones] + [np.reshape(scene["pairs"], (-1, 2))])
    lo, hi = float(xy.min()), float(xy.max())
    pad = 0.01 * (hi - lo)
    peer_scene = dict(scene, zones=zones, box=[lo - pad, hi + pad])
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "scenes.json", Path(tmp) / "routes.json"
        src.write_text(json.dumps([peer_scene]))
        try:
            subprocess.run(
                [python, PEERS_DIR / "run_peers.py", src, dst, peer],
                check=True,
                timeout=cap,
                capture_output=True,
            )
        except subprocess.TimeoutExpired:
            return None
        return json.loads(dst.read_text())[0][peer]


def fit_exponent(nodes: Sequence[float], seconds: Sequence[float]) -> float:
    """Least-squares slope of ``log(seconds)`` against ``log(nodes)``."""
    x, y = np.log(np.asarray(nodes, float)), np.log(np.asarray(seconds, float))
    return float(np.polyfit(x, y, 1)[0])


def _length(route: list | None) -> float | None:
    if not route:
        return None
    w = np.asarray(route, float)
    return float(np.sum(np.hypot(*np.diff(w, axis=0).T)))


def _break_even(eager: dict[str, Any], other: dict[str, Any]) -> float:
    """The query count (by median CPU times) below which ``other`` (cheaper to prepare) costs less CPU in
    all than ``eager``: ``inf`` when its queries are not slower, ``nan`` without CPU times."""
    extra = other.get("query_cpu_median_ms", math.nan) - eager.get("query_cpu_median_ms", math.nan)
    saved = eager["prepare_cpu_s"] - other["prepare_cpu_s"]
    if not (math.isfinite(extra) and math.isfinite(saved)):
        return math.nan
    return math.inf if extra <= 0 else max(saved, 0.0) / (1e-3 * extra)


def _deviation(ours: list, theirs: list) -> tuple[float, int]:
    """Largest relative length difference over the pairs both solved, and how many both solved."""
    both = [(a, b) for a, b in zip(ours, theirs, strict=True) if a is not None and b is not None]
    if not both:
        return math.nan, 0
    return max(abs(b - a) / a if a > 0 else abs(b - a) for a, b in both), len(both)


def _plot(rows: list[dict[str, Any]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))

    def cpu_or_wall(r: dict[str, Any], cpu: str, wall: str) -> float:
        """CPU time where measured (steadier on a shared machine), else wall (the peers)."""
        v = r.get(cpu, math.nan)
        return r[wall] if v is None or not math.isfinite(v) else v

    for impl, style, colour in (
        ("pruned", "o-", "C0"),
        ("dense", "s--", "C1"),
        ("ondemand", "D-", "C3"),
        ("extremitypathfinder", "^:", "C4"),
        ("pyvisgraph", "v:", "C5"),
    ):
        mine = [r for r in rows if r["impl"] == impl]
        pts = sorted((r["nodes"], cpu_or_wall(r, "prepare_cpu_s", "prepare_s")) for r in mine if r["random"])
        if pts:
            ax1.loglog(*zip(*pts, strict=True), style, color=colour, label=impl)
        real = [(r["nodes"], cpu_or_wall(r, "prepare_cpu_s", "prepare_s")) for r in mine if not r["random"]]
        if real:
            ax1.loglog(
                *zip(*real, strict=True), style[0], color=colour, mfc="none", ms=11, label=f"{impl} (UK)"
            )
        q = sorted(
            (r["nodes"], cpu_or_wall(r, "query_cpu_median_ms", "query_median_ms"))
            for r in mine
            if r["random"]
        )
        if q:
            ax2.loglog(*zip(*q, strict=True), style, color=colour, label=f"{impl}, map-wide")
        local = sorted(
            (r["nodes"], r["local_query_cpu_median_ms"])
            for r in mine
            if r["random"] and math.isfinite(r.get("local_query_cpu_median_ms", math.nan))
        )
        if local:
            ax2.loglog(
                *zip(*local, strict=True), style[0] + ":", color=colour, mfc="none", label=f"{impl}, 10-30 km"
            )
    ax1.set(xlabel="graph nodes (zone vertices kept)", ylabel="preparation, CPU s", title="Preparation")
    ax2.set(xlabel="graph nodes", ylabel="median query, CPU ms", title="Queries (random maps)")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.prepare_scaling", description=__doc__)
    parser.add_argument("--zones", type=int, nargs="*", default=list(DEFAULT_ZONES))
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--dense-max-nodes", type=int, default=15_000)
    parser.add_argument("--peer-cap", type=float, default=180.0, help="seconds per peer and map")
    parser.add_argument("--no-peers", action="store_true")
    parser.add_argument("--no-uk", action="store_true", help="no UK file, neither whole nor its tile")
    parser.add_argument("--no-ondemand", action="store_true", help="leave out nfz.OnDemandGraph")
    parser.add_argument("--local-pairs", type=int, default=20, help="10-30 km trips per map (not the tile)")
    parser.add_argument(
        "--query-budget", type=float, default=120.0, help="CPU seconds of OnDemandGraph queries per pair list"
    )
    parser.add_argument("--tiny", action="store_true", help="K = 20, 40; 4 pairs; no peers, no UK file")
    parser.add_argument("--out", type=Path, default=OUT, help="folder of prepare_scaling.{json,png}")
    args = parser.parse_args(argv)
    if args.tiny:
        args.zones, args.pairs, args.no_peers, args.no_uk, args.local_pairs = [20, 40], 4, True, True, 3
    print(f"load average at start (1, 5, 15 min): {os.getloadavg()} on {os.cpu_count()} cpus")
    maps = [scaled_map(k, args.pairs, seed=k) for k in args.zones]
    real = [] if args.no_uk else [uk_map(args.pairs, seed=1), uk_tile_map(args.pairs, seed=1)]
    maps += [m for m in real if m is not None]
    for sc in maps:
        if "boundary" not in sc:  # the tile's pairs are local already
            sc["local"] = local_pairs(sc, args.local_pairs, seed=sc["k"])
    rows: list[dict[str, Any]] = []
    peers_left = set() if args.no_peers else {"extremitypathfinder", "pyvisgraph"}
    head = (
        f"{'map':<20}{'impl':<21}{'nodes':>7}{'prep s':>9}{'cpu s':>8}{'MiB':>7}{'q med ms':>9}"
        f"{'q p95 ms':>9}{'x prep':>9}{'x query':>9}{'even at':>9}{'len dev':>9}{'local ms':>9}{'l p95':>8}"
        f"{'x local':>8}{'load':>6}"
    )
    print(head + "\n" + "-" * len(head))
    for sc in maps:
        random_map = sc["name"].startswith("random")
        ours = _in_fresh_process(sc, "pruned")
        results = [("pruned", ours)]
        if ours["nodes"] <= args.dense_max_nodes:
            results.append(("dense", _in_fresh_process(sc, "dense")))
        if not args.no_ondemand:
            results.append(("ondemand", _in_fresh_process(sc, "ondemand", args.query_budget)))
        for peer in sorted(peers_left):
            t0 = time.perf_counter()
            res = run_peer(sc, peer, args.peer_cap)
            if res is None:
                print(
                    f"{sc['name']:<20}{peer:<21} did not finish within {args.peer_cap:.0f} s: not run further"
                )
                peers_left.discard(peer)
                rows.append({"map": sc["name"], "impl": peer, "random": random_map, "capped": args.peer_cap})
                continue
            res = {
                "prepare_s": res["prepare"],
                "prepare_cpu_s": math.nan,
                "peak_mib": math.nan,
                "nodes": ours["nodes"],
                "query_median_ms": 1e3 * float(np.median(res["queries"])),
                "query_p95_ms": 1e3 * float(np.percentile(res["queries"], 95)),
                "lengths": [_length(r) for r in res["routes"]],
                "wall_s": time.perf_counter() - t0,
                "load": os.getloadavg()[0],
            }
            results.append((peer, res))
        for impl, res in results:
            dev, both = _deviation(ours["lengths"], res["lengths"])
            if "local_lengths" in res:
                local_dev, _ = _deviation(ours["local_lengths"], res["local_lengths"])
                dev = max(dev, local_dev) if math.isfinite(local_dev) else dev
            row = {
                "map": sc["name"],
                "k": sc["k"],
                "impl": impl,
                "random": random_map,
                **{k: v for k, v in res.items() if k not in ("lengths", "local_lengths")},
                "length_dev": dev,
                "solved_both": both,
                "ratio": res["prepare_s"] / ours["prepare_s"],
                "query_ratio": res["query_median_ms"] / ours["query_median_ms"],
                "break_even": _break_even(ours, res) if impl == "ondemand" else math.nan,
                "local_ratio": res.get("local_query_median_ms", math.nan) / ours["local_query_median_ms"],
            }
            rows.append(row)
            print(
                f"{sc['name']:<20}{impl:<21}{row['nodes']:>7}{row['prepare_s']:>9.3f}"
                f"{row['prepare_cpu_s']:>8.2f}{row['peak_mib']:>7.0f}{row['query_median_ms']:>9.2f}"
                f"{row['query_p95_ms']:>9.2f}{row['ratio']:>9.3g}{row['query_ratio']:>9.3g}"
                f"{row['break_even']:>9.3g}{dev:>9.1e}{row.get('local_query_median_ms', math.nan):>9.2f}"
                f"{row.get('local_query_p95_ms', math.nan):>8.1f}{row['local_ratio']:>8.3g}"
                f"{row['load']:>6.2f}"
            )
    slopes = {}
    for impl in ("pruned", "ondemand"):
        fitted = [r for r in rows if r["impl"] == impl and r["random"] and r["nodes"] >= 1000]
        if len(fitted) > 1:
            nodes = [r["nodes"] for r in fitted]
            slopes[impl] = {
                "prepare_cpu": fit_exponent(nodes, [r["prepare_cpu_s"] for r in fitted]),
                "query_cpu_median": fit_exponent(nodes, [r["query_cpu_median_ms"] for r in fitted]),
            }
            print(
                f"\nfitted exponents of {impl} (random maps of >= 1,000 nodes, CPU): preparation "
                f"{slopes[impl]['prepare_cpu']:.2f}, median query {slopes[impl]['query_cpu_median']:.2f}"
            )
    slope = slopes.get("pruned", {}).get("prepare_cpu")
    print(f"load average at end (1, 5, 15 min): {os.getloadavg()}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "prepare_scaling.json").write_text(
        json.dumps({"rows": rows, "slope": slope, "slopes": slopes}, indent=1)
    )
    _plot([r for r in rows if "prepare_s" in r], args.out / "prepare_scaling.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
