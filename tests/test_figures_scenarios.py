"""Tests of figures/fig_scenarios.py's caption and drawing stride (the runs themselves are long)."""

from __future__ import annotations

import numpy as np

from figures import fig_scenarios
from flocking import scenarios
from flocking.vehicles import PAV


def test_caption_sets_separation_and_peaks_beside_their_bounds():
    sc = scenarios.crossing_streams(2, angle=90.0)
    text = fig_scenarios.caption(sc, {"min_separation": 61.25, "accel_max": 2.5, "jerk_max": 1.75})
    assert "min sep 61.2 m (protected 50 m)" in text
    assert f"peak accel 2.50 m/s^2 (bound {PAV.max_accel:.2f})" in text
    assert f"peak jerk 1.75 m/s^3 (bound {PAV.max_jerk:.2f})" in text


def test_drawn_frames_keep_the_first_the_last_and_every_fifth():
    sc = scenarios.crossing_streams(1, angle=90.0)
    traj = sc.run(steps=23)
    drawn = fig_scenarios._drawn(traj)
    assert drawn.times.tolist() == traj.times[[0, 5, 10, 15, 20, 23]].tolist()
    assert np.array_equal(drawn.positions, traj.positions[[0, 5, 10, 15, 20, 23]], equal_nan=True)
    assert np.array_equal(drawn.arrival_times, traj.arrival_times, equal_nan=True)
