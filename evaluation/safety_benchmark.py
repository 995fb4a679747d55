"""Cost of the safety filter: ``python -m evaluation.safety_benchmark [--sizes ...] [--budget 2]``.

N agents at PAV density (a jittered hexagonal lattice at the lattice distance ``d`` of
:func:`flocking.scenarios.pav_physics`, flying east at its cruise speed with a velocity spread of
``--spread`` times it, default 0.1) with the acceleration bounded at 0.25 g times the scale and a sensor
range covering the filter's reach at a closing speed of three times the cruise. The same run is timed
with and without :class:`flocking.SafetyFilter` in one process (pipelines interleaved, best of `repeat`
rounds of :func:`evaluation.flocking_scaling.rate`); it prints agent-steps per second of both, their
ratio, and what the filter did (the share of agent-steps it changed, its fallbacks and the pair rows found
outside the safe set).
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


def setup(scale: float) -> tuple[Params, flocking.Migration, SafetyFilter]:
    """The PAV physics at `scale` with ``max_accel = 2.5 scale`` and a sensor range of the filter's reach at
    a closing speed of three times the cruise; the filter keeps ``3 scale`` metres."""
    params, migration = scenarios.pav_physics(scale)
    a_max = 2.5 * scale
    closing = 2.0 * (migration.cruise_speed * 1.5 + a_max * params.dt)
    brake = 2.0 * a_max * 0.999 * 0.5
    reach = 3.0 * scale + closing**2 / (2 * brake) + params.dt * closing
    params = replace(params, max_accel=a_max, sensor_range=1.05 * reach)
    return params, migration, SafetyFilter(3.0 * scale)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.safety_benchmark", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--spread", type=float, default=0.1, help="velocity spread, fraction of cruise")
    parser.add_argument("--budget", type=float, default=2.0, help="seconds of timing per measurement")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    params, migration, filt = setup(args.scale)
    print(
        f"PAV density: d = {params.d:g} m, cruise {migration.cruise_speed:g} m/s, max_accel "
        f"{params.max_accel:g} m/s^2, sensor range {params.sensor_range:.1f} m, protected radius "
        f"{filt.protected_radius:g} m"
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
