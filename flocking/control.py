"""The control terms that the autopilot adds to the flocking control ``u_i``, in one place.

Each term is a :class:`~flocking.ControlTerm`: a callable ``(observations, params) -> (n, dim)``
accelerations, built on the model's functions (:func:`~flocking.sigma_norm`, :func:`~flocking.bump` and
``sigma_1``, the sigma-gradient :func:`~flocking.sigma_grad` with ``eps = 1``):

- :class:`Migration`: Olfati-Saber's bounded navigational feedback towards each agent's current goal;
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
from .errors import InvalidParameterError
from .model import bump, sigma_grad, sigma_norm
from .params import Params
from .sim import Observations

if TYPE_CHECKING:
    from .obstacles import Obstacles

__all__ = [
    "Migration",
    "ZoneRepulsion",
]

FloatArray = NDArray[np.float64]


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
