"""The safety filter's remembered pair directions follow their agents when the rows change."""

from __future__ import annotations

import numpy as np

import flocking.sim
from evaluation.safety_benchmark import lattice, setup_vehicle
from flocking import Pipeline, simulate, vehicles


def _remembered(filt, ids):
    n, keys, dirs = filt._memory
    return {(int(ids[k // n]), int(ids[k % n])): d for k, d in zip(keys.tolist(), dirs, strict=True)}


def test_remembered_directions_follow_a_spatial_reorder(monkeypatch):
    # simulate re-orders large flocks spatially every `resort_every` steps, with as many agents: the
    # step after a re-order must read each pair's remembered direction, not another pair's (they were
    # kept by row while the number of rows did not change)
    params, terms, cruise, filt = setup_vehicle(vehicles.PAV)
    state = lattice(300, params, cruise, spread=0.1, seed=1)
    monkeypatch.setattr(flocking.sim, "_RESORT_MIN", 0)
    runs = {}
    for every in (0, 4):
        f = filt.replace()
        pipe = Pipeline(terms=terms, safety=f)
        traj = simulate(state, params, steps=5, pipeline=pipe, save_every=1, resort_every=every)
        order = np.argsort(traj.final.ids)
        assert not (every and np.array_equal(order, np.arange(len(order))))  # it did re-order
        runs[every] = (traj, _remembered(f, traj.final.ids))
    (plain, mem_plain), (sorted_, mem_sorted) = runs[0], runs[4]
    np.testing.assert_allclose(sorted_.positions, plain.positions, rtol=0, atol=1e-9)
    assert mem_plain.keys() == mem_sorted.keys() and len(mem_plain) > 0
    for pair, d in mem_plain.items():
        np.testing.assert_allclose(mem_sorted[pair], d, rtol=0, atol=1e-9)
