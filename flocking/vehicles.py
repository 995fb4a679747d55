"""Vehicle presets with physical limits, and the flocking physics that fits each of them.

The flocking model of the report D5.5 is defined at a 7 m lattice and, in :mod:`flocking.scenarios`, a
5 m/s cruise with unbounded acceleration: no PAV flies like that. A :class:`Vehicle` holds what a real
vehicle can do (speeds, horizontal and vertical acceleration, response time, jerk, protected radius)
and derives from it the lengths the model needs:

- the *braking distance* from cruise ``v^2 / (2 a)``;
- the *closing stop distance* ``v_max^2 / a + 2 v_max t_r``: two vehicles closing head-on at ``2 v_max``
  that both brake at ``a`` after a response delay ``t_r`` (the time constant) come this much closer;
- the *barrier reach* (:meth:`Vehicle.barrier_reach`): how far the safety filter's jerk-aware barrier
  (:class:`~flocking.SafetyFilter`, :mod:`flocking._braking`) must look for two vehicles closing head-on
  at their top speed;
- the *sensing range*, the barrier reach at a 0.25 s step (at least ``1.2 * 3 R``; :func:`physics`
  takes the larger of it and the reach at its own step): a pair first sensed there can still keep the
  protected radius ``R`` under the filter's braking plan; it is the range of the sensors
  (``Params.sensor_range``), which the safety filter uses;
- the *lattice distance* ``d = 3 R``, the flock's spacing, with Olfati-Saber's interaction range
  ``r = 1.2 d`` (so the flocking sees neighbours within ``r``, the filter within the sensing range).

Deviation (issue 13): the lattice used to be tied to the sensing range (``d = r / 1.2``, 469 m for
:data:`PAV`), so that the flocking alone kept pairs apart. Measured with the PAV preset and the safety
filter (``python -m evaluation.encounters``), that spacing deadlocked: the repulsion within 469 m held
antipodal swaps of 8-64 PAVs on a ring more than 300 m apart around the centre, where nobody closed in,
so the filter never acted, and 0 % arrived. Keeping the pairs apart is the filter's job, which needs
the sensing range to cover the braking distance, not the flocking's; the flocking only needs a spacing
of a few protected radii. With ``d = 3 R`` (150 m; the report-scale model keeps ``d / R`` at 7 / 3) and
the right-hand rule of :mod:`flocking.tiebreak` the swaps and crossings arrive. A longer interaction
range than ``1.2 d`` lets the attraction of a flock overpower the migration (two PAVs crossing at 90
degrees flew on together, away from both their goals, in a trial with ``r = 3.7 d``), so ``r`` stays
``1.2 d``.

:func:`physics` turns a vehicle into the model's :class:`~flocking.Params` and
:class:`~flocking.Migration`, by scaling the report-scale physics of :mod:`flocking.scenarios` in length
and time so that its lattice becomes ``d`` and its cruise the vehicle's, deriving the lattice gains from
the vehicle's acceleration bound (a deviation from the report's values, see :func:`physics`), and adding
the vehicle's actuator limits. The presets are :data:`PAV` and :data:`SMALL_DRONE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .errors import InvalidParameterError
from .model import phi_alpha, sigma_grad, sigma_norm
from .params import Params
from .routes import Migration

__all__ = [
    "LATTICE_SHARE",
    "PAV",
    "SMALL_DRONE",
    "Vehicle",
    "physics",
]

#: Standard gravity, m/s^2.
G = 9.80665

#: The report-scale model that :func:`physics` scales: lattice, cruise, and its gains (see
#: :data:`flocking.scenarios.PAV_PARAMS` and :data:`flocking.scenarios.PAV_MIGRATION`).
_BASE_D, _BASE_CRUISE, _BASE_EPS, _BASE_A, _BASE_B = 7.0, 5.0, 0.1, 5.0, 20.0
_BASE_PULL, _BASE_DAMPING = 1.0, 0.2
#: The share of ``max_accel`` that the lattice (gradient) term of :func:`physics` takes at most for an
#: agent within one transition width (:data:`_TRANSITION` ``d``) of its site in a hexagonal lattice; the
#: rest is headroom for the migration, the right-hand rule and the safety filter.
LATTICE_SHARE = 0.5
#: The width of the gradient term's transition at ``d``, as a share of ``d``: the report-scale model's
#: (``sqrt(1 + eps d^2) / d`` at ``d = 7``, ``eps = 0.1``: 0.35 m, 5.0 % of ``d``).
_TRANSITION = 0.05
#: Directions of :func:`_hexagon_peak`'s displacement, over the lattice's symmetry cell [0, 30] degrees.
_HEXAGON_ANGLES = np.linspace(0.0, math.pi / 6.0, 61)
#: The step of :attr:`Vehicle.sensing_range`: the longest one :func:`physics` uses by default, s.
_REACH_DT = 0.25


def _positive(name: str, value: object, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise InvalidParameterError(f"`{name}` must be {kind} and finite, but found {value!r}.")
    return v


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A vehicle's physical limits and the lengths derived from them.

    Parameters
    ----------
    name : str
        For tables and titles.
    cruise_speed : float
        Speed of a lone vehicle on its route, m/s, > 0.
    max_speed : float
        Largest horizontal speed, m/s, >= `cruise_speed`.
    max_accel : float
        Largest horizontal acceleration norm, m/s^2, > 0.
    tau : float
        Time constant of the velocity response (first-order lag), s, >= 0; also the response delay in
        the sensing range.
    max_jerk : float
        Largest rate of change of the acceleration, m/s^3, > 0 (passed to ``Params.max_jerk`` where
        :class:`~flocking.Params` has that field).
    max_climb_rate, max_vertical_accel : float
        Vertical limits for 3-D runs, m/s and m/s^2, > 0 (documented; :class:`~flocking.Params` has one
        acceleration bound for all axes, so they are not passed to it).
    protected_radius : float
        Radius whose intrusion by another vehicle is a loss of separation, m, > 0.

    Attributes
    ----------
    braking_distance : float
        ``cruise_speed^2 / (2 max_accel)``.
    closing_stop_distance : float
        ``max_speed^2 / max_accel + 2 max_speed tau``.
    sensing_range : float
        ``max(3.6 protected_radius, barrier_reach(0.25))``, the sensors' range.
    lattice_distance : float
        ``d = 3 protected_radius``, the flock's spacing (the interaction range is ``1.2 d``).
    length_scale, time_scale : float
        How :func:`physics` stretches the report-scale model (7 m lattice, 5 m/s): ``d / 7`` and
        ``5 d / (7 cruise_speed)``.

    Raises
    ------
    InvalidParameterError
        If a value is not a finite real in its range, or ``max_speed < cruise_speed``.

    Examples
    --------
    >>> v = Vehicle(name="test", cruise_speed=10.0, max_speed=12.0, max_accel=5.0, tau=0.5,
    ...             max_jerk=10.0, max_climb_rate=3.0, max_vertical_accel=2.0, protected_radius=4.0)
    >>> v.braking_distance, round(v.sensing_range, 1), round(v.lattice_distance, 6)
    (10.0, 151.6, 12.0)
    """

    name: str
    cruise_speed: float
    max_speed: float
    max_accel: float
    tau: float
    max_jerk: float
    max_climb_rate: float
    max_vertical_accel: float
    protected_radius: float

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name != "name":
                value = _positive(f.name, getattr(self, f.name), allow_zero=f.name == "tau")
                object.__setattr__(self, f.name, value)
        if self.max_speed < self.cruise_speed:
            raise InvalidParameterError(
                f"`max_speed` must be >= cruise_speed={self.cruise_speed!r}, but found {self.max_speed!r}."
            )

    @property
    def braking_distance(self) -> float:
        """Distance to stop from cruise at the largest acceleration, ``v^2 / (2 a)``, m."""
        return self.cruise_speed**2 / (2.0 * self.max_accel)

    @property
    def lattice_distance(self) -> float:
        """The flock's lattice distance ``d = 3 R``, m (see the module docstring)."""
        return 3.0 * self.protected_radius

    @property
    def closing_stop_distance(self) -> float:
        """How far two vehicles closing head-on at ``2 v_max`` travel towards each other before both
        have stopped, braking at ``a`` after a delay ``tau`` and after reversing their acceleration at
        the jerk bound ``J`` (worst case: a ramp of ``T = 2 a / J``, as the safety filter's barrier
        assumes): ``v_max^2 / a + 2 v_max (tau + T) + (4/3) a^3 / J^2``, m. A continuous-time estimate
        with full braking by both; the sensing range is the safety filter's :meth:`barrier_reach`,
        which plans with half of each vehicle's braking and is about twice as long."""
        ramp = 2.0 * self.max_accel / self.max_jerk
        return (
            self.max_speed**2 / self.max_accel
            + 2.0 * self.max_speed * (self.tau + ramp)
            + 4.0 / 3.0 * self.max_accel**3 / self.max_jerk**2
        )

    def barrier_reach(
        self, dt: float = _REACH_DT, *, position_error: float = 0.0, velocity_error: float = 0.0
    ) -> float:
        """How far the safety filter must see for two of these vehicles closing head-on, m.

        The worst closing speed the vehicle allows after one step is ``C = 2 (v_top + a_max dt)``: both
        at their top speed ``v_top = v_max + a_max^2 / (2 J)``, head-on, each adding a step at ``a_max``.
        ``v_top`` is ``max_speed`` plus the overshoot of the jerk ramp: the actuator's speed clip is the
        target that the acceleration follows at ``J``, so a vehicle reaching ``max_speed`` at ``a_max``
        still gains ``a_max^2 / (2 J)`` (measured: 37.0 m/s for :data:`PAV`, whose ``v_top`` is 38.2
        m/s). The filter bounds a pair's closing speed after the step by ``2 (w + a_max dt)`` with ``w``
        the largest deviation from the mean velocity, which in a swap or crossing is at most the top
        speed, so there the two agree. A pair farther than
        ``R' + dt C + D(C, a_max, a_max)`` cannot make the barrier bind within the step, where ``D`` is
        the largest closing distance under both jerk-limited braking plans starting from the worst
        contributions ``a_max`` (the jerk ramp down to the hold level ``share * a_max``, see
        :mod:`flocking._braking`) and ``R'`` the filter's protected radius with its guard band: this is
        ``JerkPlan.reach(C, R')`` of a :class:`~flocking.SafetyFilter` with the per-pair plans (share 1/2);
        the common stop backup (``backup="stop"``, the default with a speed bound; :mod:`flocking._backup`)
        has a reach of its own, and the larger of the two is returned.

        Parameters
        ----------
        dt : float
            Time step, s, >= 1e-3 (default 0.25 s, the longest step :func:`physics` and the scenario
            builders use by default; the reach grows with the step, up to the rounding to whole steps).
        position_error, velocity_error : float, keyword-only
            The sensor error bounds the filter plans with (:class:`~flocking.SafetyFilter`), >= 0: they
            add to ``R'`` and to ``C`` (default 0).

        Returns
        -------
        float
            The reach, m.

        Raises
        ------
        InvalidParameterError
            If `dt` or an error bound is out of range.
        """
        from .safety import SafetyFilter  # safety imports the simulator; vehicles stays light

        dt = _positive("dt", dt)
        if dt < 1e-3:
            raise InvalidParameterError(f"`dt` must be at least 1e-3 s, but found {dt!r}.")
        params = Params(max_accel=self.max_accel, max_jerk=self.max_jerk, max_speed=self.max_speed, dt=dt)
        top_speed = self.max_speed + self.max_accel**2 / (2.0 * self.max_jerk)
        reaches = []
        for backup in ("pair", "stop"):  # the larger of the two barriers' reaches (either may be chosen)
            layer = SafetyFilter(
                self.protected_radius,
                position_error=position_error,
                velocity_error=velocity_error,
                backup=backup,
            )
            try:
                plan = layer._plan(params)
            except InvalidParameterError:  # no admissible stop backup within these limits
                continue
            closing = 2.0 * (top_speed + self.max_accel * dt) + layer.velocity_error
            reaches.append(plan.reach(closing, layer._ds))
        return max(reaches)

    @property
    def sensing_range(self) -> float:
        """The sensors' range ``max(1.2 d, barrier_reach(0.25))`` (``1.2 d = 3.6 R``, written as the
        flocking range ``r`` is, so the two agree to the bit), m."""
        return max(1.2 * self.lattice_distance, self.barrier_reach())

    @property
    def length_scale(self) -> float:
        """``d / 7``: the lattice relative to the report's."""
        return self.lattice_distance / _BASE_D

    @property
    def time_scale(self) -> float:
        """``length_scale * 5 / cruise_speed``: time relative to the report-scale model's."""
        return self.length_scale * _BASE_CRUISE / self.cruise_speed


#: A passenger PAV (the myCopter vision: a personal aerial vehicle flying low over cities).
#:
#: - ``cruise_speed = 30`` m/s (108 km/h), ``max_speed = 36`` m/s. Order of magnitude, reasoning: the
#:   task's range is 25-40 m/s; Uber Elevate's white paper "Fast-Forwarding to a Future of On-Demand
#:   Urban Air Transportation" (2016) assumes 150-200 mph (67-89 m/s) cruise for eVTOLs on longer
#:   trips, and a PAV in dense low-level traffic near its origin and destination flies well below that
#:   (of the order of a fast road vehicle); 20 % above cruise is left to catch up in a flock.
#: - ``max_accel = 0.3 g`` (2.94 m/s^2). Passenger comfort: ground public transport is usually designed
#:   for about 0.1-0.15 g with standing passengers and up to about 0.3 g seated; a seated PAV passenger
#:   is taken at the upper end. (ISO 2631-1 rates vibration, not sustained accelerations, and gives no
#:   such bound; order of magnitude, reasoning.)
#: - ``tau = 1`` s: the report (§2) only says its simulator used "response rates based on expected PAV
#:   dynamics" and gives no number. Order of magnitude, reasoning: a vehicle of several hundred kg
#:   changes its velocity by tilting its thrust (or rotor disc) to about 17 degrees for 0.3 g, which
#:   takes of the order of a second for a comfortable manoeuvre.
#: - ``max_jerk = 2`` m/s^3: comfort limits for lifts and trains are commonly put at 1-2 m/s^3; order
#:   of magnitude, reasoning (the ramp to 0.3 g then takes 1.5 s, consistent with ``tau``).
#: - ``max_climb_rate = 5`` m/s, ``max_vertical_accel = 0.1 g``: lift-like vertical comfort (about
#:   1 m/s^2); order of magnitude, reasoning.
#: - ``protected_radius = 50`` m: order of magnitude, reasoning: a span of about 10 m, a navigation
#:   error of the order of 10 m per vehicle (GNSS with augmentation) and a buffer of the same order for
#:   wake and sensing; well below the 500 ft (152 m) "near mid-air collision" radius used for manned
#:   aircraft, because PAVs fly much denser traffic, slower.
#:
#: Derived: braking distance 153 m, lattice ``d`` 150 m, sensing range 1,612 m, the safety barrier's reach
#: (:meth:`Vehicle.barrier_reach`) at the 0.25 s step: top speed ``36 + 2.94^2 / (2 * 2) = 38.2`` m/s
#: (the jerk ramp's overshoot), worst closing speed after a step ``C = 2 (38.2 + 2.94 * 0.25) = 77.8``
#: m/s; R = 50 m, one step ``dt C = 19.4`` m, and the largest closing distance under both braking plans
#: 1,542.9 m, of which 1,029.7 m is ``C^2 / (2 * 2 beta)`` at the hold level ``beta = share * 0.999
#: a_max = 1.47`` m/s^2 each (the filter plans with half of each vehicle's braking, so that it can meet
#: a second constraint at once) and 513.2 m the jerk ramp: each plan turns its contribution from
#: ``+a_max`` to ``-beta`` at ``0.99 rho J`` (``rho = 0.5``, :func:`flocking._braking.backup_rate`), in
#: 4.46 s. (The earlier 783 m, ``R + v_max^2 / a + 2 v_max (tau + 2 a / J) + (4/3) a^3 / J^2``, assumed
#: full braking by both and was short of the filter's reach in 2,398 of 3,197 steps of a 64-PAV swap.)
PAV = Vehicle(
    name="PAV",
    cruise_speed=30.0,
    max_speed=36.0,
    max_accel=0.3 * G,
    tau=1.0,
    max_jerk=2.0,
    max_climb_rate=5.0,
    max_vertical_accel=0.1 * G,
    protected_radius=50.0,
)

#: A small multirotor drone (DJI Mavic / Matrice class).
#:
#: - ``cruise_speed = 12`` m/s, ``max_speed = 15`` m/s: the makers' data sheets give top speeds of about
#:   20-23 m/s for this class (DJI Mavic 3: 21 m/s in sport mode; Matrice 300 RTK: 23 m/s); survey and
#:   delivery flights cruise well below the top speed, at 10-15 m/s (order of magnitude, reasoning).
#: - ``max_accel = 0.5 g`` (4.9 m/s^2): no passengers, and a multirotor tilts by about 27 degrees for it,
#:   well within its attitude limits (the sport modes tilt to about 35 degrees); order of magnitude.
#: - ``tau = 0.3`` s: multirotor attitude loops settle in a few tenths of a second; order of magnitude.
#: - ``max_jerk = 10`` m/s^3: the acceleration ramp to 0.5 g then takes 0.5 s; order of magnitude.
#: - ``max_climb_rate = 5`` m/s (the Mavic class ascends at 5-8 m/s), ``max_vertical_accel = 0.3 g``.
#: - ``protected_radius = 10`` m: order of magnitude, reasoning: a span below 1 m, GNSS errors of a few
#:   metres per drone, and a buffer for gusts.
#:
#: Derived: braking distance 14.7 m, lattice ``d`` 30 m, sensing range 207.4 m, the barrier's reach at
#: the 0.25 s step as for :data:`PAV`: top speed ``15 + 4.90^2 / 20 = 16.2`` m/s, ``C = 2 (16.2 + 4.90 *
#: 0.25) = 34.9`` m/s; R = 10 m, one step 8.7 m, the closing distance 188.7 m (124.0 m braking at
#: ``beta = 2.45`` m/s^2 each, 64.7 m the jerk ramp of 1.49 s). (Previously 95.9 m, from the formula of
#: :attr:`Vehicle.closing_stop_distance`.)
SMALL_DRONE = Vehicle(
    name="small drone",
    cruise_speed=12.0,
    max_speed=15.0,
    max_accel=0.5 * G,
    tau=0.3,
    max_jerk=10.0,
    max_climb_rate=5.0,
    max_vertical_accel=0.3 * G,
    protected_radius=10.0,
)


def _hexagon_peak(params: Params, shift: float) -> float:
    """The largest norm of the gradient term (``normalise=False``) of an agent displaced by `shift` metres
    from its site among the six neighbours at ``d`` of a hexagonal lattice, over the directions of
    :data:`_HEXAGON_ANGLES`.

    Time complexity: O(1) (6 x 61 pairs).
    """
    sites = np.arange(6) * (math.pi / 3.0)
    neighbours = params.d * np.column_stack([np.cos(sites), np.sin(sites)])
    offsets = shift * np.column_stack([np.cos(_HEXAGON_ANGLES), np.sin(_HEXAGON_ANGLES)])
    dq = neighbours[None, :, :] - offsets[:, None, :]
    z = sigma_norm(dq, eps=params.eps)
    term = (phi_alpha(z, params=params)[..., None] * sigma_grad(dq, eps=params.eps)).sum(axis=1)
    return float(np.max(np.hypot(term[:, 0], term[:, 1])))


def physics(vehicle: Vehicle, /, *, dt: float = 0.25) -> tuple[Params, Migration]:
    """The flocking parameters and the migration term that fly `vehicle` within its limits.

    The report-scale physics (:data:`flocking.scenarios.PAV_PARAMS`: lattice 7 m, ``eps = 0.1``,
    ``a = 5``, ``b = 20``, no normalisation; :data:`flocking.scenarios.PAV_MIGRATION`: 1 m/s^2 pull,
    0.2 1/s damping, 5 m/s cruise) is stretched by the vehicle's :attr:`Vehicle.length_scale` ``L`` and
    :attr:`Vehicle.time_scale` ``T``: ``d = 7 L``, the pull times ``L / T^2`` and the damping divided by
    ``T``, so that a lone vehicle cruises at ``cruise_speed``. The velocity-consensus term has no gain and
    is left as it is (it damps relative velocities ``T`` times faster than the stretched model would).

    The lattice (gradient) term is not stretched but derived from the vehicle's limits (a deviation from
    the report's values and Olfati-Saber's (2006) examples, issue 13). A neighbour's term
    ``phi_alpha n_ij`` is at most ``b / sqrt(eps)``, and ``phi``'s sigmoid has unit width in the
    sigma-norm, i.e. ``sqrt(1 + eps d^2) / d`` metres at ``d``:

    - ``eps = (0.05 d)^2`` makes that width ``sqrt((0.05 d)^2 + 1 / d^2)``, 5 % of ``d`` at a vehicle's
      scale like the report-scale model's (0.35 m at 7 m); for :data:`PAV` 7.5 m (``eps = 56.25``).
    - ``a = b / 4`` keeps the report's ratio, and ``b`` is chosen so that an agent displaced by up to one
      transition width (``0.05 d``) from its site in a hexagonal lattice, among its six neighbours, gets
      at most :data:`LATTICE_SHARE` (0.5) ``max_accel`` from them (computed over the directions of the
      lattice's symmetry cell). The other half is headroom for the migration (whose pull, 0.57
      ``max_accel`` for :data:`PAV`, acts fully only away from cruise), the right-hand rule (0.5
      ``max_accel``, only when blocked) and the safety filter's braking. A settled lattice deviates
      from ``d`` by 1-4 % on average (``python -m evaluation.lattice_calm``), so it stays within that share.

    For :data:`PAV` that is ``a = 21.0``, ``b = 84.1``: a neighbour's repulsion ``b / sqrt(eps)`` is at
    most 11.2 m/s^2 (3.8 ``max_accel``), reached only well inside ``d`` (the bump ``rho_h`` already
    weighs ``d`` by about 0.1); an agent 10 % of ``d`` off its site gets 1.1 ``max_accel`` and one
    compressed to half of ``d`` saturates, as it should: the flock's repulsion must outweigh the
    migration's pull of the agents pressing behind it. A weaker lattice (``b / sqrt(eps) = 0.2
    max_accel``, measured with the stop-backup filter in ``python -m evaluation.encounters``) let the
    antipodal swaps of 16-64 PAVs collapse into a jam that only the safety filter held and the
    right-hand rule could not unwind: 0 % arrived in circle-16 and circle-32.

    The stretched report values (``eps = 0.1 / L^2``, ``a = 5 / T^2``, ``b = 20 / T^2``) gave
    ``b / sqrt(eps) = 106`` m/s^2, 36 times ``max_accel``, with a transition at ``d`` 1.6 cm wide
    (-17.4 m/s^2 at 0.999 ``d``, +4.2 at 1.001 ``d``): every agent's command saturated the actuator
    whichever way its neighbours sat, and the jerk bound turned that relay into a limit cycle (a
    settled 400-agent lattice had 77 % of PAVs above half of ``max_accel`` and neighbours 10.9 m/s
    apart; with these gains 0 % and under 1 m/s; ``python -m evaluation.lattice_calm``).

    The interaction range is ``1.2 d``, the sensors' range (``sensor_range``, used by the safety filter)
    the vehicle's sensing range, and the actuators get its ``max_speed``, ``max_accel``,
    ``tau`` (and ``max_jerk`` where :class:`~flocking.Params` has that field); the sensing range is at
    least :meth:`Vehicle.barrier_reach` at `dt`. A vehicle has arrived
    (leaves the en-route simulation for its final approach, which is not modelled) within its braking
    distance plus its protected radius of its destination: with bounded acceleration a vehicle that
    misses a 1 m arrival disc at cruise turns on a circle of radius ``v^2 / a`` (306 m for :data:`PAV`),
    and the migration term, saturated down to 1 m from the goal and weakly damped, then kept two PAVs
    that had crossed at 90 degrees orbiting 150-500 m from their goals for minutes.

    Route following: the returned :class:`~flocking.Migration` damps the whole velocity (at ``0.2 / T``,
    0.056 1/s for :data:`PAV`), far too slowly to hold a leg after a corner at a vehicle's scale. The
    scenario builders fly ``routes.following(migration)`` instead (:class:`~flocking.RouteFollowing`:
    the migration's cruise speed, and its pull ``c1`` as the largest acceleration it applies, so that
    the shares above still hold), and so should any run of many vehicles on routes.

    Parameters
    ----------
    vehicle : Vehicle
    dt : float, keyword-only
        Time step, s, > 0 and at most ``tau`` (the lag must be resolved), unless ``tau = 0`` (default
        0.25 s: the stretched model's dynamics are ``time_scale`` times slower than the report-scale
        model's, which steps at 0.1 s).

    Returns
    -------
    (Params, Migration)

    Raises
    ------
    InvalidParameterError
        If `vehicle` is not a :class:`Vehicle` or `dt` is out of range.

    Examples
    --------
    >>> params, migration = physics(PAV)
    >>> round(params.d, 1), round(params.r, 1), round(params.max_accel, 2), round(migration.cruise_speed, 6)
    (150.0, 180.0, 2.94, 30.0)
    """
    if not isinstance(vehicle, Vehicle):
        raise InvalidParameterError(f"`vehicle` must be a flocking.vehicles.Vehicle, but found {vehicle!r}.")
    dt = _positive("dt", dt)
    if vehicle.tau > 0.0 and dt > vehicle.tau:
        raise InvalidParameterError(
            f"`dt` must be at most the vehicle's tau={vehicle.tau!r}, but found {dt!r}."
        )
    scale, time = vehicle.length_scale, vehicle.time_scale
    d = vehicle.lattice_distance
    options = {
        "eps": (_TRANSITION * d) ** 2,
        "a": _BASE_A / _BASE_B,
        "b": 1.0,
        "d": d,
        "r": 1.2 * vehicle.lattice_distance,
        "sensor_range": max(vehicle.sensing_range, vehicle.barrier_reach(max(dt, 1e-3))),
        "c1": 0.0,
        "c2": 0.0,
        "normalise": False,
        "dt": dt,
        "arrival_radius": vehicle.braking_distance + vehicle.protected_radius,
        "max_speed": vehicle.max_speed,
        "max_accel": vehicle.max_accel,
        "tau": vehicle.tau,
        "max_jerk": vehicle.max_jerk,
    }
    unit = Params(**options)  # type: ignore[arg-type]
    # phi is linear in b at a fixed ratio a / b (its offset c depends on the ratio only)
    b = LATTICE_SHARE * vehicle.max_accel / _hexagon_peak(unit, _TRANSITION * d)
    params = replace(unit, a=b * _BASE_A / _BASE_B, b=b)
    migration = Migration(c1=_BASE_PULL * scale / time**2, c2=_BASE_DAMPING / time)
    return params, migration
