"""Tests of evaluation/corners.py: its distance to a route, and its before/after comparison."""

from __future__ import annotations

import numpy as np

from evaluation import corners
from flocking.vehicles import PAV


def test_to_route_is_the_distance_to_the_nearest_leg():
    route = np.array([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)])
    q = np.array([(5.0, 3.0), (12.0, 5.0), (-3.0, -4.0), (13.0, 14.0)])
    assert np.allclose(corners.to_route(q, route), [3.0, 2.0, 5.0, 5.0])


def test_following_holds_the_corner_that_the_migration_overshoots():
    """The PAV preset at a 45 degree corner (legs of 4 turn radii): the migration overshoots by several
    hundred metres, the route following by about a fifth of its turn radius, both within the bounds."""
    old = corners.corner(PAV, 45.0, follower="migration", legs=4.0)
    new = corners.corner(PAV, 45.0, follower="following", legs=4.0)
    assert old["arrived"] == new["arrived"] == 1.0
    assert old["xtrack"] > 500.0 and new["xtrack"] < 0.25 * 536.0
    assert new["settle"] < old["settle"] / 5.0
    assert max(old["accel"], new["accel"]) <= PAV.max_accel * (1.0 + 1e-9)
    assert corners.main(["--vehicles", "drone", "--angles", "90", "--legs", "3"]) == 0
