"""flocking.state: State keeps what it is given (defaults filled), `take` selects rows by mask or index with
ids following them, every malformed array raises a typed error naming it, and Trajectory.all_arrived."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from flocking import FlockingError, InvalidStateError, State, Trajectory

reals = st.floats(-1e9, 1e9, allow_nan=False, allow_infinity=False)


@st.composite
def states(draw, *, max_n: int = 8):
    """A State with random positions, velocities, goals, distinct (shuffled) ids and time."""
    n = draw(st.integers(0, max_n))
    dim = draw(st.integers(1, 3))
    arrays = [draw(hnp.arrays(np.float64, (n, dim), elements=reals)) for _ in range(3)]
    ids = np.array(draw(st.lists(st.integers(-(2**62), 2**62), min_size=n, max_size=n, unique=True)))
    return State(*arrays, ids=ids.astype(np.int64), time=draw(reals))


@given(states())
def test_fields_are_kept(state):
    again = State(state.positions, state.velocities, state.goals, state.ids, state.time)
    for name in ("positions", "velocities", "goals", "ids"):
        assert np.array_equal(getattr(again, name), getattr(state, name))
    assert again.time == state.time and again.n == len(state.ids) and again.dim == state.positions.shape[1]
    assert state.positions.dtype == np.float64 and state.ids.dtype == np.int64


@given(hnp.arrays(np.float64, st.tuples(st.integers(0, 6), st.integers(1, 3)), elements=reals))
def test_base_case_defaults(positions):
    state = State(positions)
    n, dim = positions.shape
    assert (state.n, state.dim, state.time) == (n, dim, 0.0)
    assert np.array_equal(state.velocities, np.zeros((n, dim)))
    assert np.array_equal(state.goals, positions) and state.ids.tolist() == list(range(n))
    assert not np.shares_memory(state.goals, state.positions)  # moving an agent does not move its goal


@given(states(), st.data())
def test_take_by_mask_and_by_index_agree(state, data):
    mask = data.draw(hnp.arrays(np.bool_, (state.n,)))
    by_mask, by_index = state.take(mask), state.take(np.flatnonzero(mask))
    for name in ("positions", "velocities", "goals", "ids"):
        assert np.array_equal(getattr(by_mask, name), getattr(by_index, name))
    assert by_mask.time == by_index.time == state.time and by_mask.n == int(mask.sum())


@given(states(), st.data())
def test_ids_follow_their_rows(state, data):
    rows = data.draw(st.lists(st.integers(0, max(state.n - 1, 0)), unique=True, max_size=state.n))
    sub = state.take(np.array(rows, dtype=np.intp))
    row_of = {int(i): k for k, i in enumerate(state.ids)}
    for k, agent in enumerate(sub.ids):
        original = row_of[int(agent)]
        assert np.array_equal(sub.positions[k], state.positions[original])
        assert np.array_equal(sub.velocities[k], state.velocities[original])
        assert np.array_equal(sub.goals[k], state.goals[original])


@given(states(max_n=6), st.data())
def test_take_composes(state, data):
    a = np.array(data.draw(st.lists(st.integers(0, max(state.n - 1, 0)), unique=True, max_size=state.n)))
    a = a.astype(np.intp)
    b = np.array(data.draw(st.lists(st.integers(0, max(len(a) - 1, 0)), unique=True, max_size=len(a))))
    b = b.astype(np.intp)
    twice, once = state.take(a).take(b), state.take(a[b])
    assert np.array_equal(twice.ids, once.ids) and np.array_equal(twice.positions, once.positions)


@given(
    st.sampled_from(["positions", "velocities", "goals"]),
    st.sampled_from([np.nan, np.inf, -np.inf]),
    st.integers(1, 5),
    st.integers(1, 3),
    st.data(),
)
def test_non_finite_raises_naming_the_array_and_index(name, bad, n, dim, data):
    arrays = {k: np.zeros((n, dim)) for k in ("positions", "velocities", "goals")}
    i, j = data.draw(st.integers(0, n - 1)), data.draw(st.integers(0, dim - 1))
    arrays[name][i, j] = bad
    with pytest.raises(InvalidStateError, match=rf"`{name}` must be finite, .* at index \({i}, {j}\)\."):
        State(**arrays)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"positions": [1.0, 2.0]}, r"`positions` must be an \(n, dim\) array, but found shape \(2,\)"),
        ({"positions": np.zeros((2, 0))}, r"`positions` must be an \(n, dim\) array"),
        ({"positions": [["a", "b"]]}, r"`positions` must be an \(n, dim\) array of reals"),
        (
            {"positions": np.zeros((2, 2)), "velocities": np.zeros((2, 3))},
            r"`velocities` must have shape \(2, 2\) like `positions`, but found \(2, 3\)",
        ),
        ({"positions": np.zeros((2, 2)), "goals": np.zeros((3, 2))}, r"`goals` must have shape \(2, 2\)"),
        ({"positions": np.zeros((2, 2)), "ids": [1, 1]}, r"`ids` must be distinct, but found \[1, 1\]"),
        ({"positions": np.zeros((2, 2)), "ids": [0.0, 1.0]}, r"`ids` must be an \(2,\) array of integers"),
        ({"positions": np.zeros((2, 2)), "ids": [0, 1, 2]}, r"`ids` must be an \(2,\) array of integers"),
        (
            {"positions": np.zeros((1, 2)), "ids": np.array([2**63], dtype=np.uint64)},
            r"`ids` must fit in int64, but found 9223372036854775808",
        ),
        ({"positions": np.zeros((1, 2)), "time": float("nan")}, r"`time` must be finite, but found nan"),
    ],
)
def test_degenerate_raises(kwargs, match):
    with pytest.raises(InvalidStateError, match=match) as info:
        State(**kwargs)
    assert isinstance(info.value, FlockingError) and isinstance(info.value, ValueError)


@given(hnp.arrays(np.float64, st.integers(0, 6), elements=st.one_of(reals, st.just(np.nan))))
def test_all_arrived_iff_every_arrival_time_is_finite(arrival_times):
    n = len(arrival_times)
    traj = Trajectory(
        times=np.zeros(1),
        ids=np.arange(n),
        positions=np.zeros((1, n, 2)),
        velocities=np.zeros((1, n, 2)),
        arrival_times=arrival_times,
        final=State(np.zeros((0, 2))),
    )
    assert traj.all_arrived == (not np.isnan(arrival_times).any())
