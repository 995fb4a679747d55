"""The control terms that the autopilot adds to the flocking control ``u_i``, in one place.

Each term is a :class:`~flocking.ControlTerm`: a callable ``(observations, params) -> (n, dim)``
accelerations, built on the model's functions (:func:`~flocking.sigma_norm`, :func:`~flocking.bump` and
``sigma_1``, the sigma-gradient :func:`~flocking.sigma_grad` with ``eps = 1``):

- :class:`Migration`: Olfati-Saber's bounded navigational feedback towards each agent's current goal;
- :class:`RouteFollowing`: the same feedback towards a gamma-agent on each agent's route, which holds the
  legs (the route following of the vehicle presets);
- :class:`ZoneRepulsion`: Olfati-Saber's beta-agent repulsion from no-fly zones.

The coming safety layer (a filter on the commanded accelerations) belongs here too.

The terms are also importable from where they were first written (``flocking.routes.Migration``,
``flocking.obstacles.ZoneRepulsion``) and from :mod:`flocking`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import gain, unit_interval
from ._checks import gain as _gain
from .errors import InvalidParameterError, InvalidStateError
from .model import bump, sigma_grad, sigma_norm
from .params import Params
from .sim import Observations

if TYPE_CHECKING:
    from .obstacles import Obstacles
    from .routes import Routes
    from .tiebreak import RightHandRule

__all__ = [
    "Migration",
    "RouteFollowing",
    "ZoneRepulsion",
]

FloatArray = NDArray[np.float64]


#: A :class:`RouteFollowing` with ``yield_to`` yields fully once an agent is blocked to half the
#: degree (``w = min(1, YIELD_GAIN * blocked)``): agents on the ring of a stalled antipodal swap are
#: blocked to a degree of about 0.59 (their neighbours on the ring sit beside them, not ahead).
YIELD_GAIN = 2.0


def _sigma_1(z: ArrayLike, /) -> FloatArray:
    """``sigma_1(z) = z / sqrt(1 + ||z||^2)`` of vectors along the last axis: :func:`~flocking.sigma_grad`
    with ``eps = 1``, a bounded (norm < 1) version of `z`."""
    return sigma_grad(z, eps=1.0)


class Migration:
    """Olfati-Saber's bounded navigational feedback towards each agent's current goal, a control term.

    ``u_i = -c1 sigma_1(q_i - q_goal_i) - c2 p_i`` with ``sigma_1(z) = z / sqrt(1 + ||z||^2)``: a pull of
    at most `c1` towards the goal (linear within about 1 m of it) and a velocity damping `c2`, so that a
    lone agent cruises at ``c1 / c2`` and settles on its leg instead of orbiting. It replaces the model's
    linear term, which must be off (``Params.c1 == 0``).

    Parameters
    ----------
    c1 : float, keyword-only
        Largest pull in m/s^2, >= 0.
    c2 : float, keyword-only
        Velocity damping in 1/s, > 0.

    Raises
    ------
    InvalidParameterError
        If a gain is out of range, or (when called) ``params.c1`` is not 0.

    Examples
    --------
    >>> term = Migration(c1=1.0, c2=0.2)
    >>> term.cruise_speed
    5.0
    """

    def __init__(self, *, c1: float, c2: float) -> None:
        self.c1 = gain("c1", c1)
        self.c2 = gain("c2", c2, positive=True)

    def __repr__(self) -> str:
        return f"Migration(c1={self.c1}, c2={self.c2})"

    @property
    def cruise_speed(self) -> float:
        """Speed of a lone agent far from its goal, ``c1 / c2``."""
        return self.c1 / self.c2

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray:
        """The accelerations (n, dim) towards the agents' current goals."""
        if params.c1 != 0.0:
            raise InvalidParameterError(
                "Migration replaces the linear migration term: use Params(c1=0.0), "
                f"but found c1={params.c1!r}."
            )
        towards = _sigma_1(observations.positions - observations.targets)
        return -self.c1 * towards - self.c2 * observations.velocities


class RouteFollowing:
    """Route following that holds the legs: Olfati-Saber's navigational feedback towards a gamma-agent
    on each agent's route, a control term for vehicles with bounded acceleration.

    Why not :class:`Migration`: its damping ``-c2 p`` acts on the whole velocity, so a velocity across
    the new leg after a corner decays only at ``c2`` (0.056 1/s for the PAV preset, an 18 s time
    constant; and the actuators' lag applies ``1 - exp(-dt / tau)`` of each command, 0.22 for the PAV
    preset at its 0.25 s step, so some 80 s): a 45 degree corner at 30 m/s overshot the leg by 1.1 km.
    Olfati-Saber's (2006) Algorithm 2 steers towards a *gamma-agent* ``(q_r, p_r)``, a moving
    reference, with ``-c1 sigma_1(q_i - q_r) - c2 (p_i - p_r)``: the damping acts on the velocity
    *error*. Here the gamma-agent of agent ``i`` is the point ``q_r`` `lookahead` metres ahead, along
    its route, of its foot point on its current leg (:meth:`Routes.lookahead`; over the corner onto
    the next leg when the current one ends sooner), and the position feedback is carried by the
    reference velocity, which points at it at the cruise speed ``v``::

        p_r = v sigma_1((q_r - q_i) / 1 m),    a_i = clip(k (p_r - p_i), a_turn)

    (``sigma_1`` makes ``p_r`` vanish smoothly at the goal; 1 m, as Olfati-Saber's ``sigma_1``). This
    is lookahead ("line-of-sight", pure-pursuit) guidance. Near a straight leg at cross-track error
    ``e`` the heading error is ``e / L`` for a lookahead ``L``, so ``e' = -v e / L`` once the velocity
    follows ``p_r``, and with the velocity loop ``e'' + k e' + (k v / L) e = 0``. The gains are derived
    from the vehicle's turn:

    - ``a_turn``, the largest acceleration applied, is the migration's pull ``c1`` (0.57 ``max_accel``
      for the PAV preset, 1.68 m/s^2; :func:`flocking.vehicles.physics`), so the headroom argument
      there still holds: the lattice and the right-hand rule keep their shares of ``max_accel``;
    - the turn radius ``R = v^2 / a_turn`` (536 m for the PAV preset) is the lookahead ``L``: the
      reference turns onto the next leg a distance ``R`` before the corner, as a fly-by waypoint's turn
      anticipation ``R tan(theta / 2)`` does at a right angle (earlier than it at smaller turns, whose
      cut is then shallower, and within ``L`` of the corner at any angle);
    - ``k = 4 v / L = 4 a_turn / v`` (0.22 1/s for the PAV preset) makes the loop critically damped
      (``zeta = sqrt(k L / (4 v)) = 1``): no overshoot of the leg in the linear range, and the velocity
      loop (``1 / k``, 4.5 s) is slower than the vehicle's response (``tau``, 1 s).

    Yielding to the right-hand rule (`yield_to`): an agent blocked by its neighbours to the degree
    ``w_i`` in ``[0, 1]`` of :meth:`RightHandRule.blocked <flocking.RightHandRule.blocked>` gets
    ``(1 - w_i) a_i + w_i m_i`` with ``m_i`` the :class:`Migration` of the same cruise and pull
    (``c1 = a_turn``, ``c2 = a_turn / v``): a blocked agent seeks its goal as before and lets the rule's
    roundabout form, where the cross-track feedback (up to ``a_turn``, against the rule's 0.5
    ``max_accel`` before the lag) would pull it back onto its leg into the jam (measured: antipodal
    swaps of 32 and 64 PAVs stalled with 0 % arrived without it, as with :class:`Migration` they
    all arrived). Agents making progress have ``w_i = 0`` and follow their legs.

    The term returns ``a_i / lag`` with ``lag = 1 - exp(-dt / tau)`` (1 without lag): the actuators
    (:func:`~flocking.actuate`) apply ``lag`` of a command, so the applied acceleration is ``a_i``, at
    most ``a_turn`` (the safety filter inverts the lag the same way). It replaces the model's linear
    migration term, which must be off (``Params.c1 == 0``), and needs the agents' ids in the
    observations (set by :func:`~flocking.sense`).

    Parameters
    ----------
    routes : Routes
        The agents' routes.
    cruise_speed : float, keyword-only
        ``v``, m/s, > 0.
    accel : float, keyword-only
        ``a_turn``, the largest acceleration the term applies, m/s^2, > 0.
    lookahead : float or None, keyword-only
        ``L``, m, > 0; default the turn radius ``v^2 / a_turn``.
    gain : float or None, keyword-only
        ``k``, 1/s, > 0; default ``4 v / L`` (critical damping).
    yield_to : RightHandRule or None, keyword-only
        The right-hand rule whose blocked agents fall back to the migration (see above); ``None``: never.

    Raises
    ------
    InvalidParameterError
        If a value is out of range, or (when called) ``params.c1`` is not 0.
    InvalidStateError
        When called on observations without ids, or with an agent not on its route.

    Examples
    --------
    >>> from flocking import Routes
    >>> routes = Routes([[(0, 0), (3000, 0), (3000, 3000)]])
    >>> term = RouteFollowing(routes, cruise_speed=30.0, accel=1.5)
    >>> round(term.lookahead, 6), round(term.gain, 6)
    (600.0, 0.2)
    """

    def __init__(
        self,
        routes: Routes,
        /,
        *,
        cruise_speed: float,
        accel: float,
        lookahead: float | None = None,
        gain: float | None = None,
        yield_to: RightHandRule | None = None,
    ) -> None:
        from .routes import Routes  # here: routes.py imports this module
        from .tiebreak import RightHandRule

        if not isinstance(routes, Routes):
            raise InvalidParameterError(f"`routes` must be a flocking.Routes, but found {routes!r}.")
        if yield_to is not None and not isinstance(yield_to, RightHandRule):
            raise InvalidParameterError(
                f"`yield_to` must be a flocking.RightHandRule or None, but found {yield_to!r}."
            )
        self.yield_to = yield_to
        self.routes = routes
        self.cruise_speed = _gain("cruise_speed", cruise_speed, positive=True)
        self.accel = _gain("accel", accel, positive=True)
        default = self.cruise_speed**2 / self.accel
        self.lookahead = default if lookahead is None else _gain("lookahead", lookahead, positive=True)
        k = 4.0 * self.cruise_speed / self.lookahead
        self.gain = k if gain is None else _gain("gain", gain, positive=True)
        self.migration = Migration(c1=self.accel, c2=self.accel / self.cruise_speed)

    @classmethod
    def from_migration(
        cls, routes: Routes, migration: Migration, /, *, yield_to: RightHandRule | None = None
    ) -> RouteFollowing:
        """The route following with `migration`'s cruise speed ``c1 / c2`` and its pull ``c1`` as
        ``a_turn`` (the default lookahead and gain), yielding to `yield_to`.

        Raises
        ------
        InvalidParameterError
            If `migration` is not a :class:`Migration` or its pull is 0.
        """
        if not isinstance(migration, Migration):
            raise InvalidParameterError(f"`migration` must be a flocking.Migration, but found {migration!r}.")
        return cls(routes, cruise_speed=migration.cruise_speed, accel=migration.c1, yield_to=yield_to)

    def for_routes(self, routes: Routes, /) -> RouteFollowing:
        """The same term (cruise speed, acceleration, lookahead and gain) following other `routes`."""
        return RouteFollowing(
            routes,
            cruise_speed=self.cruise_speed,
            accel=self.accel,
            lookahead=self.lookahead,
            gain=self.gain,
            yield_to=self.yield_to,
        )

    def __repr__(self) -> str:
        return (
            f"RouteFollowing({self.routes!r}, cruise_speed={self.cruise_speed}, accel={self.accel}, "
            f"lookahead={self.lookahead}, gain={self.gain})"
        )

    @property
    def turn_radius(self) -> float:
        """``v^2 / a_turn``, m: the tightest turn the term flies at cruise."""
        return self.cruise_speed**2 / self.accel

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray:
        """The accelerations (n, dim) that follow the agents' routes."""
        if params.c1 != 0.0:
            raise InvalidParameterError(
                "RouteFollowing replaces the linear migration term: use Params(c1=0.0), "
                f"but found c1={params.c1!r}."
            )
        q, p = observations.positions, observations.velocities
        if len(q) == 0:
            return np.zeros_like(q, dtype=np.float64)
        if observations.ids is None:
            raise InvalidStateError(
                "RouteFollowing needs the agents' ids in the observations, but found None."
            )
        routes = self.routes
        rows = routes.rows(observations.ids)
        legs = routes._legs_of(rows, observations.targets, observations.ids)
        reference = routes._lookahead(rows, legs, q, self.lookahead)
        p_r = self.cruise_speed * _sigma_1(reference - q)
        a = self.gain * (p_r - p)
        norm = np.sqrt(np.einsum("ij,ij->i", a, a))
        a *= np.divide(self.accel, norm, out=np.ones_like(norm), where=norm > self.accel)[:, None]
        lag = -np.expm1(-params.dt / params.tau) if params.tau > 0.0 else 1.0
        a /= lag
        if self.yield_to is not None:
            w = np.minimum(YIELD_GAIN * self.yield_to.blocked(observations, params), 1.0)[:, None]
            if w.any():
                a = (1.0 - w) * a + w * self.migration(observations, params)
        return a


class ZoneRepulsion:
    """Olfati-Saber's beta-agent repulsion from no-fly zones, as a :class:`~flocking.ControlTerm`.

    For each agent ``i`` and each zone ``k`` whose boundary is closer than `range`, a beta-agent sits at
    the projection ``q_ik`` of ``q_i`` onto the boundary, and the term adds::

        u_beta_i = sum_k  -c1 phi_beta(||q_ik - q_i||_sigma) a_ik  +  c2 b_ik (p_ik - p_i)

    with ``phi_beta(z) = rho_h(z / d_beta) (sigma_1(z - d_beta) - 1) <= 0`` (zero beyond ``d_beta``, the
    sigma-norm of `range`), ``b_ik = rho_h(||q_ik - q_i||_sigma / d_beta)`` and ``a_ik`` the unit vector
    out of the zone at the agent. Two documented changes to Olfati-Saber's Algorithm 3, both so that
    the push is strongest at the boundary and always points out of the zone:

    - the direction is the unit ``a_ik`` rather than ``sigma_eps(q_ik - q_i)``, whose norm vanishes at the
      boundary, and an agent inside a zone is pushed outwards at full strength (``z = 0``), towards the
      nearest boundary point however deep it is (even beyond `range`);
    - the beta-agent's velocity ``p_ik`` is ``p_i`` without its component *into* the zone (Olfati-Saber
      removes the whole normal component, which would also slow an agent leaving the zone).

    Parameters
    ----------
    zones : Obstacles or iterable of zones
        The zones (see :class:`Obstacles`).
    range : float, keyword-only
        Euclidean distance from a boundary within which it repels, > 0. Choose it below the planning
        margin so that an agent on its route feels nothing.
    c1 : float, keyword-only
        Gain of the position term, >= 0 (default 20: up to about 40 m/s^2 at the boundary).
    c2 : float, keyword-only
        Gain of the velocity term, >= 0 (default 2).
    h : float, keyword-only
        Bump parameter of ``rho_h``, in ``[0, 1)`` (Olfati-Saber: 0.9 for beta-agents).

    Examples
    --------
    >>> from flocking import Observations
    >>> term = ZoneRepulsion([[(0, 0), (10, 0), (10, 10), (0, 10)]], range=5.0)
    >>> q = np.array([[12.0, 5.0], [30.0, 5.0]])
    >>> none = np.zeros(0, dtype=np.intp)
    >>> obs = Observations(q, np.zeros_like(q), q, none, none, np.zeros((0, 2)), np.zeros((0, 2)), True)
    >>> u = term(obs, Params())
    >>> bool(u[0, 0] > 0.0), u[1].tolist()
    (True, [0.0, 0.0])
    """

    def __init__(
        self,
        zones: Obstacles | Iterable[Any],
        /,
        *,
        range: float,
        c1: float = 20.0,
        c2: float = 2.0,
        h: float = 0.9,
    ) -> None:
        from .obstacles import Obstacles  # here: obstacles.py re-exports this class

        self.obstacles = zones if isinstance(zones, Obstacles) else Obstacles(zones)
        self.range = gain("range", range, positive=True)
        self.c1 = gain("c1", c1)
        self.c2 = gain("c2", c2)
        self.h = unit_interval("h", h)

    def __repr__(self) -> str:
        return f"ZoneRepulsion({self.obstacles!r}, range={self.range}, c1={self.c1}, c2={self.c2})"

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray:
        """The accelerations (n, dim) away from the zones, for the agents' observed positions."""
        q, p = observations.positions, observations.velocities
        u = np.zeros_like(q, dtype=np.float64)
        if len(q) == 0 or self.obstacles.n_zones == 0:
            return u
        found = self.obstacles.nearest(q, within=self.range)
        agent, inside, outward = found.agent, found.inside, found.outward
        if self.obstacles._reach >= self.range:
            # agents deeper inside a zone than `range` see no boundary: push them out to the nearest one
            rest = np.ones(len(q), dtype=bool)
            rest[agent] = False
            deep, _, foot, dist = self.obstacles._deep_inside(q[:, :2], np.flatnonzero(rest))
            if len(deep):
                out = (foot - q[deep, :2]) / dist[:, None]  # dist > range > 0
                agent, outward = np.concatenate([agent, deep]), np.concatenate([outward, out])
                inside = np.concatenate([inside, np.ones(len(deep), dtype=bool)])
                dist = np.concatenate([found.distance, dist])
            else:
                dist = found.distance
        else:
            dist = found.distance
        if not len(agent):
            return u
        d_beta = float(sigma_norm([self.range], eps=params.eps))
        z = np.where(inside, 0.0, sigma_norm(dist[:, None], eps=params.eps))
        b_ik = bump(z / d_beta, h=self.h)
        push = self.c1 * b_ik * (1.0 - _sigma_1((z - d_beta)[:, None])[:, 0])  # -c1 phi_beta >= 0
        v = p[agent, :2]
        into = np.minimum(np.einsum("ij,ij->i", v, outward), 0.0)  # normal speed into the zone
        push -= self.c2 * b_ik * into
        force = push[:, None] * outward
        for k in range(2):
            u[:, k] = np.bincount(agent, weights=force[:, k], minlength=len(q))
        return u
