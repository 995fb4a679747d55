"""Cost of the safety filter: ``python -m evaluation.safety_benchmark [--sizes ...] [--budget 2]``.

N agents at PAV density (a jittered hexagonal lattice at the lattice distance ``d`` of
:func:`flocking.scenarios.pav_physics`, flying east at its cruise speed with a velocity spread of
``--spread`` times it, default 0.1) with the acceleration bounded at 0.25 g times the scale and a sensor
range covering the filter's reach at a closing speed of three times the cruise. The same run is timed
with and without :class:`flocking.SafetyFilter` in one process (pipelines interleaved, best of `repeat`
rounds of :func:`evaluation.flocking_scaling.rate`); it prints agent-steps per second of both, their
ratio, and what the filter did (the share of agent-steps it changed, its fallbacks and the pair rows found
outside the safe set). ``--max-jerk J`` bounds the jerk as well (``Params.max_jerk``; default none).

``--swaps 32 64`` instead runs dense antipodal swaps (N agents on a 300 m circle, the report-scale PAV
physics at scale 5, 2.5 m/s^2, protected radius 15 m, routes through the centre) with each of the
filter's fallbacks (``least-violation``, ``brake``) and prints the closest approach, the pairs that lost
separation, the arrivals and the filter's counts.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

import flocking
from evaluation.flocking_scaling import rate
from flocking import Params, Pipeline, SafetyFilter, State, scenarios


def lattice(n: int, params: Params, speed: float, spread: float = 0.1, seed: int = 0) -> State:
    """`n` agents on a hexagonal lattice of spacing ``params.d`` (jittered by a tenth of it), flying east at
    `speed` with a Gaussian spread of ``spread * speed`` per axis, goals 50 km east."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    j, i = np.divmod(np.arange(n), side)
    q = np.column_stack([(i + 0.5 * (j % 2)) * params.d, j * params.d * math.sqrt(3) / 2])
    q += rng.uniform(-0.1, 0.1, q.shape) * params.d
    v = np.column_stack([np.full(n, speed), np.zeros(n)]) + rng.normal(0.0, spread * speed, (n, 2))
    return State(q, v, q + np.array([50_000.0, 0.0]))


def setup(scale: float, max_jerk: float = math.inf) -> tuple[Params, flocking.Migration, SafetyFilter]:
    """The PAV physics at `scale` with ``max_accel = 2.5 scale``, `max_jerk`, and a sensor range of the
    filter's reach at a closing speed of three times the cruise; the filter keeps ``3 scale`` metres."""
    params, migration = scenarios.pav_physics(scale)
    a_max = 2.5 * scale
    closing = 2.0 * (migration.cruise_speed * 1.5 + a_max * params.dt)
    brake = 2.0 * a_max * 0.999 * 0.5
    reach = 3.0 * scale + closing**2 / (2 * brake) + params.dt * closing
    if math.isfinite(max_jerk):  # the ramp of the jerk-aware barrier (flocking.safety)
        ramp = 2.0 * a_max / max_jerk
        reach += 2.0 * (2.0 / 3.0) * a_max**3 / max_jerk**2 + ramp * closing
    params = replace(params, max_accel=a_max, max_jerk=max_jerk, sensor_range=1.05 * reach)
    return params, migration, SafetyFilter(3.0 * scale)


def swap(n: int, fallback: str, max_jerk: float = math.inf) -> dict[str, float]:
    """One dense antipodal swap of `n` agents (module docstring) with the filter's `fallback`."""
    params, migration = scenarios.pav_physics(5.0)
    params = replace(params, max_accel=2.5, sensor_range=1e4, max_jerk=max_jerk)
    angles = 2.0 * np.pi * np.arange(n) / n
    ends = 300.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    routes = flocking.Routes([np.vstack([e, -e]) for e in ends], capture_radius=50.0)
    filt = SafetyFilter(15.0, fallback=fallback)
    pipe = routes.pipeline(Pipeline(safety=filt), terms=[migration])
    traj = flocking.simulate(routes.start(speed=migration.cruise_speed), params, steps=4000, pipeline=pipe)
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(traj.positions[:, i] - traj.positions[:, j], axis=2)
    return {
        "min_separation": float(np.nanmin(d)),
        "pairs_lost": float(np.sum(np.nanmin(d, axis=0) < 15.0)),
        "arrived": float(np.isfinite(traj.arrival_times).mean()),
        "steps": float(traj.steps),
        "fallbacks": float(filt.record.fallbacks),
        "infeasible": float(filt.record.infeasible_pairs),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.safety_benchmark", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--spread", type=float, default=0.1, help="velocity spread, fraction of cruise")
    parser.add_argument("--budget", type=float, default=2.0, help="seconds of timing per measurement")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--max-jerk", type=float, default=math.inf, help="jerk bound, m/s^3 (default none)")
    parser.add_argument("--swaps", type=int, nargs="*", default=None, help="run dense swaps of these sizes")
    args = parser.parse_args(argv)
    if args.swaps:
        head = ("N", 4), ("fallback", 16), ("min sep", 8), ("lost", 5), ("arrived", 8), ("steps", 6)
        print(" ".join(f"{name:>{width}}" for name, width in head), f"{'fallbacks':>9}")
        for n in args.swaps:
            for fallback in ("least-violation", "brake"):
                r = swap(n, fallback, args.max_jerk)
                print(
                    f"{n:>4} {fallback:>16} {r['min_separation']:>8.2f} {r['pairs_lost']:>5.0f} "
                    f"{r['arrived']:>8.2f} {r['steps']:>6.0f} {r['fallbacks']:>9.0f}"
                )
        return 0
    params, migration, filt = setup(args.scale, args.max_jerk)
    print(
        f"PAV density: d = {params.d:g} m, cruise {migration.cruise_speed:g} m/s, max_accel "
        f"{params.max_accel:g} m/s^2, max_jerk {params.max_jerk:g} m/s^3, sensor range "
        f"{params.sensor_range:.1f} m, protected radius {filt.protected_radius:g} m"
    )
    print(
        f"{'N':>8} {'off (agent-steps/s)':>20} {'on (agent-steps/s)':>20} {'on/off cost':>12} "
        f"{'changed':>8} {'fallbacks':>9} {'infeasible':>10}"
    )
    for n in args.sizes:
        state = lattice(n, params, migration.cruise_speed, args.spread)
        pipelines = {
            "off": Pipeline(terms=(migration,)),
            "on": Pipeline(terms=(migration,), safety=filt),
        }
        best = {name: math.inf for name in pipelines}
        for _ in range(args.repeat):
            for name, pipe in pipelines.items():
                filt.record.reset()

                def run(s: State, k: int, pipe: Pipeline = pipe) -> State:
                    return flocking.simulate(s, params, steps=k, pipeline=pipe, save_every=k).final

                seconds, _ = rate(run, state, args.budget)
                best[name] = min(best[name], seconds)
        rec = filt.record
        changed = rec.changed / max(1, rec.steps * n)
        print(
            f"{n:>8} {n / best['off']:>20.3g} {n / best['on']:>20.3g} {best['on'] / best['off']:>11.2f}x "
            f"{changed:>8.2%} {rec.fallbacks:>9} {rec.infeasible_pairs:>10}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
