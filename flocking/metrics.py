"""Metrics of a recorded run: safety, efficiency, flocking and comfort, computed on a :class:`Trajectory`.

Every function takes the :class:`~flocking.Trajectory` that :func:`~flocking.simulate` returns (frames
``(t, n0, dim)``, NaN once an agent has left) and works on whole arrays: per frame with a k-d tree for
the pairs, never a Python loop over agents. Frames are what was saved: use ``save_every=1`` when time
spent, accelerations or jerks must resolve single steps.

- safety: :func:`min_separation`, :func:`losses_of_separation`, :func:`zone_incursions`;
- efficiency: :func:`distance_flown`, :func:`route_efficiency`, :func:`extra_time`, :func:`arrival_rate`,
  and :func:`alone` (the pipeline in which every agent flies as if alone, for the baseline);
- flocking: :func:`flocks`, :func:`polarisation`, :func:`velocity_correlation`, :func:`deviation_energy`;
- comfort: :func:`comfort` (acceleration and jerk per agent, max and RMS);
- :func:`summary`, a flat dict of the headline numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ._checks import gain, real
from .errors import InvalidParameterError, InvalidStateError
from .obstacles import Obstacles
from .sim import Pipeline
from .state import Trajectory

__all__ = [
    "Comfort",
    "Events",
    "Flocks",
    "alone",
    "arrival_rate",
    "comfort",
    "deviation_energy",
    "distance_flown",
    "extra_time",
    "flocks",
    "losses_of_separation",
    "min_separation",
    "polarisation",
    "route_efficiency",
    "summary",
    "velocity_correlation",
    "zone_incursions",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _frame_pairs(traj: Trajectory, radius: float) -> tuple[IntArray, IntArray, IntArray, FloatArray]:
    """All pairs of agents closer than `radius` in every frame: (frame, a, b, distance), ``a < b`` by
    column of the trajectory."""
    frames, first, second, dist = [], [], [], []
    for f in range(len(traj.times)):
        q = traj.positions[f]
        alive = np.flatnonzero(~np.isnan(q[:, 0]))
        if len(alive) < 2:
            continue
        pairs = cKDTree(q[alive]).query_pairs(radius, output_type="ndarray")
        if not len(pairs):
            continue
        a, b = alive[pairs[:, 0]], alive[pairs[:, 1]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        frames.append(np.full(len(lo), f))
        first.append(lo)
        second.append(hi)
        dist.append(np.linalg.norm(q[hi] - q[lo], axis=1))
    if not frames:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty, empty, np.zeros(0)
    return (np.concatenate(frames), np.concatenate(first), np.concatenate(second), np.concatenate(dist))


def _frame_steps(traj: Trajectory) -> FloatArray:
    """Duration each frame stands for: the time to the next frame (the last frame: the one before)."""
    t = traj.times
    if len(t) < 2:
        return np.zeros(len(t))
    gaps = np.diff(t)
    return np.append(gaps, gaps[-1])


def min_separation(traj: Trajectory, /) -> FloatArray:
    """The smallest distance between two agents in each frame.

    Returns
    -------
    (t,) ndarray
        NaN in frames with fewer than two agents.

    Time complexity: O(t n log n).
    """
    out = np.full(len(traj.times), np.nan)
    for f in range(len(traj.times)):
        q = traj.positions[f]
        q = q[~np.isnan(q[:, 0])]
        if len(q) >= 2:
            out[f] = cKDTree(q).query(q, k=2)[0][:, 1].min()
    return out


@dataclass(frozen=True)
class Events:
    """Maximal runs of consecutive frames in which a condition holds for one pair (or agent and zone).

    Attributes
    ----------
    first, second : (e,) int ndarray
        The two agents (trajectory columns) of a loss of separation, or the agent and the zone of an
        incursion.
    start, end : (e,) ndarray
        Time of the first and last frame of the event.
    duration : (e,) ndarray
        Time spent in the event (sum of the durations of its frames).
    extreme : (e,) ndarray
        Closest distance in the event (losses) or deepest incursion (zones).
    severity : (e,) ndarray
        ``(R - d_min) / R`` for a loss of separation, the depth for an incursion.
    """

    first: IntArray
    second: IntArray
    start: FloatArray
    end: FloatArray
    duration: FloatArray
    extreme: FloatArray
    severity: FloatArray

    @property
    def count(self) -> int:
        """Number of events."""
        return len(self.first)

    @property
    def total_time(self) -> float:
        """Time spent in all events together."""
        return float(self.duration.sum())


def _events(
    traj: Trajectory, frame: IntArray, a: IntArray, b: IntArray, value: FloatArray, *, smallest: bool
) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Group (frame, a, b, value) rows into runs of consecutive frames per (a, b)."""
    if not len(frame):
        e = np.zeros(0, dtype=np.intp)
        z = np.zeros(0)
        return e, e, z, z, z, z
    order = np.lexsort((frame, b, a))
    frame, a, b, value = frame[order], a[order], b[order], value[order]
    new = np.ones(len(frame), dtype=bool)
    new[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1]) | (frame[1:] != frame[:-1] + 1)
    run = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], len(frame)) - 1
    steps = _frame_steps(traj)[frame]
    duration = np.bincount(run, weights=steps)
    extreme = (np.minimum if smallest else np.maximum).reduceat(value, starts)
    return a[starts], b[starts], traj.times[frame[starts]], traj.times[frame[ends]], duration, extreme


def losses_of_separation(traj: Trajectory, /, *, radius: float) -> Events:
    """Losses of separation: pairs of agents closer than the protected radius `radius`.

    Each event is a maximal run of consecutive frames in which one pair stays closer than `radius`; its
    severity is ``(radius - d_min) / radius`` in ``(0, 1]`` with ``d_min`` the closest approach.

    Parameters
    ----------
    traj : Trajectory
    radius : float, keyword-only
        The protected radius R, > 0.

    Returns
    -------
    Events

    Time complexity: O(t n log n + k log k) for k pair-frames within `radius`.
    """
    radius = gain("radius", radius, positive=True, high=math.inf)
    frame, a, b, dist = _frame_pairs(traj, radius)
    inside = dist < radius
    first, second, start, end, duration, closest = _events(
        traj, frame[inside], a[inside], b[inside], dist[inside], smallest=True
    )
    return Events(first, second, start, end, duration, closest, (radius - closest) / radius)


def zone_incursions(traj: Trajectory, zones: Obstacles | Iterable[Any], /) -> Events:
    """Zone incursions: an agent strictly inside a zone (the boundary is outside, as for routes).

    Each event is a maximal run of consecutive frames in which one agent is inside one zone; ``extreme``
    and ``severity`` are the deepest penetration (distance to the zone's boundary).

    Parameters
    ----------
    traj : Trajectory
    zones : Obstacles or iterable of zones
        The zones, not inflated (see :class:`~flocking.Obstacles`).

    Returns
    -------
    Events
        ``first`` is the agent column, ``second`` the zone index.

    Time complexity: O(t n v) in the worst case for v zone vertices; points outside a zone's bounding box
    cost nothing for it.
    """
    obstacles = zones if isinstance(zones, Obstacles) else Obstacles(zones)
    t, n, dim = traj.positions.shape
    flat = traj.positions.reshape(t * n, dim)
    alive = np.flatnonzero(~np.isnan(flat[:, 0]))
    inside = obstacles.contains(flat[alive])
    row, zone = np.nonzero(inside)
    point = alive[row]
    depth = obstacles.depth(flat[point], zone)
    first, second, start, end, duration, deepest = _events(
        traj, point // n, point % n, zone.astype(np.intp), depth, smallest=False
    )
    return Events(first, second, start, end, duration, deepest, deepest)


def distance_flown(traj: Trajectory, /) -> FloatArray:
    """Length of each agent's recorded path (the polyline through its frames).

    Returns
    -------
    (n0,) ndarray
    """
    steps = np.linalg.norm(np.diff(traj.positions, axis=0), axis=2)
    return np.nansum(steps, axis=0)


def route_efficiency(traj: Trajectory, lengths: Any, /) -> FloatArray:
    """Distance flown over planned route length, per agent (1 is a perfect flight; larger is a detour).

    Parameters
    ----------
    traj : Trajectory
    lengths : (n0,) array_like or Routes
        Planned route lengths in the trajectory's column order, or a :class:`~flocking.Routes` (matched
        by id).

    Returns
    -------
    (n0,) ndarray
        NaN for zero-length routes.
    """
    if hasattr(lengths, "rows"):
        lengths = lengths.lengths[lengths.rows(traj.ids)]
    lengths = np.asarray(lengths, dtype=np.float64)
    if lengths.shape != traj.ids.shape:
        raise InvalidStateError(
            f"`lengths` must have shape {traj.ids.shape} (one per agent), but found {lengths.shape}."
        )
    flown = distance_flown(traj)
    return np.divide(flown, lengths, out=np.full(len(flown), np.nan), where=lengths > 0)


def alone(pipeline: Pipeline, /) -> Pipeline:
    """`pipeline` with an empty neighbour selection: every agent flies as if it were alone.

    Running the same initial state through it gives, in one vectorised run, each agent's baseline for
    :func:`extra_time` (control terms such as the zone repulsion still act). A safety stage
    (:class:`~flocking.SafetyFilter`) is left out: it finds its own neighbours beyond the selection, so
    with it the agents would not be alone.
    """

    def nobody(state: Any, params: Any, /, *, workers: int = 1) -> tuple[IntArray, IntArray]:
        none = np.zeros(0, dtype=np.intp)
        return none, none

    return replace(pipeline, select=nobody, safety=None)


def extra_time(traj: Trajectory, baseline: Trajectory, /) -> FloatArray:
    """Flight time minus the flight time of the same agent alone (:func:`alone`), by id.

    Returns
    -------
    (n0,) ndarray
        In the column order of `traj`; NaN where either run did not arrive.

    Raises
    ------
    InvalidStateError
        If an agent of `traj` is not in `baseline`.
    """
    missing = ~np.isin(traj.ids, baseline.ids)
    if missing.any():
        raise InvalidStateError(f"agent id {int(traj.ids[missing][0])} is not in `baseline`.")
    order = np.argsort(baseline.ids)
    rows = order[np.searchsorted(baseline.ids, traj.ids, sorter=order)]
    start = traj.times[0]
    return (traj.arrival_times - start) - (baseline.arrival_times[rows] - baseline.times[0])


def arrival_rate(traj: Trajectory, /, *, time_limit: float = math.inf) -> float:
    """Fraction of the agents that arrived within `time_limit` seconds of the start (NaN without agents)."""
    if real("time_limit", time_limit, allow_inf=True) < 0:
        raise InvalidParameterError(f"`time_limit` must be non-negative, but found {time_limit!r}.")
    if not len(traj.ids):
        return math.nan
    flown = traj.arrival_times - (traj.times[0] if len(traj.times) else 0.0)
    return float(np.mean(np.isfinite(flown) & (flown <= time_limit)))


@dataclass(frozen=True)
class Flocks:
    """Flocks in every frame: connected components of the proximity graph restricted to headings.

    Attributes
    ----------
    labels : (t, n0) int ndarray
        Per frame, each agent's flock, named by its smallest member's column (so a flock keeps its label
        while its smallest member stays in it); -1 where the agent is absent or isolated.
    count : (t,) int ndarray
        Number of flocks (components of at least two agents) per frame.
    isolated : (t,) int ndarray
        Number of agents in no flock per frame.
    largest : (t,) int ndarray
        Size of the largest flock per frame (0 if none).
    sizes : list of (k_f,) int ndarray
        Sizes of the flocks of each frame.
    """

    labels: IntArray
    count: IntArray
    isolated: IntArray
    largest: IntArray
    sizes: list[IntArray]


def _unit(v: FloatArray) -> FloatArray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)


def flocks(traj: Trajectory, /, *, radius: float, heading_tolerance: float = 30.0) -> Flocks:
    """Flocks over time: agents linked when closer than `radius` and flying within `heading_tolerance`.

    Parameters
    ----------
    traj : Trajectory
    radius : float, keyword-only
        Proximity radius (typically the interaction range ``r``).
    heading_tolerance : float, keyword-only
        Largest angle in degrees between two linked agents' velocities (``[0, 180]``).

    Returns
    -------
    Flocks

    Time complexity: O(t (n log n + m)) for m linked pairs per frame.
    """
    radius = gain("radius", radius, positive=True, high=math.inf)
    if (
        isinstance(heading_tolerance, bool)
        or not isinstance(heading_tolerance, int | float | np.floating | np.integer)
        or not 0.0 <= heading_tolerance <= 180.0
    ):
        raise InvalidParameterError(
            f"`heading_tolerance` must be in [0, 180], but found {heading_tolerance!r}."
        )
    t, n = traj.positions.shape[:2]
    frame, a, b, _ = _frame_pairs(traj, radius)
    heading = _unit(np.nan_to_num(traj.velocities))
    cos = np.einsum("ij,ij->i", heading[frame, a], heading[frame, b])
    linked = cos >= math.cos(math.radians(heading_tolerance)) - 1e-12
    frame, a, b = frame[linked], a[linked], b[linked]
    # one graph for all frames: node f * n + k
    graph = coo_matrix((np.ones(len(a)), (frame * n + a, frame * n + b)), shape=(t * n, t * n))
    _, comp = connected_components(graph, directed=False)
    size = np.bincount(comp)[comp]
    smallest = np.full(comp.max() + 1 if len(comp) else 0, n, dtype=np.intp)
    np.minimum.at(smallest, comp, np.tile(np.arange(n), t))
    labels = np.where(size >= 2, smallest[comp], -1).reshape(t, n)
    alive = ~np.isnan(traj.positions[..., 0])
    labels[~alive] = -1
    in_flock = (labels >= 0).reshape(t, n)
    isolated = (alive & ~in_flock).sum(axis=1)
    sizes = []
    for f in range(t):
        lab = labels[f][labels[f] >= 0]
        sizes.append(np.unique(lab, return_counts=True)[1] if len(lab) else np.zeros(0, dtype=np.intp))
    count = np.array([len(s) for s in sizes], dtype=np.intp)
    largest = np.array([s.max() if len(s) else 0 for s in sizes], dtype=np.intp)
    return Flocks(labels, count, isolated, largest, sizes)


def polarisation(traj: Trajectory, /) -> FloatArray:
    """Order parameter ``|mean of p_i / |p_i|||`` per frame, in ``[0, 1]`` (1: all fly the same way).

    Returns
    -------
    (t,) ndarray
        NaN in frames without agents.
    """
    heading = _unit(np.nan_to_num(traj.velocities))
    alive = (~np.isnan(traj.positions[..., 0])).sum(axis=1)
    total = np.linalg.norm(heading.sum(axis=1), axis=1)
    return np.divide(total, alive, out=np.full(len(alive), np.nan), where=alive > 0)


def velocity_correlation(traj: Trajectory, /, *, radius: float) -> FloatArray:
    """Local velocity correlation: the mean cosine between the velocities of agents closer than `radius`.

    Returns
    -------
    (t,) ndarray
        In ``[-1, 1]``; NaN in frames without such a pair.
    """
    radius = gain("radius", radius, positive=True, high=math.inf)
    frame, a, b, _ = _frame_pairs(traj, radius)
    heading = _unit(np.nan_to_num(traj.velocities))
    cos = np.einsum("ij,ij->i", heading[frame, a], heading[frame, b])
    t = len(traj.times)
    count = np.bincount(frame, minlength=t)
    total = np.bincount(frame, weights=cos, minlength=t)
    return np.divide(total, count, out=np.full(t, np.nan), where=count > 0)


def deviation_energy(traj: Trajectory, /, *, d: float, r: float) -> FloatArray:
    """Olfati-Saber's (2006, eq. 44) normalised deviation energy per frame.

    ``E(q) = 1 / (|E| + 1) sum_{(i, j) in E} (||q_j - q_i|| - d)^2 / d^2`` over the proximity edges
    ``E = {(i, j) : ||q_j - q_i|| < r}``: 0 for a perfect alpha-lattice, small for a quasi-lattice.

    Returns
    -------
    (t,) ndarray
    """
    d = gain("d", d, positive=True, high=math.inf)
    r = gain("r", r, positive=True, high=math.inf)
    frame, _, _, dist = _frame_pairs(traj, r)
    t = len(traj.times)
    edges = np.bincount(frame, minlength=t)
    total = np.bincount(frame, weights=((dist - d) / d) ** 2, minlength=t)
    return total / (edges + 1)


@dataclass(frozen=True)
class Comfort:
    """Acceleration and jerk norms per agent, from finite differences of the recorded velocities.

    Attributes
    ----------
    accel_max, accel_rms, jerk_max, jerk_rms : (n0,) ndarray
        Per agent (NaN where it has too few frames).
    """

    accel_max: FloatArray
    accel_rms: FloatArray
    jerk_max: FloatArray
    jerk_rms: FloatArray


def comfort(traj: Trajectory, /) -> Comfort:
    """Acceleration ``dp/dt`` and jerk ``d^2p/dt^2`` of every agent, max and RMS of their norms.

    Returns
    -------
    Comfort
    """
    dt = np.diff(traj.times)[:, None, None]
    if not (dt > 0).all():
        raise InvalidStateError(f"`traj.times` must be increasing, but found {traj.times.tolist()[:20]!r}.")
    if not len(dt):
        nan = np.full(len(traj.ids), np.nan)
        return Comfort(nan, nan, nan, nan)
    accel = np.diff(traj.velocities, axis=0) / dt
    jerk = np.diff(accel, axis=0) / dt[1:]
    out = []
    for x in (accel, jerk):
        norm = np.linalg.norm(x, axis=2)
        valid = ~np.isnan(norm)
        count = valid.sum(axis=0)
        filled = np.where(valid, norm, 0.0)
        peak = np.where(count > 0, filled.max(axis=0, initial=0.0), np.nan)
        rms = np.sqrt(
            np.divide((filled**2).sum(axis=0), count, out=np.full(len(count), np.nan), where=count > 0)
        )
        out += [peak, rms]
    return Comfort(*out)


def summary(
    traj: Trajectory,
    /,
    *,
    protected_radius: float,
    flock_radius: float,
    heading_tolerance: float = 30.0,
    zones: Obstacles | Iterable[Any] | None = None,
    routes: Any = None,
    baseline: Trajectory | None = None,
    time_limit: float = math.inf,
    d: float | None = None,
) -> dict[str, float]:
    """The headline numbers of a run, as a flat dict (for tables).

    Keys: ``agents``, ``arrival_rate``, ``min_separation``, ``los_events``, ``los_time``,
    ``los_max_severity``, ``incursions``, ``incursion_max_depth`` (with `zones`), ``efficiency_mean``
    and ``efficiency_max`` (with `routes`), ``extra_time_mean`` and ``extra_time_max`` (with
    `baseline`), ``flocks_max``, ``flocks_final``, ``isolated_mean``, ``polarisation_mean``,
    ``correlation_mean``, ``deviation_energy_mean`` (with `d`), ``accel_max``, ``accel_rms``,
    ``jerk_max``, ``jerk_rms`` (the worst agent's max, the mean agent's RMS).
    """
    out: dict[str, float] = {
        "agents": float(len(traj.ids)),
        "arrival_rate": arrival_rate(traj, time_limit=time_limit),
    }
    sep = min_separation(traj)
    out["min_separation"] = float(np.nanmin(sep)) if np.isfinite(sep).any() else math.nan
    los = losses_of_separation(traj, radius=protected_radius)
    out["los_events"] = float(los.count)
    out["los_time"] = los.total_time
    out["los_max_severity"] = float(los.severity.max()) if los.count else 0.0
    if zones is not None:
        inc = zone_incursions(traj, zones)
        out["incursions"] = float(inc.count)
        out["incursion_max_depth"] = float(inc.extreme.max()) if inc.count else 0.0
    if routes is not None:
        eff = route_efficiency(traj, routes)
        out["efficiency_mean"] = _nan_reduce(np.nanmean, eff)
        out["efficiency_max"] = _nan_reduce(np.nanmax, eff)
    if baseline is not None:
        extra = extra_time(traj, baseline)
        out["extra_time_mean"] = _nan_reduce(np.nanmean, extra)
        out["extra_time_max"] = _nan_reduce(np.nanmax, extra)
    fl = flocks(traj, radius=flock_radius, heading_tolerance=heading_tolerance)
    out["flocks_max"] = float(fl.count.max()) if len(fl.count) else 0.0
    out["flocks_final"] = float(fl.count[-1]) if len(fl.count) else 0.0
    out["isolated_mean"] = float(fl.isolated.mean()) if len(fl.isolated) else 0.0
    out["polarisation_mean"] = _nan_reduce(np.nanmean, polarisation(traj))
    out["correlation_mean"] = _nan_reduce(np.nanmean, velocity_correlation(traj, radius=flock_radius))
    if d is not None:
        out["deviation_energy_mean"] = _nan_reduce(np.nanmean, deviation_energy(traj, d=d, r=flock_radius))
    c = comfort(traj)
    out["accel_max"] = _nan_reduce(np.nanmax, c.accel_max)
    out["accel_rms"] = _nan_reduce(np.nanmean, c.accel_rms)
    out["jerk_max"] = _nan_reduce(np.nanmax, c.jerk_max)
    out["jerk_rms"] = _nan_reduce(np.nanmean, c.jerk_rms)
    return out


def _nan_reduce(reduce: Any, values: FloatArray) -> float:
    """`reduce` (np.nanmean, np.nanmax) over the non-NaN values; NaN, without a warning, if there are none."""
    return float(reduce(values)) if np.isfinite(values).any() else math.nan
