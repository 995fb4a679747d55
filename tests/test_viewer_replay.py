"""Tests of flocking.viewer.replay: a replay shows the saved frames, steps, seeks and plays in order."""

from __future__ import annotations

import time

import numpy as np
import pytest

from flocking import InvalidParameterError, InvalidTypeError, scenarios
from flocking.viewer import Replay, decode_frame


def _wait(predicate, timeout=20.0):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture(scope="module")
def saved():
    sc = scenarios.two_streams(per_stream=3)
    return sc, sc.run(steps=80, save_every=8)


def test_replay_seek_shows_the_saved_frame(saved):
    _, traj = saved
    replay = Replay(traj, paused=True)
    for k in (0, 5, len(traj.times) - 1):
        replay.seek(k)
        frame = decode_frame(replay.snapshot().frame)
        alive = ~np.isnan(traj.positions[k, :, 0])
        assert frame.time == traj.times[k] and replay.snapshot().status["frame"] == k
        np.testing.assert_array_equal(frame.ids, traj.ids[alive])
        np.testing.assert_array_equal(frame.positions, traj.positions[k, alive].astype(np.float32))
    replay.seek(3)
    replay.step_once()
    assert replay.frame == 4 and replay.paused
    with pytest.raises(InvalidParameterError, match=r"`frame` must be an integer in \[0, 10\], but found 11"):
        replay.seek(11)
    with pytest.raises(InvalidParameterError, match=r"but found 2.5"):
        replay.seek(2.5)


def test_replay_plays_to_the_end_in_order(saved):
    _, traj = saved
    replay = Replay(traj, speed="max")
    seen = []
    replay.subscribe(lambda: seen.append(replay.snapshot().status["frame"]))
    replay.start()
    try:
        assert _wait(lambda: replay.frame == len(traj.times) - 1)
    finally:
        replay.stop()
    assert seen == sorted(seen) and seen[-1] == len(traj.times) - 1


def test_bad_arguments_raise(saved):
    with pytest.raises(InvalidTypeError, match=r"`trajectory` must be a flocking.Trajectory"):
        Replay(saved[0])
    with pytest.raises(InvalidParameterError, match="`speed`"):
        Replay(saved[1], speed=0)
