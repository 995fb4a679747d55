"""Run the peer planners (extremitypathfinder, pyvisgraph) on scenes from a JSON file; write their routes.

Runs in the peers' own venv (see ``evaluation/planner_benchmark.py``), so it imports nothing from pavnav.
Usage: ``python run_peers.py scenes.json out.json [PEER ...]`` (default: both peers).
Input: a list of ``{"k", "zones", "pairs", "box"}``;
output: per scene and peer ``{"prepare": s, "queries": [s, ...], "routes": [[[x, y], ...] or null, ...]}``.
"""

from __future__ import annotations

import json
import sys
import time


def signed_area(ring):
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1], strict=True))


def run_extremitypathfinder(scene):
    from extremitypathfinder import PolygonEnvironment

    lo, hi = scene["box"]
    boundary = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)]  # counter-clockwise
    holes = [z if signed_area(z) < 0 else z[::-1] for z in scene["zones"]]  # clockwise
    t = time.perf_counter()
    env = PolygonEnvironment()
    env.store(boundary, holes, validate=False)
    prep = time.perf_counter() - t
    times, routes = [], []
    for s, g in scene["pairs"]:
        t = time.perf_counter()
        try:
            path, _ = env.find_shortest_path(tuple(s), tuple(g))
        except Exception:  # the peer's own failures count as unsolved
            path = []
        times.append(time.perf_counter() - t)
        routes.append([list(map(float, p)) for p in path] if path else None)
    return {"prepare": prep, "queries": times, "routes": routes}


def run_pyvisgraph(scene):
    import pyvisgraph as vg

    polys = [[vg.Point(x, y) for x, y in z] for z in scene["zones"]]
    t = time.perf_counter()
    graph = vg.VisGraph()
    graph.build(polys, workers=1, status=False)
    prep = time.perf_counter() - t
    times, routes = [], []
    for s, g in scene["pairs"]:
        t = time.perf_counter()
        try:
            path = graph.shortest_path(vg.Point(*s), vg.Point(*g))
        except Exception:
            path = []
        times.append(time.perf_counter() - t)
        routes.append([[p.x, p.y] for p in path] if path else None)
    return {"prepare": prep, "queries": times, "routes": routes}


def main() -> int:
    scenes = json.load(open(sys.argv[1]))
    runners = {"extremitypathfinder": run_extremitypathfinder, "pyvisgraph": run_pyvisgraph}
    peers = sys.argv[3:] or list(runners)
    out = []
    for scene in scenes:
        out.append({peer: runners[peer](scene) for peer in peers})
        print(f"peers done K={scene['k']}", file=sys.stderr, flush=True)
    json.dump(out, open(sys.argv[2], "w"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
