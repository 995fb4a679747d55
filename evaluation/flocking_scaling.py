"""Scaling benchmark of the flocking simulator: ``python -m evaluation.flocking_scaling [--dim 3] [...]``.

For N = 10^2 ... 10^5 agents at a fixed density (about 10 neighbours within ``r`` each) it times
:func:`flocking.simulate` (per step, best of several runs of a few steps) and, side by side in the same
process, the dense O(N^2) numpy reference of the same model (``flocking._dense``, which the tests compare
the fast path with), and prints agent-steps per second, the ratio between them, the real-time factor at
``dt = 0.1`` s and the peak memory traced during a step. The dense reference is skipped (and its time
extrapolated as N^2, marked ``~``) where a step would take too long.
With ``--profile`` it also prints, for the largest N, the time of each stage of one step (best of a few).
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

import flocking
from flocking import Params, State
from flocking._dense import dense_step  # the one dense reference of the model, shared with the tests

#: Largest N for which the dense reference is actually run.
DENSE_MAX = 10_000


def scenario(n: int, dim: int, params: Params, seed: int = 0) -> State:
    """N agents uniformly in a box sized for about 10 neighbours within ``r`` each, flying roughly east at
    10 m/s towards goals 5 km away."""
    assert params.r is not None
    rng = np.random.default_rng(seed)
    ball = np.pi * params.r**2 if dim == 2 else 4.0 / 3.0 * np.pi * params.r**3
    side = (n * ball / 10.0) ** (1.0 / dim)
    q = rng.uniform(0.0, side, (n, dim))
    heading = np.zeros(dim)
    heading[0] = 1.0
    p = 10.0 * heading + rng.normal(0.0, 2.0, (n, dim))
    goals = q + 5000.0 * heading + rng.normal(0.0, 500.0, (n, dim))
    return State(q, p, goals)


def rate(run: Callable[[State, int], State], state: State, budget: float) -> tuple[float, float]:
    """(Seconds per step, best of runs of a few steps within about `budget` s; peak MiB traced in a step)."""
    state = run(state, 1)  # warm up
    tracemalloc.start()
    run(state, 1)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    best, spent, steps = np.inf, 0.0, 1
    while spent < budget:
        t0 = time.perf_counter()
        state = run(state, steps)
        elapsed = time.perf_counter() - t0
        best, spent = min(best, elapsed / steps), spent + elapsed
        steps = min(2 * steps, 20)
    return best, peak


def stage_profile(state: State, params: Params, repeats: int = 5) -> dict[str, float]:
    """Milliseconds of each stage of :func:`flocking.step` on `state` (best of `repeats`), rows first put
    in the spatial order that :func:`flocking.simulate` keeps and advanced by one step."""
    state = flocking.simulate(state, params, steps=1, save_every=1).final
    best: dict[str, float] = {}

    def timed(name: str, stage: Callable[..., Any], *args: Any) -> Any:
        t0 = time.perf_counter()
        out = stage(*args)
        best[name] = min(best.get(name, np.inf), 1e3 * (time.perf_counter() - t0))
        return out

    for _ in range(repeats):
        pairs = timed("select", flocking.select_stage, state, params)
        seen = timed("sense", flocking.sense, state, pairs, params)
        commands = timed("autopilot", flocking.autopilot, seen, params)
        accel = timed("actuate", flocking.actuate, commands, state, params)
        moved = timed("integrate", flocking.integrate, state, accel, params)
        timed("arrive", flocking.arrive, moved, params)
        timed("step", flocking.step, state, params)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.flocking_scaling", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--workers", type=int, choices=(1, 2), default=1)
    parser.add_argument("--precision", choices=("float64", "float32"), default="float64")
    parser.add_argument("--sizes", type=int, nargs="*", default=[100, 1_000, 10_000, 100_000])
    parser.add_argument("--budget", type=float, default=3.0, help="seconds of timing per measurement")
    parser.add_argument("--profile", action="store_true", help="time each stage of a step at the largest N")
    args = parser.parse_args(argv)
    params = Params(dt=0.1, precision=args.precision)
    pipeline = flocking.Pipeline(workers=args.workers)

    def fast(s: State, steps: int) -> State:
        return flocking.simulate(s, params, steps=steps, save_every=steps, pipeline=pipeline).final

    def dense(s: State, steps: int) -> State:
        for _ in range(steps):
            s = dense_step(s, params)
        return s

    # the two implementations agree (same model, same step)
    check = scenario(300, args.dim, params)
    gap = np.abs(fast(check, 1).positions - dense_step(check, params).positions).max()
    print(
        f"dim={args.dim} workers={args.workers} {args.precision} dt={params.dt}; "
        f"fast - dense max |dq| after 1 step: {gap:.0e}"
    )
    print(
        f"{'N':>8} {'pairs/agent':>11} {'fast [agent-steps/s]':>21} {'dense [agent-steps/s]':>22} "
        f"{'ratio':>8} {'x real time':>11} {'peak MiB':>9}"
    )
    dense_per_pair: float | None = None
    for n in args.sizes:
        state = scenario(n, args.dim, params)
        pairs = len(flocking.select_neighbours(state.positions, params.r)[0]) * 2 / n  # type: ignore[arg-type]
        seconds, peak = rate(fast, state, args.budget)
        if n <= DENSE_MAX:
            t0 = time.perf_counter()
            dense(state, 1)  # one step is long enough to time, and its cost does not warm up
            dense_seconds = time.perf_counter() - t0
            dense_per_pair = dense_seconds / n**2
            mark = " "
        else:
            if dense_per_pair is None:  # calibrate the N^2 extrapolation on a smaller population
                small = scenario(2_000, args.dim, params)
                t0 = time.perf_counter()
                dense(small, 1)
                dense_per_pair = (time.perf_counter() - t0) / 2_000**2
            dense_seconds, mark = dense_per_pair * n**2, "~"
        print(
            f"{n:>8} {pairs:>11.1f} {n / seconds:>21.3g} {mark}{n / dense_seconds:>21.3g} "
            f"{mark}{dense_seconds / seconds:>7.3g} {params.dt / seconds:>11.2f} {peak:>9.1f}"
        )
    if args.profile and args.sizes:
        n = max(args.sizes)
        stages = stage_profile(scenario(n, args.dim, params), params)
        print(f"stages of one step at N={n} [ms]: " + ", ".join(f"{k} {v:.1f}" for k, v in stages.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
