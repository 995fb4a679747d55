"""The safety filter's far pairs: a Verlet list with a skin in position and in velocity (private).

The filter needs every pair farther than the selection radius (whose pairs the sensing stage reports)
that could still bind in the step. A pair can bind only within its *reach* ``Ds + clear(C, T)``
(:meth:`~flocking._braking.JerkPlan.clear`), a distance that grows with a bound ``C`` on its closing
speed after the step (``|v_i - v_j|``, plus what the step can add) and with its agents' accelerations.

Searching a k-d tree for these pairs at every step dominated the filter's cost in jittery flocks
(reaches of hundreds of metres), so the filter keeps a *Verlet list* in the manner of molecular dynamics
(jax-md's ``partition.neighbor_list``, with separate :func:`allocate` and update): at a build it lists
each pair whose distance ``d^b`` could still come within its reach while

    2 max_k e_k <= skin     and     max_k u_k <= speed,

with ``e_k = |(q_k - q_k^b) - mean displacement|`` and ``u_k = |(v_k - v_k^b) - mean change of
velocity|`` each agent's displacement and change of velocity since the build relative to the mean ones
(:func:`covers`). As long as both hold, a pair's distance is at least ``d^b - skin`` and its relative
speed at most ``|v_i^b - v_j^b| + 2 speed`` (the common translation and acceleration cancel in a
difference), so the pairs that can bind now are among those the build kept: those within
``skin + Ds + clear(|v_i^b - v_j^b| + 2 speed + ..., a_max)`` and beyond ``low - skin``. The build finds
them with k-d trees over groups of agents by their deviation ``w`` from the mean velocity (a pair's
relative speed is at most ``w_i + w_j``, so two groups search within the bound of their largest
deviations' sum), and a step tests the listed pairs against their current state: O(m) for m listed
pairs, against O(n log n + m) and a Python list per agent for a tree search at every step.
So the list is exact, not a heuristic, whatever the agents do between builds: it never asks who they are
(index ``k`` is whatever is in row ``k``; only the row count and dimension must stay).

With a *horizon* ``H`` the build extrapolates each agent along its velocity at the build, and the drift
is measured from there: ``e_k = |(q_k - q_k^b - v_k^b t) - mean|`` for the common ``t`` in ``[0, H]``
that fits the displacements best, and a pair is listed if its extrapolation ``|dq^b + dv^b t|`` comes
within its reach (plus the skin) for some ``t`` in ``[0, H]``. An agent whose velocity deviates from the
mean then drifts only by what its velocity changed, not by the deviation itself, so the position skin
no longer runs out within a few steps of the fastest agent (``H = 0`` is the plain list).

A third skin bounds the pairs' accelerations: the list stays valid while no agent's acceleration norm
exceeds its norm at the build by more than ``accel``, so a pair's contribution ``T`` is bounded by its
agents' accelerations at the build rather than by ``a_max`` (in a settled flock the reach of a pair at
relative rest falls from 226 m to about 100 m for the PAV). And when the observations carry the agents'
ids, the list follows them to new rows (:func:`follow`: :func:`flocking.simulate` re-sorts the rows every
25 steps and arrivals shift them), instead of being rebuilt.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ._backup import StopPlan
from ._braking import JerkPlan, table_column
from ._qp import _norms

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__: list[str] = []  # private: used by flocking._pairrows

#: The list's skin in position as a fraction of the largest query radius at the build, and its skin in
#: velocity, m/s. Measured on the settled lattice of ``evaluation.safety_benchmark``: smaller skins
#: rebuild more often, larger ones list more pairs.
SKIN = 0.05
SPEED = 3.0
#: The list's skin in acceleration, m/s^2, and its horizon, s (:func:`jerk_far_pairs`).
ACCEL = 0.5
HORIZON = 5.0

_GROUPS = 8  # groups of agents by speed of the build (few tree queries, few extra pairs)
# agents beyond a skin whose pairs are searched apart before the list is rebuilt: at least _HOT, and up to
# the share _HOT_SHARE of the agents
_HOT = 16
_HOT_SHARE = 0.002
_ROUND = 1e-9  # relative slack for rounding in the distance and speed bounds


@dataclass(frozen=True)
class FarList:
    """A Verlet list of pairs, and the state at its build that decides how long it is valid.

    Attributes
    ----------
    positions, velocities : (n, dim) ndarray
        The agents at the build.
    skin, speed : float
        The skins in position (m) and in velocity (m/s).
    i, j : (m,) int ndarray
        The listed pairs, each unordered pair once, sorted by `distance`, farthest first.
    distance : (m,) ndarray
        Their distances at the build, or with a `horizon` the largest distance of their extrapolation
        over it.
    key : tuple
        What the pairs were chosen with (a list built with another key is not reused).
    builds : int
        Builds so far, this one included (for measurements).
    accelerations : (n,) ndarray or None
        The norms of the agents' accelerations at the build, or ``None`` (no skin in acceleration).
    accel : float
        The skin in acceleration, m/s^2: the list stays valid while no agent's acceleration norm exceeds
        its norm at the build by more (``inf``: not checked).
    ids : (n,) int ndarray or None
        The agents' ids at the build, row by row (``None``: rows are taken to be the same agents); a list
        with ids follows its agents to their new rows (:func:`follow`).
    follows : int
        Times the list was kept by following its agents to new rows (for measurements).
    horizon : float
        How long the build extrapolates the agents along their velocities, s (module docstring).
    trees : tuple of (cKDTree, (k,) int ndarray, float)
        The build's k-d trees over the build positions of each group of agents, with the group's current
        rows (-1: left) and the largest deviation of its velocities from their mean at the build; the
        pairs of the agents beyond a skin are searched in them (:func:`_hot_pairs`).
    mean_velocity : (dim,) ndarray or None
        That mean (:func:`_mean`) of the velocities at the build.
    """

    positions: FloatArray
    velocities: FloatArray
    skin: float
    speed: float
    i: IntArray
    j: IntArray
    distance: FloatArray
    key: tuple[object, ...] = ()
    builds: int = 1
    accelerations: FloatArray | None = None
    accel: float = math.inf
    ids: IntArray | None = None
    follows: int = 0
    horizon: float = 0.0
    trees: tuple[tuple[cKDTree, IntArray, float], ...] = ()
    mean_velocity: FloatArray | None = None


def allocate(
    positions: FloatArray,
    velocities: FloatArray,
    groups: Sequence[IntArray],
    radius: FloatArray,
    /,
    *,
    skin: float,
    speed: float,
    keep: Callable[[IntArray, IntArray, FloatArray, FloatArray], NDArray[np.bool_]] | None = None,
    key: tuple[object, ...] = (),
    builds: int = 1,
    accelerations: FloatArray | None = None,
    accel: float = math.inf,
    ids: IntArray | None = None,
    horizon: float = 0.0,
) -> FarList:
    """A new :class:`FarList` of the pairs of `positions` (n, dim) within ``radius[a, b]`` ((g, g),
    symmetric) of each other for agents of ``groups[a]`` and ``groups[b]`` (disjoint index arrays),
    for which ``keep(i, j, nearest, farthest)`` holds (default: all), with ``nearest`` and ``farthest``
    the least and largest distance of the pair's extrapolation ``q + v t`` over ``0 <= t <= horizon``
    (both its distance without a horizon); `accelerations` (n,) (their norms), `accel` and `ids` (n,)
    are kept as :class:`FarList` describes.

    One k-d tree per group, and one :meth:`scipy.spatial.cKDTree.sparse_distance_matrix` (or
    :meth:`~scipy.spatial.cKDTree.query_pairs` within a group) per pair of groups with a positive
    radius: array output, no Python list per agent.

    Time complexity: O(n log n + g^2 + m) for the m pairs within the radii.
    """
    empty = np.zeros(0, dtype=np.intp)
    found_i, found_j, found_d = [empty], [empty], [np.zeros(0)]
    trees = [cKDTree(positions[g]) if len(g) else None for g in groups]
    for a, tree_a in enumerate(trees):
        for b in range(a, len(trees)):
            r, tree_b = float(radius[a, b]) * (1.0 + _ROUND), trees[b]
            if r <= 0.0 or tree_a is None or tree_b is None:
                continue
            if a == b:
                pairs = tree_a.query_pairs(r, output_type="ndarray").reshape(-1, 2)
                f, j = groups[a][pairs[:, 0]], groups[a][pairs[:, 1]]
                d = _norms(positions[f] - positions[j])
            else:
                m = tree_a.sparse_distance_matrix(tree_b, r, output_type="ndarray")
                f, j, d = groups[a][m["i"]], groups[b][m["j"]], m["v"]
            nearest, d = _swept(positions, velocities, f, j, d, horizon)
            if keep is not None:
                ok = keep(f, j, nearest, d)
                f, j, d = f[ok], j[ok], d[ok]
            found_i.append(f)
            found_j.append(j)
            found_d.append(d)
    i, j, d = (np.concatenate(x) for x in (found_i, found_j, found_d))
    order = np.argsort(-d, kind="stable")  # farthest first (:func:`_listed` takes a leading slice)
    i, j, d = i[order], j[order], d[order]
    mean_velocity = _mean(velocities) if len(velocities) else None
    deviation = np.sqrt(_norms_sq(velocities)) if len(velocities) else np.zeros(0)
    kept = tuple(
        (tree, np.asarray(g, dtype=np.intp), float(deviation[g].max()))
        for tree, g in zip(trees, groups, strict=True)
        if tree is not None
    )
    return FarList(
        positions.copy(),
        velocities.copy(),
        skin,
        speed,
        i,
        j,
        d,
        key,
        builds,
        None if accelerations is None else accelerations.copy(),
        accel,
        None if ids is None else ids.copy(),
        0,
        horizon,
        kept,
        mean_velocity,
    )


def _swept(
    q: FloatArray, v: FloatArray, i: IntArray, j: IntArray, d: FloatArray, horizon: float
) -> tuple[FloatArray, FloatArray]:
    """The least and the largest distance of the pairs ``(i, j)`` (now `d` apart) over the extrapolation
    ``q + v t``, ``0 <= t <= horizon``: at the closest approach clipped to the interval, and at one of its
    ends (the distance is convex in ``t``)."""
    if horizon == 0.0 or not len(i):
        return d, d
    dims = range(q.shape[1])  # a coordinate at a time: faster gathers, no (m, dim) temporaries
    dq = [q[j, k] - q[i, k] for k in dims]
    dv = [v[j, k] - v[i, k] for k in dims]
    s = sum(x * x for x in dv)
    dot = sum(x * y for x, y in zip(dq, dv, strict=True))
    t = np.clip(np.divide(-dot, s, out=np.zeros(len(i)), where=s > 0.0), 0.0, horizon)
    nearest = np.sqrt(sum(np.square(x + t * y) for x, y in zip(dq, dv, strict=True)))
    farthest = np.sqrt(sum(np.square(x + horizon * y) for x, y in zip(dq, dv, strict=True)))
    return nearest, np.maximum(d, farthest)


def moved_rows(old_ids: IntArray, ids: IntArray, /) -> NDArray[np.intp]:
    """The row in `ids` of each agent of `old_ids` (both (n,) arrays of distinct ids), -1 for the agents
    no longer there: where rows went when :func:`flocking.simulate` re-ordered them or agents arrived.

    Time complexity: O(n log n).
    """
    if not len(ids):
        return np.full(len(old_ids), -1, dtype=np.intp)
    order = np.argsort(ids, kind="stable")
    at = order[np.minimum(np.searchsorted(ids, old_ids, sorter=order), len(ids) - 1)]
    return np.where(ids[at] == old_ids, at, -1).astype(np.intp)


def follow(far: FarList, ids: IntArray | None, /) -> FarList | None:
    """`far` with its rows moved to where the agents of `ids` (n,) now are, or ``None`` if an agent of
    `ids` was not there at the build (the list must be rebuilt).

    The rows change when :func:`flocking.simulate` puts them in spatial order or agents arrive: the
    agents' build states and the listed pairs follow their ids, and the pairs of agents that left are
    dropped. A list is complete for the agents' build states whatever their rows, and so is its part for
    the agents that remain, so :func:`covers` and :func:`candidates` stay exact. Without ids (in `far` or
    in `ids`) the rows are taken to be the same agents, as they are for any list: `far` is returned.

    Time complexity: O(n log n + m) for m listed pairs, O(n) when the rows did not change.
    """
    if ids is None or far.ids is None or (len(ids) == len(far.ids) and np.array_equal(ids, far.ids)):
        return far
    new = moved_rows(far.ids, ids)  # the current row of each build row
    there = np.flatnonzero(new >= 0)
    if len(there) != len(ids):
        return None  # an agent that was not there at the build
    old = np.empty(len(ids), dtype=np.intp)  # the build row of each current row
    old[new[there]] = there
    i, j = new[far.i], new[far.j]
    kept = (i >= 0) & (j >= 0)
    return FarList(
        far.positions[old],
        far.velocities[old],
        far.skin,
        far.speed,
        i[kept],
        j[kept],
        far.distance[kept],
        far.key,
        far.builds,
        None if far.accelerations is None else far.accelerations[old],
        far.accel,
        ids.copy(),
        far.follows + 1,
        far.horizon,
        tuple((tree, np.where(g >= 0, new[g], -1), top) for tree, g, top in far.trees),
        far.mean_velocity,
    )


def covers(
    far: FarList,
    positions: FloatArray,
    velocities: FloatArray,
    /,
    key: tuple[object, ...] = (),
    *,
    accelerations: FloatArray | None = None,
) -> bool:
    """Whether `far` is still valid for `positions` and `velocities` (module docstring): the same shape
    and `key`, the agents' displacements and changes of velocity within its skins and, if `far` has a
    skin in acceleration, the norms `accelerations` (n,) (``None``: all zero) within it of theirs at the
    build.

    Time complexity: O(n).
    """
    return _valid(far, positions, velocities, key, accelerations, hot=0) is not None


def _valid(
    far: FarList,
    positions: FloatArray,
    velocities: FloatArray,
    key: tuple[object, ...],
    accelerations: FloatArray | None,
    *,
    hot: int = 0,
) -> tuple[float, IntArray, float, FloatArray] | None:
    """``(largest drift, hot agents, t, shift)`` if `far` is valid for all agents but at most `hot` of
    them (their rows, *hot*: beyond one of the skins), with the largest drift ``max e_k`` of the others
    and the common time and translation of the drifts (:func:`_drifts`); ``None`` if the list must be
    rebuilt.

    The list holds every pair of two agents within the skins that can bind, whatever the others do (the
    bounds of the module docstring are per pair), so only the pairs of the hot agents must be searched
    otherwise (:func:`_hot_pairs`).
    """
    if far.positions.shape != positions.shape or far.key != key or not len(positions):
        return None
    beyond = _norms_sq(velocities - far.velocities) > (far.speed * (1.0 - _ROUND)) ** 2
    if far.accelerations is not None and accelerations is not None:
        beyond |= accelerations > far.accelerations + far.accel
    e, fit, shift = _drifts(far, positions)
    beyond |= 2.0 * e > far.skin - _slack(far, positions)
    rows = np.flatnonzero(beyond)
    if len(rows) > hot:
        return None
    if len(rows):
        e[rows] = 0.0
    return float(e.max()), rows, fit, shift


def _norms_sq(change: FloatArray) -> FloatArray:
    """The squared norms of the rows of `change` less their mean (any common translation keeps the bounds
    of the module docstring; the mean keeps the largest small), a coordinate at a time (numpy's
    operations on rows of two or three numbers are several times slower than on columns)."""
    return _centred_sq(change, _mean(change))


def _centred_sq(x: FloatArray, centre: FloatArray) -> FloatArray:
    """``|x_k - centre|^2`` of each row of `x` (n, dim), a coordinate at a time."""
    out = np.square(x[:, 0] - centre[0])
    for k in range(1, x.shape[1]):
        out += np.square(x[:, k] - centre[k])
    return out


def _drifts(far: FarList, positions: FloatArray) -> tuple[FloatArray, float, FloatArray]:
    """Each agent's drift ``e_k`` (n,): its displacement since the build less a common one (``shift``,
    their mean), and with a horizon also less ``v_k^b t`` (its velocity at the build times a common ``t``
    in ``[0, horizon]``, the least-squares fit); and ``t`` and ``shift`` (so ``q_k = q_k^b + t v_k^b +
    shift + error`` with ``|error| = e_k``). Any ``t`` keeps that identity, so the fit's rounding does not
    matter."""
    change = positions - far.positions
    t = 0.0
    if far.horizon > 0.0:
        mean = _mean(far.velocities)
        v = [far.velocities[:, k] - mean[k] for k in range(change.shape[1])]
        spread = sum(float(np.square(x).sum()) for x in v)  # no BLAS (see _mean)
        if spread > 0.0:
            # v sums to zero: no mean of the change needed
            fit = sum(float((change[:, k] * x).sum()) for k, x in enumerate(v)) / spread
            t = min(max(fit, 0.0), far.horizon)
            change = change - t * far.velocities
    shift = _mean(change)
    return np.sqrt(_centred_sq(change, shift)), t, shift


def _hot_pairs(
    far: FarList,
    rows: IntArray,
    positions: FloatArray,
    /,
    *,
    low: float,
    radius: float,
    drift: float,
    fit: float,
    shift: FloatArray,
) -> tuple[IntArray, IntArray, FloatArray]:
    """The pairs ``(i, j, distance)`` of the agents `rows` (hot) with any agent farther than `low` and
    within `radius`, each once (the distances computed as :func:`candidates` does).

    Two hot agents are paired by brute force. The others are within `drift` of their extrapolation
    ``q_k^b + fit v_k^b + shift`` (:func:`_drifts`), so an agent ``k`` within `radius` of a hot agent at
    ``q_h`` has ``|q_k^b - (q_h - shift - fit m)| <= radius + fit |v_k^b - m| + drift`` for the mean
    ``m`` of the build velocities of the agents now there: each build tree is searched around those
    points within that radius, with the group's largest deviation from the mean at the build plus the
    shift of the mean for ``|v_k^b - m|``.

    Time complexity: O(h^2 + h g log n + c) for h rows, g groups and c agents found.
    """
    n = len(positions)
    hot = np.zeros(n, dtype=bool)
    hot[rows] = True
    a, b = np.triu_indices(len(rows), 1)
    found_i, found_j = [rows[a]], [rows[b]]
    if far.trees and far.mean_velocity is not None:
        m = _mean(far.velocities)
        moved = float(np.sqrt(np.sum((m - far.mean_velocity) ** 2)))
        centres = positions[rows] - shift - fit * m
        for tree, members, top in far.trees:
            reach = (radius + fit * (top + moved) + drift) * (1.0 + _ROUND) + _slack(far, positions)
            lists = tree.query_ball_point(centres, reach, return_sorted=False)
            counts = np.array([len(x) for x in lists], dtype=np.intp)
            if not counts.sum():
                continue
            k = members[np.concatenate([np.asarray(x, dtype=np.intp) for x in lists])]
            h = np.repeat(rows, counts)
            ok = k >= 0
            ok[ok] = ~hot[k[ok]]  # agents that left, and hot pairs (paired above)
            found_i.append(h[ok])
            found_j.append(k[ok])
    else:  # no trees (a list made without groups): brute force
        h, k = np.nonzero(np.broadcast_to(~hot, (len(rows), n)))
        found_i.append(rows[h])
        found_j.append(k)
    i, j = np.concatenate(found_i), np.concatenate(found_j)
    d = np.sqrt(sum((x[i] - x[j]) ** 2 for x in positions.T))
    ok = (d > low) & (d <= radius)
    return i[ok], j[ok], d[ok]


def _mean(x: FloatArray) -> FloatArray:
    """The mean row of `x` (n, dim), n > 0, a coordinate at a time (``x.mean(axis=0)`` is slow on narrow
    rows, and a matrix-vector product goes to a threaded BLAS, which waits for a busy core on a shared
    machine; only used where any common translation would do)."""
    return np.array([x[:, k].sum() for k in range(x.shape[1])]) / len(x)


def _slack(far: FarList, positions: FloatArray) -> float:
    """Rounding in the distances: a relative 1e-9 of the coordinates' extent."""
    return _ROUND * (1.0 + float(np.abs(positions).max()) + far.skin)


def candidates(
    far: FarList,
    positions: FloatArray,
    /,
    *,
    low: float,
    drift: float | None = None,
    hot: IntArray | None = None,
) -> tuple[IntArray, IntArray, FloatArray]:
    """The pairs ``(i, j, distance)`` of `far` now farther than `low`.

    Only the listed pairs farther than ``low - 2 max_k e_k`` at the build (with a horizon: at the farthest
    point of their extrapolation) are looked at (:func:`_listed`): the others are still within `low`
    (``|q_i - q_j| <= |q_i^b - q_j^b| + e_i + e_j``, with ``e_k`` the drift of :func:`covers`).

    `drift` is that largest ``e_k`` if known (:func:`_valid`); the pairs of the agents `hot` (rows) are
    left out.

    Time complexity: O(m) for the m listed pairs.
    """
    i, j, d = _listed(far, positions, low=low, drift=drift)
    return _beyond(i, j, d, low, hot, len(positions))


def _listed(
    far: FarList, positions: FloatArray, /, *, low: float, drift: float | None = None
) -> tuple[IntArray, IntArray, FloatArray]:
    """The listed pairs farther than ``low - 2 max_k e_k`` at the build, a leading slice of the list (it is
    sorted farthest first), with their distances now (a coordinate at a time: faster gathers).

    Time complexity: O(m) for the m pairs of the slice, O(log m) to find it.
    """
    if not len(far.i):
        return far.i, far.j, far.distance
    if drift is None:
        drift = float(_drifts(far, positions)[0].max())
    near = low - 2.0 * drift - _slack(far, positions)
    count = len(far.distance) - int(np.searchsorted(far.distance[::-1], near, side="right"))
    i, j = far.i[:count], far.j[:count]
    return i, j, np.sqrt(sum((x[i] - x[j]) ** 2 for x in positions.T))


def _beyond(
    i: IntArray, j: IntArray, d: FloatArray, low: float, hot: IntArray | None, n: int
) -> tuple[IntArray, IntArray, FloatArray]:
    """The pairs farther than `low` of which neither agent is one of the rows `hot` (of `n`)."""
    keep = d > low
    if hot is not None and len(hot):
        is_hot = np.zeros(n, dtype=bool)
        is_hot[hot] = True
        keep &= ~(is_hot[i] | is_hot[j])
    at = np.flatnonzero(keep)
    return i[at], j[at], d[at]


def _surely_clear(
    plan: JerkPlan | StopPlan,
    i: IntArray,
    j: IntArray,
    d: FloatArray,
    v: FloatArray,
    accel_norms: FloatArray,
    protected: float,
    max_jerk: float,
    dt: float,
    velocity_error: float,
) -> NDArray[np.bool_]:
    """The pairs ``(i, j)``, now `d` apart, that :func:`jerk_far_pairs`' table test would drop, by a test
    without the table: its ``C = (|v_i - v_j| + 2 dt T + e_v) (1 + 1e-9) + 1e-9`` with ``T = max(T_i, T_j)``,
    ``T_k = min(|a_k| + J dt, a_max)``, is read from the table column ``l = max(l_i, l_j)``
    (:func:`flocking._braking.table_column`, monotone), with ``T <= l a_max / 32``; the column's line
    (:meth:`~flocking._backup.StopPlan.clear_lines`) lies above the table for ``C <= 256``, so

        d - protected >= (I_l + S_l C') (1 + 1e-9),    C' = (|v_i - v_j| (1 + 1e-9) + 2 dt l a_max / 32 + e_v)
        (1 + 1e-9) + 1e-9 <= 255

    drops it too (``C' >= C`` up to rounding that the relative 1e-9 of the line covers). Computed a
    coordinate at a time.

    Time complexity: O(m) for m pairs.
    """
    lines = _lines(plan, accel_norms, max_jerk, dt, velocity_error)
    clear = np.empty(len(i), dtype=bool)
    for start in range(0, len(i), _CHUNK):  # in chunks that stay in the cache
        rows = slice(start, start + _CHUNK)
        clear[rows] = _clear_pairs(i[rows], j[rows], d[rows], v, protected, *lines)
    return clear


_CHUNK = 32768  # pairs of _surely_clear's test at a time


def _lines(
    plan: JerkPlan | StopPlan, accel_norms: FloatArray, max_jerk: float, dt: float, velocity_error: float
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
    """What :func:`_clear_pairs` needs: each agent's table column, and each column's intercept, slope and
    the ``2 dt l a_max / 32 + e_v`` added to the pairs' relative speeds."""
    a_max = plan.a_max
    intercept, slope = plan.clear_lines()
    column = table_column(np.minimum(accel_norms + max_jerk * dt, a_max), a_max)
    tops = np.arange(len(intercept)) * (a_max / (len(intercept) - 1))  # the largest T of each column
    return column, intercept, slope, 2.0 * dt * tops + velocity_error


def _clear_pairs(
    i: IntArray,
    j: IntArray,
    d: FloatArray,
    v: FloatArray,
    protected: float,
    column: IntArray,
    intercept: FloatArray,
    slope: FloatArray,
    extra: FloatArray,
) -> NDArray[np.bool_]:
    """:func:`_surely_clear`'s test of the pairs ``(i, j)`` (in place, a coordinate at a time)."""
    lane = np.maximum(column[i], column[j])
    rel = np.square(v[i, 0] - v[j, 0])
    for k in range(1, v.shape[1]):
        rel += np.square(v[i, k] - v[j, k])
    np.sqrt(rel, out=rel)
    rel *= 1.0 + _ROUND
    rel += extra[lane]
    rel *= 1.0 + _ROUND
    rel += _ROUND
    line = slope[lane] * rel
    line += intercept[lane]
    line *= 1.0 + _ROUND
    return (d - protected >= line) & (rel <= 255.0)


def _maybe_binding(
    far: FarList,
    positions: FloatArray,
    velocities: FloatArray,
    protected: float,
    lines: tuple[IntArray, FloatArray, FloatArray, FloatArray],
    /,
    *,
    low: float,
    drift: float,
) -> tuple[IntArray, IntArray, FloatArray]:
    """The pairs of :func:`_listed` that :func:`_surely_clear` does not find clear, a chunk of the list
    at a time (their distances and the test stay in the cache)."""
    if not len(far.i):
        return far.i, far.j, far.distance
    near = low - 2.0 * drift - _slack(far, positions)
    count = len(far.distance) - int(np.searchsorted(far.distance[::-1], near, side="right"))
    found: list[tuple[IntArray, IntArray, FloatArray]] = [(far.i[:0], far.j[:0], np.zeros(0))]
    for start in range(0, count, _CHUNK):
        i, j = far.i[start : min(count, start + _CHUNK)], far.j[start : min(count, start + _CHUNK)]
        d = np.sqrt(sum((x[i] - x[j]) ** 2 for x in positions.T))
        maybe = np.flatnonzero(~_clear_pairs(i, j, d, velocities, protected, *lines))
        found.append((i[maybe], j[maybe], d[maybe]))
    i, j, d = (np.concatenate(x) for x in zip(*found, strict=True))
    return i, j, d


def jerk_far_pairs(
    far: FarList | None,
    positions: FloatArray,
    velocities: FloatArray,
    accelerations: FloatArray | None,
    /,
    *,
    plan: JerkPlan | StopPlan,
    protected: float,
    low: float,
    radius: float,
    sensor_range: float,
    dt: float,
    max_jerk: float,
    velocity_error: float = 0.0,
    skin: float = SKIN,
    speed: float = SPEED,
    accel: float = ACCEL,
    horizon: float = HORIZON,
    ids: IntArray | None = None,
    deviations: FloatArray | None = None,
    shortcut: bool = True,
) -> tuple[FarList, IntArray, IntArray]:
    """The updated list and the far pairs ``(f, j)`` that can bind with a jerk bound.

    A pair can bind only within ``protected + clear(C, T)`` (:meth:`JerkPlan.clear`) with ``T =
    min(max(|a_f|, |a_j|) + max_jerk dt, a_max)`` its largest contribution after the step and ``C = |v_f -
    v_j| + 2 dt T + velocity_error`` a bound on its closing speed after the step (rounded up by a relative
    1e-9), and only within `radius` (what the sensors reach, at most `sensor_range`); those farther than
    `low` are returned, each unordered pair once, from the agent whose velocity deviates more from the
    mean (``w``; then the lower index), sorted by ``(f, j)``. They come from the list `far` (moved to the
    rows of `ids` by :func:`follow`) while it :func:`covers` the agents, else from a new one
    (:func:`allocate`) of the pairs beyond ``low - skin`` within ``skin + protected + clear(|v_f - v_j| +
    2 speed + 2 dt T' + velocity_error, T')`` and ``sensor_range + skin``, with ``T' = min(max(|a_f|,
    |a_j|) + accel + max_jerk dt, a_max)`` the largest ``T`` while the agents' accelerations stay within
    the skin `accel` of theirs at the build; found between 8 groups of agents by ``w`` within the same
    bound with the sum of the two groups' largest ``w`` for ``|v_f - v_j|`` and the largest ``|a|`` for
    both agents.

    `deviations` (n,) are the ``w``, ``_norms(v - v.mean(axis=0))``, if the caller has them. With
    `shortcut` the pairs that :func:`_surely_clear` finds clear skip the table test, which would drop each
    of them (the same pairs; ``shortcut=False`` is the plain test, for tests).

    Time complexity: O(n + m) for m listed pairs while the list is valid; O(n log n + m') to rebuild it
    for the m' pairs within the agents' query radii.
    """
    q, v = positions, velocities
    n = len(q)
    a_max = plan.a_max
    if n < 2:  # no pairs
        empty = np.zeros(0, dtype=np.intp)
        return allocate(q, v, [], np.zeros((0, 0)), skin=0.0, speed=0.0), empty, empty
    w = _norms(v - v.mean(axis=0)) if deviations is None else deviations
    an = np.zeros(n) if accelerations is None else _norms(accelerations)
    # the sensors' range caps the pairs that can be needed (`radius` <= `sensor_range`); without one the
    # list is only valid for the current `radius`
    cap = sensor_range if math.isfinite(sensor_range) else radius
    key = (*plan.key, protected, velocity_error, cap)
    old = far
    far = None if far is None else follow(far, ids)
    valid = None if far is None else _valid(far, q, v, key, an, hot=max(_HOT, int(n * _HOT_SHARE)))
    if far is None or valid is None:

        def top(an_i: FloatArray, an_j: FloatArray) -> FloatArray:
            """The largest ``T`` of a step of two agents whose accelerations were `an_i` and `an_j` at the
            build, while the list is valid (evaluated as the step's ``T``, so that it bounds it in floats)."""
            return np.minimum(np.maximum(an_i, an_j) + accel + max_jerk * dt, a_max)

        def reach(closing: FloatArray, t: FloatArray) -> FloatArray:
            """What a pair whose relative speed is at most `closing` at the build, and whose ``T`` is at
            most `t` while the list is valid, can reach before the list is rebuilt (without the skin)."""
            c = (closing + 2.0 * speed + 2.0 * dt * t + velocity_error) * (1.0 + _ROUND) + _ROUND
            return protected + plan.clear(c, t)

        # groups by each agent's own reach: a pair's relative speed is at most the sum of its two agents'
        # deviations w from the mean velocity and its T the larger of theirs, so the groups of slow, calm
        # agents search a smaller radius
        t = top(an, an)
        groups = np.array_split(np.argsort(reach(2.0 * w, t), kind="stable"), _GROUPS)
        top_w = np.array([w[g].max() if len(g) else 0.0 for g in groups])
        top_t = np.array([t[g].max() if len(g) else 0.0 for g in groups])
        closing = (top_w[:, None] + top_w[None, :]) * (1.0 + _ROUND) + _ROUND
        bound = np.minimum(reach(closing, np.maximum(top_t[:, None], top_t[None, :])), cap)
        gap = skin * float(bound.max())

        def keep(i: IntArray, j: IntArray, nearest: FloatArray, farthest: FloatArray) -> NDArray[np.bool_]:
            rel = np.sqrt(sum(np.square(v[i, k] - v[j, k]) for k in range(v.shape[1])))
            near = np.minimum(reach(rel, top(an[i], an[j])), cap)
            return (farthest > low - gap) & (nearest <= near + gap)

        # a pair's extrapolation over the horizon moves it by at most its relative speed times the horizon
        sweep = (top_w[:, None] + top_w[None, :]) * (horizon * (1.0 + _ROUND))
        radius_q = np.where(bound + gap > low - gap, bound + gap + sweep, 0.0)
        builds, follows = (1, 0) if old is None else (old.builds + 1, old.follows)
        far = allocate(
            q,
            v,
            groups,
            radius_q,
            skin=gap,
            speed=speed,
            keep=keep,
            key=key,
            builds=builds,
            accelerations=an if math.isfinite(accel) else None,
            accel=accel,
            ids=ids,
            horizon=horizon,
        )
        far = replace(far, follows=follows)
        valid = (0.0, np.zeros(0, dtype=np.intp), 0.0, np.zeros(q.shape[1]))
    drift, hot, fit, shift = valid
    # candidates(), in the order that does least work: most listed pairs are clear by a margin, found
    # without the table
    if shortcut:
        lines = _lines(plan, an, max_jerk, dt, velocity_error)
        i, j, d = _maybe_binding(far, q, v, protected, lines, low=low, drift=drift)
    else:
        i, j, d = _listed(far, q, low=low, drift=drift)
    i, j, d = _beyond(i, j, d, low, hot, n)
    if len(hot):  # the pairs of the agents beyond a skin, searched apart
        hi, hj, hd = _hot_pairs(far, hot, q, low=low, radius=radius, drift=drift, fit=fit, shift=shift)
        i, j, d = np.concatenate([i, hi]), np.concatenate([j, hj]), np.concatenate([d, hd])
    if len(i):
        pair_top = np.minimum(np.maximum(an[i], an[j]) + max_jerk * dt, a_max)
        c = (_norms(v[i] - v[j]) + 2.0 * dt * pair_top + velocity_error) * (1.0 + _ROUND) + _ROUND
        can = (d <= radius) & (d - protected < plan.clear(c, pair_top))
        i, j = i[can], j[can]
    swap = (w[j] > w[i]) | ((w[j] == w[i]) & (j < i))
    f, j = np.where(swap, j, i), np.where(swap, i, j)
    order = np.lexsort((j, f))
    return far, f[order], j[order]
