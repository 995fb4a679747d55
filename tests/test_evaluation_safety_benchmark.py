"""Tests of evaluation/safety_benchmark.py: its plain cKDTree + numpy step is the same model as flocking's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import flocking
from evaluation import safety_benchmark
from flocking import Direction, Pipeline, RightHandRule, RouteFollowing, scenarios, vehicles


def control_signature(terms) -> list[tuple[str, dict[str, object]]]:
    """Each term's type and its scalar settings (gains, speeds, lookahead), and the type and settings of
    the rule a route following yields to: what two pipelines must share to fly the same control."""

    def scalars(term) -> dict[str, object]:
        return {k: v for k, v in vars(term).items() if isinstance(v, (bool, int, float, str))}

    out = []
    for term in terms:
        settings = scalars(term)
        if isinstance(term, RouteFollowing):
            settings["yield_to"] = (type(term.yield_to).__name__, scalars(term.yield_to))
            settings["migration"] = scalars(term.migration)
        out.append((type(term).__name__, settings))
    return out


@pytest.mark.parametrize("name", sorted(safety_benchmark.VEHICLES))
def test_benchmark_flies_the_scenario_builders_control(name: str) -> None:
    """Regression: the benchmark flew Migration while every vehicle-preset scenario flies the route
    following yielding to the right-hand rule. Its default terms now have the types and gains of a
    scenario builder's (two_streams, no zones), its params and protected radius those of the builder,
    and its route following follows the benchmark's own agents."""
    vehicle = safety_benchmark.VEHICLES[name]
    sc = scenarios.two_streams(vehicle=vehicle)
    params, migration = vehicles.physics(vehicle)
    _, _, cruise, filt = safety_benchmark.setup_vehicle(vehicle)
    state = safety_benchmark.spawn(50, params, cruise)
    routes, terms = safety_benchmark.vehicle_terms(vehicle, state, migration)
    assert [type(t) for t in terms] == [RouteFollowing, RightHandRule]
    assert control_signature(terms) == control_signature(sc.pipeline.terms)
    assert terms[0].yield_to is terms[1] and terms[0].routes is routes
    assert params == sc.params and filt.protected_radius == sc.pipeline.safety.protected_radius
    assert routes.capture_radius == sc.routes.capture_radius
    np.testing.assert_array_equal(routes.ids, state.ids)
    old = safety_benchmark.vehicle_terms(vehicle, state, migration, control="migration")[1]
    assert [type(t).__name__ for t in old] == ["Migration", "RightHandRule"]
    assert control_signature(old) != control_signature(sc.pipeline.terms)


def test_vehicle_terms_checks_control() -> None:
    params, migration = vehicles.physics(vehicles.PAV)
    state = safety_benchmark.spawn(4, params, 30.0)
    with pytest.raises(ValueError, match=r"`control` must be one of .*, but found 'gamma'\."):
        safety_benchmark.vehicle_terms(vehicles.PAV, state, migration, control="gamma")


@pytest.mark.parametrize("name", sorted(safety_benchmark.VEHICLES))
@pytest.mark.parametrize("direction", list(Direction))
@pytest.mark.parametrize("normalise", [False, True])
@pytest.mark.parametrize("control", safety_benchmark.CONTROLS)
def test_plain_accelerations_equal_step(
    name: str, direction: Direction, normalise: bool, control: str
) -> None:
    """On the same state with the same params and terms (safety off), the plain step's accelerations equal
    those of :func:`flocking.step` to 1e-9, for two steps (so the jerk bound starts from a non-zero
    acceleration) on a lattice with clipped accelerations, with either control (the route following
    needs the ids the plain step now passes)."""
    vehicle = safety_benchmark.VEHICLES[name]
    params, migration = vehicles.physics(vehicle)
    cruise = migration.cruise_speed
    params = replace(params, direction=direction, normalise=normalise)
    state = safety_benchmark.lattice(300, params, cruise, spread=0.3, seed=1)
    _, terms = safety_benchmark.vehicle_terms(vehicle, state, migration, control=control)
    pipe = Pipeline(terms=terms)
    for _ in range(3):
        ours = flocking.step(state, params, pipeline=pipe)
        plain = safety_benchmark.plain_step(state, params, terms)
        assert ours.n == state.n  # nobody arrived: rows still line up
        np.testing.assert_allclose(plain.accelerations, ours.accelerations, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(plain.positions, ours.positions, rtol=0.0, atol=1e-9)
        state = ours
    assert np.abs(ours.accelerations).max() > 1e-3  # the comparison is not of zeros


def test_plain_accelerations_see_pairs() -> None:
    """The pair forces matter: a squeezed lattice gives other accelerations than the terms alone."""
    params, terms, cruise, _ = safety_benchmark.setup_vehicle(vehicles.PAV)
    state = safety_benchmark.lattice(50, replace(params, d=0.5 * params.d), cruise, seed=2)
    alone = flocking.Observations(
        state.positions,
        state.velocities,
        state.goals,
        np.zeros(0, np.intp),
        np.zeros(0, np.intp),
        np.zeros((0, 2)),
        np.zeros((0, 2)),
        mutual=True,
    )
    ideal = replace(params, max_accel=np.inf, max_speed=np.inf, max_jerk=np.inf, tau=0.0)
    u = sum(term(alone, ideal) for term in terms)
    plain = safety_benchmark.plain_accelerations(state, ideal, terms)
    assert np.abs(plain - u).max() > 1e-2


def test_main_prints_three_columns(capsys: pytest.CaptureFixture[str]) -> None:
    """A tiny run prints the load average and one row with on, off and plain rates and their ratios."""
    assert safety_benchmark.main(["--sizes", "200", "--steps", "2", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "load average" in out and "plain" in out and "PAV density: d = 150 m" in out
    row = [line.split() for line in out.splitlines() if line.split()[:1] == ["200"]]
    assert len(row) == 1 and row[0][4].endswith("x") and row[0][5].endswith("x")
    assert "control following" in out and "terms RouteFollowing, RightHandRule" in out


def test_main_control_migration_is_labelled(capsys: pytest.CaptureFixture[str]) -> None:
    """``--control migration`` flies the older term, and says so."""
    argv = ["--sizes", "100", "--steps", "2", "--repeat", "1", "--control", "migration"]
    assert safety_benchmark.main(argv) == 0
    out = capsys.readouterr().out
    assert "control migration" in out and "terms Migration, RightHandRule" in out


def test_main_prints_cpu_columns_and_rebuilds(capsys: pytest.CaptureFixture[str]) -> None:
    """The row also carries the CPU milliseconds of the three runs, their ratios and the far-pair list's
    rebuilds per step of the ``on`` run (a fraction of the steps, at most one per step)."""
    assert (
        safety_benchmark.main(
            ["--sizes", "300", "--steps", "3", "--call", "2", "--repeat", "1", "--spread", "0.5"]
        )
        == 0
    )
    row = next(line.split() for line in capsys.readouterr().out.splitlines() if line.split()[:1] == ["300"])
    on, off, plain = (float(x) for x in row[11].split("/"))
    assert min(on, off, plain) > 0.0 and row[12].endswith("x") and row[13].endswith("x")
    assert 0.0 <= float(row[14]) <= 1.0 and 0.0 <= float(row[15]) <= 1.0


def test_timed_run_flies_as_one_simulate_call() -> None:
    """A timed run in calls of a few steps, the filter carried from call to call, reaches the state that
    one call of all its steps reaches (below simulate's re-sort size), and the plain run as many steps."""
    params, terms, cruise, filt = safety_benchmark.setup_vehicle(vehicles.PAV)
    state = safety_benchmark.lattice(200, params, cruise, spread=0.3, seed=3)
    wall, cpu, final = safety_benchmark.timed_run(state, params, terms, filt, steps=7, call=3)
    pipe = Pipeline(terms=terms, safety=filt.replace())
    one = flocking.simulate(state, params, steps=7, pipeline=pipe, save_every=7).final
    assert wall > 0.0 and cpu > 0.0 and filt.record.steps == 7
    np.testing.assert_array_equal(final.positions, one.positions)
    plain = safety_benchmark.timed_run(state, params, terms, None, steps=7, call=3, plain=True)[2]
    assert plain.time == one.time


def test_timed_run_with_routes_flies_the_routes_pipeline() -> None:
    """With `routes`, a timed run of the route following in calls of a few steps reaches the state of one
    call of the routes' pipeline (their arrival stage), and the agents hold their legs' line."""
    params, migration = vehicles.physics(vehicles.PAV)
    _, _, cruise, filt = safety_benchmark.setup_vehicle(vehicles.PAV)
    state = safety_benchmark.spawn(200, params, cruise, seed=3)
    routes, terms = safety_benchmark.vehicle_terms(vehicles.PAV, state, migration)
    final = safety_benchmark.timed_run(state, params, terms, filt, steps=7, call=3, routes=routes)[2]
    pipe = routes.pipeline(Pipeline(safety=filt.replace()), terms=terms)
    one = flocking.simulate(state, params, steps=7, pipeline=pipe, save_every=7).final
    np.testing.assert_array_equal(final.positions, one.positions)
    assert filt.record.steps == 7 and final.n == state.n


def test_steps_and_call_are_checked() -> None:
    for option in ("--steps", "--call"):
        with pytest.raises(SystemExit):
            safety_benchmark.main([option, "0"])


def test_gain_scale_is_checked(capsys: pytest.CaptureFixture[str]) -> None:
    """``--gain-scale`` must be positive; a valid one is announced as a diagnostic."""
    with pytest.raises(SystemExit):
        safety_benchmark.main(["--gain-scale", "0"])
    assert "`--gain-scale` must be positive and finite, but found 0.0." in capsys.readouterr().err
    assert (
        safety_benchmark.main(["--sizes", "100", "--steps", "2", "--repeat", "1", "--gain-scale", "0.1"]) == 0
    )
    assert "lattice gains a, b of the preset times 0.1" in capsys.readouterr().out


@pytest.mark.parametrize("spread", [0.0, 0.1])
def test_spawned_start_is_feasible(spread: float) -> None:
    """The spawned lattice (as the scenario builders spawn a flock, without a spread) starts inside the
    filter's safe set: no pair inside each other's braking distance, no agent too fast for the stop
    backup, the lattice spacing kept within the builders' jitter; a spread is capped below the speed
    given (no agent too fast; pairs closing fast may start inside their braking distance)."""
    params, _, cruise, filt = safety_benchmark.setup_vehicle(vehicles.PAV)
    top = filt._plan(params).v_row
    state = safety_benchmark.spawn(400, params, cruise, spread=spread, top=top, seed=4)
    feasibility = filt.check(state, params)
    assert len(feasibility.fast_agents) == 0
    assert (len(feasibility.pairs) == 0) == (spread == 0.0)
    speed = np.linalg.norm(state.velocities, axis=1)
    assert speed.max() <= top * (1 + 1e-12)
    assert (speed.max() - speed.min() > 1.0) == (spread > 0.0)
    fast, over, fastest = safety_benchmark.start_speeds(state, params, top)
    assert fast == over == 0.0 and fastest == speed.max()
    gaps = safety_benchmark.cKDTree(state.positions).query(state.positions, k=2)[0][:, 1]
    assert gaps.min() >= params.d - 2.0 * 0.3 * params.d / 7.0 * np.sqrt(2.0)
    jittered = safety_benchmark.lattice(400, params, cruise, seed=4)
    assert safety_benchmark.start_speeds(jittered, params, top)[0] > 0.1  # what the old start does


def test_main_labels_the_start(capsys: pytest.CaptureFixture[str]) -> None:
    """Each start is announced with the shares of agents beyond the backup's speed and max_speed."""
    assert safety_benchmark.main(["--sizes", "200", "--steps", "2", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "start spawn (N 200, spread 0): 0.0% of the agents above 32.4 m/s, 0.0% above max_speed 36" in out
    assert (
        safety_benchmark.main(["--sizes", "200", "--steps", "2", "--repeat", "1", "--start", "jittered"]) == 0
    )
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("start jittered"))
    assert "spread 0.1" in line and not line.split(": ")[1].startswith("0.0%")
