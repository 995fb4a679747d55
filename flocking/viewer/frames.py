"""The binary frames streamed to the page, and the live metrics computed on each simulated step.

A frame is one little-endian byte string that the page reads with typed-array views, without parsing:

========  ===========  =====================================================================
offset    type         field
========  ===========  =====================================================================
0         uint32       :data:`MAGIC`
4         uint32       ``n``, the agents in the frame (flying ones only)
8         uint32       sequence number of the frame (grows by one per published frame)
12        uint32       simulation step (live) or frame index (replay)
16        float64      simulated time, s
24        uint32       flags: bit 0 paused, bit 1 finished, bit 2 replay
28        uint32       reserved (0)
32        int32[n]     agent ids
32+4n     int32[n]     flock label: the smallest id in the agent's flock, -1 if in none
32+8n     float32[2n]  positions ``x0, y0, x1, y1, ...``, m
32+16n    float32[2n]  velocities, m/s
32+24n    float32[2n]  accelerations, m/s^2
========  ===========  =====================================================================

so a frame is ``32 + 32 n`` bytes (320 kB for 10,000 agents). Only the first two coordinates are sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .._checks import as_vectors, count, gain
from ..errors import InvalidStateError

__all__ = [
    "FLAG_FINISHED",
    "FLAG_PAUSED",
    "FLAG_REPLAY",
    "HEADER_BYTES",
    "MAGIC",
    "DecodedFrame",
    "LiveMetrics",
    "decode_frame",
    "encode_frame",
    "flock_labels",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: First word of every frame ("PVF1" read as a little-endian uint32).
MAGIC = int.from_bytes(b"PVF1", "little")
HEADER_BYTES = 32
FLAG_PAUSED, FLAG_FINISHED, FLAG_REPLAY = 1, 2, 4


def _planar(name: str, value: ArrayLike, n: int) -> NDArray[np.float32]:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] != n or array.shape[1] < 2:
        raise InvalidStateError(f"`{name}` must be an ({n}, dim >= 2) array, but found shape {array.shape}.")
    return np.ascontiguousarray(array[:, :2], dtype="<f4")


def encode_frame(
    ids: ArrayLike,
    positions: ArrayLike,
    velocities: ArrayLike,
    accelerations: ArrayLike | None = None,
    labels: ArrayLike | None = None,
    /,
    *,
    seq: int = 0,
    step: int = 0,
    time: float = 0.0,
    flags: int = 0,
) -> bytes:
    """One frame as bytes (layout in the module docstring).

    Parameters
    ----------
    ids : (n,) array_like of int
        Agent ids, within int32.
    positions, velocities : (n, dim) array_like
        ``dim >= 2``; only x and y are sent.
    accelerations : (n, dim) array_like or None
        ``None``: zeros.
    labels : (n,) array_like of int or None
        Flock labels; ``None``: all -1.
    seq, step, flags : int, keyword-only
    time : float, keyword-only

    Returns
    -------
    bytes

    Raises
    ------
    InvalidStateError
        If the arrays disagree in length, or an id does not fit in int32.

    Examples
    --------
    >>> raw = encode_frame([7], [[1.0, 2.0]], [[3.0, 4.0]], time=0.5)
    >>> len(raw), decode_frame(raw).positions.tolist(), decode_frame(raw).time
    (64, [[1.0, 2.0]], 0.5)
    """
    id_array = np.asarray(ids)
    if id_array.ndim != 1 or (id_array.size and not np.issubdtype(id_array.dtype, np.integer)):
        raise InvalidStateError(f"`ids` must be a 1-d array of integers, but found {id_array!r}.")
    n = len(id_array)
    if n and (id_array.min() < -(2**31) or id_array.max() >= 2**31):
        raise InvalidStateError(f"`ids` must fit in int32, but found {int(np.abs(id_array).max())}.")
    q = _planar("positions", positions, n)
    p = _planar("velocities", velocities, n)
    a = np.zeros((n, 2), dtype="<f4") if accelerations is None else _planar("accelerations", accelerations, n)
    lab = np.full(n, -1, dtype="<i4") if labels is None else np.asarray(labels).astype("<i4")
    if lab.shape != (n,):
        raise InvalidStateError(f"`labels` must be an ({n},) array, but found shape {lab.shape}.")
    header = np.zeros(1, dtype=[("magic", "<u4"), ("n", "<u4"), ("seq", "<u4"), ("step", "<u4"),
                                ("time", "<f8"), ("flags", "<u4"), ("reserved", "<u4")])  # fmt: skip
    header[0] = (MAGIC, n, seq % 2**32, step % 2**32, float(time), flags, 0)
    return b"".join(
        [
            header.tobytes(),
            id_array.astype("<i4").tobytes(),
            lab.tobytes(),
            q.tobytes(),
            p.tobytes(),
            a.tobytes(),
        ]
    )


@dataclass(frozen=True)
class DecodedFrame:
    """A frame read back by :func:`decode_frame` (the page's reading, for tests)."""

    seq: int
    step: int
    time: float
    flags: int
    ids: NDArray[np.int32]
    labels: NDArray[np.int32]
    positions: NDArray[np.float32]
    velocities: NDArray[np.float32]
    accelerations: NDArray[np.float32]


def decode_frame(raw: bytes, /) -> DecodedFrame:
    """The inverse of :func:`encode_frame`.

    Raises
    ------
    InvalidStateError
        If `raw` is not a frame (wrong magic number or length).
    """
    if len(raw) < HEADER_BYTES or int.from_bytes(raw[:4], "little") != MAGIC:
        raise InvalidStateError(f"`raw` must start with the frame magic number, but found {raw[:4]!r}.")
    n, seq, step = (int.from_bytes(raw[k : k + 4], "little") for k in (4, 8, 12))
    if len(raw) != HEADER_BYTES + 32 * n:
        raise InvalidStateError(
            f"`raw` must be {HEADER_BYTES + 32 * n} bytes for {n} agents, but found {len(raw)}."
        )
    time = float(np.frombuffer(raw, dtype="<f8", count=1, offset=16)[0])
    flags = int.from_bytes(raw[24:28], "little")
    o = HEADER_BYTES
    ids = np.frombuffer(raw, dtype="<i4", count=n, offset=o)
    labels = np.frombuffer(raw, dtype="<i4", count=n, offset=o + 4 * n)
    q, p, a = (
        np.frombuffer(raw, dtype="<f4", count=2 * n, offset=o + k * n).reshape(n, 2) for k in (8, 16, 24)
    )
    return DecodedFrame(seq, step, time, flags, ids, labels, q, p, a)


def flock_labels(
    positions: ArrayLike,
    velocities: ArrayLike,
    ids: ArrayLike,
    /,
    *,
    radius: float,
    heading_tolerance: float = 30.0,
    pairs: NDArray[np.intp] | None = None,
) -> IntArray:
    """Flocks of one frame, as :func:`flocking.metrics.flocks` finds them: agents linked when closer than
    `radius` and flying within `heading_tolerance` degrees; each agent's label is the smallest id in its
    flock (components of two or more), -1 for an agent in none.

    Parameters
    ----------
    positions, velocities : (n, dim) array_like
    ids : (n,) array_like of int
    radius : float, keyword-only
        > 0, m.
    heading_tolerance : float, keyword-only
        Degrees.
    pairs : (m, 2) int ndarray or None, keyword-only
        The pairs of rows within `radius` (as :meth:`scipy.spatial.cKDTree.query_pairs` finds them), when
        already known (:attr:`LiveMetrics.pairs`); ``None`` finds them.

    Returns
    -------
    (n,) int ndarray

    Time complexity: O(n log n + m) for m pairs within `radius`.
    """
    radius = gain("radius", radius, positive=True, high=math.inf)
    q = as_vectors("positions", positions)
    p = as_vectors("velocities", velocities, q.shape)
    ids_ = np.asarray(ids, dtype=np.int64)
    n = len(q)
    if n < 2:
        return np.full(n, -1, dtype=np.intp)
    if pairs is None:
        pairs = cKDTree(q).query_pairs(radius, output_type="ndarray")
    elif pairs.ndim != 2 or pairs.shape[1] != 2 or (len(pairs) and (pairs.min() < 0 or pairs.max() >= n)):
        raise InvalidStateError(
            f"`pairs` must be an (m, 2) array of rows below {n}, but found shape {pairs.shape}."
        )
    norm = np.linalg.norm(p, axis=1, keepdims=True)
    unit = np.divide(p, norm, out=np.zeros_like(p), where=norm > 0)
    a, b = pairs[:, 0], pairs[:, 1]
    cos = np.einsum("ij,ij->i", unit[a], unit[b])
    linked = cos >= math.cos(math.radians(heading_tolerance)) - 1e-12
    a, b = a[linked], b[linked]
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    size = np.bincount(comp)
    smallest = np.full(len(size), np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(smallest, comp, ids_)
    return np.where(size[comp] >= 2, smallest[comp], -1).astype(np.intp)


class LiveMetrics:
    """The metrics of a run, updated one simulated step at a time (the page's live panel).

    Parameters
    ----------
    n0 : int
        Agents at the start.
    protected_radius : float
        Pairs closer than this are in a loss of separation, > 0.
    search_radius : float or None
        The pairs within this radius (at least the protected radius; default the protected radius) are
        found once per step and kept in :attr:`pairs`, for example for :func:`flock_labels` with the
        flocking radius.

    Attributes
    ----------
    arrived : int
        Agents that have left the simulation (arrived).
    min_separation : float
        Smallest distance between two agents in the last state (NaN with fewer than two).
    losses_now : int
        Pairs closer than the protected radius in the last state.
    losses : int
        Losses of separation so far: a pair entering the protected radius in a step counts once, until it
        leaves it (the events of :func:`flocking.metrics.losses_of_separation` on every step).
    pairs : (m, 2) int ndarray
        The pairs of rows of the last state within `search_radius`.
    """

    def __init__(self, n0: int, *, protected_radius: float, search_radius: float | None = None) -> None:
        self.n0 = count("n0", n0)
        self.protected_radius = gain("protected_radius", protected_radius, positive=True, high=math.inf)
        search = self.protected_radius if search_radius is None else search_radius
        self.search_radius = max(
            self.protected_radius, gain("search_radius", search, positive=True, high=math.inf)
        )
        self.pairs = np.zeros((0, 2), dtype=np.intp)
        self.arrived = 0
        self.min_separation = math.nan
        self.losses_now = 0
        self.losses = 0
        self._inside: set[tuple[int, int]] = set()

    def update(self, positions: FloatArray, ids: IntArray, /) -> None:
        """Take the state after a step: (n, dim) positions and (n,) ids of the agents still flying.

        Time complexity: O(n log n + m) for m pairs within the search radius.
        """
        n = len(positions)
        self.arrived = self.n0 - n
        if n < 2:
            self.min_separation, self.losses_now, self._inside = math.nan, 0, set()
            self.pairs = np.zeros((0, 2), dtype=np.intp)
            return
        tree = cKDTree(positions)
        pairs = tree.query_pairs(self.search_radius, output_type="ndarray")
        self.pairs = pairs
        d = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
        # the closest pair is within the search radius whenever any pair is; otherwise ask the tree
        self.min_separation = float(d.min()) if len(d) else float(tree.query(positions, k=2)[0][:, 1].min())
        inside_rows = pairs[d < self.protected_radius]
        a, b = ids[inside_rows[:, 0]], ids[inside_rows[:, 1]]
        inside = set(zip(np.minimum(a, b).tolist(), np.maximum(a, b).tolist(), strict=True))
        self.losses += len(inside - self._inside)
        self.losses_now = len(inside)
        self._inside = inside
