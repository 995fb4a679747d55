"""Benchmark pavnav's planners against extremitypathfinder, pyvisgraph and OMPL on random maps.

Run ``python -m evaluation.planner_benchmark`` from the repository root.

Scenes: K = 5, 20 and 80 random non-overlapping zones (half convex, half star-shaped, 6-30 vertices) in a
100 x 100 km square in metres, 50 start/goal pairs each, fixed seeds.  pavnav's planners run in this
process; the peers run in a venv of their own (``evaluation/peers/.venv``, created on demand, because
extremitypathfinder pins numpy<2) on the same scenes passed by a JSON file, and their routes come back
the same way; they run on each scene just before pavnav's planners, so both see similar machine load.
Every route of every planner is checked exactly with :func:`nfz.validate_route`; lengths are compared
with the visibility planner's optimum.  pavnav's visibility graph is prepared ``--repeat`` times (the
median is shown), with and without its all-pairs table; the machine's load average is printed for each
scene, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import venv
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

import nfz

from . import scenes
from .batch import plan_pairs

PEERS_DIR = Path(__file__).resolve().parent / "peers"
PEERS_VENV = PEERS_DIR / ".venv"
PEER_PACKAGES = ["extremitypathfinder==2.7.2", "pyvisgraph==0.2.1", "tqdm"]
SIDE = scenes.SIDE  # metres


def random_zone(rng: np.random.Generator, convex: bool) -> Polygon:
    """Deprecated: :func:`evaluation.scenes.random_zone` (the same zone from the same ``rng``)."""
    warnings.warn(
        "evaluation.planner_benchmark.random_zone is deprecated; use evaluation.scenes.random_zone",
        DeprecationWarning,
        stacklevel=2,
    )
    return scenes.random_zone(rng, convex=convex)


def random_scene(k: int, pairs: int, seed: int) -> dict:
    """Deprecated: :func:`evaluation.scenes.random_map` (the same scene)."""
    warnings.warn(
        "evaluation.planner_benchmark.random_scene is deprecated; use evaluation.scenes.random_map",
        DeprecationWarning,
        stacklevel=2,
    )
    return scenes.random_map(k, pairs, seed)


def ensure_venv(path: Path, packages: Sequence[str]) -> Path:
    """A peer's own venv at `path`, created with its pinned `packages` on first use; returns its python."""
    python = path / "bin" / "python"
    if not python.exists():
        print(f"creating {path} for {', '.join(packages)} ...", file=sys.stderr)
        venv.create(path, with_pip=True)
        subprocess.run([python, "-m", "pip", "install", "-q", *packages], check=True)
    return python


def ensure_peers_venv() -> Path:
    """The planner peers' venv (extremitypathfinder, pyvisgraph); returns its python."""
    return ensure_venv(PEERS_VENV, PEER_PACKAGES)


def run_peers(scenes: list[dict]) -> list[dict]:
    """Routes and timings of the peers on the scenes, from their own venv via JSON files."""
    python = ensure_peers_venv()
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "scenes.json", Path(tmp) / "routes.json"
        src.write_text(json.dumps(scenes))
        subprocess.run([python, PEERS_DIR / "run_peers.py", src, dst], check=True)
        return json.loads(dst.read_text())


def run_pavnav(
    scene: dict, planner: str, pairs: list, options: dict | None = None, *, repeat: int = 1
) -> dict:
    """Preparation time (median of ``repeat`` preparations), per-query times and routes (None when
    unsolved) of one pavnav planner; ``"visibility-all-pairs"`` is the visibility graph with its
    all-pairs table."""
    prepared = planner in ("visibility", "visibility-all-pairs")
    batch = plan_pairs(
        scene["zones"],
        pairs,
        planner="visibility" if prepared else planner,
        options=options,
        all_pairs=planner == "visibility-all-pairs",
        repeat=repeat,
    )
    routes = [None if p.error is not None else p.route.waypoints.tolist() for p in batch.results]
    return {"prepare": batch.prepare_s, "queries": batch.seconds, "routes": routes}


def summarise(name: str, result: dict, zones: list, optimum: list[float], pairs: list) -> dict:
    """One table row: solved, exactly valid (nfz.validate_route), length ratios to the optimum."""
    zs = nfz.as_zones(zones)
    solved = valid = 0
    ratios = []
    for (s, g), route, best in zip(pairs, result["routes"], optimum, strict=False):
        if route is None or len(route) < 2:
            continue
        wp = np.asarray(route, dtype=np.float64)
        if not (np.allclose(wp[0], s) and np.allclose(wp[-1], g)):
            continue
        solved += 1
        if not nfz.validate_route(wp, zs):
            valid += 1
        length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
        ratios.append(length / best if best > 0 else 1.0)
    return {
        "planner": name,
        "prepare": result["prepare"],
        "query": float(np.median(result["queries"])),
        "solved": f"{solved}/{len(result['routes'])}",
        "valid": f"{valid}/{len(result['routes'])}",
        "ratio_med": float(np.median(ratios)) if ratios else float("nan"),
        "ratio_max": float(np.max(ratios)) if ratios else float("nan"),
        "ratio_dev": float(np.max(np.abs(np.asarray(ratios) - 1.0))) if ratios else float("nan"),
    }


def print_table(k: int, n_nodes: int, rows: list[dict]) -> None:
    print(f"\nK = {k} zones ({n_nodes} graph nodes)")
    head = f"{'planner':<32}{'prepare s':>10}{'query ms':>10}{'solved':>8}{'valid':>8}"
    head += f"{'len med':>9}{'len max':>9}"
    print(head)
    print("-" * len(head))
    for r in rows:
        prep = "-" if math.isnan(r["prepare"]) else f"{r['prepare']:.3f}"
        print(
            f"{r['planner']:<32}{prep:>10}{1e3 * r['query']:>10.2f}{r['solved']:>8}{r['valid']:>8}"
            f"{r['ratio_med']:>9.4f}{r['ratio_max']:>9.4f}"
        )
    vis = rows[0]
    for peer in ("extremitypathfinder", "pyvisgraph"):
        p = next((r for r in rows if r["planner"] == peer), None)
        if p is not None:
            print(
                f"visibility vs {peer}: preparation {p['prepare'] / vis['prepare']:.0f}x faster, "
                f"median query {p['query'] / vis['query']:.1f}x faster; "
                f"its lengths differ from the optimum by at most {p['ratio_dev']:.1e} (relative)"
            )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.planner_benchmark", description=__doc__)
    parser.add_argument("--zones", type=int, nargs="*", default=[5, 20, 80])
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--ompl-pairs", type=int, default=5, help="pairs per scene for each OMPL planner")
    parser.add_argument("--ompl-time", type=float, default=1.0, help="OMPL time limit per query, seconds")
    parser.add_argument("--no-peers", action="store_true", help="skip extremitypathfinder and pyvisgraph")
    parser.add_argument("--no-ompl", action="store_true", help="skip the OMPL planners")
    parser.add_argument(
        "--repeat", type=int, default=5, help="preparations of pavnav's visibility graph (median reported)"
    )
    args = parser.parse_args(argv)
    print(f"load average at start (1, 5, 15 min): {os.getloadavg()} on {os.cpu_count()} cpus")
    maps = [scenes.random_map(k, args.pairs, seed=k) for k in args.zones]
    for sc in maps:
        sc["box"] = [-0.01 * SIDE, 1.01 * SIDE]
    ompl = [] if args.no_ompl else [n for n in nfz.planners() if n.startswith("ompl-")]
    if ompl:
        try:
            import ompl as _  # noqa: F401
        except ImportError:
            print("ompl is not installed (pip install pavnav[ompl]): skipping the OMPL planners")
            ompl = []
    for sc in maps:
        # The peers run on each scene just before pavnav does, so both see about the same machine load.
        load = os.getloadavg()[0]
        peer = {} if args.no_peers else run_peers([sc])[0]
        pairs = sc["pairs"]
        vis = run_pavnav(sc, "visibility", pairs, repeat=args.repeat)
        optimum = [float(np.sum(np.hypot(*np.diff(np.asarray(r), axis=0).T))) for r in vis["routes"]]
        rows = [summarise("visibility", vis, sc["zones"], optimum, pairs)]
        table = run_pavnav(sc, "visibility-all-pairs", pairs, repeat=args.repeat)
        rows.append(summarise("visibility (all-pairs)", table, sc["zones"], optimum, pairs))
        for name in ("furthest-vertex", "furthest-vertex-robust"):
            rows.append(summarise(name, run_pavnav(sc, name, pairs), sc["zones"], optimum, pairs))
        for name, result in peer.items():
            rows.append(summarise(name, result, sc["zones"], optimum, pairs))
        few = pairs[: args.ompl_pairs]
        for name in ompl:
            res = run_pavnav(sc, name, few, options={"time_limit": args.ompl_time, "seed": 1})
            rows.append(summarise(f"{name} ({len(few)} pairs)", res, sc["zones"], optimum, few))
        print_table(sc["k"], len(nfz.VisibilityGraph(sc["zones"]).nodes), rows)
        print(f"load average (1 min): {load:.2f} before the peers, {os.getloadavg()[0]:.2f} at the end")
    print(f"\nload average at end (1, 5, 15 min): {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
