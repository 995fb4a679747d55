"""Is a settled preset lattice calm? ``python -m evaluation.lattice_calm [--sizes 400 2500] [--steps ...]``.

The benchmark lattice of :mod:`evaluation.safety_benchmark` (N agents of ``--vehicle`` on a hexagonal
lattice at ``d`` jittered by a tenth of ``d``, flying east at cruise with a 10 % velocity spread, the
preset's migration and right-hand rule) flown ``--steps`` steps with the lattice gains of
:func:`flocking.vehicles.physics` (``preset``) and with the report-scale gains stretched by length and time
(``stretched``: ``eps = 0.1 / L^2``, ``a = 5 / T^2``, ``b = 20 / T^2``, what ``physics`` used before
issue 13), the safety filter off and on. It prints, over the last 20 steps: the share of agents above
2 m/s^2 and above half of ``max_accel``, the peak acceleration and jerk, the mean relative speed of
neighbours within ``r`` and the lattice's deviation, the mean and largest ``|s - d| / d`` over the
pairs within ``r``, with the filter's fallbacks, and the load average.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

import flocking
from evaluation.safety_benchmark import VEHICLES, lattice, setup_vehicle
from flocking import Params, Pipeline, vehicles

#: The last steps the accelerations and jerks are taken over.
TAIL = 20


def stretched(params: Params, vehicle: vehicles.Vehicle) -> Params:
    """`params` with the report-scale lattice gains stretched by the vehicle's length and time scales."""
    length, time = vehicle.length_scale, vehicle.time_scale
    return replace(params, eps=0.1 / length**2, a=5.0 / time**2, b=20.0 / time**2)


def measure(vehicle: vehicles.Vehicle, n: int, steps: int, *, gains: str, safety: bool) -> dict[str, float]:
    """Fly the benchmark lattice and return the calm metrics of the module docstring."""
    params, terms, cruise, filt = setup_vehicle(vehicle)
    if gains == "stretched":
        params = stretched(params, vehicle)
    state = lattice(n, params, cruise)
    pipe = Pipeline(terms=terms, safety=filt if safety else None)
    head = flocking.simulate(state, params, steps=steps - TAIL, pipeline=pipe, save_every=steps).final
    traj = flocking.simulate(head, params, steps=TAIL, pipeline=pipe, save_every=1, stop_when_arrived=False)
    comfort = flocking.metrics.comfort(traj)
    final = traj.final
    accel = np.linalg.norm(final.accelerations, axis=1)
    pairs = cKDTree(final.positions).query_pairs(params.r, output_type="ndarray")
    i, j = pairs.T
    s = np.linalg.norm(final.positions[i] - final.positions[j], axis=1)
    deviation = np.abs(s - params.d) / params.d
    return {
        "above_2": float(np.mean(accel > 2.0)),
        "above_half": float(np.mean(accel > 0.5 * params.max_accel)),
        "accel_max": float(np.nanmax(comfort.accel_max)),
        "jerk_max": float(np.nanmax(comfort.jerk_max)),
        "relative_speed": float(np.mean(np.linalg.norm(final.velocities[i] - final.velocities[j], axis=1))),
        "deviation_mean": float(np.mean(deviation)),
        "deviation_max": float(np.max(deviation)),
        "pairs_per_agent": len(i) / n,
        "fallbacks": float(filt.record.fallbacks) if safety else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.lattice_calm", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--vehicle", choices=sorted(VEHICLES), default="PAV")
    parser.add_argument("--sizes", type=int, nargs="*", default=[400, 2500])
    parser.add_argument("--steps", type=int, nargs="*", default=[100, 400], help="steps flown (> 20)")
    parser.add_argument("--safety", nargs="*", choices=["off", "on"], default=["off", "on"])
    args = parser.parse_args(argv)
    if min(args.steps) <= TAIL:
        parser.error(f"`--steps` must be more than {TAIL}, but found {min(args.steps)}.")
    vehicle = VEHICLES[args.vehicle]
    print(f"{vehicle.name}: max_accel {vehicle.max_accel:.2f} m/s^2, max_jerk {vehicle.max_jerk:g} m/s^3")
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    head = (
        f"{'gains':>9} {'safety':>6} {'N':>5} {'steps':>5} {'>2m/s2':>7} {'>A/2':>6} {'acc max':>7} "
        f"{'jerk max':>8} {'rel v':>6} {'|s-d|/d':>7} {'max':>5} {'pairs/ag':>8} {'fallbk':>6}"
    )
    print(head)
    for n in args.sizes:
        for steps in args.steps:
            for safety in args.safety:
                for gains in ("preset", "stretched"):
                    m = measure(vehicle, n, steps, gains=gains, safety=safety == "on")
                    row = (
                        f"{gains:>9} {safety:>6} {n:>5} {steps:>5} {m['above_2']:>7.0%} "
                        f"{m['above_half']:>6.0%} {m['accel_max']:>7.2f} {m['jerk_max']:>8.2f} "
                        f"{m['relative_speed']:>6.2f} {m['deviation_mean']:>7.3f} {m['deviation_max']:>5.2f} "
                        f"{m['pairs_per_agent']:>8.2f} {m['fallbacks']:>6.0f}"
                    )
                    print(row, flush=True)
    print("load average after (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
