"""Tests of evaluation/lattice_calm.py: its metrics separate the derived gains from the stretched ones."""

from __future__ import annotations

import math

import pytest

from evaluation import lattice_calm
from flocking.vehicles import PAV, physics


def test_stretched_gains_are_the_old_physics():
    params, _ = physics(PAV)
    old = lattice_calm.stretched(params, PAV)
    assert old.eps == pytest.approx(0.1 / PAV.length_scale**2)
    assert (old.a, old.b) == pytest.approx((5.0 / PAV.time_scale**2, 20.0 / PAV.time_scale**2))
    assert old.b / math.sqrt(old.eps) > 30.0 * PAV.max_accel  # the relay the issue found


def test_derived_gains_are_calmer_than_stretched():
    new = lattice_calm.measure(PAV, 150, 60, gains="preset", safety=False)
    old = lattice_calm.measure(PAV, 150, 60, gains="stretched", safety=False)
    assert new["above_half"] < 0.05 < old["above_half"]
    assert new["relative_speed"] < old["relative_speed"]
    assert new["accel_max"] <= PAV.max_accel * (1 + 1e-9) and old["accel_max"] <= PAV.max_accel * (1 + 1e-9)


def test_steps_must_exceed_the_tail():
    with pytest.raises(SystemExit):
        lattice_calm.main(["--steps", str(lattice_calm.TAIL)])
