"""Vehicle presets with physical limits, and the flocking physics that fits each of them.

The flocking model of the report D5.5 is defined at a 7 m lattice and, in :mod:`flocking.scenarios`, a
5 m/s cruise with unbounded acceleration: no PAV flies like that. A :class:`Vehicle` holds what a real
vehicle can do (speeds, horizontal and vertical acceleration, response time, jerk, protected radius)
and derives from it the lengths the model needs:

- the *braking distance* from cruise ``v^2 / (2 a)``;
- the *closing stop distance* ``v_max^2 / a + 2 v_max t_r``: two vehicles closing head-on at ``2 v_max``
  that both brake at ``a`` after a response delay ``t_r`` (the time constant) come this much closer;
- the *sensing range* ``R + closing stop distance`` (at least ``1.2 * 3 R``): a pair first sensed there
  can still keep the protected radius ``R``; it is the range of the sensors (``Params.sensor_range``),
  which the safety filter (:class:`~flocking.SafetyFilter`) uses;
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
and time so that its lattice becomes ``d`` and its cruise the vehicle's, and adding the vehicle's
actuator limits. The presets are :data:`PAV` and :data:`SMALL_DRONE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .errors import InvalidParameterError
from .params import Params
from .routes import Migration

__all__ = [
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
        ``max(3.6 protected_radius, protected_radius + closing_stop_distance)``, the sensors' range.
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
    >>> v.braking_distance, v.sensing_range, round(v.lattice_distance, 6)
    (10.0, 70.46666666666667, 12.0)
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
        assumes): ``v_max^2 / a + 2 v_max (tau + T) + (4/3) a^3 / J^2``, m."""
        ramp = 2.0 * self.max_accel / self.max_jerk
        return (
            self.max_speed**2 / self.max_accel
            + 2.0 * self.max_speed * (self.tau + ramp)
            + 4.0 / 3.0 * self.max_accel**3 / self.max_jerk**2
        )

    @property
    def sensing_range(self) -> float:
        """The sensors' range ``max(1.2 d, R + closing_stop_distance)`` (``1.2 d = 3.6 R``, written as
        the flocking range ``r`` is, so the two agree to the bit), m."""
        return max(1.2 * self.lattice_distance, self.protected_radius + self.closing_stop_distance)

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
#: Derived: braking distance 153 m, sensing range 783 m (the jerk ramp adds 220 m), lattice ``d`` 150 m.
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
#: Derived: braking distance 14.7 m, sensing range 95.9 m, lattice ``d`` 30 m.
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


def physics(vehicle: Vehicle, /, *, dt: float = 0.25) -> tuple[Params, Migration]:
    """The flocking parameters and the migration term that fly `vehicle` within its limits.

    The report-scale physics (:data:`flocking.scenarios.PAV_PARAMS`: lattice 7 m, ``eps = 0.1``,
    ``a = 5``, ``b = 20``, no normalisation; :data:`flocking.scenarios.PAV_MIGRATION`: 1 m/s^2 pull,
    0.2 1/s damping, 5 m/s cruise) is stretched by the vehicle's :attr:`Vehicle.length_scale` ``L`` and
    :attr:`Vehicle.time_scale` ``T``: ``d = 7 L``, ``eps = 0.1 / L^2`` (the sigma-norm stays a squared
    length), ``a`` and ``b`` divided by ``T^2`` (the gradient term, ``~ b / sqrt(eps)``, then scales like
    an acceleration, ``L / T^2``), the pull times ``L / T^2`` and the damping divided by ``T``, so that a
    lone vehicle cruises at ``cruise_speed``. The velocity-consensus term has no gain and is left as it
    is (it damps relative velocities ``T`` times faster than the stretched model would). The interaction
    range is ``1.2 d``, the sensors' range (``sensor_range``, used by the safety filter) the vehicle's
    sensing range, and the actuators get its ``max_speed``, ``max_accel``,
    ``tau`` (and ``max_jerk`` where :class:`~flocking.Params` has that field). A vehicle has arrived
    (leaves the en-route simulation for its final approach, which is not modelled) within its braking
    distance plus its protected radius of its destination: with bounded acceleration a vehicle that
    misses a 1 m arrival disc at cruise turns on a circle of radius ``v^2 / a`` (306 m for :data:`PAV`),
    and the migration term, saturated down to 1 m from the goal and weakly damped, then kept two PAVs
    that had crossed at 90 degrees orbiting 150-500 m from their goals for minutes.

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
    options = {
        "eps": _BASE_EPS / scale**2,
        "a": _BASE_A / time**2,
        "b": _BASE_B / time**2,
        "d": vehicle.lattice_distance,
        "r": 1.2 * vehicle.lattice_distance,
        "sensor_range": vehicle.sensing_range,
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
    params = Params(**options)  # type: ignore[arg-type]
    migration = Migration(c1=_BASE_PULL * scale / time**2, c2=_BASE_DAMPING / time)
    return params, migration
