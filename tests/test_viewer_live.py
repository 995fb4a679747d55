"""Tests of flocking.viewer.live and flocking.viewer.source: a live run flies exactly what flocking.simulate
flies, pauses, steps and paces, and takes the page's commands."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import flocking
from flocking import InvalidParameterError, InvalidTypeError, scenarios
from flocking.viewer import LiveRun, decode_frame, parse_speed


@pytest.fixture(scope="module")
def encounter():
    return scenarios.encounter(90.0)


def _wait(predicate, timeout=20.0):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def test_live_run_flies_what_simulate_flies():
    sc = scenarios.two_streams(per_stream=3)
    run = LiveRun(sc, steps=60, speed="max", record_every=1).start()
    assert run.join(60.0)
    got = run.trajectory()
    expected = flocking.simulate(sc.start(), sc.params, steps=60, pipeline=sc.pipeline)
    np.testing.assert_array_equal(got.times, expected.times)
    np.testing.assert_array_equal(got.positions, expected.positions)
    np.testing.assert_array_equal(got.velocities, expected.velocities)
    assert got.steps == expected.steps == 60
    status = run.snapshot().status
    assert status["finished"] and status["step"] == 60 and status["time"] == pytest.approx(60 * sc.params.dt)
    frame = decode_frame(run.snapshot().frame)
    np.testing.assert_array_equal(frame.positions, got.final.positions.astype(np.float32))


def test_arrivals_are_counted_and_timed():
    sc = scenarios.encounter(90.0, length=400.0)
    run = LiveRun(sc, speed="max", record_every=10).start()
    assert run.join(60.0)
    traj = run.trajectory()
    expected = sc.run()
    assert traj.all_arrived and expected.all_arrived
    np.testing.assert_array_equal(traj.arrival_times, expected.arrival_times)
    assert run.snapshot().status["arrived"] == 2


def test_pause_stops_the_clock_and_step_advances_one_step(encounter):
    run = LiveRun(encounter, speed="max", paused=True).start()
    try:
        time.sleep(0.3)
        assert run.snapshot().status["step"] == 0 and run.snapshot().status["time"] == 0.0
        run.step_once()
        assert _wait(lambda: run.snapshot().status["step"] == 1)
        time.sleep(0.2)
        assert run.snapshot().status["step"] == 1 and run.paused
        run.play()
        assert _wait(lambda: run.snapshot().status["step"] > 20)
        run.pause()
        time.sleep(0.05)
        frozen = run.snapshot().status["step"]
        time.sleep(0.3)
        assert run.snapshot().status["step"] == frozen
    finally:
        run.stop()
    assert run.join(5.0)


def test_speed_never_runs_ahead_of_wall_clock(encounter):
    run = LiveRun(encounter, speed=10.0)
    start = time.perf_counter()
    run.start()
    try:
        time.sleep(1.0)
        elapsed = time.perf_counter() - start
        t = run.snapshot().status["time"]
    finally:
        run.stop()
    assert 0.0 < t <= 10.0 * elapsed + encounter.params.dt


def test_stop_keeps_what_was_flown(encounter):
    run = LiveRun(encounter, speed=20.0, record_every=4).start()
    assert _wait(lambda: run.snapshot().status["step"] >= 10)
    run.stop()
    traj = run.trajectory()
    assert traj.steps == run.snapshot().status["step"] >= 10
    assert traj.times[-1] == pytest.approx(traj.steps * encounter.params.dt)
    np.testing.assert_array_equal(traj.positions[-1], traj.final.positions)


def test_a_failing_listener_is_dropped_and_the_run_goes_on(encounter):
    calls = []

    def broken():
        calls.append(1)
        raise RuntimeError("event loop is closed")

    run = LiveRun(encounter, steps=30, speed="max")
    run.subscribe(broken)
    run.start()
    assert run.join(30.0)
    assert len(calls) == 1 and run.snapshot().status["step"] == 30


def test_commands(encounter):
    run = LiveRun(encounter, paused=True)
    run.command({"cmd": "speed", "value": "max"})
    assert math.isinf(run.speed)
    run.command({"cmd": "speed", "value": 10})
    assert run.speed == 10.0
    run.command({"cmd": "toggle"})
    assert not run.paused
    with pytest.raises(InvalidParameterError, match=r"`cmd` must be one of .* but found 'jump'"):
        run.command({"cmd": "jump"})
    with pytest.raises(
        InvalidParameterError, match="`speed` must be a positive number or 'max', but found -1"
    ):
        run.command({"cmd": "speed", "value": -1})
    with pytest.raises(InvalidParameterError, match="a live run cannot go back"):
        run.command({"cmd": "seek", "value": 0})


def test_bad_arguments_raise(encounter):
    with pytest.raises(InvalidTypeError, match=r"`scenario` must be a flocking.scenarios.Scenario"):
        LiveRun("fig18")
    with pytest.raises(InvalidParameterError, match="`steps`"):
        LiveRun(encounter, steps=-1)
    with pytest.raises(InvalidParameterError, match="`record_every`"):
        LiveRun(encounter, record_every=0)
    with pytest.raises(InvalidParameterError, match="but found nan"):
        parse_speed(float("nan"))
