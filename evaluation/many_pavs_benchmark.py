"""Cost of flying routes among zones: ``python -m evaluation.many_pavs_benchmark [--sizes ...] [--repeat 3]``.

The N sweep of :mod:`evaluation.flocking_scaling` (its :func:`~evaluation.flocking_scaling.scenario`: N
agents at about 10 neighbours each, flying east), timed side by side in one process for four pipelines:

- ``plain``: the flocking simulator as benchmarked there (linear migration to a static goal);
- ``routes``: route following (:meth:`flocking.Routes.arrive`, 5 waypoints per agent) with the bounded
  :class:`flocking.Migration` term;
- ``zones``: plain flocking plus :class:`flocking.ZoneRepulsion` from a grid of square zones covering about
  a fifth of the area (so many agents are within range of a boundary every step);
- ``both``: routes and zone repulsion, the many-PAV configuration.

It prints agent-steps per second of each and the slowdown of ``routes``, ``zones`` and ``both`` against
``plain`` (best of `repeat` rounds of :func:`~evaluation.flocking_scaling.rate`, pipelines interleaved).
"""

from __future__ import annotations

import argparse
import os
from dataclasses import replace

import numpy as np

import flocking
from evaluation.flocking_scaling import rate, scenario
from flocking import Migration, Params, Routes, State, ZoneRepulsion


def routes_for(state: State, seed: int = 0) -> Routes:
    """Each agent's straight line to its goal broken into 5 legs with lateral zig-zags of 50 m."""
    rng = np.random.default_rng(seed)
    q, g = state.positions, state.goals
    t = np.linspace(0.0, 1.0, 6)[None, :, None]
    waypoints = q[:, None, :] + t * (g - q)[:, None, :]
    side = rng.uniform(-50.0, 50.0, (len(q), 4, q.shape[1]))
    waypoints[:, 1:5] += side
    return Routes(list(waypoints), ids=state.ids, capture_radius=10.0)


def zone_grid(state: State, cell: float) -> list[np.ndarray]:
    """Squares of side ``0.45 cell`` on a grid of pitch `cell` over the agents' bounding box (about a fifth
    of the area)."""
    lo, hi = state.positions[:, :2].min(axis=0), state.positions[:, :2].max(axis=0)
    xs = np.arange(lo[0], hi[0] + cell, cell)
    ys = np.arange(lo[1], hi[1] + cell, cell)
    half = 0.225 * cell
    return [
        np.array([(x - half, y - half), (x + half, y - half), (x + half, y + half), (x - half, y + half)])
        for x in xs
        for y in ys
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.many_pavs_benchmark", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[100, 1_000, 10_000, 100_000])
    parser.add_argument("--budget", type=float, default=2.0, help="seconds of timing per measurement")
    parser.add_argument("--repeat", type=int, default=3, help="interleaved rounds; the best is kept")
    args = parser.parse_args(argv)
    plain_params = Params(dt=0.1)
    route_params = replace(plain_params, c1=0.0)
    migration = Migration(c1=1.0, c2=0.1)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; dim=2, dt={plain_params.dt}")
    print(
        f"{'N':>8} {'zones':>6} {'plain':>11} {'routes':>11} {'zones':>11} {'both':>11}   "
        f"{'routes/plain':>12} {'zones/plain':>11} {'both/plain':>10}   [agent-steps/s; slowdowns]"
    )
    for n in args.sizes:
        state = scenario(n, 2, plain_params)
        routes = routes_for(state)
        start = routes.start(speed=10.0)
        assert plain_params.r is not None
        zones = zone_grid(state, 6.0 * plain_params.r)
        repulsion = ZoneRepulsion(zones, range=0.5 * plain_params.r)
        runs = {
            "plain": (state, plain_params, flocking.DEFAULT_PIPELINE),
            "routes": (start, route_params, routes.pipeline(terms=[migration])),
            "zones": (state, plain_params, replace(flocking.DEFAULT_PIPELINE, terms=(repulsion,))),
            "both": (start, route_params, routes.pipeline(terms=[migration, repulsion])),
        }
        best = dict.fromkeys(runs, np.inf)
        for _ in range(args.repeat):
            for name, (s0, prm, pipeline) in runs.items():

                def run(
                    s: State, steps: int, prm: Params = prm, pipeline: flocking.Pipeline = pipeline
                ) -> State:
                    return flocking.simulate(s, prm, steps=steps, save_every=steps, pipeline=pipeline).final

                seconds, _ = rate(run, s0, args.budget / args.repeat)
                best[name] = min(best[name], seconds)
        speeds = " ".join(f"{n / best[name]:>11.3g}" for name in runs)
        slowdowns = [best[name] / best["plain"] for name in ("routes", "zones", "both")]
        print(
            f"{n:>8} {len(zones):>6} {speeds}   "
            f"{slowdowns[0]:>12.2f} {slowdowns[1]:>11.2f} {slowdowns[2]:>10.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
