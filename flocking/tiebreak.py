"""A right-hand rule for the many-PAV pipeline: a control term that turns blocked agents to their right.

The flocking potential has symmetric equilibria that no gradient term leaves: two agents exactly head-on
on one line hold each other at the lattice distance, and in an antipodal swap of ``n`` agents the
repulsion holds them on a ring around the centre. Each agent then stands still, its migration towards
its goal balanced by its neighbours' repulsion, and the safety filter never acts because nobody closes
in. :class:`RightHandRule` breaks the symmetry deterministically, as the rules of the air do: an agent
that is *blocked* accelerates to the right of the direction to its goal, so a head-on pair passes left to
left and a swap turns into a roundabout whose agents leave it towards their goals.

An agent ``i`` with goal direction ``g_i`` (unit vector to its current target) is blocked by the degree

    ``w_i = clip(1 - (p_i . g_i) / (f v_c), 0, 1) * clip(-g_i . sum_j e_ij rho_0(s_ij), 0, 1)``

where ``e_ij = (q_i - q_j) / ||q_i - q_j||`` points away from neighbour ``j`` (the direction of its
repulsion), ``rho_0`` is Olfati-Saber's bump function with ``h = 0`` and ``s_ij = max(||q_j - q_i|| - d,
0) / (r - d)``, so the weight is 1 within the lattice distance ``d`` and falls smoothly to 0 at the
interaction range ``r``, ``v_c`` the cruise speed and ``f`` the fraction of it below which progress counts as
stalled: the first factor measures how much progress towards the goal has stalled, the second how much
the neighbours it observes lie between it and its goal. The term is ``strength * max_accel * w_i`` along
``g_i`` turned by -90 degrees in the horizontal (x, y) plane. Agents making progress, in particular
agents flying together in a flock, get nothing, so ``c_d``'s joining and leaving of flocks is untouched.

This is not in the report D5.5, whose flocking has no tie-break (its simulations did not fly exactly
symmetric encounters); it is a deviation made for issue 13.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError
from .model import bump
from .params import Params
from .sim import Observations

__all__ = ["RightHandRule"]

FloatArray = NDArray[np.float64]


def _fraction(name: str, value: object, *, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    v = float(value)
    if not 0.0 < v <= high:
        raise InvalidParameterError(f"`{name}` must be in (0, {high:g}], but found {value!r}.")
    return v


def _sum_rows(
    i: NDArray[np.intp], j: NDArray[np.intp] | None, away: FloatArray, shape: tuple[int, int]
) -> FloatArray:
    """``push[k] = -sum of away[i == k] + sum of away[j == k]`` (`shape`: (n, dim)), summed in that
    order (the ``i`` rows first, each in turn) as ``np.add.at(push, i, -away)`` then ``np.add.at(push, j,
    away)`` sum them, bit for bit: one :func:`numpy.bincount` per coordinate, several times faster.

    Time complexity: O(n + m) for m rows.
    """
    index = i if j is None else np.concatenate([i, j])
    n, dim = shape
    push = np.empty(shape)
    for d in range(dim):
        column = -away[:, d] if j is None else np.concatenate([-away[:, d], away[:, d]])
        push[:, d] = np.bincount(index, weights=column, minlength=n)
    return push


class RightHandRule:
    """Turn agents blocked by their neighbours to the right of their goal direction (a control term).

    See the module docstring for the rule.

    Parameters
    ----------
    cruise_speed : float, keyword-only
        The speed ``v_c`` of an unobstructed agent, m/s, > 0 (a :class:`~flocking.Migration`'s
        ``cruise_speed``).
    strength : float, keyword-only
        Largest lateral acceleration as a fraction of ``params.max_accel``, in ``(0, 1]`` (default 0.5).
        With ``max_accel = inf`` it is a fraction of ``cruise_speed`` per second.
    stall : float, keyword-only
        Fraction ``f`` of the cruise speed below which progress towards the goal counts as stalled, in
        ``(0, 1]`` (default 0.5).

    Raises
    ------
    InvalidParameterError
        If an option is out of range.

    Examples
    --------
    Two agents at rest head-on on the x axis, 100 m apart with a 120 m range: both turn to their right.

    >>> from flocking import Params
    >>> q = np.array([[0.0, 0.0], [100.0, 0.0]])
    >>> targets = np.array([[1000.0, 0.0], [-900.0, 0.0]])
    >>> i, j = np.array([0]), np.array([1])
    >>> obs = Observations(q, np.zeros((2, 2)), targets, i, j, q[j] - q[i], np.zeros((1, 2)), True)
    >>> RightHandRule(cruise_speed=30.0)(obs, Params(d=100.0, r=120.0, max_accel=3.0)).round(6).tolist()
    [[0.0, -1.5], [0.0, 1.5]]
    """

    def __init__(self, *, cruise_speed: float, strength: float = 0.5, stall: float = 0.5) -> None:
        self.cruise_speed = _fraction("cruise_speed", cruise_speed, high=math.inf)
        if not math.isfinite(self.cruise_speed):
            raise InvalidParameterError(f"`cruise_speed` must be finite, but found {cruise_speed!r}.")
        self.strength = _fraction("strength", strength, high=1.0)
        self.stall = _fraction("stall", stall, high=1.0)
        # the last step's degrees: a RouteFollowing that yields to this rule asks for them in the same
        # step, with the same observations, before or after the rule itself
        self._last: tuple[Observations, Params, FloatArray] | None = None

    def __repr__(self) -> str:
        return (
            f"RightHandRule(cruise_speed={self.cruise_speed}, strength={self.strength}, stall={self.stall})"
        )

    def __getstate__(self) -> dict[str, object]:
        return {**self.__dict__, "_last": None}  # a pickled rule carries no step's arrays

    def blocked(self, observations: Observations, params: Params, /) -> FloatArray:
        """The degree ``w`` (n,) in ``[0, 1]`` to which each agent is blocked (module docstring); computed
        once for a step's observations and params (the same objects again give the same array, which the
        caller must not modify)."""
        last = self._last
        if last is not None and last[0] is observations and last[1] is params:
            return last[2]
        o = observations
        n, dim = o.positions.shape
        to_goal = o.targets - o.positions
        dist = np.hypot.reduce(to_goal, axis=1)  # no underflow of tiny lengths
        g = np.divide(to_goal, dist[:, None], out=np.zeros_like(to_goal), where=dist[:, None] > 0.0)
        progress = np.einsum("ij,ij->i", o.velocities, g)
        stalled = np.clip(1.0 - progress / (self.stall * self.cruise_speed), 0.0, 1.0)
        assert params.r is not None
        rng = np.hypot.reduce(o.dq, axis=1) if len(o.dq) else np.zeros(0)
        weight = bump(np.maximum(rng - params.d, 0.0) / (params.r - params.d), h=0.0)
        away = np.divide(o.dq, rng[:, None], out=np.zeros_like(o.dq), where=rng[:, None] > 0.0)
        away = weight[:, None] * away  # unit from i towards j, weighted
        push = _sum_rows(o.i, o.j if o.mutual else None, away, (n, dim))
        opposing = np.clip(-np.einsum("ij,ij->i", push, g), 0.0, 1.0)
        w = stalled * opposing
        self._last = (observations, params, w)
        return w

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray:
        """The lateral accelerations (n, dim)."""
        o = observations
        w = self.blocked(o, params)
        to_goal = o.targets - o.positions
        right = np.zeros_like(to_goal)
        right[:, 0], right[:, 1] = to_goal[:, 1], -to_goal[:, 0]
        norm = np.hypot(right[:, 0], right[:, 1])
        right = np.divide(right, norm[:, None], out=np.zeros_like(right), where=norm[:, None] > 0.0)
        bound = params.max_accel if math.isfinite(params.max_accel) else self.cruise_speed
        return (self.strength * bound * w)[:, None] * right
