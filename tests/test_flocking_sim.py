"""The simulator of :mod:`flocking.sim`: forces against independent references, the report's scenarios
(Figs. 3-6), symmetries, degenerate inputs and validation."""

from __future__ import annotations

import math
import re
import time
import warnings
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import flocking
from flocking import InvalidParameterError, InvalidStateError, Params, State
from flocking import model as model_module
from flocking._dense import dense_control
from flocking._geometry import swept_gap_sq

from .strategies import flocking_params
from .strategies import flocking_states as states

model_params = flocking_params()

# --- independent references ------------------------------------------------------------------------------


def reference_control(q: np.ndarray, p: np.ndarray, goals: np.ndarray, prm: Params) -> np.ndarray:
    """The report's control law (§3.1.2-3.1.3) written out agent by agent, pair by pair, with ``math``."""
    assert prm.r is not None
    n, dim = q.shape

    def sigma(v: list[float]) -> float:  # (sqrt(1 + eps s) - 1) / eps, accurate however small eps s
        return math.expm1(0.5 * math.log1p(prm.eps * sum(x * x for x in v))) / prm.eps

    def rho(x: float) -> float:
        if 0.0 <= x < prm.h:
            return 1.0
        if prm.h <= x < 1.0:
            return 0.5 * (1.0 + math.cos(math.pi * (x - prm.h) / (1.0 - prm.h)))
        return 0.0

    def phi(x: float) -> float:
        c = abs(prm.a - prm.b) / math.sqrt(4.0 * prm.a * prm.b)
        return 0.5 * ((prm.a + prm.b) * (x + c) / math.sqrt(1.0 + (x + c) ** 2) + (prm.a - prm.b))

    def cd(u: list[float], v: list[float]) -> float:
        nu, nv = math.sqrt(sum(x * x for x in u)), math.sqrt(sum(x * x for x in v))
        cos = 0.0 if nu * nv == 0.0 else sum(a * b for a, b in zip(u, v, strict=True)) / (nu * nv)
        return (max(-1.0, min(1.0, cos)) + 1.0) / 2.0

    d_alpha, r_alpha = sigma([prm.d]), sigma([prm.r])
    out = np.zeros((n, dim))
    for i in range(n):
        neighbours = [j for j in range(n) if j != i and math.dist(q[j], q[i]) < prm.r]
        grad, match = [0.0] * dim, [0.0] * dim
        for j in neighbours:
            z = [q[j][k] - q[i][k] for k in range(dim)]
            zs = sigma(z)
            a_ij = rho(zs / r_alpha)
            n_ij = [x / math.sqrt(1.0 + prm.eps * sum(y * y for y in z)) for x in z]
            v_opt = [goals[i][k] - q[i][k] for k in range(dim)]
            if prm.direction == "heading":
                c_d = cd(v_opt, list(p[j]))
            elif prm.direction == "bearing":
                c_d = cd(v_opt, z)
            else:
                c_d = 1.0
            c_ij = 1.0 if zs < d_alpha else c_d
            for k in range(dim):
                grad[k] += c_ij * a_ij * phi(zs - d_alpha) * n_ij[k]
                match[k] += c_d * a_ij * (p[j][k] - p[i][k])
        scale = 1.0 / len(neighbours) if prm.normalise and neighbours else 1.0
        for k in range(dim):
            out[i, k] = scale * grad[k] + match[k] - prm.c1 * (q[i][k] - goals[i][k]) - prm.c2 * p[i][k]
    return out


def olfati_saber_algorithm2(
    q: np.ndarray, p: np.ndarray, q_r: np.ndarray, c1: float, c2: float
) -> np.ndarray:
    """Olfati-Saber (2006) Algorithm 2 with a static gamma agent at ``q_r``, dense numpy over all pairs:
    ``u_i = sum phi_alpha(||q_j - q_i||_s) n_ij + sum a_ij (p_j - p_i) - c1 (q_i - q_r) - c2 p_i``."""
    eps, h, a, b, d, r = 0.1, 0.2, 5.0, 5.0, 7.0, 8.4
    sig = lambda x: (np.sqrt(1 + eps * x**2) - 1) / eps  # noqa: E731 - of a distance
    d_a, r_a = sig(d), sig(r)
    diff = q[None, :, :] - q[:, None, :]  # [i, j] = q_j - q_i
    dist = np.linalg.norm(diff, axis=-1)
    zs = sig(dist)
    x = zs / r_a
    rho = np.where(x < h, 1.0, np.where(x < 1.0, 0.5 * (1 + np.cos(np.pi * (x - h) / (1 - h))), 0.0))
    sig1 = (zs - d_a) / np.sqrt(1 + (zs - d_a) ** 2)
    phi_a = rho * 0.5 * ((a + b) * sig1 + (a - b))
    adjacency = (dist < r) & ~np.eye(len(q), dtype=bool)
    n_ij = diff / np.sqrt(1 + eps * dist**2)[..., None]
    grad = np.where(adjacency[..., None], phi_a[..., None] * n_ij, 0.0).sum(axis=1)
    cons = np.where(adjacency[..., None], rho[..., None] * (p[None, :, :] - p[:, None, :]), 0.0).sum(axis=1)
    return grad + cons - c1 * (q - q_r) - c2 * p


def fast_control(state: State, prm: Params, *, mutual: bool = True, workers: int = 1) -> np.ndarray:
    """The simulator's control input: stage 1 and 2, then :func:`flocking.flocking_control`."""
    i, j = flocking.select_stage(state, prm)
    if not mutual:
        i, j = np.concatenate([i, j]), np.concatenate([j, i])
    q, p = state.positions, state.velocities
    return flocking.flocking_control(
        q, p, state.goals, i, j, q[j] - q[i], p[j] - p[i], params=prm, mutual=mutual, workers=workers
    )


# --- the shared dense reference is the report's control law -----------------------------------------------


@settings(max_examples=60)
@given(states(max_n=20), model_params, st.integers(1, 8))
def test_dense_reference_matches_the_control_law_pair_by_pair(state: State, prm: Params, block: int) -> None:
    """flocking._dense (the one dense reference, also timed by evaluation/flocking_scaling.py) against the
    control law written out with ``math``, in blocks of any size."""
    expected = reference_control(state.positions, state.velocities, state.goals, prm)
    got = dense_control(state.positions, state.velocities, state.goals, params=prm, block=block)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


# --- the fast forces equal the references ----------------------------------------------------------------


@given(states(), model_params, st.booleans())
def test_fast_forces_match_dense_reference(state: State, prm: Params, mutual: bool) -> None:
    expected = dense_control(state.positions, state.velocities, state.goals, params=prm)
    np.testing.assert_allclose(fast_control(state, prm, mutual=mutual), expected, rtol=1e-9, atol=1e-9)


@settings(max_examples=10)
@given(states(max_n=60, spread=20.0), model_params)
def test_threaded_forces_match_dense_reference(state: State, prm: Params) -> None:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(model_module, "_BLOCK", 7)  # many blocks, shared by two threads
        fast = fast_control(state, prm, workers=2)
    expected = dense_control(state.positions, state.velocities, state.goals, params=prm)
    np.testing.assert_allclose(fast, expected, rtol=1e-9, atol=1e-9)


@given(states(), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.sampled_from([2, 3]))
def test_reduces_to_olfati_saber_algorithm2(state: State, c1: float, c2: float, dim: int) -> None:
    q_r = np.full(state.dim, 3.0)
    common = State(state.positions, state.velocities, np.broadcast_to(q_r, state.positions.shape))
    prm = Params(direction="none", normalise=False, c1=c1, c2=c2)
    expected = olfati_saber_algorithm2(state.positions, state.velocities, q_r, c1, c2)
    np.testing.assert_allclose(fast_control(common, prm), expected, rtol=1e-9, atol=1e-9)
    reference = dense_control(common.positions, common.velocities, common.goals, params=prm)
    np.testing.assert_allclose(reference, expected, rtol=1e-9, atol=1e-9)
    # and one step is the semi-implicit Euler step of the double integrator q' = p, p' = u
    after = flocking.step(common, Params(direction="none", normalise=False, c1=c1, c2=c2, arrival_radius=0.0))
    if after.n == common.n:
        p1 = common.velocities + 0.1 * expected
        np.testing.assert_allclose(after.velocities, p1, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(after.positions, common.positions + 0.1 * p1, rtol=1e-9, atol=1e-9)


# --- symmetries ------------------------------------------------------------------------------------------


def random_rotation(dim: int, seed: int) -> np.ndarray:
    matrix, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(dim, dim)))
    return matrix


def on_grid(state: State) -> State:
    """The state rounded to multiples of 1/1024, so that integer shifts are exact and a goal is either
    exactly at its agent or clearly away from it (the goal direction is ill-conditioned in between)."""
    return State(*(np.round(x * 1024.0) / 1024.0 for x in (state.positions, state.velocities, state.goals)))


@given(states().map(on_grid), model_params, st.integers(-1000, 1000))
def test_forces_are_translation_invariant(state: State, prm: Params, shift: int) -> None:
    moved = State(state.positions + shift, state.velocities, state.goals + shift)
    np.testing.assert_allclose(fast_control(moved, prm), fast_control(state, prm), rtol=1e-6, atol=1e-6)


@given(states().map(on_grid), model_params, st.integers(0, 2**32 - 1))
def test_forces_are_rotation_equivariant(state: State, prm: Params, seed: int) -> None:
    rot = random_rotation(state.dim, seed)
    turned = State(state.positions @ rot.T, state.velocities @ rot.T, state.goals @ rot.T)
    np.testing.assert_allclose(
        fast_control(turned, prm), fast_control(state, prm) @ rot.T, rtol=1e-7, atol=1e-7
    )


@given(states(), model_params)
def test_forces_do_not_depend_on_agent_order(state: State, prm: Params) -> None:
    order = np.random.default_rng(0).permutation(state.n)
    permuted = State(state.positions[order], state.velocities[order], state.goals[order])
    np.testing.assert_allclose(
        fast_control(permuted, prm), fast_control(state, prm)[order], rtol=1e-9, atol=1e-9
    )


# --- the report's scenarios (Figs. 3-6) ------------------------------------------------------------------


def pair_state(distance: float, dim: int, seed: int, velocity: float = 0.0) -> State:
    """Two agents `distance` apart along a random direction, flying the same way, goals far away."""
    direction = random_rotation(dim, seed)[0]
    q = np.array([np.zeros(dim), distance * direction])
    heading = random_rotation(dim, seed + 1)[0]
    return State(q, np.array([velocity * heading] * 2), q + 1e4 * heading)


@given(
    st.floats(0.1, 6.99), st.sampled_from([2, 3]), st.integers(0, 1000), st.sampled_from(["heading", "none"])
)
def test_fig3_separation_agents_closer_than_d_move_apart(
    distance: float, dim: int, seed: int, mode: str
) -> None:
    prm = Params(c1=0.0, direction=mode)
    state = pair_state(distance, dim, seed)
    u = fast_control(state, prm)
    gap = state.positions[1] - state.positions[0]
    assert u[0] @ gap < 0.0 < u[1] @ gap
    after = flocking.step(state, prm)
    assert np.linalg.norm(after.positions[1] - after.positions[0]) > distance


@given(
    st.floats(7.05, 8.35), st.sampled_from([2, 3]), st.integers(0, 1000), st.sampled_from(["heading", "none"])
)
def test_fig4_cohesion_agent_beyond_d_within_r_moves_toward_neighbour(
    distance: float, dim: int, seed: int, mode: str
) -> None:
    prm = Params(c1=0.0, direction=mode)
    state = pair_state(distance, dim, seed, velocity=1.0)
    u = fast_control(state, prm)
    gap = state.positions[1] - state.positions[0]
    assert u[0] @ gap > 0.0 > u[1] @ gap
    after = flocking.step(state, prm)
    assert np.linalg.norm(after.positions[1] - after.positions[0]) < distance


def test_fig4_cohesion_agent_beyond_r_is_not_attracted() -> None:
    state = pair_state(8.5, 2, 0)
    np.testing.assert_array_equal(fast_control(state, Params(c1=0.0)), 0.0)


@settings(max_examples=15)
@given(st.sampled_from([2, 3]), st.integers(0, 2**32 - 1), st.booleans())
def test_fig5_alignment_velocities_of_connected_group_converge(dim: int, seed: int, normalise: bool) -> None:
    rng = np.random.default_rng(seed)
    if dim == 2:  # a hexagon around a centre: the alpha-lattice
        angles = np.arange(6) * np.pi / 3
        shape = np.vstack([[0.0, 0.0], np.c_[np.cos(angles), np.sin(angles)]])
    else:  # a regular tetrahedron of edge 1 (a star such as an octahedron around a centre can, rarely,
        # keep oscillating: the 1/card(N_i) normalisation makes the gradient term non-reciprocal)
        shape = np.array(
            [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]
        ) / np.sqrt(8)
    q = 7.0 * shape + rng.uniform(-0.2, 0.2, shape.shape)
    p = rng.uniform(-0.5, 0.5, q.shape)
    prm = Params(c1=0.0, direction="none", normalise=normalise)
    state = State(q, p, q + 1e6)
    spread0 = np.abs(p - p.mean(axis=0)).max()
    traj = flocking.simulate(state, prm, steps=600, save_every=600)
    final = traj.final.velocities
    assert np.abs(final - final.mean(axis=0)).max() < 0.01 * spread0
    i, j = flocking.select_neighbours(traj.final.positions, prm.r)
    assert len(np.unique(np.concatenate([i, j]))) == len(q), "the group stayed connected"


@given(
    arrays(np.float64, 2, elements=st.floats(-500.0, 500.0)),
    st.floats(0.01, 0.2),
)
def test_fig6_migration_lone_agent_at_rest_reaches_its_goal(goal: np.ndarray, c1: float) -> None:
    traj = flocking.simulate(State([[0.0, 0.0]], goals=[goal]), Params(c1=c1), steps=2000, save_every=50)
    assert traj.all_arrived and traj.final.n == 0
    assert traj.steps < 2000


@settings(max_examples=30)
@given(
    arrays(np.float64, 3, elements=st.floats(-300.0, 300.0)),
    arrays(np.float64, 3, elements=st.floats(-20.0, 20.0)),
)
def test_fig6_migration_with_damping_any_initial_velocity_reaches_goal(
    goal: np.ndarray, v0: np.ndarray
) -> None:
    prm = Params(c1=0.05, c2=0.5, max_speed=30.0, max_accel=5.0, tau=0.5)
    traj = flocking.simulate(State([[0.0, 0.0, 0.0]], [v0], [goal]), prm, steps=5000, save_every=5000)
    assert traj.all_arrived


def test_agents_join_then_each_leaves_at_its_own_goal() -> None:
    q = np.array([[0.0, 0.0], [0.0, 7.0], [0.0, 14.0]])
    goals = np.array([[200.0, 0.0], [300.0, 7.0], [400.0, 14.0]])
    prm = Params(c1=0.02, c2=0.3, max_speed=15.0, max_accel=3.0)
    traj = flocking.simulate(State(q, goals=goals, ids=[10, 20, 30]), prm, steps=5000)
    assert traj.all_arrived
    assert traj.arrival_times[0] < traj.arrival_times[1] < traj.arrival_times[2]
    assert traj.ids.tolist() == [10, 20, 30]
    leaving = int(np.searchsorted(traj.times, traj.arrival_times[0]))
    assert np.isnan(traj.positions[leaving:, 0]).all() and not np.isnan(traj.positions[:leaving, 0]).any()


# --- stages ----------------------------------------------------------------------------------------------


@given(states(), st.floats(0.5, 20.0), st.floats(0.1, 10.0), st.floats(0.0, 2.0))
def test_actuators_bound_speed_and_acceleration(
    state: State, max_speed: float, max_accel: float, tau: float
) -> None:
    prm = Params(max_speed=max_speed, max_accel=max_accel, tau=tau)
    slow = State(state.positions, np.zeros_like(state.velocities), state.goals)
    commands = np.random.default_rng(0).normal(0.0, 50.0, state.positions.shape)
    accel = flocking.actuate(commands, slow, prm)
    assert (np.linalg.norm(accel, axis=1) <= max_accel * (1 + 1e-12)).all()
    assert (np.linalg.norm(accel * prm.dt, axis=1) <= max_speed * (1 + 1e-12)).all()


def test_actuator_lag_covers_the_exponential_fraction_of_the_gap() -> None:
    state = State([[0.0, 0.0]])
    accel = flocking.actuate(np.array([[10.0, 0.0]]), state, Params(tau=1.0, dt=0.1))
    assert accel[0, 0] * 0.1 == pytest.approx(10.0 * (1.0 - math.exp(-0.1)))


def test_arrival_is_swept_so_fast_agents_cannot_jump_over_their_goal() -> None:
    # at 30 m/s the agent flies 3 m per step, past a goal 1.5 m ahead, ending 1.5 m beyond it
    state = State([[1.5, 0.0]], [[30.0, 0.0]], [[0.0, 0.0]])
    assert flocking.arrive(state, Params(arrival_radius=1.0)).n == 0
    assert flocking.arrive(state, Params(arrival_radius=1.0, dt=0.01)).n == 1


@given(
    arrays(np.float64, st.tuples(st.integers(1, 8), st.integers(1, 3)), elements=st.floats(-50.0, 50.0)),
    st.floats(0.0, 2.0),
    st.integers(0, 2**32 - 1),
)
def test_swept_gap_is_the_exact_distance_to_the_segment_flown(q: np.ndarray, dt: float, seed: int) -> None:
    """The one swept test of arrive and Routes.arrive, against an exact Fraction point-segment distance."""
    rng = np.random.default_rng(seed)
    p = rng.normal(0.0, 20.0, q.shape) * rng.integers(0, 2, (len(q), 1))  # some agents at rest
    targets = rng.uniform(-60.0, 60.0, q.shape)
    got = swept_gap_sq(q, p, dt, targets)
    for k in range(len(q)):
        end = [Fraction(x) for x in q[k]]
        flown = [Fraction(dt) * Fraction(v) for v in p[k]]
        rel = [Fraction(t) - e + f for t, e, f in zip(targets[k], end, flown, strict=True)]  # target - start
        length = sum(f * f for f in flown)
        along = min(max(sum(r * f for r, f in zip(rel, flown, strict=True)) / length, 0), 1) if length else 0
        exact = float(sum((r - along * f) ** 2 for r, f in zip(rel, flown, strict=True)))
        assert got[k] == pytest.approx(exact, rel=1e-9, abs=1e-9)


def test_noisy_sensors_are_reproducible_with_a_seed_and_need_a_generator() -> None:
    q = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    state = State(q, goals=q + 100.0)
    prm = Params(position_noise=0.3, velocity_noise=0.1)
    a = flocking.step(state, prm, rng=np.random.default_rng(7))
    b = flocking.step(state, prm, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, flocking.step(state, Params()).positions)
    with pytest.raises(TypeError, match=r"`rng` must be a numpy\.random\.Generator"):
        flocking.step(state, prm)


def test_sensor_range_limits_the_neighbours() -> None:
    state = pair_state(6.0, 2, 0)
    assert (fast_control(state, Params(c1=0.0, sensor_range=5.0)) == 0.0).all()
    assert (fast_control(state, Params(c1=0.0, sensor_range=6.5)) != 0.0).any()


def test_extra_control_terms_are_added_to_u() -> None:
    def push(observations: flocking.Observations, params: Params) -> np.ndarray:
        return np.tile([1.0, 0.0], (len(observations.positions), 1))

    state = State([[0.0, 0.0]], goals=[[0.0, 100.0]])
    plain = flocking.step(state, Params())
    pushed = flocking.step(state, Params(), pipeline=flocking.Pipeline(terms=(push,)))
    np.testing.assert_allclose(pushed.velocities - plain.velocities, [[0.1, 0.0]])


def test_step_is_pure() -> None:
    state = pair_state(3.0, 3, 1, velocity=2.0)
    copies = [x.copy() for x in (state.positions, state.velocities, state.goals, state.ids)]
    flocking.step(state, Params())
    for before, now in zip(copies, (state.positions, state.velocities, state.goals, state.ids), strict=True):
        np.testing.assert_array_equal(before, now)


# --- degenerate inputs never give NaN or infinity --------------------------------------------------------


@pytest.mark.parametrize("mode", ["heading", "bearing", "none"])
@pytest.mark.parametrize(
    "q",
    [
        np.zeros((0, 2)),
        np.zeros((1, 3)),
        np.zeros((5, 2)),  # coincident agents
        np.array([[0.0, 0.0], [8.4, 0.0]]),  # exactly at r
        np.array([[0.0, 0.0], [7.0, 0.0]]),  # exactly at d
        np.array([[0.0, 0.0, 0.0], [1e-300, 0.0, 0.0]]),
    ],
)
def test_degenerate_states_give_finite_results(q: np.ndarray, mode: str) -> None:
    prm = Params(direction=mode)
    state = State(q, goals=q + 50.0)
    u = fast_control(state, prm)
    assert u.shape == q.shape and np.isfinite(u).all()
    traj = flocking.simulate(state, prm, steps=20, stop_when_arrived=False)
    assert np.isfinite(traj.final.positions).all() and np.isfinite(traj.final.velocities).all()
    assert traj.steps == 20
    assert traj.positions.shape[1:] == q.shape


def test_agents_at_exactly_r_do_not_count_as_neighbours() -> None:
    q = np.array([[0.0, 0.0], [8.4, 0.0], [-3.0, 0.0]])
    state = State(q, goals=q + np.array([0.0, 1e4]))
    with_far = fast_control(state, Params(c1=0.0))
    without = fast_control(State(q[[0, 2]], goals=state.goals[[0, 2]]), Params(c1=0.0))
    np.testing.assert_allclose(with_far[0], without[0], rtol=1e-12)


@settings(max_examples=20)
@given(states(max_n=30, spread=25.0), st.integers(1, 4))
def test_spatial_resorting_does_not_change_the_trajectory(state: State, resort_every: int) -> None:
    from flocking import sim as sim_module

    prm = Params(arrival_radius=3.0)
    plain = flocking.simulate(state, prm, steps=12, resort_every=0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sim_module, "_RESORT_MIN", 0)
        resorted = flocking.simulate(state, prm, steps=12, resort_every=resort_every)
    np.testing.assert_allclose(resorted.positions, plain.positions, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(resorted.arrival_times, plain.arrival_times)


@pytest.mark.parametrize("ids", [[2, 0, 1], [-5, 10**12, 7]])
def test_trajectory_rows_follow_the_ids_whatever_their_values(ids: list[int]) -> None:
    q = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    goals = q + np.array([[30.0, 0.0], [60.0, 0.0], [0.0, 90.0]])
    prm = Params(c1=0.1, c2=0.5, max_speed=10.0)
    plain = flocking.simulate(State(q, goals=goals), prm, steps=300, save_every=7)
    named = flocking.simulate(State(q, goals=goals, ids=ids), prm, steps=300, save_every=7)
    assert named.ids.tolist() == ids
    np.testing.assert_array_equal(named.positions, plain.positions)
    np.testing.assert_array_equal(named.arrival_times, plain.arrival_times)
    assert np.isfinite(plain.arrival_times).sum() >= 1


def test_empty_simulation_stops_at_once() -> None:
    traj = flocking.simulate(State(np.zeros((0, 2))), Params(), steps=100)
    assert traj.steps == 0 and traj.all_arrived


# --- validation ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"positions": [1.0, 2.0]}, r"`positions` must be an \(n, dim\) array, but found shape \(2,\)"),
        ({"positions": [[0.0, np.nan]]}, "`positions` must be finite, but found"),
        ({"positions": [[0.0, 0.0]], "velocities": [[0.0, 0.0, 0.0]]}, "`velocities` must have shape"),
        ({"positions": [[0.0, 0.0]], "goals": [[np.inf, 0.0]]}, "`goals` must be finite"),
        ({"positions": [[0.0, 0.0]], "goals": "here"}, "`goals` must be an"),
        ({"positions": [[0.0, 0.0], [1.0, 1.0]], "ids": [3, 3]}, "`ids` must be distinct"),
        ({"positions": [[0.0, 0.0]], "ids": [0.5]}, "`ids` must be an"),
        ({"positions": [[0.0, 0.0]], "ids": np.array([2**63], dtype=np.uint64)}, "`ids` must fit in int64"),
        ({"positions": [[0.0, 0.0]], "time": np.nan}, "`time` must be finite"),
    ],
)
def test_invalid_state_raises_naming_the_argument(kwargs: dict[str, object], fragment: str) -> None:
    with pytest.raises(InvalidStateError, match=fragment):
        State(**kwargs)  # type: ignore[arg-type]


def test_invalid_simulate_arguments_raise() -> None:
    state = State([[0.0, 0.0]], goals=[[10.0, 0.0]])
    with pytest.raises(InvalidParameterError, match="`steps` must be a non-negative integer, but found -1"):
        flocking.simulate(state, Params(), steps=-1)
    with pytest.raises(InvalidParameterError, match="`save_every` must be a positive integer, but found 0"):
        flocking.simulate(state, Params(), steps=1, save_every=0)
    with pytest.raises(TypeError, match=r"`params` must be a flocking\.Params"):
        flocking.step(state, {"d": 7.0})  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="`workers` must be 1 or 2"):
        flocking.Pipeline(workers=0)


def test_simulation_that_diverges_fails_loudly() -> None:
    state = State([[9.9e149, 0.0]], [[1e150, 0.0]], [[0.0, 0.0]])
    with pytest.raises(InvalidStateError, match="`positions` must be at most 1e"):
        flocking.step(state, Params(c1=1.0))


def test_flocking_control_rejects_inconsistent_shapes() -> None:
    q = np.zeros((3, 2))
    i = j = np.array([0])
    with pytest.raises(InvalidStateError, match="`targets` must have shape"):
        flocking.flocking_control(q, q, np.zeros((3, 3)), i, j, np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(InvalidStateError, match="`dq` must have shape"):
        flocking.flocking_control(q, q, q, i, j, np.zeros((2, 2)), np.zeros((1, 2)))


def test_realtime_pacing_does_not_run_ahead_of_the_clock() -> None:
    state = State([[0.0, 0.0]], goals=[[1e3, 0.0]])
    start = time.perf_counter()
    traj = flocking.simulate(state, Params(dt=0.02), steps=10, realtime=True)
    assert time.perf_counter() - start >= 0.2 - 1e-3
    assert traj.steps == 10


def test_callback_sees_every_state() -> None:
    seen: list[float] = []
    flocking.simulate(
        State([[0.0, 0.0]], goals=[[1e3, 0.0]]), Params(), steps=5, callback=lambda s: seen.append(s.time)
    )
    assert seen == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5])


# --- single precision -----------------------------------------------------------------------------------


@given(states().map(on_grid), model_params)
def test_single_precision_forces_match_dense_reference_to_1e_5(state: State, prm: Params) -> None:
    single = Params(
        **{
            **{f: getattr(prm, f) for f in ("direction", "normalise", "c1", "c2", "a")},
            "precision": "float32",
        }
    )
    expected = dense_control(state.positions, state.velocities, state.goals, params=single)
    fast = fast_control(state, single)
    assert fast.dtype == np.float64
    np.testing.assert_allclose(fast, expected, rtol=1e-5, atol=1e-5)


def test_single_precision_keeps_the_exact_cut_off_at_r() -> None:
    state = pair_state(8.4, 2, 0)
    np.testing.assert_array_equal(fast_control(state, Params(c1=0.0, precision="float32")), 0.0)


# --- numeric edges (issue 11, item 8) ---------------------------------------------------------------------


@settings(max_examples=30)
@given(states(max_n=12), st.sampled_from([1e-18, 1e-30, 1e-8]), st.sampled_from(["heading", "none"]))
def test_tiny_eps_forces_match_the_reference(state: State, eps: float, mode: str) -> None:
    # Params(eps=1e-18) was a ZeroDivisionError in the model (r_alpha computed as 0)
    prm = Params(eps=eps, direction=mode)
    expected = dense_control(state.positions, state.velocities, state.goals, params=prm)
    np.testing.assert_allclose(fast_control(state, prm), expected, rtol=1e-9, atol=1e-9)
    assert np.isfinite(flocking.step(state, prm).positions).all()


@pytest.mark.parametrize("name", ["positions", "velocities", "goals"])
@pytest.mark.parametrize("value", [1e300, -1e151, 1.0000000000000002e150])
def test_coordinates_beyond_the_bound_raise_naming_the_argument(name: str, value: float) -> None:
    # positions near 1e300 were a scipy ValueError from the k-d tree (and silently wrong forces below it)
    arrays_ = {"positions": np.zeros((3, 2)), "velocities": np.zeros((3, 2)), "goals": np.zeros((3, 2))}
    arrays_[name][1, 1] = value
    with pytest.raises(
        InvalidStateError, match=f"^`{name}` must be at most 1e\\+150 in magnitude.*index \\(1, 1\\)"
    ):
        State(**arrays_)
    arrays_[name][1, 1] = 1e150  # the bound itself is accepted
    State(**arrays_)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 8),
    st.sampled_from([2, 3]),
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 150.0),
    st.floats(0.0, 150.0),
)
def test_any_state_within_the_bound_steps_without_overflow(
    n: int, dim: int, seed: int, position_exponent: float, velocity_exponent: float
) -> None:
    """At any magnitude up to 1e150 a step gives finite agents or a typed error, never a numpy warning."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, (n, dim)) * 10.0**position_exponent
    p = rng.uniform(-1.0, 1.0, (n, dim)) * 10.0**velocity_exponent
    q[: n // 2] = q[0] + rng.uniform(-5.0, 5.0, (n // 2, dim))  # some neighbours, wherever they are
    state = State(q, p, goals=-q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            new = flocking.step(state, Params(c2=0.5, max_speed=1e150))
        except InvalidStateError as err:
            assert re.match(r"^`(positions|velocities)` must be at most 1e\+150", str(err))
        else:
            assert _within(new.positions) and _within(new.velocities)


def _within(x: np.ndarray) -> bool:
    return bool((np.abs(x) <= 1e150).all())


def test_pathological_density_in_a_simulation_is_refused_with_the_knob_named() -> None:
    # 20,000 agents at one point took 117 s for two steps; now any crowd beyond the bound is refused
    crowd = State(np.zeros((20_000, 2)), goals=np.ones((20_000, 2)))
    start = time.perf_counter()
    with pytest.raises(InvalidStateError, match=r"too crowded.*20000 agents.*`Params\.max_crowding`"):
        flocking.simulate(crowd, Params(), steps=2)
    assert time.perf_counter() - start < 60.0  # generous: the refusal itself takes milliseconds
    small = State(np.zeros((1_500, 2)), goals=np.ones((1_500, 2)))
    with pytest.raises(InvalidStateError, match="too crowded"):
        flocking.step(small, Params())
    assert flocking.step(small, Params(max_crowding=math.inf)).n == 1_500  # the knob lifts the bound


def test_normal_density_is_never_refused() -> None:
    # the benchmark's density (about 10 neighbours within r) at N = 20,000, in 2-D and 3-D
    rng = np.random.default_rng(5)
    for dim in (2, 3):
        ball = math.pi * 8.4**2 if dim == 2 else 4.0 / 3.0 * math.pi * 8.4**3
        side = (20_000 * ball / 10.0) ** (1.0 / dim)
        q = rng.uniform(0.0, side, (20_000, dim))
        assert flocking.step(State(q, goals=q + 100.0), Params()).n == 20_000


def test_bad_simulate_flags_and_pipeline_members_raise_naming_them() -> None:
    state = State([[0.0, 0.0]], goals=[[10.0, 0.0]])
    with pytest.raises(TypeError, match="`callback` must be callable or None, but found 5"):
        flocking.simulate(state, Params(), steps=1, callback=5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`realtime` must be a bool, but found 'no'"):
        flocking.simulate(state, Params(), steps=1, realtime="no")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`stop_when_arrived` must be a bool"):
        flocking.simulate(state, Params(), steps=1, stop_when_arrived=None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`terms` must hold callable control terms, but found 5"):
        flocking.Pipeline(terms=(5,))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`terms` must be a tuple of control terms"):
        flocking.Pipeline(terms=5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="`select` must be a callable stage, but found None"):
        flocking.Pipeline(select=None)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("output", "fragment"),
    [
        (np.zeros(2), r"must return an \(3, 2\) array, but found \(2,\)"),
        (np.zeros((2, 2)), r"must return an \(3, 2\) array, but found \(2, 2\)"),
        (np.full((3, 2), np.nan), "must be finite, but found"),
        (np.full((3, 2), 1e200), "must be at most 1e\\+150"),
        ("push", "must return an \\(3, 2\\) array of reals, but found str"),
    ],
)
def test_bad_control_term_output_raises_naming_the_term(output: object, fragment: str) -> None:
    def term(observations: flocking.Observations, params: Params) -> object:
        return output

    state = State(np.arange(6.0).reshape(3, 2), goals=np.zeros((3, 2)))
    with pytest.raises(InvalidStateError, match="control term <function .*term.*" + fragment):
        flocking.step(state, Params(), pipeline=flocking.Pipeline(terms=(term,)))  # type: ignore[arg-type]


def test_spatial_order_of_an_enormous_spread_does_not_overflow() -> None:
    rng = np.random.default_rng(2)
    q = rng.uniform(-1e150, 1e150, (6_000, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = flocking.simulate(State(q, goals=-q), Params(), steps=2)
    assert traj.steps == 2 and _within(traj.final.positions)
    plain = flocking.simulate(State(q, goals=-q), Params(), steps=2, resort_every=0)
    np.testing.assert_array_equal(traj.positions, plain.positions)


SQUARE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])


@pytest.mark.parametrize(
    ("make", "error", "fragment"),
    [
        # each overflowed inside numpy (RuntimeWarning, then wrong or non-finite numbers) or raised deep in it
        (
            lambda: flocking.Routes([[(0.0, 0.0), (1e300, 0.0)]]),
            InvalidStateError,
            "`routes[0]` must be finite and within 1e+150",
        ),
        (
            lambda: flocking.Routes([[(0.0, 0.0), (1.0, 0.0)]], capture_radius=1e200),
            InvalidParameterError,
            "`capture_radius` must be non-negative and finite (at most 1e+150)",
        ),
        (
            lambda: flocking.Obstacles([SQUARE * 1e300]),
            InvalidStateError,
            "`zones[0]` must have finite (m, 2) vertices within 1e+150",
        ),
        (
            lambda: flocking.Obstacles([SQUARE], piece=1e300),
            InvalidParameterError,
            "`piece` must be a positive real",
        ),
        (
            lambda: flocking.Obstacles([SQUARE]).nearest([[1e300, 0.0]], within=5.0),
            InvalidStateError,
            "`points` must be finite and within 1e+150",
        ),
        (
            lambda: flocking.Obstacles([SQUARE]).nearest([[0.0, 0.0]], within=1e300),
            InvalidParameterError,
            "`within` must be a positive real",
        ),
        (
            lambda: flocking.ZoneRepulsion([SQUARE], range=1e300),
            InvalidParameterError,
            "`range` must be positive and finite (at most 1e+150)",
        ),
        (
            lambda: flocking.ZoneRepulsion([SQUARE], range=30.0, c1=1e300),
            InvalidParameterError,
            "`c1` must be non-negative and finite (at most 1e+150)",
        ),
        (
            lambda: flocking.Migration(c1=1.0, c2=1e300),
            InvalidParameterError,
            "`c2` must be positive and finite (at most 1e+150)",
        ),
    ],
)
def test_other_constructors_refuse_magnitudes_that_overflow(
    make: object, error: type[Exception], fragment: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(error, match=re.escape(fragment)):
            make()  # type: ignore[operator]
