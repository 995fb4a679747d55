"""Neighbour selection, the first stage of a simulation step: which agents are within range of each other.

:func:`select_neighbours` uses a cell list with sorted agents (or, where a cell grid would be too large, a
k-d tree, :class:`scipy.spatial.cKDTree`) so that its cost grows with the number of agents and pairs, never
with its square; :func:`dense_neighbours` is the O(n^2) brute force, kept for checking and benchmarking.
"""

from __future__ import annotations

import itertools
import math
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from . import _checks
from ._checks import bounded, positive, real, too_large
from .errors import InvalidParameterError, InvalidStateError

__all__ = [
    "NeighbourList",
    "NeighbourSearch",
    "dense_neighbours",
    "select_neighbours",
]

IntArray = NDArray[np.intp]

#: Below this many agents the selection runs in one thread: splitting costs more than it saves.
_SPLIT_MIN = 20_000

#: Cell list: cells are ``radius / _X_CELLS`` long along the first axis and ``radius`` wide across it,
#: enlarged by a relative ``_GROW`` so that rounding in the cell coordinates can never hide a pair.
_X_CELLS = 4
_GROW = 1.0 + 1e-6

#: The cell list reads where each cell starts from a table while it has at most this many cells per agent
#: (plus a constant); sparser populations find the same runs by binary search in the sorted cell numbers,
#: so memory stays O(n) whatever the spread. More than 3 dimensions use the k-d tree.
_CELLS_PER_AGENT = 16

#: Agents per block of the cell-list search: its per-candidate temporaries then stay in the cache.
_GRID_BLOCK = 8_192

#: Below this many agents the k-d tree is faster than the cell list (whose cost is then its set-up).
_GRID_MIN = 1_000


def _check_max_pairs(max_pairs: float | None) -> float:
    if max_pairs is None:
        return math.inf
    try:
        bound = real("max_pairs", max_pairs, allow_inf=True)
    except InvalidParameterError:
        bound = math.nan
    if not bound >= 0:
        raise InvalidParameterError(
            f"`max_pairs` must be None or a non-negative number, but found {max_pairs!r}."
        )
    return bound


def _check_positions(positions: NDArray[np.float64]) -> NDArray[np.float64]:
    if not isinstance(positions, np.ndarray) or positions.dtype != np.float64:
        positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 2:
        raise InvalidStateError(f"`positions` must be an (n, dim) array, but found shape {positions.shape}.")
    if not bounded(positions):
        raise too_large("positions", positions)
    return positions


def _crowded(
    positions: NDArray[np.float64], radius: float, count: int, max_pairs: float
) -> InvalidStateError:
    """The error for more than `max_pairs` candidate pairs, naming the densest cube of side `radius`."""
    low = positions.min(axis=0)
    if math.isinf(radius):  # a single cube holds everyone
        corner, most = tuple(float(x) for x in low), len(positions)
    else:
        cells, counts = np.unique(np.floor((positions - low) / radius), axis=0, return_counts=True)
        densest = int(np.argmax(counts))
        corner, most = tuple(float(x) for x in low + cells[densest] * radius), int(counts[densest])
    return InvalidStateError(
        f"`positions` are too crowded to select neighbours within {radius:g}: at least {count} "
        f"candidate pairs "
        f"exceed `max_pairs` = {max_pairs:g} for {len(positions)} agents; the densest cube of side "
        f"{radius:g}, at {corner}, holds {most} agents. Raise `max_pairs` (in a "
        f"simulation, `Params.max_crowding`) to allow it."
    )


def _sure_pairs(positions: NDArray[np.float64], radius: float) -> int:
    """A lower bound on the pairs within `radius`, in O(n log n): the pairs sharing a cube of side
    ``radius / sqrt(dim)`` (shrunk a little for rounding), which are all within `radius`; 0 where the cube
    numbers would not be exact integers."""
    side = radius / math.sqrt(positions.shape[1]) / (1.0 + 1e-9)
    cells = (positions - positions.min(axis=0)) / side
    if not float(cells.max()) < 2.0**52:
        return 0
    counts = np.unique(np.floor(cells), axis=0, return_counts=True)[1]
    return int((counts * (counts - 1) // 2).sum())


def _tree_pairs(positions: NDArray[np.float64], radius: float) -> NDArray[np.intp]:
    tree = cKDTree(positions, balanced_tree=False, compact_nodes=False)
    return tree.query_pairs(radius, output_type="ndarray")


def _cell_keys(columns: list[NDArray[np.float64]], radius: float) -> tuple[IntArray, list[int], int] | None:
    """Each agent's cell number in the cell list, the strides of the cross axes and the number of cells;
    ``None`` in more than three dimensions or when the cell numbers could overflow.

    Cell coordinates are offset from the border so that every cell of the search stencil of an occupied
    cell exists: the stencil never wraps around to another row of cells."""
    dim = len(columns)
    width = (radius / _X_CELLS * _GROW, radius * _GROW)
    lows = [float(c.min()) for c in columns]
    spans = [float(c.max()) - low for c, low in zip(columns, lows, strict=True)]
    if not 1 <= dim <= 3 or not all(math.isfinite(x) for x in spans):
        return None
    reach = [span / width[k > 0] for k, span in enumerate(spans)]
    if math.prod(x + 10.0 for x in reach) >= 2.0**62:
        return None
    extents = [math.floor(x) + 1 + 2 * (_X_CELLS if k == 0 else 1) for k, x in enumerate(reach)]
    key = ((columns[0] - lows[0]) / width[0]).astype(np.intp)
    key += _X_CELLS
    strides, stride = [], extents[0]
    for k in range(1, dim):
        cell = ((columns[k] - lows[k]) / width[1]).astype(np.intp)
        cell += 1
        cell *= stride
        key += cell
        strides.append(stride)
        stride *= extents[k]
    return key, strides, stride


def _cell_order(positions: NDArray[np.float64], radius: float) -> IntArray | None:
    """The row order that sorts agents into the cell order of the cell list (so that a later selection
    within `radius` needs no sort and returns pairs sorted by ``i``), or ``None`` where the tree is used."""
    if len(positions) < 2:
        return None
    cells = _cell_keys([np.ascontiguousarray(positions[:, k]) for k in range(positions.shape[1])], radius)
    return None if cells is None else np.argsort(cells[0], kind="stable")


def _stencil(strides: list[int]) -> IntArray:
    """The half stencil of the cell list: the shifts of the 3^(dim - 1) rows of cells around a cell (along
    the first axis) that come at or after it in cell order, its own row first.

    Partners are at most `radius` apart on every axis, so at most one cell apart across the first axis
    and at most ``_X_CELLS`` cells apart along it: the partners of an agent in cell ``c`` lie in the runs
    of cells ``c + shift - _X_CELLS ... c + shift + _X_CELLS``. Taking only the rows at or after the own
    row (and, in it, the agents after this one) finds each unordered pair once."""
    shifts = [
        sum(d * s for d, s in zip(delta, strides, strict=True))
        for delta in itertools.product((-1, 0, 1), repeat=len(strides))
    ]
    return np.array(sorted(s for s in shifts if s >= 0), dtype=np.intp)


def _grid_pairs(
    positions: NDArray[np.float64], radius: float, *, workers: int = 1, max_pairs: float = math.inf
) -> tuple[IntArray, IntArray] | None:
    """The pairs within `radius` by a cell list with sorted agents, or ``None`` in more than three
    dimensions (or if the cell numbers could overflow).

    Agents are sorted by cell, the first axis varying fastest, so that for each agent and each of the
    3^(dim - 1) rows of cells around it (half of them, by symmetry) the candidates are one contiguous run
    of sorted agents, read from a table of where each cell starts. The candidates are then filtered by
    their exact squared distance, ``<= radius^2``: the same test as the k-d tree and the brute force.
    With the agents already in cell order (as :func:`flocking.simulate` keeps them) no sort is needed and
    the pairs come out sorted by ``i``.

    Each block counts its candidates (from the cell counts) before it builds any; once the candidates
    of all blocks so far exceed `max_pairs` the search stops with :class:`InvalidStateError`.
    """
    n = len(positions)
    if n < 2:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy()
    columns = [np.ascontiguousarray(positions[:, k]) for k in range(positions.shape[1])]
    cells = _cell_keys(columns, radius)
    if cells is None:
        return None
    key, strides, ncells = cells
    order: IntArray | None = None
    if not bool((key[1:] >= key[:-1]).all()):
        order = np.argsort(key, kind="stable")
        key = np.take(key, order)
        columns = [np.take(c, order) for c in columns]
    stencil = _stencil(strides)
    first, last = stencil - _X_CELLS, stencil + (_X_CELLS + 1)
    limit = radius * radius
    if ncells <= _CELLS_PER_AGENT * n + 4_096:
        start = np.zeros(ncells + 1, dtype=np.intp)
        np.cumsum(np.bincount(key, minlength=ncells), out=start[1:])

        def starts(cells: IntArray) -> IntArray:  # (agents, stencil) -> first sorted agent in each cell
            return np.take(start, cells)
    else:

        def starts(cells: IntArray) -> IntArray:
            found = np.empty_like(cells)
            for k in range(cells.shape[1]):  # column by column: sorted queries search faster
                found[:, k] = np.searchsorted(key, cells[:, k])
            return found

    seen, lock = [0], threading.Lock()  # candidates counted so far, over the blocks of both threads

    def block(lo: int, hi: int) -> tuple[IntArray, IntArray]:
        own = key[lo:hi, None]
        begin = starts(own + first)  # (agents, stencil): where each run of candidates begins
        begin[:, 0] = np.arange(lo + 1, hi + 1)  # own row: only the agents after this one
        length = starts(own + last)
        length -= begin
        per_agent = length[:, 0].copy()
        for k in range(1, length.shape[1]):
            per_agent += length[:, k]
        if max_pairs != math.inf:
            with lock:
                seen[0] += int(per_agent.sum())
                total = seen[0]
            if total > max_pairs:
                raise _crowded(positions, radius, total, max_pairs)
        begin, length = begin.ravel(), length.ravel()
        # candidate k of run r is agent begin[r] + k: one repeat and one arange for all runs
        j = np.repeat(begin - (np.cumsum(length) - length), length)
        j += np.arange(len(j))
        sq = np.zeros(len(j))
        for column in columns:
            diff = np.take(column, j)
            diff -= np.repeat(column[lo:hi], per_agent)
            diff *= diff
            sq += diff
        keep = np.flatnonzero(sq <= limit)
        return np.repeat(np.arange(lo, hi), per_agent)[keep], np.take(j, keep)

    bounds = [(lo, min(lo + _GRID_BLOCK, n)) for lo in range(0, n, _GRID_BLOCK)]
    if workers == 2 and len(bounds) > 1:
        with ThreadPoolExecutor(max_workers=2) as pool:
            found = list(pool.map(lambda b: block(*b), bounds))
    else:
        found = [block(lo, hi) for lo, hi in bounds]
    i = np.concatenate([f[0] for f in found]) if found else np.empty(0, dtype=np.intp)
    j = np.concatenate([f[1] for f in found]) if found else np.empty(0, dtype=np.intp)
    if order is None:
        return i, j  # sorted agents: i < j already
    i, j = np.take(order, i), np.take(order, j)
    return np.minimum(i, j), np.maximum(i, j)


def select_neighbours(
    positions: NDArray[np.float64], radius: float, /, *, workers: int = 1, max_pairs: float | None = None
) -> tuple[IntArray, IntArray]:
    """Every unordered pair of agents at Euclidean distance ``<= radius``, found with a cell list.

    The agents are sorted into cells (``radius / 4`` along the first axis, ``radius`` across it) and each
    agent's candidates, read as contiguous runs of sorted agents, are filtered by their exact distance.
    Where the cells start is read from a table, or for a sparse population (more than 16 cells per agent)
    found by binary search. Below 1,000 agents or in more than three dimensions a k-d tree
    (:class:`scipy.spatial.cKDTree`) is used instead. Both find exactly the pairs of
    :func:`dense_neighbours`.

    With ``workers=2`` the work is shared by two threads (numpy and scipy release the GIL): the cell list
    shares its blocks of agents; the k-d tree splits the agents at the median of the first coordinate
    into two halves, each including the agents within `radius` of the cut, and a pair is kept by exactly
    one half.

    With `max_pairs` the search refuses a pathological density instead of growing with the square of
    the agents in one spot: it counts its candidate pairs before building them (the cell list from its
    cell counts, block by block; the k-d tree from the agents sharing small cubes, then with
    :meth:`scipy.spatial.cKDTree.count_neighbors`, or below 1,000 agents after the search) and raises
    once they exceed `max_pairs`. Candidates are the pairs of agents in nearby cells for the cell list
    (for evenly spread agents about 1.1 (2-D) or 2.4 (3-D) times the pairs within `radius`), the pairs
    within `radius` for the tree.

    Parameters
    ----------
    positions : (n, dim) ndarray
        Agent positions, finite and at most :data:`flocking.state.MAX_MAGNITUDE` in magnitude.
    radius : float
        Selection radius, > 0 (infinite selects every pair).
    workers : int, keyword-only
        1 or 2 threads.
    max_pairs : float or None, keyword-only
        Most candidate pairs to examine, >= 0; ``None`` (the default) means no bound.
        :func:`flocking.select_stage` passes :meth:`flocking.Params.max_pairs`.

    Returns
    -------
    i, j : (m,) int ndarray
        The pairs, with ``i < j``, in no particular order (sorted by ``i`` when the rows are already in
        the cell order that :func:`flocking.simulate` keeps).

    Raises
    ------
    InvalidParameterError
        If `radius` is not positive, `workers` is not 1 or 2 or `max_pairs` is not a non-negative number.
    InvalidStateError
        If `positions` is not an (n, dim) array of coordinates within ``MAX_MAGNITUDE``, or there are more
        than `max_pairs` candidate pairs (the message gives their number and the densest spot).

    Time complexity: O(n log n + m) for n agents and m pairs (O(n + m) when already in cell order, at
    a fixed density); memory O(n + m).

    Examples
    --------
    >>> i, j = select_neighbours(np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]]), 2.0)
    >>> i.tolist(), j.tolist()
    ([0], [1])
    """
    radius = positive("radius", radius, allow_inf=True)
    _checks.workers(workers)
    bound = _check_max_pairs(max_pairs)
    positions = _check_positions(positions)
    n = len(positions)
    if n < 2:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty.copy()
    if n * (n - 1) // 2 <= bound:
        bound = math.inf  # cannot be exceeded: nothing to count
    if not np.isfinite(radius):
        if bound != math.inf:
            raise _crowded(positions, radius, n * (n - 1) // 2, bound)
        return dense_neighbours(positions, radius)
    found = _grid_pairs(positions, radius, workers=workers, max_pairs=bound) if n >= _GRID_MIN else None
    if found is not None:
        return found
    if bound != math.inf and n >= _GRID_MIN:
        close = _sure_pairs(positions, radius)
        if close > bound:
            raise _crowded(positions, radius, close, bound)
        tree = cKDTree(positions, balanced_tree=False, compact_nodes=False)
        count = (int(tree.count_neighbors(tree, radius)) - n) // 2  # ordered pairs, each agent with itself
        if count > bound:
            raise _crowded(positions, radius, count, bound)
    found = _tree_neighbours(positions, radius, workers=workers)
    if len(found[0]) > bound:
        raise _crowded(positions, radius, len(found[0]), bound)
    return found


def _tree_neighbours(
    positions: NDArray[np.float64], radius: float, *, workers: int = 1
) -> tuple[IntArray, IntArray]:
    """The pairs within `radius` by a k-d tree, split at the median of the first coordinate into two halves
    searched in parallel threads if ``workers=2``."""
    n = len(positions)
    if workers == 1 or n < _SPLIT_MIN:
        pairs = _tree_pairs(positions, radius)
        # contiguous columns: every later gather and scatter indexes with them
        return np.ascontiguousarray(pairs[:, 0], dtype=np.intp), np.ascontiguousarray(
            pairs[:, 1], dtype=np.intp
        )
    x = positions[:, 0]
    cut = float(np.median(x))
    left = np.flatnonzero(x < cut + radius)
    right = np.flatnonzero(x >= cut - radius)
    with ThreadPoolExecutor(max_workers=2) as pool:
        found = list(pool.map(lambda rows: _tree_pairs(positions[rows], radius), (left, right)))
    # The left half keeps pairs with an end left of the cut; the right half those with both ends right of it.
    lp = left[found[0]]
    lp = lp[(x[lp[:, 0]] < cut) | (x[lp[:, 1]] < cut)]
    rp = right[found[1]]
    rp = rp[(x[rp[:, 0]] >= cut) & (x[rp[:, 1]] >= cut)]
    # ``left`` and ``right`` are ascending, so the mapped pairs keep ``i < j``.
    return np.concatenate([lp[:, 0], rp[:, 0]]), np.concatenate([lp[:, 1], rp[:, 1]])


def dense_neighbours(positions: NDArray[np.float64], radius: float, /) -> tuple[IntArray, IntArray]:
    """The same pairs as :func:`select_neighbours`, by comparing every pair: O(n^2) time and memory.

    Parameters
    ----------
    positions : (n, dim) ndarray
        Agent positions.
    radius : float
        Selection radius, > 0.

    Returns
    -------
    i, j : (m,) int ndarray
        The pairs at distance ``<= radius``, with ``i < j``, in lexicographic order.

    Raises
    ------
    InvalidParameterError
        If `radius` is not positive.

    Examples
    --------
    >>> i, j = dense_neighbours(np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]]), 4.5)
    >>> i.tolist(), j.tolist()
    ([0, 1], [1, 2])
    """
    radius = positive("radius", radius, allow_inf=True)
    diff = positions[:, None, :] - positions[None, :, :]
    close = np.einsum("ijk,ijk->ij", diff, diff) <= radius * radius
    i, j = np.nonzero(np.triu(close, k=1))
    return i.astype(np.intp), j.astype(np.intp)


@dataclass(frozen=True)
class NeighbourList:
    """The pairs of agents within range that a :class:`NeighbourSearch` found, and that search.

    Attributes
    ----------
    i, j : (m,) int ndarray
        The pairs, ``i < j`` (as :func:`select_neighbours`).
    search : NeighbourSearch
        The search that found them; :meth:`update` repeats it.
    """

    i: IntArray
    j: IntArray
    search: NeighbourSearch

    def __len__(self) -> int:
        return len(self.i)

    def update(self, positions: NDArray[np.float64], /) -> NeighbourList:
        """The pairs of the same search at new `positions` (numpy arrays grow as needed, so unlike jax-md
        there is no capacity to overflow: this is a new search).

        Parameters
        ----------
        positions : (n, dim) ndarray
            Agent positions (any number of agents).

        Returns
        -------
        NeighbourList
        """
        return self.search.allocate(positions)


@dataclass(frozen=True)
class NeighbourSearch:
    """The neighbour search of the simulator, in the manner of jax-md's neighbour list: settings checked
    once, then :meth:`allocate` (and :meth:`NeighbourList.update`) per set of positions, and the
    :meth:`spatial_order` of rows that makes the search (and the rest of a step) hit the cache.

    Parameters
    ----------
    radius : float
        Selection radius, > 0 (infinite selects every pair).
    workers : int, keyword-only
        1 or 2 threads.
    max_pairs : float or None, keyword-only
        Most candidate pairs to examine, >= 0; ``None`` means no bound (see :func:`select_neighbours`).

    Raises
    ------
    InvalidParameterError
        If `radius` is not positive, `workers` is not 1 or 2 or `max_pairs` is not a non-negative number.

    Examples
    --------
    >>> search = NeighbourSearch(2.0)
    >>> found = search.allocate(np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]]))
    >>> found.i.tolist(), found.j.tolist()
    ([0], [1])
    >>> moved = found.update(np.array([[0.0, 0.0], [3.0, 0.0], [4.0, 0.0]]))
    >>> moved.i.tolist(), moved.j.tolist()
    ([1], [2])
    """

    radius: float
    workers: int = field(default=1, kw_only=True)
    max_pairs: float | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("radius", self.radius, allow_inf=True))
        _checks.workers(self.workers)
        if self.max_pairs is not None:
            object.__setattr__(self, "max_pairs", _check_max_pairs(self.max_pairs))

    def allocate(self, positions: NDArray[np.float64], /) -> NeighbourList:
        """Every unordered pair of agents at Euclidean distance ``<= radius``, by :func:`select_neighbours`.

        Parameters
        ----------
        positions : (n, dim) ndarray
            Agent positions, finite and at most :data:`flocking.state.MAX_MAGNITUDE` in magnitude.

        Returns
        -------
        NeighbourList

        Raises
        ------
        InvalidStateError
            As :func:`select_neighbours`.

        Time complexity: O(n log n + m) for n agents and m pairs.
        """
        i, j = select_neighbours(positions, self.radius, workers=self.workers, max_pairs=self.max_pairs)
        return NeighbourList(i, j, self)

    def spatial_order(self, positions: NDArray[np.float64], /) -> IntArray:
        """The row order that sorts agents by grid cell, so that neighbours are near each other in memory:
        the search, the gathers and the scatters of a step then hit the cache.

        It is the cell order of the cell list (in which a later search needs no sort of its own and
        returns pairs sorted by ``i``), or where the k-d tree is used, the order of cells of side `radius`.

        Parameters
        ----------
        positions : (n, dim) ndarray
            Agent positions.

        Returns
        -------
        (n,) int ndarray
            A permutation of the rows.

        Time complexity: O(n log n).
        """
        positions = _check_positions(positions)
        order = _cell_order(positions, self.radius)
        if order is not None:
            return order
        if len(positions) < 2:
            return np.arange(len(positions), dtype=np.intp)
        cells = np.floor((positions - positions.min(axis=0)) / self.radius)
        if math.prod(float(x) + 1.0 for x in cells.max(axis=0)) >= 2.0**62:  # one int64 key would overflow
            return np.lexsort(cells.T[::-1])
        cells = cells.astype(np.int64)
        key = np.zeros(len(positions), dtype=np.int64)
        for k in range(positions.shape[1]):
            key = key * (int(cells[:, k].max()) + 1) + cells[:, k]
        return np.argsort(key, kind="stable")
