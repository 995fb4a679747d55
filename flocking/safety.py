"""A decentralised safety filter for the autopilot: discrete-time braking barriers and a batched small QP.

The flocking command stays the nominal control. :class:`SafetyFilter` changes each agent's acceleration
as little as possible (least squares) so that, within the acceleration bound ``a_max`` (``params.max_accel``),
no pair comes closer than the protected radius ``Ds`` and no agent enters a zone inflated by its margin.
It follows the safety barrier certificates of Wang, Ames and Egerstedt (IEEE T-RO 2017): double
integrators, braking-distance-aware pairwise constraints, responsibility shared half and half between the
two agents of a pair (a static zone boundary leaves all of it to the agent), one small QP per agent::

    minimise ||a_i - a_nom_i||^2   subject to   G_i a_i <= b_i,   ||a_i|| <= a_max.

Each agent uses only what it senses: its own state, the positions and velocities of the agents within
sensor range and the nearest boundary points of the zones near it.

Discrete-time barrier
---------------------
The simulator integrates ``v+ = v + a dt``, ``q+ = q + v+ dt`` (semi-implicit Euler), so the continuous
condition ``hdot >= -gamma(h)`` does not carry over as is. The filter uses instead a set that is invariant
for these discrete dynamics. Let ``f`` be a convex distance function (``||q_i - q_j||`` for a pair; the
distance from ``q_i`` to a convex zone), ``n = grad f`` (the unit vector away from the other agent or from
the zone's nearest boundary point), ``c = -n . v`` the closing speed (``v`` the relative velocity) and ``A``
the braking capability along ``n`` that the barrier plans with (``2 s a_b`` for a pair, with the share
``s <= 1`` below; ``a_b`` for a static zone; ``a_b`` slightly below ``a_max``). The safe set is::

    S = { f - Ds >= max(c, 0)^2 / (2 A) }           (Ds the protected radius, or the zone margin)

and the constraint imposed for the step is ``c+ <= c*`` with ``c+ = -n . v+`` (``n`` the current one)
and ``c*`` the root of ``c^2 / (2A) + dt c = f - Ds``: linear in the accelerations, ``-n . (a_i - a_j) <=
(c* - c) / dt``, of which agent ``i`` takes half (all of it for a zone). It is

- *invariant*: ``f(q+) >= n . (q+ - q) + f(q) = f - dt c+`` (convexity), so ``f(q+) - Ds >= c+^2 / (2A)``
  when ``c+ <= c*``; and convexity again gives ``-grad f(q+) . v+ <= c+``: the closing speed along the new
  direction is no larger, so the state after the step is in ``S``;
- *feasible* from ``S``: braking at full capability along ``n`` (``a_i = a_b n``) gives ``c+ <= c - A dt``,
  and ``(c - A dt)^2 / (2A) + dt (c - A dt) = c^2 / (2A) - A dt^2 / 2 <= f - Ds``;
- *safe*: ``S`` lies in ``f >= Ds``.

So a pair whose two QPs are feasible at every step never comes closer than ``Ds``, and an agent never gets
closer than the margin to a convex zone, hence (starting outside) never enters its margin; both hold
exactly on whole trajectories, up to the guard bands below. Several constraints of one agent can be jointly
infeasible (an agent squeezed between two others); the filter then applies the full acceleration in the
direction that least violates the worst of them and counts the event (:attr:`SafetyRecord.fallbacks`):
the guarantee then rests on the other agents' halves and is not proved. The pair constraints plan with a share
``s = 1/2`` of the braking (option ``share``), which leaves each agent capability for a second
constraint at the same time: measured on antipodal swaps at 25 m/s and 2.5 m/s^2, ``s = 1`` lost
feasibility in 32-agent swaps, ``s = 1/2`` kept it up to 32 (not at 64).

Zones: the distance to a non-convex zone is not convex (in a notch its nearest point jumps from one
edge to another), so the argument holds for convex zones only. For non-convex ones the filter adds a
constraint for every edge the agent faces (each edge's distance is convex), but the walls of a notch can
still demand more than ``a_max`` together: measured on 79 random star-shaped zones with an agent pulled
straight through them by its goal, 29 runs entered the margin (31 with fallbacks, which are counted).
Convex zones (or a convex decomposition of the zones) are safe. With a jerk bound (below) the filter
uses such a decomposition (:mod:`flocking._pieces`): convex rings whole, the others cut into constrained
Delaunay triangles, one row per (agent, piece) along a supporting line of the piece (the same
one-dimensional barrier as a pair with a static partner; the direction is the one from the piece's
nearest point, the one used in the last step, braking along the velocity, or the mean of the agent's
nearest directions, whichever has the larger barrier, and one direction for all the rows of an agent
wherever one certifies them all, so that they cannot squeeze it). A convex zone is then one row: proved.
An agent in a notch with rows of several pieces can still be squeezed (a fallback): measured on 187
random star-shaped zones with the agent pulled straight through (``J`` reversing ``a_max`` in 0.2-2 s),
3 runs entered the margin (by at most 0.22 m, all after fallbacks); the previous barrier with the same
jerk bounds entered it in 23 of 78, with fallbacks in all 78.

A pair or a zone farther than ``Ds + (c + A dt)^2 / (2A) + dt (c + A dt)``, with ``c`` the largest
possible closing speed after the step (``2 (w + a_max dt)`` with ``w`` the largest deviation of an
agent's velocity from the mean velocity, since ``|v_i - v_j| <= |v_i - vbar| + |v_j - vbar|``), cannot
violate its constraint in the step, so agents only need to see that far (a flock flying together need not
look far; crossing traffic must): the filter finds its own neighbours within
``min(sensor_range, that radius)`` and records in :attr:`SafetyRecord.short_range` the steps where the
sensors do not reach it (the guarantee is then void).

Actuators: :func:`~flocking.actuate` scales the commanded change of velocity by ``k = 1 - exp(-dt/tau)``
(``k = 1`` without lag) and clips the acceleration to ``max_accel`` and the speed to ``max_speed``. The
filter predicts that (the nominal acceleration is ``clip(k u_nom)``) and inverts it (the command for an
acceleration ``a`` is ``v + dt a / k``). For agents with constraints it adds a speed constraint
``v^ . (v + a dt) <= sqrt(vmax^2 - (a_max dt)^2)``, which with ``||a|| <= a_max`` keeps the speed within
``max_speed`` so that the actuator's speed clip never undoes the filter.

Jerk: with a finite ``params.max_jerk`` ``J`` the actuator moves the acceleration from the last applied one
``a_prev`` (:attr:`~flocking.State.accelerations`, sensed as ``Observations.accelerations``; a
neighbour's is assumed broadcast with its state) by at most ``J dt`` per step, so the QP's feasible set
is the intersection of the disk ``||a|| <= a_max`` and the disk ``||a - a_prev|| <= J dt``
(:func:`solve_qp` handles both exactly), and the nominal is predicted through the same clip. Braking can
then no longer start at once, so the barrier is built on the full state ``(q, v, a)`` (a backup, or
high-order, barrier; :mod:`flocking._braking`). Along a unit direction ``m`` a pair is a one-dimensional
discrete system: gap ``s = m . (q_i - q_j) - Ds``, closing speed ``c`` and the contributions ``alpha_i =
-m . a_i``, ``alpha_j = m . a_j`` of the last accelerations. The *braking plan* of each agent ramps its
contribution down by ``delta`` per step to ``min(alpha, -beta)`` and holds it (``beta = share a_b``);
``D`` is the largest closing distance under both plans (in closed form, checked against the plan run step
by step) and the barrier is ``h_m = s - D``. The argument:

- *the plan is always admissible*: from any ``||a_prev|| <= a_max``, moving ``a`` straight towards
  ``a_max m`` raises ``m . a`` by at least ``sqrt((a_max - x) / (2 a_max))`` per unit of length while
  ``x = m . a < beta`` (:func:`~flocking._braking.backup_rate`), and the segment stays in the disk, so
  ``delta = 0.99 rho J dt`` per step, ``rho = sqrt((a_max - beta) / (2 a_max))``, is reachable within
  both disks of the QP (tested on random accelerations and directions);
- *the step constraint is linear and shared*: the state after the step decreases in both new
  contributions, so each agent takes ``alpha_k' <= B_k + lam`` with ``B_k`` its plan's next contribution
  and the same slack ``lam >= 0``, the largest (bisection, rounded down) for which ``h_m >= 0`` after
  the step with the contributions ``min(B_k + lam, what agent k can reach)``; both agents compute the
  same ``lam`` from the same measurements, and any pair of commands within their rows keeps ``h_m >= 0``;
- *feasible from the safe set*: the plan is time-consistent (after one planned step the plan from the new
  state is the rest of the old one) and monotone, so ``h_m >= 0`` now makes ``lam = 0`` feasible;
- *invariant without rotation errors*: ``m`` stays fixed across the step (the projection is linear, so
  no convexity argument is needed), and each pair keeps the direction it used (the filter remembers it)
  unless the current direction ``(q_i - q_j) / |q_i - q_j|`` has a larger ``h``; any direction gives a
  valid certificate, since ``|q_i - q_j| - Ds >= s >= h_m``;
- *safe*: ``h_m >= 0`` gives ``|q_i - q_j| >= Ds``.

So with a jerk bound every agent with a single row (a pair, or an agent and a zone edge) always has a
feasible QP and keeps ``Ds`` (or the margin) on the whole trajectory, with ``|a| <= a_max`` and jerk ``<=
J``. With these per-pair plans (``backup="pair"``) an agent with several rows can still be squeezed (two
neighbours whose plans ask it to brake in opposite directions at once); its QP is then infeasible, the
fallback is used and counted, and the guarantee is not proved (the common stop backup below closes it).
With them the speed row (below) can also conflict with a plan that brakes along the velocity of an agent
at ``max_speed``. Measured on random two-, three- and six-agent encounters (``J`` reversing ``a_max`` in
0.2-2 s; the hypothesis tests): no fallback. The previous barrier (a worst-case ramp ``T = 2 a_max / J``
added to the braking distance, which the jerk disk could not always follow) fell back in 29 of 200
two-agent and 60 of 150 three-agent runs, and 2,417 times in a swap of 64 PAVs.

Common stop backup (``backup="stop"``, the default ``"auto"`` with a finite ``max_speed``): the rows of
*every* pair and zone piece are instead barriers under one manoeuvre per agent, a linear jerk-limited stop
``a+ = p a - q v`` (:mod:`flocking._backup`, where the argument is): linear, so along any direction a
pair's relative motion under both backups is a 1-D system with a closed-form largest closing distance, and
time-consistent, so the backup command of an agent satisfies all of its rows at once, whatever their
number and directions, and lies in both disks of its QP. The QP of an agent in the safe set is then never
infeasible for lack of a common point: squeezes between neighbours, or in a notch between zone pieces, are
covered. The speed row keeps agents within the speed ``v_row`` the backup's bounds are proved from (0.9
``max_speed`` for the presets); agents whose nominal would exceed it get a QP too, and where the speed row
cannot be met with the others the filter flies the backup command (counted in
:attr:`SafetyRecord.backups`, not a fallback), which keeps ``|v| <= max_speed``. What remains outside the
proof: starts outside the safe set (:meth:`SafetyFilter.check`, with the agents faster than ``v_row`` in
:attr:`Feasibility.fast_agents`), rows beyond the cap ``k``, sensors shorter than the reach (the stop
backup closes about ``11 c`` metres at a closing speed ``c`` for the PAV preset, more than the per-pair
plans' ``c^2 / (2 a_max)`` below about 65 m/s), and rounding on the boundary (a tolerance of 1e-12 of the
gap's scale, well within the guard bands). Measured (``python -m evaluation.backup_compare``, PAV preset,
stop against the per-pair plans): no fallback and no observation outside the safe set in any encounter (2
fallbacks and 28 such observations in circle-64 with the pair plans), no loss of separation, every PAV
arrives, minimum separation 97-134 m (61-94 m), extra time -16 % to +12 % (circle-8 204 s against 217 s,
circle-64 470 s against 421 s); on the settled jittered 1e4 lattice of :mod:`evaluation.safety_benchmark`,
whose start is outside the stop backup's safe set, 139 fallbacks in 50 steps (1,080), none after the first
20 steps, but the backup's rows bind for 64 % of the agents and the run takes 3.9-4.6 times as long (two
runs on a loaded machine).

Sensor errors: with ``position_error`` ``e_p`` and ``velocity_error`` ``e_v`` (bounds on the error of each
measured relative position and velocity) the filter plans with ``Ds + e_p`` (and the margin ``+ e_p``) and
every closing speed ``+ e_v``. Along a fixed direction the true gap is then at least the planned one and
the true closing speed at most the planned one, and the barrier grows with the gap and shrinks with the
closing speed, so each agent's own bounds are no looser than those of the true state (the shared slack
computed from the true state is at least either agent's). Pairs beyond the flocking range (which the
sensors report only within ``r``) are taken from the broadcast states (``Observations.positions``,
``velocities``), which both agents see alike.

The two agents of a noisy pair (``Observations.mutual`` false, each measuring the other on its own)
measure different directions, while the shared argument needs one. With the jerk bound the filter covers
the difference in the barrier's margin. A measured relative position within ``e_p`` of the true ``x``
points within ``phi = asin(e_p / |x|)`` of it, and ``|x| >= rho - e_p`` for the measured distance
``rho``. So both agents' directions lie within ``phi`` of ``x`` (``phi = pi`` where ``rho <= 2 e_p``),
and within ``theta = 2 phi`` of each other. Along the other agent's direction:

- the gap differs by at most ``|x| (1 - cos phi) <= (rho + e_p) (1 - cos phi)``: both projections of
  ``x`` lie in ``[|x| cos phi, |x|]``;
- the closing speed differs by at most ``theta |w| <= theta (|w~| + e_v)`` (``w`` the relative
  velocity, ``w~`` the measured one);
- each agent's acceleration in the step projects differently by at most ``theta a_max``. Over the step
  this adds at most ``2 theta a_max dt`` to the closing speed after it (the step takes ``c' = c + dt
  (alpha_i' + alpha_j')``, ``s' = s - dt c'``), which is added to the closing speed now.

Each noisy row adds these to its gap and closing-speed errors. Then its gap and closing speed are no
better than the true ones along the other agent's direction as well.

Not covered:

- the shift of the slack itself: each agent's last contribution, from which its plan starts, also
  differs by up to ``theta a_max`` between the two directions;
- a direction remembered from an earlier step, which can lie farther from the current one;
- the free-row test, which is made along the agent's own direction.

The bounds are absolute. For Gaussian noise, :func:`flocking.scenarios.with_sensor_noise` derives them
at ``k`` standard deviations, which makes the guarantee a probabilistic one.

Measured: random three-agent encounters with errors uniform in disks of 0.1-2 m and 0.1-2 m/s keep the
protected radius, and so do two and three agents with errors uniform within the ``k``-sigma bounds
(the hypothesis tests).

Dense swaps (``python -m evaluation.safety_benchmark --swaps 32 64``: 300 m circle, 25 m/s, 2.5 m/s^2,
protected radius 15 m, no jerk bound): 32 agents keep separation without fallbacks; 64 lose it (35 pairs,
closest 11.4 m, 963 fallbacks). The ``fallback="brake"`` option (an infeasible agent brakes towards a
stop, the manoeuvre every agent can always fly) is worse on its own (45 pairs, closest 1.7 m): braking
helps only inside a barrier that plans with it for every agent, which this filter does not do yet.

Guard bands: braking uses ``a_b = (1 - 1e-3) a_max`` while the QP allows ``(1 - 1e-9) a_max``, and the
barrier keeps ``Ds (1 + 1e-6) + 1e-6`` (the same for the margin: at least a micrometre, so that the
direction to a vertex is well conditioned), so that rounding cannot push a state out of ``S`` by more than the
slack.

Deadlocks: when a pair constraint is violated by the nominal and the approach is within 15 degrees of
head-on (relative velocity, or for agents nearly at rest the nominal itself, pointing at the neighbour),
and also when a slow agent (speed below ``a_max`` times 1 s) has its goal beyond a neighbour closer than
the flocking range ``r``, within 15 degrees (the flocking potential's own face-to-face equilibrium, which
the barrier never sees), the nominal gets a lateral bias to the right of the direction to the neighbour
(``bias * a_max`` in the horizontal plane): both agents of a head-on pair turn right, and symmetric swaps
turn into a roundabout. The flocking terms (and so ``c_d``'s joining and leaving of flocks) are otherwise
untouched: a safe nominal is returned exactly.

Solver: each agent keeps its ``k`` most demanding constraints (smallest bound ``b``; constraints with
``b >= a_max`` can never bind and are dropped first; the count of others left out is recorded) plus the speed
constraint. A command that breaks a row left out sends its agent back to a QP with every row it has, so the
cap ``k`` bounds the batch's width, never the guarantee (before that check, circle-64 at the PAV preset
left the safe set in 8 constraint-steps with ``k = 6``). The QP is solved exactly by enumerating its active
sets (at most ``dim`` planes, or the disk and at most ``dim - 1`` planes) in a batch over all agents whose
nominal is not safe; the candidate closest to the nominal among the feasible ones is the optimum (the
problem is strictly convex).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._backup import StopPlan
from ._braking import JerkPlan
from ._pairrows import _DISK, _reach
from ._pieces import ZonePieces
from ._qp import _clip, _least_violation, _norms, solve_qp
from ._zonerows import _ZoneRows
from .errors import FlockingError, InvalidParameterError
from .neighbours import select_neighbours
from .obstacles import Obstacles
from .params import Params
from .sim import Observations
from .state import State

__all__ = [
    "Feasibility",
    "InfeasibleStartError",
    "SafetyFilter",
    "SafetyOutput",
    "SafetyRecord",
    "solve_qp",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

_ON_CHOICES = ("record", "raise")
_FALLBACK_CHOICES = ("least-violation", "brake")
_BACKUP_CHOICES = ("auto", "stop", "pair")


class InfeasibleStartError(FlockingError, ValueError):
    """Agents start where the acceleration bound cannot keep them safe (and ``on_infeasible="raise"``)."""


@dataclass
class SafetyRecord:
    """Counts that a :class:`SafetyFilter` accumulates over the steps it filters (reset with :meth:`reset`).

    Attributes
    ----------
    steps : int
        Steps filtered.
    changed : int
        Agent-steps whose command was changed.
    fallbacks : int
        Agent-steps whose QP was infeasible (the full acceleration that least violates the worst constraint).
    infeasible_pairs, infeasible_zones : int
        Constraint-steps of a pair (counted once per agent) or an agent and a zone found outside the
        safe set: inside each other's braking distance, or within braking distance of a zone's margin.
    dropped : int
        Constraints beyond the cap ``k`` of an agent that could bind and were left out of its first QP
        (each is checked against the command; an agent whose command breaks one is solved again with
        all its rows).
    short_range : int
        Steps where the sensor range was shorter than the distance the guarantee needs.
    backups : int
        Agent-steps that flew the common stop backup's command (``backup="stop"``) because their QP,
        with its speed row, had no solution: the command satisfies every pair and zone row (proved), so
        these are not fallbacks.
    """

    steps: int = 0
    changed: int = 0
    fallbacks: int = 0
    infeasible_pairs: int = 0
    infeasible_zones: int = 0
    dropped: int = 0
    short_range: int = 0
    backups: int = 0

    def reset(self) -> None:
        """Set every count to zero."""
        for name in self.__dataclass_fields__:
            setattr(self, name, 0)


@dataclass(frozen=True)
class SafetyOutput:
    """The result of :meth:`SafetyFilter.filter` for one step.

    Attributes
    ----------
    accelerations : (n, dim) ndarray
        The accelerations to apply, ``||a|| <= max_accel``.
    changed : (n,) bool ndarray
        Agents whose nominal acceleration was not safe and was changed.
    fallback : (n,) bool ndarray
        Agents whose QP was infeasible.
    infeasible_pairs, infeasible_zones, dropped : int
        As in :class:`SafetyRecord`, for this step.
    short_range : bool
        Whether the sensors did not reach as far as the guarantee needs.
    """

    accelerations: FloatArray
    changed: NDArray[np.bool_]
    fallback: NDArray[np.bool_]
    infeasible_pairs: int
    infeasible_zones: int
    dropped: int
    short_range: bool


@dataclass(frozen=True)
class Feasibility:
    """Where a state lies outside the filter's safe set (:meth:`SafetyFilter.check`).

    Attributes
    ----------
    pairs : (p, 2) int ndarray
        Rows ``(i, j)``, ``i < j``, of the pairs inside each other's braking distance (or closer than the
        protected radius).
    zone_agents : (z,) int ndarray
        Rows of the agents inside a zone, or within braking distance of its margin.
    fast_agents : (f,) int ndarray
        With the common stop backup (``backup="stop"``), rows of the agents faster than the speed its
        bounds are proved from (:attr:`flocking._backup.StopPlan.v_row`, 0.9 ``max_speed`` for the presets)
        or accelerating beyond ``max_accel``.
    """

    pairs: IntArray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.intp))
    zone_agents: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    fast_agents: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    @property
    def count(self) -> int:
        """Number of infeasible pairs plus infeasible agents near zones and too fast agents."""
        return len(self.pairs) + len(self.zone_agents) + len(self.fast_agents)


def _positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InvalidParameterError(f"`{name}` must be finite and {kind}, but found {value!r}.")
    return value


class SafetyFilter(_ZoneRows):
    """Decentralised safety filter of the autopilot (see the module docstring for the argument).

    Parameters
    ----------
    protected_radius : float
        No two agents may come closer than this, > 0.
    zones : Obstacles, iterable of zones or None, keyword-only
        The no-fly zones (see :class:`~flocking.Obstacles`); ``None`` means none.
    zone_margin : float, keyword-only
        Agents keep at least this distance from every zone, >= 0.
    k : int, keyword-only
        Most constraints in an agent's first QP (the most demanding ones), >= 1 (default 6); an agent whose
        command breaks one left out is solved again with all of them.
    bias : float, keyword-only
        Strength of the right-hand tie-break as a fraction of ``max_accel``, in ``[0, 1]`` (default 0.5).
    on_infeasible : str, keyword-only
        ``"record"`` (default): count states outside the safe set in :attr:`record`; ``"raise"``: raise
        :class:`InfeasibleStartError` as well.
    fallback : str, keyword-only
        What an agent whose QP is infeasible does: ``"least-violation"`` (default) the full acceleration
        that least violates the worst of its constraints; ``"brake"`` brake towards a stop (``-v / dt``
        clipped to ``max_accel``, within the jerk bound), the manoeuvre every agent can always fly, so
        that agents in conflict all slow down together (measured in the module docstring).
    backup : str, keyword-only
        The barrier with a jerk bound: ``"stop"`` the common stop backup of every agent
        (:mod:`flocking._backup`; needs a finite ``max_speed``), under which the QP of every agent in
        the safe set is feasible whatever its number of rows; ``"pair"`` the per-pair braking plans
        (:mod:`flocking._braking`), under which an agent with several rows can be squeezed (a fallback);
        ``"auto"`` (default) ``"stop"`` when ``params.max_speed`` is finite, ``"pair"`` otherwise.

    position_error, velocity_error : float, keyword-only
        Bounds on the error of each sensed relative position and velocity of a neighbour (and of the
        agent's own position and velocity against the zones), >= 0 (default 0: exact sensors). The
        filter plans with the protected radius and the zone margin inflated by `position_error` and every
        closing speed by `velocity_error`, the worst the sensors can hide (module docstring, "Sensor
        errors").

    Attributes
    ----------
    record : SafetyRecord
        Counts accumulated over the filtered steps.

    Raises
    ------
    InvalidParameterError
        If an option is out of range.

    Examples
    --------
    Two agents 10 m apart closing at 8 m/s with a 2 m protected radius and 2 m/s^2 (a braking distance of
    8 m): the filter brakes.

    >>> from flocking import Params
    >>> f = SafetyFilter(2.0)
    >>> q = np.array([[0.0, 0.0], [10.0, 0.0]])
    >>> v = np.array([[4.0, 0.0], [-4.0, 0.0]])
    >>> pairs = np.array([0]), np.array([1])
    >>> obs = Observations(q, v, q, *pairs, q[[1]] - q[[0]], v[[1]] - v[[0]], True)
    >>> out = f.filter(obs, np.zeros((2, 2)), Params(max_accel=2.0))
    >>> out.changed.tolist(), bool(out.accelerations[0, 0] < 0.0)
    ([True, True], True)
    """

    def __init__(
        self,
        protected_radius: float,
        /,
        *,
        zones: Obstacles | Iterable[Any] | None = None,
        zone_margin: float = 0.0,
        k: int = 6,
        bias: float = 0.5,
        share: float = 0.5,
        on_infeasible: str = "record",
        fallback: str = "least-violation",
        position_error: float = 0.0,
        velocity_error: float = 0.0,
        backup: str = "auto",
    ) -> None:
        self.protected_radius = _positive("protected_radius", protected_radius)
        self.zone_margin = _positive("zone_margin", zone_margin, allow_zero=True)
        if zones is None or isinstance(zones, Obstacles):
            self.obstacles = zones
        else:
            self.obstacles = Obstacles(zones)
        if self.obstacles is not None and self.obstacles.n_zones == 0:
            self.obstacles = None
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise InvalidParameterError(f"`k` must be a positive integer, but found {k!r}.")
        self.k = int(k)
        self.bias = _positive("bias", bias, allow_zero=True)
        if self.bias > 1.0:
            raise InvalidParameterError(f"`bias` must be in [0, 1], but found {bias!r}.")
        self.share = _positive("share", share)
        if self.share > 1.0:
            raise InvalidParameterError(f"`share` must be in (0, 1], but found {share!r}.")
        if on_infeasible not in _ON_CHOICES:
            valid = ", ".join(repr(c) for c in _ON_CHOICES)
            raise InvalidParameterError(
                f"`on_infeasible` must be one of {valid}, but found {on_infeasible!r}."
            )
        self.on_infeasible = on_infeasible
        if fallback not in _FALLBACK_CHOICES:
            valid = ", ".join(repr(c) for c in _FALLBACK_CHOICES)
            raise InvalidParameterError(f"`fallback` must be one of {valid}, but found {fallback!r}.")
        self.fallback = fallback
        if backup not in _BACKUP_CHOICES:
            valid = ", ".join(repr(c) for c in _BACKUP_CHOICES)
            raise InvalidParameterError(f"`backup` must be one of {valid}, but found {backup!r}.")
        self.backup = backup
        self.position_error = _positive("position_error", position_error, allow_zero=True)
        self.velocity_error = _positive("velocity_error", velocity_error, allow_zero=True)
        self.record = SafetyRecord()
        self._plans: tuple[tuple[float | None, ...], JerkPlan | StopPlan] | None = None
        # (n, sorted keys i * n + j, directions): the pair directions certified in the last step
        self._zone_memory: tuple[int, NDArray[np.int64], FloatArray] | None = None
        self._pieces: ZonePieces | None = None
        self._memory: tuple[int, NDArray[np.int64], FloatArray] | None = None
        self._predicted: FloatArray | None = None  # positions after the last filtered step
        self._ids: NDArray[np.int64] | None = None  # the agents' ids in the last filtered step's rows
        # guard bands (module docstring)
        self._ds = self.protected_radius * (1.0 + 1e-6) + 1e-6 + self.position_error
        self._margin = self.zone_margin * (1.0 + 1e-6) + 1e-6 + self.position_error

    def __repr__(self) -> str:
        return (
            f"SafetyFilter({self.protected_radius}, zones={self.obstacles!r}, "
            f"zone_margin={self.zone_margin}, k={self.k})"
        )

    def replace(self, **changes: Any) -> SafetyFilter:
        """A new filter with this one's options except `changes` (keyword arguments of the constructor,
        ``protected_radius`` included); its :attr:`record` and remembered directions start empty.

        Raises
        ------
        InvalidParameterError
            For an option the constructor does not take, or a value out of range.

        Examples
        --------
        >>> SafetyFilter(2.0, k=4).replace(backup="pair").k
        4
        """
        options = {
            "protected_radius": self.protected_radius,
            "zones": self.obstacles,
            "zone_margin": self.zone_margin,
            "k": self.k,
            "bias": self.bias,
            "share": self.share,
            "on_infeasible": self.on_infeasible,
            "fallback": self.fallback,
            "position_error": self.position_error,
            "velocity_error": self.velocity_error,
            "backup": self.backup,
        }
        unknown = sorted(set(changes) - set(options))
        if unknown:
            valid = ", ".join(options)
            raise InvalidParameterError(f"`replace` takes the options {valid}, but found {unknown!r}.")
        options.update(changes)
        return SafetyFilter(options.pop("protected_radius"), **options)

    # ------------------------------------------------------------------------------------------------
    # constraints

    # ------------------------------------------------------------------------------------------------
    # the filter

    def filter(self, observations: Observations, nominal: FloatArray, params: Params, /) -> SafetyOutput:
        """The safe accelerations nearest to the `nominal` ones (the accelerations the actuators would apply).

        Parameters
        ----------
        observations : Observations
            What the sensors report (stage 2).
        nominal : (n, dim) ndarray
            The nominal accelerations; those beyond ``max_accel`` are first clipped as the actuators would.
        params : Params
            Supplies ``dt``, ``max_accel`` (must be finite), ``max_speed`` and the sensor range.

        Returns
        -------
        SafetyOutput
            The accelerations and what the filter did.

        Raises
        ------
        InvalidParameterError
            If ``params.max_accel`` is infinite.
        InfeasibleStartError
            With ``on_infeasible="raise"``, if a pair or an agent near a zone is outside the safe set.

        Time complexity: O(n log n + m) for the constraints, O(n' C(k + 1, dim)) for the n' agents whose
        nominal is not safe.
        """
        a_max, _, disk = self._limits(params)
        o = observations
        q, v = o.positions, o.velocities
        n, dim = q.shape
        self._remap_memory(q, o.ids)
        nominal = np.asarray(nominal, dtype=np.float64)
        previous = np.zeros((n, dim)) if o.accelerations is None else o.accelerations
        step = params.max_jerk * params.dt
        a0 = self._applied(nominal, previous, params)
        vmax = float(_norms(v).max()) if n else 0.0
        agent, g, b, dv, dist, infeasible_pairs, short = self._pair_rows(o, params)
        n_pairs = len(agent)
        za, zg, zb, zout = self._zone_rows(q, v, params, vmax, previous)
        infeasible_zones = int(zout.sum())
        if self.on_infeasible == "raise" and (infeasible_pairs or infeasible_zones):
            raise InfeasibleStartError(
                f"{infeasible_pairs} pair observations and {infeasible_zones} agent-zone pairs are inside "
                f"their braking distance (`protected_radius` {self.protected_radius}, `zone_margin` "
                f"{self.zone_margin}, `max_accel` {a_max})."
            )
        agent = np.concatenate([agent, za])
        g = np.concatenate([g, zg])
        b = np.concatenate([b, zb])
        violated = np.einsum("md,md->m", g, a0[agent]) > b
        push = self._tie_break(o, params, a0, agent[:n_pairs], g[:n_pairs], violated[:n_pairs], dv, dist)
        # constraints that can never bind are dropped
        binding = b < a_max
        agent, g, b, violated = agent[binding], g[binding], b[binding], violated[binding]
        pushed = push.any(axis=1)
        nominal_b = a0
        if pushed.any():
            nominal_b = self._applied(a0 + push, previous, params)
            violated = np.einsum("md,md->m", g, nominal_b[agent]) > b
        need = np.zeros(n, dtype=bool)
        need[agent[violated]] = True
        plan = self._plan(params) if math.isfinite(params.max_jerk) else None
        stop = plan if isinstance(plan, StopPlan) else None
        if stop is not None:  # the backup is admissible from speeds within v_row (flocking._backup)
            need |= _norms(v + params.dt * nominal_b) > stop.v_row
        result = a0.copy()
        fallback = np.zeros(n, dtype=bool)
        dropped = backups = 0
        rows = np.flatnonzero(need)
        if len(rows):
            mine = need[agent]
            agent, g, b = agent[mine], g[mine], b[mine]
            order = np.lexsort((b, agent))
            agent, g, b = agent[order], g[order], b[order]
            start = np.searchsorted(agent, agent, side="left")
            rank = np.arange(len(agent)) - start
            keep = rank < self.k
            dropped = int((~keep).sum())
            slot = np.full(n, -1, dtype=np.intp)
            slot[rows] = np.arange(len(rows))
            vmax_p = params.max_speed if stop is None else stop.v_row

            def solve(
                at: IntArray, sel: NDArray[np.bool_], width: int
            ) -> tuple[FloatArray, NDArray[np.bool_], int]:
                """The QP of the agents ``rows[at]`` over their rows ``sel`` (at most `width` each, ranked
                as kept), with the speed row: commands, fallbacks, stop backups flown."""
                here = np.full(len(rows), -1, dtype=np.intp)
                here[at] = np.arange(len(at))
                ra, rr = here[slot[agent[sel]]], rank[sel]
                gk = np.zeros((len(at), width + 1, dim))
                bk = np.full((len(at), width + 1), np.inf)
                gk[ra, rr] = g[sel]
                bk[ra, rr] = b[sel]
                if math.isfinite(vmax_p) and vmax_p > 2.0 * a_max * params.dt:
                    vr = v[rows[at]]
                    speed = _norms(vr)
                    moving = speed > 0.0
                    limit = math.sqrt(vmax_p**2 - (a_max * params.dt) ** 2)
                    gk[moving, width] = vr[moving] / speed[moving, None]
                    bk[moving, width] = (limit - speed[moving]) / params.dt
                prev = previous[rows[at]]
                u, ok = solve_qp(nominal_b[rows[at]], gk, bk, disk, centre=prev, step=step * _DISK)
                bad = np.flatnonzero(~ok)
                flown = 0
                if len(bad) and stop is not None:  # the backup command satisfies every row but the speed's
                    cmd = stop.command(v[rows[at[bad]]], prev[bad])
                    tol = 1e-9 * a_max
                    rows_ok = np.einsum("mkd,md->mk", gk[bad, :width], cmd) <= bk[bad, :width] + tol
                    fits = rows_ok.all(axis=1)
                    fits &= _norms(cmd) <= disk + tol
                    fits &= _norms(cmd - prev[bad]) <= step * _DISK + tol
                    u[bad[fits]] = _clip(cmd[fits], disk)
                    flown = int(fits.sum())
                    bad = bad[~fits]
                if len(bad) and self.fallback == "brake":
                    u[bad] = self._applied(_clip(-v[rows[at[bad]]] / params.dt, disk), prev[bad], params)
                elif len(bad):
                    u[bad] = _least_violation(gk[bad], bk[bad], disk, prev[bad], step * _DISK)
                failed = np.zeros(len(at), dtype=bool)
                failed[bad] = True
                return u, failed, flown

            u, failed, backups = solve(np.arange(len(rows)), keep, self.k)
            if dropped:
                # a row left out of an agent's QP may still bind: where the command breaks one, the agent
                # is solved again with every row it has, so the cap never costs the guarantee
                at = slot[agent[~keep]]
                over = np.einsum("md,md->m", g[~keep], u[at]) > b[~keep] + 1e-9 * a_max
                if over.any():
                    redo = np.unique(at[over])
                    mine = np.zeros(len(rows), dtype=bool)
                    mine[redo] = True
                    wide = int(rank[mine[slot[agent]]].max()) + 1
                    u[redo], failed[redo], flown = solve(redo, mine[slot[agent]], wide)
                    backups += flown
            fallback[rows[failed]] = True
            result[rows] = u
        result[pushed & ~need] = nominal_b[pushed & ~need]
        self._predicted = q + params.dt * (v + params.dt * result)  # where the agents will be
        changed = need | pushed
        out = SafetyOutput(
            result, changed, fallback, infeasible_pairs, infeasible_zones, dropped, bool(short)
        )
        rec = self.record
        rec.steps += 1
        rec.changed += int(changed.sum())
        rec.fallbacks += int(fallback.sum())
        rec.infeasible_pairs += infeasible_pairs
        rec.infeasible_zones += infeasible_zones
        rec.dropped += dropped
        rec.short_range += int(short)
        rec.backups += backups
        return out

    def commands(self, observations: Observations, commands: FloatArray, params: Params, /) -> FloatArray:
        """The pipeline hook: velocity commands whose accelerations, through :func:`~flocking.actuate`, are
        the filter's safe ones; commands whose nominal is safe are returned unchanged.

        Parameters
        ----------
        observations : Observations
            What the sensors report.
        commands : (n, dim) ndarray
            The autopilot's velocity commands ``v + dt u_nom``.
        params : Params
            As :meth:`filter`.

        Returns
        -------
        (n, dim) ndarray
            Velocity commands.
        """
        v = observations.velocities
        dt = params.dt
        lag = -math.expm1(-dt / params.tau) if params.tau > 0.0 else 1.0
        nominal = (commands - v) * (lag / dt)  # what the actuators would apply, before the clip
        out = self.filter(observations, nominal, params)
        if not out.changed.any():
            return commands
        result = commands.copy()
        rows = out.changed
        result[rows] = v[rows] + out.accelerations[rows] * (dt / lag)
        return result

    def check(self, state: State, params: Params, /) -> Feasibility:
        """The pairs and the agents that start outside the safe set, including agents inside a zone.

        Parameters
        ----------
        state : State
            The agents.
        params : Params
            Supplies ``max_accel`` and ``dt``.

        Returns
        -------
        Feasibility
            The pairs inside each other's braking distance and the agents inside a zone or within braking
            distance of its margin.

        Raises
        ------
        InfeasibleStartError
            With ``on_infeasible="raise"``, if any.
        """
        a_max, brake, _ = self._limits(params)
        ds = self._ds
        q, v, acc = state.positions, state.velocities, state.accelerations
        vmax = float(_norms(v).max()) if state.n else 0.0
        jerk = math.isfinite(params.max_jerk)
        if jerk:
            need = self._plan(params).reach(2.0 * vmax, ds) * (1.0 + 1e-9)
        else:
            need = _reach(2.0 * vmax, ds, 2.0 * brake * self.share, 0.0) * (1.0 + 1e-9)
        i, j = select_neighbours(q, need) if state.n else (np.zeros(0, np.intp),) * 2
        dq, dv = q[i] - q[j], v[i] - v[j]
        dist = _norms(dq)
        if jerk:
            unit = dq / np.where(dist > 0.0, dist, 1.0)[:, None]
            h = self._jerk_pair_barrier(self._plan(params), unit, dq, dv, acc[i], acc[j])
            bad = h - ds < -1e-9 * max(1.0, self.protected_radius)
        else:
            c = -np.divide(np.einsum("md,md->m", dq, dv), dist, out=np.zeros(len(i)), where=dist > 0)
            closing = np.maximum(c, 0.0)
            bad = dist - ds < closing**2 / (4.0 * brake * self.share)
        pairs = np.column_stack([i[bad], j[bad]]).astype(np.intp)
        zone_agents = np.zeros(0, dtype=np.intp)
        if self.obstacles is not None and state.n:
            inside = self.obstacles.contains(q).any(axis=1)
            za, _, _, zout = self._zone_rows(q, v, params, vmax, acc)
            zone_agents = np.union1d(np.flatnonzero(inside), za[zout]).astype(np.intp)
        fast_agents = np.zeros(0, dtype=np.intp)
        if jerk and isinstance(self._plan(params), StopPlan) and state.n:
            plan = self._plan(params)
            assert isinstance(plan, StopPlan)
            fast = (_norms(v) > plan.v_row) | (_norms(acc) > a_max)
            fast_agents = np.flatnonzero(fast).astype(np.intp)
        result = Feasibility(pairs, zone_agents, fast_agents)
        if self.on_infeasible == "raise" and result.count:
            raise InfeasibleStartError(
                f"{len(pairs)} pairs start inside each other's braking distance and {len(zone_agents)} "
                f"agents inside a zone or its margin's braking distance, {len(fast_agents)} agents too fast "
                f"for the stop backup (first pairs {pairs[:5].tolist()}, agents {zone_agents[:5].tolist()}, "
                f"{fast_agents[:5].tolist()})."
            )
        return result
