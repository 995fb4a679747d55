"""Scaling experiments: time against problem size, each implementation side by side with its peers.

Each task measures one size in one process, alone on the machine (the runner's ``serial`` tasks), so the
ratios between the implementations it times are fair:

- :func:`hull_size`: :func:`nfz.graham_scan` against Qhull (scipy) and GEOS (shapely) on ``n`` uniform
  points and ``n`` points on a circle;
- :func:`map_size`: visibility-graph preparation and median query time, and the furthest-vertex
  planners' median planning time (``max_depth=16``, as in the planners experiment), on a map of ``K``
  random zones; with ``peers=True`` also extremitypathfinder and pyvisgraph (in their own venv, see
  :mod:`evaluation.planner_benchmark`);
- :func:`flock_size`: :func:`flocking.simulate` agent-steps per second at ``N`` agents against the dense
  O(N^2) reference (:mod:`evaluation.flocking_scaling`; above ``dense_max`` the reference's time is
  extrapolated as N^2 from a smaller run, and marked so).

:func:`fit_exponent` fits ``time ~ size^alpha`` on log-log axes.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.spatial
import shapely

import flocking
import nfz

from .. import flocking_scaling, hull_benchmark, planner_benchmark, scenes
from ..batch import plan_pairs
from ..runner import Task
from ..tables import fit_exponent, loglog, markdown_table, save_figure
from .base import Experiment

__all__ = [
    "FLOCKING",
    "HULL",
    "MAPS",
    "PEERS_MAX_K",
    "fit_exponent",
    "flock_report",
    "flock_size",
    "flock_tasks",
    "hull_report",
    "hull_size",
    "hull_tasks",
    "map_size",
    "map_tasks",
    "maps_report",
]

_SCALING = {
    "tiny": {"hull": [1_000, 4_000], "maps": [3, 6], "pairs": 3, "flocks": [100, 400], "budget": 0.2},
    "quick": {"hull": [10**3, 10**4, 10**5], "maps": [5, 10, 20, 40], "pairs": 10,
              "flocks": [100, 1_000, 10_000], "budget": 1.0},
    "full": {"hull": [10**3, 10**4, 10**5, 10**6], "maps": [5, 10, 20, 40, 80, 160], "pairs": 30,
             "flocks": [100, 1_000, 10_000, 100_000], "budget": 3.0},
}  # fmt: skip
#: The largest map the peers are timed on (extremitypathfinder takes about 30 s to prepare 80 zones).
PEERS_MAX_K = 80


def hull_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    """A serial task per point count."""
    return [
        Task("hull", f"n={n}", f"{__name__}:hull_size", {"n": n}, serial=True) for n in _SCALING[size]["hull"]
    ]


def map_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    """A serial task per zone count; the peers (``options["peers"]``, default at the full size only) up to
    :data:`PEERS_MAX_K` zones."""
    cfg, peers = _SCALING[size], bool(options.get("peers", size == "full"))
    return [
        Task(
            "maps",
            f"k={k}",
            f"{__name__}:map_size",
            {"k": k, "pairs": cfg["pairs"], "peers": peers and k <= PEERS_MAX_K},
            serial=True,
        )
        for k in cfg["maps"]
    ]


def flock_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    """A serial task per (dimension, population); 3-D at the full size only."""
    cfg = _SCALING[size]
    dims = (2, 3) if size == "full" else (2,)
    return [
        Task("flocking-scaling", f"n={n}-d{d}", f"{__name__}:flock_size",
             {"n": n, "dim": d, "budget": cfg["budget"]}, serial=True)
        for d in dims
        for n in cfg["flocks"]
    ]  # fmt: skip


def hull_size(n: int, seed: int = 0, repeat: int = 3) -> list[dict[str, Any]]:
    """Rows ``{case, n, impl, seconds, vertices}`` for the three hull implementations at one size."""
    rng = np.random.default_rng([seed, n])
    t = np.sort(rng.random(n)) * 2 * np.pi
    cases = {"uniform": rng.random((n, 2)), "circle": np.column_stack((np.cos(t), np.sin(t)))}
    rows = []
    for case, pts in cases.items():
        ours, qhull = nfz.graham_scan(pts), scipy.spatial.ConvexHull(pts).vertices
        impls = {
            "pavnav": lambda pts=pts: nfz.graham_scan(pts),
            "qhull": lambda pts=pts: scipy.spatial.ConvexHull(pts),
            "geos": lambda pts=pts: shapely.convex_hull(shapely.MultiPoint(pts)),
        }
        for impl, fn in impls.items():
            rows.append(
                {
                    "case": case,
                    "n": n,
                    "impl": impl,
                    "seconds": hull_benchmark.best_time(fn, repeat),
                    "vertices": len(ours) if impl == "pavnav" else len(qhull),
                    "load": os.getloadavg()[0],
                }
            )
    return rows


def map_size(k: int, pairs: int = 20, seed: int | None = None, peers: bool = False) -> list[dict[str, Any]]:
    """Rows ``{k, nodes, impl, prepare_s, query_s, solved, valid}`` for each planner on one map size."""
    sc = scenes.random_map(k, pairs, seed=k if seed is None else seed)
    zones, ends = sc["zones"], sc["pairs"]
    vis = plan_pairs(zones, ends, planner="visibility")
    for found in vis.results:
        if found.error is not None:  # the map's endpoints are free: the optimum always exists
            raise found.error
    graph = vis.graph
    optimum = [found.route.length for found in vis.results if found.route is not None]
    rows = [_map_row(k, graph, "visibility", vis.prepare_s, vis.seconds, len(ends), len(ends))]
    for name in ("furthest-vertex", "furthest-vertex-robust"):
        batch = plan_pairs(zones, ends, planner=name, max_depth=16)
        valid = sum(found.valid for found in batch.results)
        rows.append(_map_row(k, graph, name, math.nan, batch.seconds, len(ends), valid))
    if peers:
        sc["box"] = [-0.01 * scenes.SIDE, 1.01 * scenes.SIDE]
        zs = nfz.as_zones(zones)
        for name, result in planner_benchmark.run_peers([sc])[0].items():
            valid, lengths_ok = 0, 0
            for route, best in zip(result["routes"], optimum, strict=True):
                if route is None or len(route) < 2:
                    continue
                wp = np.asarray(route, dtype=float)
                if not nfz.validate_route(wp, zs):
                    valid += 1
                    length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
                    lengths_ok += abs(length - best) <= 1e-6 * best
            row = _map_row(k, graph, name, result["prepare"], result["queries"], len(ends), valid)
            row["optimal"] = lengths_ok
            rows.append(row)
    return rows


def _map_row(k: int, graph: Any, impl: str, prepare: float, times: list, runs: int, valid: int) -> dict:
    return {
        "k": k,
        "nodes": len(graph.nodes),
        "impl": impl,
        "prepare_s": prepare,
        "query_s": float(np.median(times)),
        "runs": runs,
        "valid": valid,
        "load": os.getloadavg()[0],
    }


def flock_size(
    n: int, dim: int = 2, budget: float = 2.0, dense_max: int = 5_000, precision: str = "float64"
) -> list[dict[str, Any]]:
    """Rows ``{n, dim, impl, steps_per_s, agent_steps_per_s, extrapolated}`` for the simulator and the
    dense reference at one population size."""
    params = flocking.Params(dt=0.1, precision=precision)
    state = flocking_scaling.scenario(n, dim, params)

    def fast(s: flocking.State, steps: int) -> flocking.State:
        return flocking.simulate(s, params, steps=steps, save_every=steps).final

    seconds, peak = flocking_scaling.rate(fast, state, budget)
    extrapolated = n > dense_max
    m = min(n, dense_max)
    small = flocking_scaling.scenario(m, dim, params)
    t0 = time.perf_counter()
    flocking_scaling.dense_step(small, params)
    dense_seconds = (time.perf_counter() - t0) * (n / m) ** 2
    base = {"n": n, "dim": dim, "precision": precision, "load": os.getloadavg()[0]}
    return [
        {**base, "impl": "pavnav", "step_s": seconds, "agent_steps_per_s": n / seconds,
         "real_time_factor": params.dt / seconds, "peak_mib": peak, "extrapolated": False},
        {**base, "impl": "dense", "step_s": dense_seconds, "agent_steps_per_s": n / dense_seconds,
         "real_time_factor": params.dt / dense_seconds, "peak_mib": math.nan, "extrapolated": extrapolated},
    ]  # fmt: skip


def hull_report(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    """The hull section: times and speed-ups per size, and the log-log plot."""
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    table = []
    for case in cases:
        for n in sorted({r["n"] for r in rows if r["case"] == case}):
            t = {r["impl"]: r["seconds"] for r in rows if r["case"] == case and r["n"] == n}
            table.append(
                {"case": case, "n": n, "pavnav_ms": 1e3 * t["pavnav"], "qhull_ms": 1e3 * t["qhull"],
                 "geos_ms": 1e3 * t["geos"], "speedup_vs_qhull": t["qhull"] / t["pavnav"],
                 "speedup_vs_geos": t["geos"] / t["pavnav"],
                 "load": max(r["load"] for r in rows if r["case"] == case and r["n"] == n)}
            )  # fmt: skip
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 3.8), squeeze=False)
    for ax, case in zip(axes[0], cases, strict=True):
        groups = {}
        for impl in ("pavnav", "qhull", "geos"):
            sel = sorted((r["n"], r["seconds"]) for r in rows if r["case"] == case and r["impl"] == impl)
            groups[impl] = ([s[0] for s in sel], [s[1] for s in sel])
        loglog(ax, groups, "points n", "seconds (best of 3)", f"convex hull, {case} points")
    png = save_figure(fig, plots / "hull_scaling.png")
    return "Ratios above 1: `nfz.graham_scan` is faster.\n\n" + markdown_table(table), [png]


def maps_report(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    """The maps section: times per map size, fitted exponents, and the speed-ups against the peers."""
    import matplotlib.pyplot as plt

    impls = list(dict.fromkeys(r["impl"] for r in rows))
    table = sorted(rows, key=lambda r: (r["k"], impls.index(r["impl"])))
    cols = ["k", "nodes", "impl", "prepare_s", "query_s", "runs", "valid", "load"]
    if any("optimal" in r for r in rows):
        cols.append("optimal")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    prep, query = {}, {}
    for impl in impls:
        sel = sorted((r["nodes"], r["prepare_s"], r["query_s"]) for r in rows if r["impl"] == impl)
        if not all(math.isnan(s[1]) for s in sel):
            prep[impl] = ([s[0] for s in sel], [s[1] for s in sel])
        query[impl] = ([s[0] for s in sel], [s[2] for s in sel])
    a = loglog(axes[0], prep, "visibility-graph nodes", "seconds", "preparation")
    b = loglog(axes[1], query, "visibility-graph nodes", "seconds (median)", "one query")
    png = save_figure(fig, plots / "maps_scaling.png")
    slopes = [{"impl": i, "prepare_slope": a.get(i, math.nan), "query_slope": b[i]} for i in impls]
    ratio = []
    vis = {r["k"]: r for r in rows if r["impl"] == "visibility"}
    for r in sorted(rows, key=lambda r: (r["k"], r["impl"])):
        if r["impl"] in ("extremitypathfinder", "pyvisgraph"):
            v = vis[r["k"]]
            ratio.append({"k": r["k"], "peer": r["impl"], "prepare_speedup": r["prepare_s"] / v["prepare_s"],
                          "query_speedup": r["query_s"] / v["query_s"], "peer_valid": r["valid"],
                          "peer_optimal": r.get("optimal", math.nan)})  # fmt: skip
    text = (
        markdown_table(table, cols)
        + "\n**Fitted exponents** (time ~ nodes^slope)\n\n"
        + markdown_table(slopes)
    )
    if ratio:
        text += "\n**pavnav's visibility planner against the peers** (speed-ups above 1: pavnav faster)\n\n"
        text += markdown_table(ratio)
    return text, [png]


def flock_report(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    """The flocking section: throughput against N beside the dense reference, and the log-log plot."""
    import matplotlib.pyplot as plt

    table = []
    for d in sorted({r["dim"] for r in rows}):
        for n in sorted({r["n"] for r in rows if r["dim"] == d}):
            f = next(r for r in rows if r["dim"] == d and r["n"] == n and r["impl"] == "pavnav")
            g = next(r for r in rows if r["dim"] == d and r["n"] == n and r["impl"] == "dense")
            table.append(
                {"dim": d, "n": n, "agent_steps_per_s": f["agent_steps_per_s"],
                 "dense_agent_steps_per_s": g["agent_steps_per_s"], "dense_extrapolated": g["extrapolated"],
                 "speedup": f["agent_steps_per_s"] / g["agent_steps_per_s"],
                 "real_time_factor": f["real_time_factor"], "peak_mib": f["peak_mib"], "load": f["load"]}
            )  # fmt: skip
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    groups = {}
    for d in sorted({r["dim"] for r in rows}):
        for impl in ("pavnav", "dense"):
            sel = sorted(
                (r["n"], r["agent_steps_per_s"]) for r in rows if r["dim"] == d and r["impl"] == impl
            )
            groups[f"{impl} {d}-D"] = ([s[0] for s in sel], [s[1] for s in sel])
    loglog(ax, groups, "agents N", "agent-steps per second", "flocking throughput (dt = 0.1 s)")
    ax.axhline(1e6, color="grey", ls=":", lw=1)
    png = save_figure(fig, plots / "flocking_scaling.png")
    text = (
        "About 10 neighbours per agent at every N. *real_time_factor* > 1 is faster than real time at "
        "dt = 0.1 s. The dense reference's time above its largest run is extrapolated as N^2.\n\n"
    )
    return text + markdown_table(table), [png]


HULL = Experiment(
    "hull",
    "convex hull time against n: Graham scan vs Qhull and GEOS",
    hull_tasks,
    title="Convex hull against Qhull and GEOS",
    report=hull_report,
)
MAPS = Experiment(
    "maps",
    "planner preparation and query time against map size, with extremitypathfinder and pyvisgraph",
    map_tasks,
    title="Planner time against map size",
    report=maps_report,
)
FLOCKING = Experiment(
    "flocking-scaling",
    "flocking agent-steps/s against N versus the dense O(N^2) reference",
    flock_tasks,
    title="Flocking throughput against N",
    report=flock_report,
)
