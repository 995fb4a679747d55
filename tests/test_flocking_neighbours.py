"""Neighbour selection with the cell list and the k-d tree against the brute-force pairs."""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import flocking
from flocking import InvalidParameterError, InvalidStateError
from flocking import neighbours as neighbours_module


def point_sets(max_n: int = 40, dims: tuple[int, ...] = (2, 3)) -> st.SearchStrategy[np.ndarray]:
    """Points on a coarse grid, so duplicates and pairs at exactly the radius are common."""
    return st.tuples(st.integers(0, max_n), st.sampled_from(dims)).flatmap(
        lambda shape: arrays(np.float64, shape, elements=st.integers(-6, 6).map(float))
    )


def scaled_point_sets() -> st.SearchStrategy[tuple[np.ndarray, float]]:
    """Either coarse-grid points scaled by a power of two (exact), with a radius that is often exactly a
    distance between two of them or a multiple of the cell length, or points anywhere in a box of side
    about ten radii (drawn by hypothesis, or uniformly, many); in cell order or not."""
    grid = st.tuples(
        point_sets(60, dims=(1, 2, 3)),
        st.sampled_from([0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 13.0]),
        st.sampled_from([2.0**-3, 1.0, 2.0**20]),
    ).map(lambda t: (t[0] * t[2], t[1] * t[2]))
    anywhere = st.tuples(st.integers(0, 80), st.sampled_from([1, 2, 3])).flatmap(
        lambda shape: st.tuples(
            arrays(np.float64, shape, elements=st.floats(-30.0, 30.0)), st.floats(0.5, 12.0)
        )
    )
    uniform = st.tuples(
        st.integers(0, 2**32 - 1), st.integers(2, 1_500), st.sampled_from([1, 2, 3]), st.floats(0.5, 12.0)
    ).map(lambda t: (np.random.default_rng(t[0]).uniform(-40.0, 40.0, (t[1], t[2])), t[3]))
    return st.tuples(st.one_of(grid, anywhere, uniform), st.booleans()).map(
        lambda t: (_in_cell_order(*t[0]) if t[1] else t[0][0], t[0][1])
    )


def as_set(pairs: tuple[np.ndarray, np.ndarray]) -> set[tuple[int, int]]:
    i, j = pairs
    assert (i < j).all()
    found = set(zip(i.tolist(), j.tolist(), strict=True))
    assert len(found) == len(i), "a pair was reported twice"
    return found


@contextlib.contextmanager
def cells_per_agent(limit: int) -> Iterator[None]:
    """Set the table size up to which the cell list reads cell starts from a table (beyond: binary search)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(neighbours_module, "_CELLS_PER_AGENT", limit)
        yield


def _in_cell_order(points: np.ndarray, radius: float) -> np.ndarray:
    return points[flocking.NeighbourSearch(radius).spatial_order(points)]


def grid_pairs(
    points: np.ndarray, radius: float, workers: int = 1, *, table: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    with cells_per_agent(10**9 if table else -(10**9)):
        found = neighbours_module._grid_pairs(points, radius, workers=workers)
    assert found is not None
    return found


@given(point_sets(), st.sampled_from([0.5, 1.0, 2.0, 3.5]))
def test_selection_equals_brute_force(points: np.ndarray, radius: float) -> None:
    assert as_set(flocking.select_neighbours(points, radius)) == as_set(
        flocking.dense_neighbours(points, radius)
    )


@given(scaled_point_sets(), st.booleans())
def test_cell_list_equals_brute_force(points_radius: tuple[np.ndarray, float], table: bool) -> None:
    points, radius = points_radius
    expected = as_set(flocking.dense_neighbours(points, radius))
    assert as_set(grid_pairs(points, radius, table=table)) == expected


@given(scaled_point_sets())
def test_cell_list_in_cell_order_gives_pairs_sorted_by_i(points_radius: tuple[np.ndarray, float]) -> None:
    points, radius = points_radius
    i, _ = grid_pairs(_in_cell_order(points, radius), radius)
    assert (np.diff(i) >= 0).all()


@given(scaled_point_sets())
def test_two_worker_cell_list_equals_one_worker(points_radius: tuple[np.ndarray, float]) -> None:
    points, radius = points_radius
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(neighbours_module, "_GRID_BLOCK", 5)  # many blocks, shared by two threads
        split = grid_pairs(points, radius, workers=2)
    assert as_set(split) == as_set(flocking.dense_neighbours(points, radius))


def test_large_populations_use_the_cell_list() -> None:
    points = np.random.default_rng(1).uniform(0.0, 100.0, (neighbours_module._GRID_MIN, 2))
    i, j = flocking.select_neighbours(points[np.argsort(points[:, 1])], 3.0)
    assert as_set((i, j)) == as_set(flocking.dense_neighbours(points[np.argsort(points[:, 1])], 3.0))
    assert len(i) and (np.diff(flocking.select_neighbours(_in_cell_order(points, 3.0), 3.0)[0]) >= 0).all()


def test_sparse_populations_use_binary_search_and_high_dimensional_ones_the_tree() -> None:
    sparse = np.array([[0.0, 0.0], [1.0, 0.0], [1e9, 1e9], [1e9 + 1.5, 1e9]])
    assert as_set(grid_pairs(sparse, 2.0, table=False)) == {(0, 1), (2, 3)}
    assert neighbours_module._cell_keys([sparse[:, 0].copy(), sparse[:, 1].copy()], 1e-300) is None
    four = np.random.default_rng(0).integers(-3, 3, (60, 4)).astype(float)
    assert neighbours_module._grid_pairs(four, 2.0) is None
    assert as_set(flocking.select_neighbours(four, 2.0)) == as_set(flocking.dense_neighbours(four, 2.0))


@given(point_sets(), st.sampled_from([0.5, 1.0, 2.0, 3.5]))
def test_tree_equals_brute_force(points: np.ndarray, radius: float) -> None:
    pairs = neighbours_module._tree_pairs(points, radius) if len(points) > 1 else np.empty((0, 2), int)
    assert as_set((pairs[:, 0], pairs[:, 1])) == as_set(flocking.dense_neighbours(points, radius))


@given(point_sets(), st.sampled_from([1.0, 2.0]))
def test_two_worker_tree_equals_one_worker(points: np.ndarray, radius: float) -> None:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(neighbours_module, "_SPLIT_MIN", 0)
        split = neighbours_module._tree_neighbours(points, radius, workers=2) if len(points) > 1 else None
    if split is not None:
        assert as_set(split) == as_set(flocking.dense_neighbours(points, radius))


def test_infinite_radius_selects_every_pair() -> None:
    assert len(flocking.select_neighbours(np.zeros((5, 2)), np.inf)[0]) == 10


@pytest.mark.parametrize("n", [0, 1])
def test_fewer_than_two_agents_have_no_pairs(n: int) -> None:
    i, j = flocking.select_neighbours(np.zeros((n, 3)), 1.0)
    assert i.shape == j.shape == (0,)


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan")])
def test_non_positive_radius_raises(radius: float) -> None:
    with pytest.raises(InvalidParameterError, match="`radius` must be positive"):
        flocking.select_neighbours(np.zeros((3, 2)), radius)


def test_bad_workers_raises() -> None:
    with pytest.raises(InvalidParameterError, match="`workers` must be 1 or 2, but found 3"):
        flocking.select_neighbours(np.zeros((3, 2)), 1.0, workers=3)


# --- pathological density and magnitudes (issue 11, item 8) ----------------------------------------------


def box_pairs(points: np.ndarray, radius: float) -> int:
    """Pairs closer than the cell list's stencil reaches, ``1.25 radius`` along the first axis and
    ``2 radius`` across (with slack): a brute-force upper bound on the cell list's candidate pairs."""
    diff = np.abs(points[:, None, :] - points[None, :, :])
    reach = np.array([1.25] + [2.0] * (points.shape[1] - 1)) * radius * 1.0001
    close = (diff <= reach).all(axis=-1)
    return int(np.triu(close, k=1).sum())


@settings(max_examples=150, deadline=None)
@given(scaled_point_sets(), st.floats(0.0, 1.0), st.sampled_from(["tree", "grid", "grid2"]))
def test_max_pairs_refuses_exactly_the_crowded_populations(
    points_radius: tuple[np.ndarray, float], fraction: float, path: str
) -> None:
    points, radius = points_radius
    n = len(points)
    max_pairs = math.floor(fraction * (n * (n - 1) // 2 + 1))
    pairs = as_set(flocking.dense_neighbours(points, radius))
    patched = {"_GRID_MIN": 2 if path != "tree" else 10**9, "_GRID_BLOCK": 7}
    original = {name: getattr(neighbours_module, name) for name in patched}
    try:
        for name, value in patched.items():
            setattr(neighbours_module, name, value)
        found = flocking.select_neighbours(
            points, radius, max_pairs=max_pairs, workers=2 if path == "grid2" else 1
        )
    except InvalidStateError as err:
        assert "too crowded" in str(err) and f"for {n} agents" in str(err)
        upper = len(pairs) if path == "tree" or points.shape[1] > 3 else box_pairs(points, radius)
        assert upper > max_pairs  # refused only when there are more than max_pairs candidates
    else:
        assert as_set(found) == pairs
        assert len(pairs) <= max_pairs  # returned only when the pairs are within the bound
    finally:
        for name, value in original.items():
            setattr(neighbours_module, name, value)


@pytest.mark.parametrize(("dim", "workers"), [(2, 1), (2, 2), (3, 1), (5, 1)])
def test_twenty_thousand_agents_at_one_point_are_refused_at_once(dim: int, workers: int) -> None:
    # was 117 s for two steps of a simulation, pairs growing with n^2 and no warning
    points = np.zeros((20_000, dim))
    points[-1] = 50.0  # the densest cube is not the only one
    with pytest.raises(InvalidStateError, match="too crowded") as info:
        flocking.select_neighbours(points, 8.4, max_pairs=10**6, workers=workers)
    message = str(info.value)
    assert "exceed `max_pairs` = 1e+06 for 20000 agents" in message
    assert f"at {(0.0,) * dim}, holds 19999 agents" in message
    count = int(message.split("at least ")[1].split()[0])
    assert 10**6 < count <= 20_000 * 19_999 // 2


def test_max_pairs_at_least_all_pairs_never_refuses() -> None:
    points = np.zeros((1_500, 2))
    assert len(flocking.select_neighbours(points, 1.0, max_pairs=1_500 * 1_499 // 2)[0]) == 1_500 * 1_499 // 2
    with pytest.raises(InvalidStateError, match="too crowded"):
        flocking.select_neighbours(points, np.inf, max_pairs=10)


@pytest.mark.parametrize("max_pairs", [-1, math.nan, "10", True])
def test_bad_max_pairs_raises(max_pairs: object) -> None:
    with pytest.raises(InvalidParameterError, match="`max_pairs` must be None or a non-negative number"):
        flocking.select_neighbours(np.zeros((3, 2)), 1.0, max_pairs=max_pairs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("points", "fragment"),
    [
        (np.array([[1e300, 0.0], [-1e300, 1.0]] * 600), "`positions` must be at most 1e+150 in magnitude"),
        (np.array([[1e300, 0.0], [-1e300, 1.0]]), "`positions` must be at most 1e+150 in magnitude"),
        (np.array([[0.0, np.nan], [1.0, 1.0]]), "`positions` must be finite, but found"),
        (np.zeros(4), "`positions` must be an (n, dim) array, but found shape (4,)"),
    ],
)
def test_positions_the_search_cannot_handle_raise_naming_them(points: np.ndarray, fragment: str) -> None:
    # near 1e300 this was a scipy ValueError ("floating point overflow") from the k-d tree
    with pytest.raises(InvalidStateError, match=re.escape(fragment)):
        flocking.select_neighbours(points, 8.4)


def test_coordinates_at_the_bound_are_searched_exactly() -> None:
    rng = np.random.default_rng(3)
    for n in (50, 1_200):
        points = rng.uniform(-1e150, 1e150, (n, 3))
        points[1] = points[0] + np.array([5e149, 0.0, 0.0])
        for radius in (8.4, 6e149):
            assert as_set(flocking.select_neighbours(points, radius)) == as_set(
                flocking.dense_neighbours(points, radius)
            )


@settings(max_examples=100, deadline=None)
@given(scaled_point_sets(), st.sampled_from([1, 2, 3, 5]))
def test_sure_pairs_is_a_lower_bound_on_the_pairs(points_radius: tuple[np.ndarray, float], dim: int) -> None:
    points, radius = points_radius
    points = np.resize(points, (len(points), dim)) if len(points) else np.zeros((0, dim))
    if len(points) < 2:
        return
    sure = neighbours_module._sure_pairs(points, radius)
    assert sure <= len(as_set(flocking.dense_neighbours(points, radius)))
    coincident = np.repeat(points[:1], len(points), axis=0)
    assert neighbours_module._sure_pairs(coincident, radius) == len(points) * (len(points) - 1) // 2


# --- the allocate/update pair --------------------------------------------------------------------------


@settings(max_examples=40)
@given(scaled_point_sets(), st.sampled_from([1, 2]))
def test_allocate_and_update_find_the_pairs_of_the_brute_force(
    points_radius: tuple[np.ndarray, float], workers: int
) -> None:
    points, radius = points_radius
    search = flocking.NeighbourSearch(radius, workers=workers)
    found = search.allocate(points)
    assert found.search is search and len(found) == len(found.i)
    assert as_set((found.i, found.j)) == as_set(flocking.dense_neighbours(points, radius))
    moved = points[::-1] * 0.5
    again = found.update(moved)
    assert as_set((again.i, again.j)) == as_set(flocking.dense_neighbours(moved, radius))


@settings(max_examples=40)
@given(scaled_point_sets())
def test_spatial_order_is_a_permutation_after_which_pairs_come_sorted_by_i(
    points_radius: tuple[np.ndarray, float],
) -> None:
    points, radius = points_radius
    order = flocking.NeighbourSearch(radius).spatial_order(points)
    assert sorted(order.tolist()) == list(range(len(points)))
    if len(points) >= 1_000:  # the cell list (the k-d tree below 1,000 agents returns pairs in any order)
        i, _ = flocking.select_neighbours(points[order], radius)
        assert (np.diff(i) >= 0).all()


def test_spatial_order_beyond_the_cell_list_sorts_by_grid_cell() -> None:
    rng = np.random.default_rng(4)
    points = rng.uniform(0.0, 100.0, (500, 4))  # 4-D: no cell list
    order = flocking.NeighbourSearch(10.0).spatial_order(points)
    cells = np.floor((points[order] - points.min(axis=0)) / 10.0)
    keys = [tuple(c) for c in cells.tolist()]
    assert keys == sorted(keys)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"radius": 0.0}, "`radius` must be positive"),
        ({"radius": math.nan}, "`radius` must be positive"),
        ({"radius": 1.0, "workers": 3}, "`workers` must be 1 or 2, but found 3."),
        ({"radius": 1.0, "max_pairs": -1}, "`max_pairs` must be None or a non-negative number"),
    ],
)
def test_search_settings_are_checked_once(kwargs: dict[str, float], fragment: str) -> None:
    with pytest.raises(InvalidParameterError, match=re.escape(fragment)):
        flocking.NeighbourSearch(**kwargs)
