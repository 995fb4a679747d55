"""Cost of the safety filter: ``python -m evaluation.safety_benchmark [--vehicle PAV] [--sizes ...]``.

N agents at the vehicle's density, on a hexagonal lattice at the lattice distance ``d`` of
:func:`flocking.vehicles.physics` (``--vehicle PAV``, the default, or ``SMALL_DRONE``: PAV d = 150 m,
sensor range 1,612 m, 0.3 g, 2 m/s^3, tau 1 s), flying east at the preset's cruise speed, each on a
straight 50 km route, with the preset's physics, ``SafetyFilter(protected_radius)`` and the control
terms the scenario builders fly (``--control``, :func:`vehicle_terms`):

- ``following`` (the default, as :mod:`flocking.scenarios` flies every vehicle preset): the
  :class:`flocking.RouteFollowing` of the routes yielding to the :class:`flocking.RightHandRule`, and the
  rule, with the routes' arrival stage;
- ``migration`` (the term of the measurements before the route following, kept to compare with
  them): :class:`flocking.Migration` and the rule.

The start (``--start``):

- ``spawn`` (the default, :func:`spawn`): as :mod:`flocking.scenarios` spawns a flock, within the
  vehicle's limits: positions jittered by up to 0.3 times the vehicle's length scale (6.4 m for the
  PAV), every agent at the cruise speed (``--spread`` 0 by default; with a spread, speeds capped at the
  stop backup's ``v_row``, 32.4 m/s for the PAV);
- ``jittered`` (:func:`lattice`, the start of earlier measurements): positions jittered by a tenth of
  ``d`` and velocities by ``--spread`` (default 0.1) times the cruise per axis. It is not a start a
  scenario produces: for the PAV 22 % of the agents start above ``v_row`` and some at 42.7 m/s, above
  the vehicle's ``max_speed`` of 36 m/s (the line ``start ...`` prints the shares).

A *whole run from a fresh start* as a user sees it is ``--settle 0 --steps 200`` (or more); the first
steps' transient is ``--settle 0 --steps 20``; the settled flock is ``--settle 50``.
Three runs of the same model are timed in one process, interleaved, best of `repeat` rounds: ``on``
(:func:`flocking.simulate` with the filter), ``off`` (without it) and ``plain`` (:func:`plain_step`: a
:class:`scipy.spatial.cKDTree` pair query and the flocking control written in numpy from the model's
elementwise functions, no cell list, no filter). Each run flies ``--steps`` steps (default 50) from the
same start as a user's run does: calls of :func:`flocking.simulate` of ``--call`` steps each (default
25, its re-sort period; each call re-sorts the rows), the filter carried from call to call, and the
time of the whole run is divided by its steps, so the far-pair list's rebuilds and everything else a
run does are counted. Every round starts again from the same state with a copy of the same filter
(:func:`timed_run`). It prints the load average, agent-steps per second of the three, the ratios
on/off and off/plain of their seconds per step, and what the filter did in the ``on`` run (the share
of agent-steps it changed, its fallbacks, the pair rows found outside the safe set, and its steps).
``--settle K`` first flies the lattice K steps with the filter on, so that all three are timed on the
same evolved flock (and the filter starts with what it learnt). Beside the wall-clock rates it prints
the CPU seconds per step of the three (on a shared machine the wall clock also counts other
processes) with their ratios, and the rebuilds per step of the filter's far-pair list
(:mod:`flocking._farpairs`) in the ``on`` run and the times it followed its agents to new rows.

``--gain-scale S`` multiplies the preset's lattice gains ``a`` and ``b`` by ``S`` (default 1: the
preset as it is). It is a diagnostic of the settled flock's jitter, not a setting the results use: the
PAV preset's gradient term reaches about 100 m/s^2, some 36 times ``max_accel``, so each agent's
command saturates the actuator and, with the 2 m/s^3 jerk bound, the lattice settles into a limit
cycle (neighbours' relative speeds grow from 5 to 11 m/s in 100 steps with the filter off, and from
0.5 m/s with ``--spread 0.01``); with ``S = 0.1`` the same lattice calms (0.3 m/s after 200 steps).

``--vehicle report`` is the older run at the report-scale physics of
:func:`flocking.scenarios.pav_physics` stretched by ``--scale``: the acceleration bounded at 0.25 g
times the scale, a sensor range covering the filter's reach at a closing speed of three times the
cruise, ``--max-jerk J`` (default none), no right-hand rule.

``--swaps 32 64`` instead runs dense antipodal swaps (N agents on a 300 m circle, the report-scale PAV
physics at scale 5, 2.5 m/s^2, protected radius 15 m, routes through the centre) with each of the
filter's fallbacks (``least-violation``, ``brake``) and prints the closest approach, the pairs that lost
separation, the arrivals and the filter's counts.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

import flocking
from flocking import (
    Direction,
    Observations,
    Params,
    Pipeline,
    RightHandRule,
    Routes,
    SafetyFilter,
    State,
    scenarios,
    vehicles,
)
from flocking.model import bump, direction_coefficient, phi_alpha, sigma_grad, sigma_norm

FloatArray = NDArray[np.float64]

#: The presets ``--vehicle`` chooses from, by name.
VEHICLES = {"PAV": vehicles.PAV, "SMALL_DRONE": vehicles.SMALL_DRONE}

#: The control terms ``--control`` chooses from (:func:`vehicle_terms`); the first is the default.
CONTROLS = ("following", "migration")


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


def spawn(
    n: int, params: Params, speed: float, *, spread: float = 0.0, top: float = math.inf, seed: int = 0
) -> State:
    """`n` agents as :mod:`flocking.scenarios` spawns a flock, within the vehicle's limits: a hexagonal
    lattice of spacing ``params.d`` jittered by up to ``0.3 d / 7`` (the builders' ``0.3`` times the
    vehicle's length scale ``d / 7``), all flying east at `speed` (the builders' cruise speed along the
    first leg), with a Gaussian spread of ``spread * speed`` per axis if asked and each speed capped below
    `top` (the speed the stop backup is proved from, so that :meth:`flocking.SafetyFilter.check` finds no
    agent too fast), goals 50 km east. Without a spread no pair starts inside each other's braking
    distance; with one, pairs closing fast enough may (``check`` lists them)."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    j, i = np.divmod(np.arange(n), side)
    q = np.column_stack([(i + 0.5 * (j % 2)) * params.d, j * params.d * math.sqrt(3) / 2])
    q += rng.uniform(-0.3, 0.3, q.shape) * (params.d / 7.0)
    v = np.column_stack([np.full(n, speed), np.zeros(n)]) + rng.normal(0.0, spread * speed, (n, 2))
    norms = np.linalg.norm(v, axis=1)
    v *= np.minimum(1.0, top * (1.0 - 1e-12) / np.maximum(norms, 1e-300))[:, None]
    return State(q, v, q + np.array([50_000.0, 0.0]))


def start_speeds(state: State, params: Params, top: float) -> tuple[float, float, float]:
    """(share of the agents faster than `top`, share faster than ``params.max_speed``, largest speed) of
    a start."""
    speed = np.linalg.norm(state.velocities, axis=1)
    return float((speed > top).mean()), float((speed > params.max_speed).mean()), float(speed.max())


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


def setup_vehicle(
    vehicle: vehicles.Vehicle,
) -> tuple[Params, tuple[flocking.ControlTerm, ...], float, SafetyFilter]:
    """The physics of `vehicle` (:func:`flocking.vehicles.physics`), route-free control terms (the older
    :class:`~flocking.Migration` and the right-hand rule: not what the scenarios fly now, see
    :func:`vehicle_terms`), its cruise speed and ``SafetyFilter(vehicle.protected_radius)``."""
    params, migration = vehicles.physics(vehicle)
    terms = (migration, flocking.RightHandRule(cruise_speed=migration.cruise_speed))
    return params, terms, migration.cruise_speed, SafetyFilter(vehicle.protected_radius)


def vehicle_terms(
    vehicle: vehicles.Vehicle, state: State, migration: flocking.Migration, *, control: str = "following"
) -> tuple[Routes, tuple[flocking.ControlTerm, ...]]:
    """The routes of `state` and the control terms `vehicle`'s scenarios fly with.

    Each agent's route is the straight leg from its position to its goal (ids ``state.ids``, capture
    radius ten times the vehicle's length scale, as the scenario builders'). With ``control="following"``
    the terms are those of :mod:`flocking.scenarios` for a vehicle preset: the route following of the
    routes with `migration`'s cruise and pull (:meth:`flocking.Routes.following`), yielding to a
    :class:`~flocking.RightHandRule` of the cruise speed, and that rule; with ``"migration"`` the older
    `migration` and the rule.

    Raises
    ------
    ValueError
        If `control` is not one of :data:`CONTROLS`.
    """
    if control not in CONTROLS:
        raise ValueError(f"`control` must be one of {CONTROLS}, but found {control!r}.")
    legs = np.stack([state.positions, state.goals], axis=1)
    routes = Routes(list(legs), ids=state.ids, capture_radius=10.0 * vehicle.length_scale)
    if control == "migration":
        return routes, (migration, RightHandRule(cruise_speed=migration.cruise_speed))
    return routes, tuple(scenarios.preset_terms(routes, migration))


def _sum_rows(index: NDArray[np.intp], values: FloatArray, n: int) -> FloatArray:
    """``out[k] = sum of values[index == k]``, (n, dim), with one ``np.bincount`` per coordinate."""
    return np.column_stack([np.bincount(index, values[:, k], minlength=n) for k in range(values.shape[1])])


def plain_accelerations(
    state: State, params: Params, terms: Sequence[flocking.ControlTerm] = ()
) -> FloatArray:
    """The accelerations of one step of the flocking model with a plain k-d tree and numpy.

    The pairs are ``cKDTree(q).query_pairs(selection_radius)``; the control is the formula of
    :func:`flocking.flocking_control` evaluated per pair with :func:`~flocking.sigma_norm`,
    :func:`~flocking.sigma_grad`, :func:`~flocking.bump`, :func:`~flocking.phi_alpha` and
    :func:`~flocking.direction_coefficient` and summed with ``np.bincount`` (no cell list, no cache
    blocks); `terms` are added, and the actuators are those of :func:`flocking.actuate` (lag, acceleration
    clip, speed clip, jerk bound) written out. No noise, no safety filter.

    Time complexity: O(n log n + m) for m pairs.
    """
    q, p, g = state.positions, state.velocities, state.goals
    n = len(q)
    pairs = cKDTree(q).query_pairs(params.selection_radius, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dq, dp = q[j] - q[i], p[j] - p[i]
    near = np.einsum("ij,ij->i", dq, dq) < params.r**2  # N_i: Euclidean distance < r
    z = sigma_norm(dq, eps=params.eps)
    a_ij = bump(z / params.r_alpha, h=params.h) * near
    action = phi_alpha(z, params=params) * near
    n_ij = sigma_grad(dq, eps=params.eps)
    if params.direction is Direction.HEADING:  # c_d of i seeing j, and of j seeing i
        cd_i, cd_j = direction_coefficient(g[i] - q[i], p[j]), direction_coefficient(g[j] - q[j], p[i])
    elif params.direction is Direction.BEARING:
        cd_i, cd_j = direction_coefficient(g[i] - q[i], dq), direction_coefficient(g[j] - q[j], -dq)
    else:
        cd_i = cd_j = np.ones(len(i))
    inside = z < params.d_alpha
    gradient = _sum_rows(i, (np.where(inside, 1.0, cd_i) * action)[:, None] * n_ij, n)
    gradient -= _sum_rows(j, (np.where(inside, 1.0, cd_j) * action)[:, None] * n_ij, n)
    if params.normalise:
        count = np.bincount(i, near, minlength=n) + np.bincount(j, near, minlength=n)
        gradient /= np.maximum(count, 1)[:, None]
    consensus = _sum_rows(i, (cd_i * a_ij)[:, None] * dp, n) - _sum_rows(j, (cd_j * a_ij)[:, None] * dp, n)
    u = gradient + consensus - params.c1 * (q - g) - params.c2 * p
    if terms:
        seen = Observations(
            q, p, g, i, j, dq, dp, mutual=True, accelerations=state.accelerations, ids=state.ids
        )
        for term in terms:
            u = u + term(seen, params)
    gap = params.dt * u  # the command v + u dt, minus v
    if params.tau > 0.0:
        gap = gap * -np.expm1(-params.dt / params.tau)
    accel = _clip(gap / params.dt, params.max_accel)
    if math.isfinite(params.max_speed):
        accel = (_clip(p + accel * params.dt, params.max_speed) - p) / params.dt
    if math.isfinite(params.max_jerk):
        previous = np.zeros_like(q) if state.accelerations is None else state.accelerations
        accel = _clip(previous + _clip(accel - previous, params.max_jerk * params.dt), params.max_accel)
    return accel


def _clip(vectors: FloatArray, bound: float) -> FloatArray:
    """Each row scaled down to norm `bound` where it is longer."""
    if not math.isfinite(bound):
        return vectors
    norms = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    return vectors * np.minimum(1.0, bound / np.maximum(norms, 1e-300))[:, None]


def plain_step(state: State, params: Params, terms: Sequence[flocking.ControlTerm] = ()) -> State:
    """One step with :func:`plain_accelerations` and semi-implicit Euler (``p += a dt``, ``q += p dt``);
    arrivals are not removed."""
    accel = plain_accelerations(state, params, terms)
    v = state.velocities + params.dt * accel
    return State(state.positions + params.dt * v, v, state.goals, state.ids, state.time + params.dt, accel)


def _builds(filt: SafetyFilter) -> tuple[int, int]:
    """Builds and follows so far of the filter's far-pair list (:class:`flocking._farpairs.FarList`),
    zeros if none."""
    far = getattr(filt, "_far", None)
    return (far.builds, getattr(far, "follows", 0)) if far is not None else (0, 0)


def timed_run(
    state: State,
    params: Params,
    terms: Sequence[flocking.ControlTerm],
    filt: SafetyFilter | None,
    *,
    steps: int,
    call: int,
    plain: bool = False,
    routes: Routes | None = None,
) -> tuple[float, float, State]:
    """(Wall, CPU seconds per step, final state) of a run of `steps` steps from `state` in calls of
    :func:`flocking.simulate` of `call` steps each, with `filt` (``None``: off), or of
    :func:`plain_step` with `plain`; with `routes`, their arrival stage (:meth:`flocking.Routes.pipeline`)."""
    pipe = Pipeline(terms=tuple(terms), safety=filt)
    if routes is not None:
        pipe = routes.pipeline(Pipeline(safety=filt), terms=terms)
    wall, clock = time.perf_counter(), time.process_time()
    left = steps
    while left > 0 and state.n:
        k = min(call, left)
        if plain:
            for _ in range(k):
                state = plain_step(state, params, terms)
        else:
            state = flocking.simulate(state, params, steps=k, pipeline=pipe, save_every=k).final
        left -= k
    return (time.perf_counter() - wall) / steps, (time.process_time() - clock) / steps, state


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
    parser.add_argument(
        "--vehicle", choices=[*VEHICLES, "report"], default="PAV", help="preset (default PAV)"
    )
    parser.add_argument(
        "--control",
        choices=CONTROLS,
        default=CONTROLS[0],
        help="a preset's control: the scenarios' route following (default), or the older Migration",
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000])
    parser.add_argument("--scale", type=float, default=1.0, help="report-scale stretch (--vehicle report)")
    parser.add_argument(
        "--start",
        choices=["spawn", "jittered"],
        default="spawn",
        help="fresh start: as the scenario builders spawn (default), or the older jittered lattice",
    )
    parser.add_argument(
        "--spread",
        type=float,
        default=None,
        help="velocity spread, fraction of cruise (default 0 with --start spawn, 0.1 jittered)",
    )
    parser.add_argument("--steps", type=int, default=50, help="steps of each timed run (default 50)")
    parser.add_argument(
        "--call", type=int, default=25, help="steps of each simulate call of a run (default 25)"
    )
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument(
        "--max-jerk", type=float, default=math.inf, help="jerk bound, m/s^3 (--vehicle report)"
    )
    parser.add_argument(
        "--settle", type=int, default=0, help="steps flown with the filter on before timing (default 0)"
    )
    parser.add_argument("--swaps", type=int, nargs="*", default=None, help="run dense swaps of these sizes")
    parser.add_argument(
        "--gain-scale", type=float, default=1.0, help="diagnostic: lattice gains a, b times this (default 1)"
    )
    args = parser.parse_args(argv)
    for name in ("steps", "call"):
        if getattr(args, name) < 1:
            parser.error(f"`--{name}` must be positive, but found {getattr(args, name)!r}.")
    if not (math.isfinite(args.gain_scale) and args.gain_scale > 0.0):
        parser.error(f"`--gain-scale` must be positive and finite, but found {args.gain_scale!r}.")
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
    if args.vehicle == "report":
        params, migration, filt = setup(args.scale, args.max_jerk)
        terms: tuple[flocking.ControlTerm, ...] = (migration,)
        cruise = migration.cruise_speed
        control = "migration, no rule"
    else:
        params, migration = vehicles.physics(VEHICLES[args.vehicle])
        _, _, cruise, filt = setup_vehicle(VEHICLES[args.vehicle])
        control = args.control
    if args.gain_scale != 1.0:
        params = replace(params, a=params.a * args.gain_scale, b=params.b * args.gain_scale)
        print(f"diagnostic: lattice gains a, b of the preset times {args.gain_scale:g}")
    print(
        f"{args.vehicle} density: d = {params.d:g} m, cruise {cruise:g} m/s, max_accel "
        f"{params.max_accel:g} m/s^2, max_jerk {params.max_jerk:g} m/s^3, tau {params.tau:g} s, sensor "
        f"range {params.sensor_range:.1f} m, protected radius {filt.protected_radius:g} m, control "
        f"{control}"
    )
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(
        f"{'N':>8} {'on (ag-st/s)':>13} {'off (ag-st/s)':>14} {'plain (ag-st/s)':>16} {'on/off':>7} "
        f"{'off/plain':>9} {'on/plain':>8} {'changed':>8} {'fallbacks':>9} {'infeasible':>10} {'steps':>6} "
        f"{'cpu ms on/off/plain':>20} {'cpu on/off':>10} {'cpu on/plain':>12} {'rebuilds':>8} {'follows':>7}"
    )
    spread = args.spread if args.spread is not None else (0.0 if args.start == "spawn" else 0.1)
    # the speed the stop backup is proved from (flocking._backup; 0.9 max_speed for the presets)
    plan = filt._plan(params) if math.isfinite(params.max_jerk) else None
    top = float(getattr(plan, "v_row", params.max_speed))
    for n in args.sizes:
        if args.start == "spawn":
            state = spawn(n, params, cruise, spread=spread, top=top)
        else:
            state = lattice(n, params, cruise, spread)
        routes = None
        if args.vehicle != "report":
            routes, terms = vehicle_terms(VEHICLES[args.vehicle], state, migration, control=args.control)
        fast, over, fastest = start_speeds(state, params, top)
        print(
            f"start {args.start} (N {n}, spread {spread:g}): {fast:.1%} of the agents above "
            f"{top:g} m/s, {over:.1%} above max_speed {params.max_speed:g}, fastest {fastest:.1f} m/s; "
            f"terms {', '.join(type(t).__name__ for t in terms)}"
        )
        if args.settle > 0:
            on = Pipeline(terms=terms, safety=filt)
            if routes is not None:
                on = routes.pipeline(Pipeline(safety=filt), terms=terms)
            state = flocking.simulate(
                state, params, steps=args.settle, pipeline=on, save_every=args.settle
            ).final
        best = {name: math.inf for name in ("on", "off", "plain")}
        cpu = dict(best)  # the least CPU seconds per step of the rounds
        changed, fallbacks, infeasible, steps, rebuilds, follows = 0.0, 0, 0, 0, 0.0, 0.0
        for _ in range(args.repeat):
            for name in best:
                mine = copy.deepcopy(filt) if name == "on" else None  # as the settling left it
                if mine is not None:
                    mine.record.reset()
                    builds = _builds(mine)
                seconds, clock, _ = timed_run(
                    state,
                    params,
                    terms,
                    mine,
                    steps=args.steps,
                    call=args.call,
                    plain=name == "plain",
                    routes=routes,
                )
                best[name], cpu[name] = min(best[name], seconds), min(cpu[name], clock)
                if mine is not None:
                    rec = mine.record
                    after = _builds(mine)
                    rebuilds = (after[0] - builds[0]) / max(1, rec.steps)
                    follows = (after[1] - builds[1]) / max(1, rec.steps)
                    changed, fallbacks, infeasible = (
                        rec.changed / max(1, rec.steps * n),
                        rec.fallbacks,
                        rec.infeasible_pairs,
                    )
                    steps = rec.steps
        print(
            f"{n:>8} {n / best['on']:>13.3g} {n / best['off']:>14.3g} {n / best['plain']:>16.3g} "
            f"{best['on'] / best['off']:>6.2f}x {best['off'] / best['plain']:>8.2f}x "
            f"{best['on'] / best['plain']:>7.2f}x {changed:>8.2%} {fallbacks:>9} {infeasible:>10} {steps:>6} "
            f"{'/'.join(f'{1e3 * cpu[k]:.3g}' for k in best):>20} {cpu['on'] / cpu['off']:>9.2f}x "
            f"{cpu['on'] / cpu['plain']:>11.2f}x {rebuilds:>8.2f} {follows:>7.2f}"
        )
    print("load average after (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
