"""Parameters of the flocking model and of the simulator, in one frozen, validated dataclass.

The model's defaults are those of Olfati-Saber (2006), which the report D5.5 (§3.1.1) adopts:
``eps = 0.1``, ``h = 0.2``, ``a = b = 5``, ``d = 7`` and ``r = 1.2 d``. The report gives no value for the
navigational gain ``c1``; the default here is ours (see :class:`Params`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from ._checks import MAX_MAGNITUDE, real, unit_interval
from .errors import InvalidParameterError

__all__ = [
    "Direction",
    "Params",
]


class Direction(StrEnum):
    """Which vector the direction coefficient ``c_d`` of §3.1.3 compares with agent ``i``'s goal direction.

    The report defines ``c_d = (cos(v_opt, v_neighbor) + 1) / 2`` with ``v_neighbor`` "a vector pointing
    from the position of agent i towards the direction of the considered neighbor", but motivates it with
    "the PAV will be more attracted to PAVs flying in the same direction". The two readings are:

    ``HEADING`` (``"heading"``, the default)
        ``v_neighbor`` is the neighbour's velocity ``p_j``: the text's intent, flocks form among agents
        that fly the same way.
    ``BEARING`` (``"bearing"``)
        ``v_neighbor`` is the bearing ``q_j - q_i`` to the neighbour: the formula read literally, agents
        are attracted to neighbours that lie ahead, towards their goal.
    ``NONE`` (``"none"``)
        ``c_d = 1`` for every pair: Olfati-Saber's unmodified flocking.

    When either vector is zero the cosine is undefined and taken as 0, so ``c_d = 1/2``.
    """

    HEADING = "heading"
    BEARING = "bearing"
    NONE = "none"


#: Smallest magnitude of a positive parameter or of a derived quantity: the model divides by some of them,
#: and ``1 / _TINY`` times a coordinate must stay finite.
_TINY = 1e-150

#: Fewest candidate pairs that neighbour selection ever refuses (see :meth:`Params.max_pairs`): below this a
#: step is fast whatever the density.
_MIN_PAIRS = 1_000_000


@dataclass(frozen=True, kw_only=True)
class Params:
    """Parameters of the flocking model (§3) and of the five-stage simulator (§2).

    All fields are keyword-only; every one is checked on construction.

    Parameters
    ----------
    eps : float
        The sigma-norm parameter epsilon > 0 (Olfati-Saber: 0.1).
    h : float
        Where the bump function ``rho_h`` starts to fall from 1, ``0 <= h < 1`` (Olfati-Saber: 0.2).
    a, b : float
        Attraction and repulsion strengths of the action function ``phi``, ``0 < a <= b`` (Olfati-Saber
        and the report's Fig. 7: ``a = b = 5``; the repulsion is still stronger than the attraction, since
        ``phi_alpha`` is cut off by the bump before ``r`` while the repulsive side is not).
    d : float
        The lattice (desired inter-agent) distance, > 0 (Olfati-Saber: 7).
    r : float or None
        The interaction range, > ``d``. ``None`` (the default) means Olfati-Saber's ``r = 1.2 d``.
    c1 : float
        Gain of the navigational feedback on position, ``u_gamma = -c1 (q_i - q_goal_i) - c2 p_i``, >= 0. The
        report gives no value; the default 0.05 is ours (an agent at rest 100 m from its goal first
        accelerates at 5 m/s^2, about the peak of one neighbour's repulsion).
    c2 : float
        Gain of the navigational feedback on velocity, >= 0. The report sets it to 0 because goals are
        static (§3.1.3), which is the default. Note that for a static goal ``p_goal = 0``, so this term is
        ``-c2 p_i``: a damping that the report's choice removes. With ``c2 = 0`` a lone agent oscillates
        through its goal instead of settling on it (arrival then happens when it first passes within
        ``arrival_radius``).
    direction : Direction or str
        Reading of the direction coefficient ``c_d``: ``"heading"`` (default), ``"bearing"`` or ``"none"``
        (``c_d = 1``); see :class:`Direction`.
    normalise : bool
        Divide the gradient term by ``card(N_i)``, the number of neighbours closer than ``r`` (§3.1.3,
        default ``True``). ``False``, with ``direction="none"``, recovers Olfati-Saber's Algorithm 2.
    dt : float
        Time step in seconds, > 0 (default 0.1).
    arrival_radius : float
        An agent closer than this to its goal has arrived and leaves the simulation, >= 0 (default 1.0).
    max_speed : float
        Actuator bound on the speed, > 0, may be ``inf`` (default: unbounded).
    max_accel : float
        Actuator bound on the norm of the acceleration, > 0, may be ``inf`` (default: unbounded).
    max_jerk : float
        Actuator bound on the rate of change of the acceleration, > 0, may be ``inf`` (default: unbounded,
        the report's model): the applied acceleration moves from the previous step's by at most
        ``max_jerk * dt`` in norm.
    tau : float
        Time constant of the actuators' first-order lag in seconds, >= 0 (default 0: no lag).
    sensor_range : float
        Range of the neighbour sensors, > 0, may be ``inf`` (default). Neighbours are selected within
        ``min(r, sensor_range)``.
    position_noise, velocity_noise : float
        Standard deviations of the Gaussian noise that the sensors add to each relative position and
        velocity they measure, >= 0 (default 0: perfect sensors).
    precision : str
        Floating-point type of the per-pair computations of the autopilot, ``"float64"`` (default) or
        ``"float32"``. Single precision makes the autopilot stage about 1.3 times faster (measured at
        N = 1e5) at a relative error of about 1e-6 in ``u``; states, sums over neighbours and integration
        stay in double precision.
    max_crowding : float
        How crowded the agents may be before neighbour selection refuses them, >= 1, may be ``inf`` (no
        bound; default 32). At a pathological density (thousands of agents in one spot) the pairs, and so
        the time and memory of a step, grow with the square of the agents; instead, selection raises
        :class:`~flocking.InvalidStateError`, naming the densest spot, when it would examine more
        candidate pairs than :meth:`max_pairs`, about ``max_crowding`` times what the same agents evenly
        spread at the lattice distance ``d`` would have. Evenly spread agents are refused only beyond
        about 30 (2-D) or 13 (3-D) times the lattice density with the default.

    Every positive parameter (``a``, ``b``, ``d``, ``r``, ``dt`` and the finite ``max_speed``,
    ``max_accel``, ``max_jerk`` and ``sensor_range``) must lie within ``[1e-150, 1e150]`` and every
    non-negative one within ``[0, 1e150]``; the derived ``d_alpha`` and ``r_alpha`` within
    ``[1e-150, 1e150]`` with ``d_alpha < r_alpha``, ``c <= 1e150`` and ``eps r^2 <= 1e300``. Within these
    bounds the squares and quotients the model forms are finite (as with coordinates within
    :data:`flocking.state.MAX_MAGNITUDE`).

    Raises
    ------
    InvalidParameterError
        If a field is not a real number (or ``bool``/:class:`Direction` where one is expected), is out of
        its range, or if ``a > b`` or ``r <= d``, or a derived quantity is out of its range. The message
        names the field (and the fields it derives from) and shows the values.

    Examples
    --------
    >>> p = Params()
    >>> p.r, round(p.d_alpha, 4), round(p.r_alpha, 4)
    (8.4, 14.2899, 18.3831)
    >>> Params(a=6.0, b=5.0)
    Traceback (most recent call last):
    ...
    flocking.errors.InvalidParameterError: `a` must not exceed `b` (0 < a <= b), but found a=6.0, b=5.0.
    """

    eps: float = 0.1
    h: float = 0.2
    a: float = 5.0
    b: float = 5.0
    d: float = 7.0
    r: float | None = None
    c1: float = 0.05
    c2: float = 0.0
    direction: Direction | str = Direction.HEADING
    normalise: bool = True
    dt: float = 0.1
    arrival_radius: float = 1.0
    max_speed: float = math.inf
    max_accel: float = math.inf
    max_jerk: float = math.inf
    tau: float = 0.0
    sensor_range: float = math.inf
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    precision: str = "float64"
    max_crowding: float = 32.0
    _derived: tuple[float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        def put(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        for name in ("eps", "h", "a", "b", "d", "c1", "c2", "dt", "arrival_radius", "tau"):
            put(name, real(name, getattr(self, name)))
        for name in ("max_speed", "max_accel", "max_jerk", "sensor_range"):
            put(name, real(name, getattr(self, name), allow_inf=True))
        for name in ("position_noise", "velocity_noise"):
            put(name, real(name, getattr(self, name)))
        put("max_crowding", real("max_crowding", self.max_crowding, allow_inf=True))
        put("r", 1.2 * self.d if self.r is None else real("r", self.r))
        for name in ("eps", "a", "b", "d", "dt", "max_speed", "max_accel", "max_jerk", "sensor_range"):
            if getattr(self, name) <= 0.0:
                raise InvalidParameterError(f"`{name}` must be positive, but found {getattr(self, name)!r}.")
        for name in ("c1", "c2", "arrival_radius", "tau", "position_noise", "velocity_noise"):
            if getattr(self, name) < 0.0:
                raise InvalidParameterError(
                    f"`{name}` must be non-negative, but found {getattr(self, name)!r}."
                )
        if not self.max_crowding >= 1.0:
            raise InvalidParameterError(
                f"`max_crowding` must be at least 1, but found {self.max_crowding!r}."
            )
        for name in ("a", "b", "d", "r", "dt", "max_speed", "max_accel", "max_jerk", "sensor_range"):
            value = getattr(self, name)
            if not (_TINY <= value <= MAX_MAGNITUDE or value == math.inf):
                raise InvalidParameterError(
                    f"`{name}` must be between {_TINY:g} and {MAX_MAGNITUDE:g}, but found {value!r}."
                )
        for name in ("c1", "c2", "arrival_radius", "tau", "position_noise", "velocity_noise"):
            if getattr(self, name) > MAX_MAGNITUDE:
                raise InvalidParameterError(
                    f"`{name}` must be at most {MAX_MAGNITUDE:g}, but found {getattr(self, name)!r}."
                )
        unit_interval("h", self.h)
        if self.a > self.b:
            raise InvalidParameterError(
                f"`a` must not exceed `b` (0 < a <= b), but found a={self.a!r}, b={self.b!r}."
            )
        assert self.r is not None
        if self.r <= self.d:
            raise InvalidParameterError(
                f"`r` must be greater than `d`, but found r={self.r!r}, d={self.d!r}."
            )
        if not isinstance(self.normalise, bool):
            raise InvalidParameterError(f"`normalise` must be a bool, but found {self.normalise!r}.")
        if self.precision not in ("float64", "float32"):
            raise InvalidParameterError(
                f"`precision` must be one of 'float64', 'float32', but found {self.precision!r}."
            )
        try:
            put("direction", Direction(self.direction))
        except ValueError as err:
            valid = ", ".join(repr(m.value) for m in Direction)
            raise InvalidParameterError(
                f"`direction` must be one of {valid}, but found {self.direction!r}."
            ) from err
        self._check_derived()

    def _check_derived(self) -> None:
        """Compute ``c``, ``d_alpha`` and ``r_alpha`` and check that the model's arithmetic on them (and on
        the squared distances up to ``r``) stays finite and non-degenerate."""
        assert self.r is not None
        if self.eps * self.r * self.r > MAX_MAGNITUDE**2:
            raise InvalidParameterError(
                f"`eps` and `r` must satisfy eps * r**2 <= {MAX_MAGNITUDE**2:g} (the sigma-norm would "
                f"overflow), but found eps={self.eps!r}, r={self.r!r}."
            )
        # (sqrt(1 + eps x^2) - 1) / eps written without cancellation: exact to rounding however small eps
        sigma = lambda x: x * x / (math.sqrt(1.0 + self.eps * x * x) + 1.0)  # noqa: E731
        c = abs(self.a - self.b) / math.sqrt(4.0 * self.a * self.b)
        d_alpha, r_alpha = sigma(self.d), sigma(self.r)
        for name, value, source in (
            ("c", c, f"a={self.a!r}, b={self.b!r}"),
            ("d_alpha", d_alpha, f"d={self.d!r}, eps={self.eps!r}"),
            ("r_alpha", r_alpha, f"r={self.r!r}, eps={self.eps!r}"),
        ):
            if value > MAX_MAGNITUDE or (value < _TINY and name != "c"):
                raise InvalidParameterError(
                    f"the derived `{name}` must be between {_TINY:g} and {MAX_MAGNITUDE:g}, but found "
                    f"{name}={value!r} from {source}."
                )
        if not r_alpha > d_alpha:
            raise InvalidParameterError(
                f"the derived `r_alpha` must be greater than `d_alpha` (r too close to d), but found "
                f"r_alpha={r_alpha!r}, d_alpha={d_alpha!r} from r={self.r!r}, d={self.d!r}, eps={self.eps!r}."
            )
        object.__setattr__(self, "_derived", (c, d_alpha, r_alpha))

    def max_pairs(self, n: int, dim: int) -> float:
        """The most candidate pairs that neighbour selection examines for `n` agents in `dim` dimensions
        before it refuses them as too crowded: ``max(10**6, max_crowding * n * k)``.

        ``k = max(1, V_dim (R / d)^dim)`` is about the number of neighbours of an agent when the agents are
        evenly spread at the lattice density ``d^-dim`` (``V_dim`` the volume of the unit ball, ``R`` the
        selection radius): 4.5 in 2-D and 7.2 in 3-D with the defaults.

        Parameters
        ----------
        n : int
            Number of agents.
        dim : int
            Dimension of space.

        Returns
        -------
        float
            The bound (``inf`` if ``max_crowding`` is).

        Examples
        --------
        >>> Params().max_pairs(100_000, 2)  # 32 * 1e5 * pi * 1.2^2
        14476458.947741767
        """
        unit_ball = math.pi ** (dim / 2.0) / math.gamma(dim / 2.0 + 1.0)
        k = max(1.0, unit_ball * (self.selection_radius / self.d) ** dim)
        return max(float(_MIN_PAIRS), self.max_crowding * n * k)

    @property
    def c(self) -> float:
        """The offset ``c = |a - b| / sqrt(4ab)`` that makes ``phi(0) = 0``."""
        return self._derived[0]

    @property
    def d_alpha(self) -> float:
        """The lattice distance in sigma-norm, ``||d||_sigma``."""
        return self._derived[1]

    @property
    def r_alpha(self) -> float:
        """The interaction range in sigma-norm, ``||r||_sigma``."""
        return self._derived[2]

    @property
    def selection_radius(self) -> float:
        """Radius of the neighbour selection stage, ``min(r, sensor_range)``."""
        assert self.r is not None
        return min(self.r, self.sensor_range)
