"""The safety filter's far pairs: a Verlet list over per-agent reaches (private).

The filter needs every pair farther than the selection radius (whose pairs the sensing stage reports)
that could still bind in the step. Each agent has a *reach* (a distance beyond which none of its pairs
can bind, from a bound on its relative speeds); a pair is a candidate when it lies within the larger of
its two agents' reaches, and a pair test then keeps those that can bind by its own relative speed.

Searching a k-d tree for the candidates at every step dominated the filter's cost in jittery flocks
(reaches of hundreds of metres), so :func:`update` keeps a *Verlet list* in the manner of molecular
dynamics (jax-md's ``partition.neighbor_list``, with separate allocate and update): the pairs within
``max(R_i, R_j) + skin`` of the positions at the last build, ``R`` the reaches then. It stays valid as
long as, with ``e_k = |(q_k - q_k^b) - mean displacement|`` each agent's displacement since the build
relative to the mean one and ``g_k = reach_k - R_k`` the growth of its reach,

    max_k (g_k + e_k) + max_k e_k <= skin.

Then it holds every pair within the larger of the current reaches: if ``|q_i - q_j| <= reach_i`` (the
larger) then ``|q_i^b - q_j^b| <= |q_i - q_j| + e_i + e_j <= R_i + (g_i + e_i) + e_j <= R_i + skin``
(the common translation cancels in a difference). So the list is exact, not a heuristic, whatever the
agents do between builds (it never asks who they are: index ``k`` is whatever is in row ``k``); only
the row count and dimension must stay. A step filters the list's pairs by their current distance:
O(m) for m listed pairs, against O(n log n + m) and a Python list per agent for the tree search.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ._braking import JerkPlan
from ._qp import _norms

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__: list[str] = []  # private: used by flocking._pairrows

#: The list's skin, m, as a fraction of the largest reach at the build, and the margin of speed, m/s,
#: added to each agent's deviation from the mean velocity for its reach at the build (a reach grows
#: with the square of the speed, so a margin of speed gives the fast agents, whose reaches grow fastest,
#: the larger margin of distance). Measured in ``evaluation.safety_benchmark`` (a smaller skin and
#: margin rebuild more often, larger ones list more pairs).
SKIN = 0.1
SPEED_MARGIN = 3.0

_BIN = 1.25  # ratio of the query radii of one batch of the build (few tree queries, few extra pairs)
_ROUND = 1e-9  # relative slack for rounding in the distance and speed bounds


@dataclass(frozen=True)
class FarList:
    """A Verlet list of the pairs within ``max(R_i, R_j) + skin`` of the positions at the build.

    Attributes
    ----------
    positions : (n, dim) ndarray
        The positions at the build.
    reach : (n,) ndarray
        The reaches ``R`` at the build.
    skin : float
        The list's skin, m.
    i, j : (m,) int ndarray
        The listed pairs, each unordered pair once.
    distance : (m,) ndarray
        Their distances at the build.
    builds : int
        Builds so far, this one included (for measurements).
    """

    positions: FloatArray
    reach: FloatArray
    skin: float
    i: IntArray
    j: IntArray
    distance: FloatArray
    builds: int = 1


def allocate(
    positions: FloatArray, reach: FloatArray, /, *, skin: float, low: float, builds: int = 1
) -> FarList:
    """A new :class:`FarList` of `positions` (n, dim) with reaches `reach` (n,) and `skin`.

    Only agents whose ``reach + skin`` exceeds `low` (the selection radius) search: a pair of two
    others lies within `low` while the list is valid. The search runs in batches of agents whose radii
    are within a factor of ``1.25``, one :meth:`scipy.spatial.cKDTree.sparse_distance_matrix` per batch
    (array output, no Python list per agent).

    Time complexity: O(n log n + m) for m listed pairs (and the extra pairs of the batches' radii).
    """
    n = len(positions)
    radius = reach + skin
    search = np.flatnonzero(radius > low)
    empty = np.zeros(0, dtype=np.intp)
    if not len(search):
        return FarList(positions.copy(), reach.copy(), skin, empty, empty, np.zeros(0), builds)
    tree = cKDTree(positions)
    r = radius[search] * (1.0 + _ROUND)
    batch = np.floor(np.log(r / r.min()) / math.log(_BIN)).astype(np.intp)
    found_i, found_j, found_d = [], [], []
    for b in np.unique(batch):
        rows = search[batch == b]
        m = cKDTree(positions[rows]).sparse_distance_matrix(
            tree, float(r[batch == b].max()), output_type="ndarray"
        )
        f, j = rows[m["i"]], m["j"].astype(np.intp)
        rf, rj = radius[f], radius[j]
        # within f's radius, and each pair once: from the agent with the larger radius (then the lower index)
        mine = (m["v"] <= rf * (1.0 + _ROUND)) & ((rj < rf) | ((rj == rf) & (f < j)))
        found_i.append(f[mine])
        found_j.append(j[mine])
        found_d.append(m["v"][mine])
    i, j, d = (np.concatenate(x) for x in (found_i, found_j, found_d))
    assert n == len(reach)
    return FarList(positions.copy(), reach.copy(), skin, i, j, d, builds)


def covers(far: FarList, positions: FloatArray, reach: FloatArray, /) -> bool:
    """Whether `far` still lists every pair within the larger of its agents' `reach` (module docstring).

    Time complexity: O(n).
    """
    if far.positions.shape != positions.shape or not len(positions):
        return False
    e = _moves(far, positions)
    grown = reach - far.reach
    return bool(float(np.max(grown + e)) + float(e.max()) <= far.skin - _slack(far, positions))


def _moves(far: FarList, positions: FloatArray) -> FloatArray:
    """``e_k``: each agent's displacement since the build relative to the mean displacement."""
    moved = positions - far.positions
    return _norms(moved - moved.mean(axis=0))


def _slack(far: FarList, positions: FloatArray) -> float:
    """Rounding in the distances: a relative 1e-9 of the coordinates' extent."""
    return _ROUND * (1.0 + float(np.abs(positions).max()) + far.skin)


def update(
    far: FarList | None, positions: FloatArray, reach: FloatArray, /, *, skin: float, low: float
) -> FarList:
    """`far` if it still :func:`covers` `positions` and `reach`, else a new list (:func:`allocate`) with
    `skin`."""
    if far is not None and covers(far, positions, reach):
        return far
    return allocate(positions, reach, skin=skin, low=low, builds=1 if far is None else far.builds + 1)


def candidates(
    far: FarList, positions: FloatArray, reach: FloatArray, /, *, low: float
) -> tuple[IntArray, IntArray, FloatArray]:
    """The pairs ``(i, j, distance)`` of `far` farther than `low` and within ``max(reach_i, reach_j)``:
    all such pairs of `positions` if `far` :func:`covers` them.

    Only the listed pairs farther than ``low - 2 max_k e_k`` at the build are looked at: the others are
    still within `low` (``|q_i - q_j| >= |q_i^b - q_j^b| - e_i - e_j``).

    Time complexity: O(m) for the m listed pairs.
    """
    if not len(far.i):
        return far.i, far.j, far.distance
    near = low - 2.0 * float(_moves(far, positions).max()) - _slack(far, positions)
    look = far.distance > near
    i, j = far.i[look], far.j[look]
    d = np.sqrt(sum((x[i] - x[j]) ** 2 for x in positions.T))  # a column at a time: faster gathers
    keep = (d > low) & (d <= np.maximum(reach[i], reach[j]))
    return i[keep], j[keep], d[keep]


def jerk_far_pairs(
    far: FarList | None,
    positions: FloatArray,
    velocities: FloatArray,
    accelerations: FloatArray | None,
    /,
    *,
    plan: JerkPlan,
    protected: float,
    low: float,
    radius: float,
    top: float,
    dt: float,
    max_jerk: float,
    velocity_error: float = 0.0,
    skin: float = SKIN,
    speed_margin: float = SPEED_MARGIN,
) -> tuple[FarList, IntArray, IntArray]:
    """The updated list and the far pairs ``(f, j)`` that can bind with a jerk bound.

    A pair can bind only within ``protected + clear(C, T)`` (:meth:`JerkPlan.clear`) with ``T =
    min(max(|a_f|, |a_j|) + max_jerk dt, a_max)`` its largest contribution after the step and ``C = |v_f -
    v_j| + 2 dt T + velocity_error`` a bound on its closing speed after the step (rounded up by a relative
    1e-9), and only within `radius` (what the sensors reach); those farther than `low` are returned, each
    unordered pair once, from the agent whose velocity deviates more from the mean (``w``; then the lower
    index), sorted by ``(f, j)``. The candidates come from :func:`update` with each agent's reach
    ``min(radius, protected + clear(2 (w + top dt) + velocity_error, top))``, which bounds that of
    every pair it is the faster agent of (``|v_f - v_j| <= w_f + w_j``).

    Time complexity: O(n + m) for m listed pairs while the list is valid; O(n log n + m) to rebuild it.
    """
    q, v = positions, velocities
    n = len(q)
    w = _norms(v - v.mean(axis=0))
    tops = np.full(n, top)

    def reach_at(w: FloatArray) -> FloatArray:
        closing = (2.0 * (w + top * dt) + velocity_error) * (1.0 + _ROUND) + _ROUND
        return np.minimum(radius, protected + plan.clear(closing, tops))

    reach = reach_at(w)
    if far is None or not covers(far, q, reach):
        bound = reach_at(w + speed_margin)
        builds = 1 if far is None else far.builds + 1
        far = allocate(q, bound, skin=skin * float(bound.max()), low=low, builds=builds)
    i, j, d = candidates(far, q, reach, low=low)
    if len(i):
        an = np.zeros(n) if accelerations is None else _norms(accelerations)
        pair_top = np.minimum(np.maximum(an[i], an[j]) + max_jerk * dt, plan.a_max)
        c = (_norms(v[i] - v[j]) + 2.0 * dt * pair_top + velocity_error) * (1.0 + _ROUND) + _ROUND
        can = (d <= radius) & (d - protected < plan.clear(c, pair_top))
        i, j = i[can], j[can]
    swap = (w[j] > w[i]) | ((w[j] == w[i]) & (j < i))
    f, j = np.where(swap, j, i), np.where(swap, i, j)
    order = np.lexsort((j, f))
    return far, f[order], j[order]
