"""Ready-made multi-PAV scenarios (report D5.5 §3.2 and §4.5): routes, parameters and pipeline together.

A :class:`Scenario` bundles what a run needs: the agents' :class:`~flocking.Routes`, the
:class:`~flocking.Params`, the :class:`~flocking.Pipeline` (route following, bounded migration, zone
repulsion) and the zones. The builders make the report's cases:

- :func:`two_streams`: two streams of PAVs whose routes share a leg (§3.2, joining and leaving flocks), the
  second flying it in the same or in the opposite direction;
- :func:`encounter`: two PAVs whose straight routes cross at an angle (180 degrees is head-on);
- :func:`random_traffic`: PAVs with random origins and destinations among no-fly zones (Fig. 18), on
  random zones or on a given map;
- :func:`circle_swap`: PAVs evenly spaced on a circle swapping with their antipodes (the dense symmetric
  encounter of the collision-avoidance literature);
- :func:`crossing_streams`: two single-file streams crossing at an angle.

Every builder flies a :class:`~flocking.vehicles.Vehicle`, by default :data:`~flocking.vehicles.PAV`
(30 m/s cruise, 0.3 g, 153 m lattice, 50 m protected radius; :func:`flocking.vehicles.physics`), and
its default lengths (legs, extents, margins, capture radii) are the report-scale ones below stretched by
the vehicle's :attr:`~flocking.vehicles.Vehicle.length_scale`. ``vehicle=None`` asks explicitly for the
report-scale model described next, with unbounded acceleration; a :class:`Scenario` whose parameters
leave the acceleration unbounded without that request warns (:class:`UnboundedDynamicsWarning`) when run.

The report-scale physics, :data:`PAV_PARAMS` and :data:`PAV_MIGRATION`, keep Olfati-Saber's lattice
(``d = 7`` m, ``r = 8.4`` m) and fly at a cruise speed of 5 m/s with the bounded migration term
(:class:`~flocking.Migration`, 1 m/s^2 pull, 0.2 1/s damping) and a 6 m/s speed bound. Two choices depart
from the report, both for mid-air safety, and were measured on :func:`two_streams` (10 PAVs):

- ``b = 20`` (repulsion four times the attraction, which Olfati-Saber's ``0 < a <= b`` allows; the report
  uses ``a = b = 5``);
- ``normalise=False``: the report's optional division of the gradient term by ``card(N_i)`` also divides
  the *repulsion*, so a PAV in a flock is pushed away from an intruder the weaker the more neighbours it
  has. With ``a = b = 5`` and the normalisation, two opposite flocks meeting head-on came within 0.49 m
  (and two merging streams within 2.1 m); with both changes the minimum separation stayed above 5.6 m.

Faster flight with this lattice loses separation in head-on encounters (the repulsion acts only within
``d``): at 10 m/s two PAVs met head-on came within 0.4 m (``a = b = 5``). :func:`pav_physics` scales it to
a larger lattice for faster PAVs (without acceleration bounds; :func:`flocking.vehicles.physics`
supersedes it).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import metrics
from ._checks import at_least as _real
from ._checks import count as _count
from .errors import InvalidParameterError
from .obstacles import Obstacles, ZoneRepulsion
from .params import Params
from .routes import Migration, RouteFollowing, Routes
from .safety import SafetyFilter
from .sim import DEFAULT_PIPELINE, ControlTerm, Pipeline, simulate
from .state import State, Trajectory
from .tiebreak import RightHandRule
from .vehicles import PAV, Vehicle, physics

__all__ = [
    "NOISE_SIGMAS",
    "PAV_MIGRATION",
    "PAV_PARAMS",
    "REPORT_SLACK",
    "VEHICLE_SLACK",
    "Scenario",
    "UnboundedDynamicsWarning",
    "circle_swap",
    "crossing_streams",
    "encounter",
    "pav_physics",
    "preset_terms",
    "random_traffic",
    "random_zones",
    "two_streams",
    "with_sensor_noise",
]

FloatArray = NDArray[np.float64]

#: The model's parameters for route following: Olfati-Saber's lattice, repulsion ``b = 20``, no
#: normalisation by the neighbour count, no linear migration (see :class:`~flocking.Migration`), a 6 m/s
#: speed bound.
PAV_PARAMS = Params(b=20.0, normalise=False, c1=0.0, c2=0.0, max_speed=6.0)

#: Bounded migration towards the current waypoint: cruise at 5 m/s.
PAV_MIGRATION = Migration(c1=1.0, c2=0.2)


#: Time allowed for a report-scale scenario, in multiples of its longest route at cruise speed.
REPORT_SLACK = 3.0

#: Time allowed for a scenario flying a vehicle preset, in multiples of its longest route at cruise
#: speed: dense symmetric swaps at the acceleration bound resolve through slow roundabouts (measured
#: with the PAV preset and the safety filter: the last of 32 PAVs in an antipodal swap arrived after
#: about 10 times its straight-line time).
VEHICLE_SLACK = 15.0


class UnboundedDynamicsWarning(UserWarning):
    """A many-PAV scenario runs with unbounded acceleration without having asked for it."""


def pav_physics(scale: float = 1.0, *, dt: float = 0.1) -> tuple[Params, Migration]:
    """:data:`PAV_PARAMS` and :data:`PAV_MIGRATION` with lengths and speeds scaled by `scale`.

    Lengths (``d``, ``r``), speeds and accelerations grow by `scale` at the same time scale, and ``eps``
    shrinks by ``scale^2`` so that the sigma-norm scales like a squared length and ``n_ij`` like a
    length: the gradient and velocity terms then scale like accelerations (the sigmoid ``phi`` is not
    scale-invariant, so this is close to, not exactly, the same flight). ``scale=5`` flies at 25 m/s with
    a 35 m lattice, a PAV's cruise on a real map.
    """
    _real("scale", scale, low=0.0, strict=True)
    p = PAV_PARAMS
    params = replace(
        p,
        eps=p.eps / scale**2,
        d=p.d * scale,
        r=p.r * scale,
        max_speed=p.max_speed * scale,
        dt=dt,  # type: ignore[operator]
    )
    return params, Migration(c1=PAV_MIGRATION.c1 * scale, c2=PAV_MIGRATION.c2)


@dataclass(frozen=True)
class Scenario:
    """A multi-PAV run, ready to simulate.

    Attributes
    ----------
    name : str
    routes : Routes
        One route per agent.
    params : Params
    pipeline : Pipeline
        Route following (:meth:`Routes.arrive`), migration and, with zones, :class:`ZoneRepulsion`.
    zones : tuple
        The zones as given (for drawing), possibly empty.
    obstacles : Obstacles or None
        The zones prepared for the metrics and the repulsion.
    margin : float
        Planning margin of the routes.
    protected_radius : float
        The radius whose intrusion counts as a loss of separation.
    groups : (k,) int ndarray
        A group label per agent (for example the stream it belongs to).
    migration : Migration
        The migration term in the pipeline (its cruise speed sets the initial speed).
    vehicle : Vehicle or None
        The vehicle whose physics the scenario flies (``None``: the report-scale model).
    unbounded : bool
        The caller asked for unbounded acceleration (``vehicle=None`` in a builder); otherwise running
        with ``params.max_accel = inf`` warns with :class:`UnboundedDynamicsWarning`.
    """

    name: str
    routes: Routes
    params: Params = PAV_PARAMS
    pipeline: Pipeline = DEFAULT_PIPELINE
    zones: tuple[Any, ...] = ()
    obstacles: Obstacles | None = None
    margin: float = 0.0
    protected_radius: float = 3.0
    groups: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    migration: Migration = PAV_MIGRATION
    vehicle: Vehicle | None = None
    unbounded: bool = False

    def start(self) -> State:
        """The agents at their origins, at cruise speed along their first legs."""
        speed = min(self.migration.cruise_speed, self.params.max_speed)
        return self.routes.start(speed=speed)

    def steps_for(self, slack: float | None = None) -> int:
        """Steps enough for the longest route at cruise speed, times `slack` (default
        :data:`REPORT_SLACK` for the report-scale model, :data:`VEHICLE_SLACK` with a vehicle)."""
        if slack is None:
            slack = REPORT_SLACK if self.vehicle is None else VEHICLE_SLACK
        speed = min(self.migration.cruise_speed, self.params.max_speed)
        longest = float(self.routes.lengths.max()) if len(self.routes) else 0.0
        return math.ceil(slack * longest / speed / self.params.dt) + 100

    def run(
        self,
        *,
        steps: int | None = None,
        save_every: int = 1,
        alone: bool = False,
        rng: np.random.Generator | None = None,
    ) -> Trajectory:
        """Simulate the scenario (every agent as if alone with `alone`, the baseline of extra time); `rng`
        drives the sensors' noise and is needed only when ``params`` has some."""
        if not self.unbounded and not math.isfinite(self.params.max_accel):
            warnings.warn(
                f"scenario {self.name!r} runs with unbounded acceleration (params.max_accel=inf): build it "
                "with a vehicle (flocking.vehicles.PAV) or ask for the report-scale model with vehicle=None.",
                UnboundedDynamicsWarning,
                stacklevel=2,
            )
        pipeline = metrics.alone(self.pipeline) if alone else self.pipeline
        return simulate(
            self.start(),
            self.params,
            steps=self.steps_for() if steps is None else steps,
            pipeline=pipeline,
            save_every=save_every,
            rng=rng,
        )

    def with_routes(self, routes: Routes, /, **changes: Any) -> Scenario:
        """The scenario flying other `routes` (same physics, terms and safety layer), with `changes` to
        its other fields (as :func:`dataclasses.replace`).

        The pipeline's arrival stage becomes ``routes.arrive`` and its :class:`~flocking.RouteFollowing`
        terms follow `routes` (a term holds the routes it follows, so replacing only ``routes`` and
        ``arrive`` would leave it on the old ones).

        Raises
        ------
        InvalidParameterError
            If `routes` is not a :class:`~flocking.Routes`.
        """
        if not isinstance(routes, Routes):
            raise InvalidParameterError(f"`routes` must be a flocking.Routes, but found {routes!r}.")
        terms = tuple(
            t.for_routes(routes) if isinstance(t, RouteFollowing) else t for t in self.pipeline.terms
        )
        pipeline = replace(self.pipeline, arrive=routes.arrive, terms=terms)
        return replace(self, routes=routes, pipeline=pipeline, **changes)

    def summary(self, traj: Trajectory, /, *, baseline: Trajectory | None = None) -> dict[str, float]:
        """:func:`flocking.metrics.summary` with the scenario's radii, zones and routes."""
        assert self.params.r is not None
        return metrics.summary(
            traj,
            protected_radius=self.protected_radius,
            flock_radius=self.params.r,
            zones=self.obstacles,
            routes=self.routes,
            baseline=baseline,
            d=self.params.d,
        )


def _vehicle_physics(vehicle: Vehicle | None) -> tuple[Params, Migration, float, float]:
    """Params, migration, length scale and protected radius of `vehicle` (``None``: report scale)."""
    if vehicle is None:
        return PAV_PARAMS, PAV_MIGRATION, 1.0, 3.0
    if not isinstance(vehicle, Vehicle):
        raise InvalidParameterError(
            f"`vehicle` must be a flocking.vehicles.Vehicle or None, but found {vehicle!r}."
        )
    params, migration = physics(vehicle, dt=min(0.25, vehicle.tau or 0.25))
    return params, migration, vehicle.length_scale, vehicle.protected_radius


def _length(
    name: str, value: float | None, default: float, *, low: float = 0.0, strict: bool = True
) -> float:
    """`value` checked, or `default` (already scaled) when it is ``None``."""
    return default if value is None else _real(name, value, low=low, strict=strict)


def preset_terms(routes: Routes, migration: Migration, /) -> list[ControlTerm]:
    """The control terms every builder flies with a vehicle preset: the route following of `routes` with
    `migration`'s cruise speed and pull (:meth:`Routes.following`), yielding to a
    :class:`~flocking.RightHandRule` of that cruise speed, and the rule itself (one rule, so its degrees of
    blocking are computed once a step for both).

    Examples
    --------
    >>> from flocking import vehicles
    >>> _, migration = vehicles.physics(vehicles.PAV)
    >>> [type(t).__name__ for t in preset_terms(Routes([[(0, 0), (5000, 0)]]), migration)]
    ['RouteFollowing', 'RightHandRule']
    """
    rule = RightHandRule(cruise_speed=migration.cruise_speed)
    return [routes.following(migration, yield_to=rule), rule]


def _pipeline(
    routes: Routes,
    obstacles: Obstacles | None,
    repulsion_range: float,
    migration: Migration,
    *,
    protected: float | None = None,
) -> Pipeline:
    """The scenario's pipeline; with a vehicle (``protected``: its protected radius) the route following
    holds the legs (:class:`~flocking.RouteFollowing` with `migration`'s cruise and pull, instead of
    `migration` itself, yielding to the right-hand rule), and the right-hand rule and the safety filter
    (pairs keep ``protected``, agents the zones' margin of ``protected``) are on."""
    terms: list[Any] = [migration] if protected is None else preset_terms(routes, migration)
    zoned = obstacles is not None and obstacles.n_zones > 0
    if zoned:
        terms.append(ZoneRepulsion(obstacles, range=repulsion_range))
    pipeline = routes.pipeline(DEFAULT_PIPELINE, terms=terms)
    if protected is None:
        return pipeline
    layer = SafetyFilter(protected, zones=obstacles if zoned else None, zone_margin=protected)
    return replace(pipeline, safety=layer)


def _block(n: int, spacing: float, rng: np.random.Generator, *, jitter: float = 0.3) -> FloatArray:
    """`n` offsets in a compact hexagonal patch of the given spacing, jittered by up to `jitter`, centred."""
    side = math.ceil(math.sqrt(n))
    cells = np.array([(i + 0.5 * (j % 2), j * math.sqrt(3) / 2) for j in range(side) for i in range(side)])
    cells = cells[np.argsort(np.hypot(*(cells - cells.mean(axis=0)).T))][:n] * spacing
    return cells - cells.mean(axis=0) + rng.uniform(-jitter, jitter, cells.shape)


def two_streams(
    *,
    per_stream: int = 5,
    opposite: bool = False,
    direction: str = "heading",
    shared: float | None = None,
    approach: float | None = None,
    lane: float = 0.0,
    seed: int = 0,
    vehicle: Vehicle | None = PAV,
) -> Scenario:
    """Two streams of PAVs whose routes share a leg (§3.2).

    Stream 0 flies from the south-west onto the shared leg ``(0, 0) -> (shared, 0)`` and leaves it to the
    south-east. Stream 1 comes from the north-west and leaves to the north-east (``opposite=False``: it
    joins stream 0 on the leg), or flies the whole thing backwards (``opposite=True``: the streams meet
    head-on on the leg). Each stream starts as one compact flock at lattice spacing.

    Parameters
    ----------
    per_stream : int, keyword-only
        Agents per stream, >= 1.
    opposite : bool, keyword-only
        Stream 1 flies the shared leg in the opposite direction.
    direction : str, keyword-only
        The direction coefficient's reading (``"none"`` ablates ``c_d``: ``c_d = 1``).
    shared, approach : float or None, keyword-only
        Length of the shared leg and of the legs to and from it, in metres (default 600 and 300 m times
        the vehicle's length scale).
    lane : float, keyword-only
        With `opposite`, stream 1 flies its leg this far to the side (a parallel lane), in metres.
    seed : int, keyword-only
        Jitter of the start positions.
    vehicle : Vehicle or None, keyword-only
        The vehicle (default :data:`~flocking.vehicles.PAV`); ``None``: the report-scale model.

    Returns
    -------
    Scenario
        ``groups`` is the stream of each agent.
    """
    _count("per_stream", per_stream, low=1)
    base, migration, scale, protected = _vehicle_physics(vehicle)
    shared = _length("shared", shared, 600.0 * scale)
    approach = _length("approach", approach, 300.0 * scale)
    lane = _real("lane", lane)
    rng = np.random.default_rng(seed)
    params = replace(base, direction=direction)
    a = approach / math.sqrt(2.0)
    ends = {
        0: [(-a, -a), (0.0, 0.0), (shared, 0.0), (shared + a, -a)],
        1: [(-a, a), (0.0, 0.0), (shared, 0.0), (shared + a, a)],
    }
    if opposite:
        ends[1] = [(shared + a, a + lane), (shared, lane), (0.0, lane), (-a, a + lane)]
    routes, groups = [], []
    for stream in (0, 1):
        w = np.array(ends[stream])
        first = (w[1] - w[0]) / np.linalg.norm(w[1] - w[0])
        back = -first * 2.0 * params.d  # the patch sits behind the origin, along the first leg
        last = (w[-1] - w[-2]) / np.linalg.norm(w[-1] - w[-2])
        for offset in _block(per_stream, params.d, rng, jitter=0.3 * scale):
            # origins in a lattice patch, destinations in a patch three times wider, waypoints in common
            goal = w[-1] + 3.0 * (params.d * last + offset)
            routes.append(np.vstack([w[0] + back + offset, w[1:-1], goal]))
            groups.append(stream)
    routes_ = Routes(routes, capture_radius=10.0 * scale)
    return Scenario(
        name=f"two streams ({'opposite' if opposite else 'same way'}, c_d {direction})",
        routes=routes_,
        params=params,
        pipeline=_pipeline(routes_, None, 0.0, migration, protected=None if vehicle is None else protected),
        protected_radius=protected,
        groups=np.array(groups, dtype=np.intp),
        migration=migration,
        vehicle=vehicle,
        unbounded=vehicle is None,
    )


def encounter(
    angle: float,
    *,
    offset: float | None = None,
    length: float | None = None,
    vehicle: Vehicle | None = PAV,
) -> Scenario:
    """Two PAVs on straight routes of equal length whose midpoints meet (up to `offset`) at `angle` degrees.

    ``angle = 180`` is head-on, 90 a right-angle crossing, small angles a converging encounter. Exact
    symmetry (``offset = 0``) is a potential-field deadlock: the pair stops face to face, so the default
    offsets the second route sideways by half a metre times the vehicle's length scale.

    Parameters
    ----------
    angle : float
        Angle between the two routes, degrees.
    offset, length : float or None, keyword-only
        Sideways offset of the second route and half the length of each route, in metres (default 0.5
        and 150 m times the vehicle's length scale).
    vehicle : Vehicle or None, keyword-only
        The vehicle (default :data:`~flocking.vehicles.PAV`); ``None``: the report-scale model.

    Returns
    -------
    Scenario
    """
    a = math.radians(_real("angle", angle))
    params, migration, scale, protected = _vehicle_physics(vehicle)
    offset = _length("offset", offset, 0.5 * scale, low=-math.inf)
    length = _length("length", length, 150.0 * scale)
    heading = np.array([math.cos(a), math.sin(a)])
    side = np.array([-heading[1], heading[0]])
    r0 = np.array([(-length, 0.0), (length, 0.0)])
    r1 = np.array([-length * heading + offset * side, length * heading + offset * side])
    routes = Routes([r0, r1], capture_radius=10.0 * scale)
    return Scenario(
        name=f"encounter at {angle:g} degrees",
        routes=routes,
        params=params,
        pipeline=_pipeline(routes, None, 0.0, migration, protected=None if vehicle is None else protected),
        protected_radius=protected,
        groups=np.array([0, 1], dtype=np.intp),
        migration=migration,
        vehicle=vehicle,
        unbounded=vehicle is None,
    )


def _straight_or_planned(
    origins: FloatArray,
    destinations: FloatArray,
    zones: Sequence[Any] | None,
    margin: float,
    capture_radius: float,
) -> tuple[Routes, tuple[Any, ...], Obstacles | None]:
    """Straight routes without zones, else exact shortest paths around them (after checking the ends)."""
    if zones is None:
        routes = Routes([np.array([o, g]) for o, g in zip(origins, destinations, strict=True)],
                        capture_radius=capture_radius)  # fmt: skip
        return routes, (), None
    zones = tuple(zones)
    obstacles = Obstacles(zones)
    ends = np.vstack([origins, destinations])
    bad = np.zeros(len(ends), dtype=bool)
    if obstacles.n_zones:
        bad |= obstacles.contains(ends).any(axis=1)
        if margin > 0:
            bad[obstacles.nearest(ends, within=margin).agent] = True
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InvalidParameterError(
            f"`zones` must leave every origin and destination outside the zones and their margin={margin:g} "
            f"m, but found {ends[k].tolist()!r} inside."
        )
    routes = Routes.plan(origins, destinations, zones, margin=margin, capture_radius=capture_radius)
    return routes, zones, obstacles


def _scenario(
    name: str,
    origins: FloatArray,
    destinations: FloatArray,
    groups: NDArray[np.intp],
    vehicle: Vehicle | None,
    zones: Sequence[Any] | None,
    margin: float | None,
    repulsion_range: float | None,
) -> Scenario:
    params, migration, scale, protected = _vehicle_physics(vehicle)
    margin = _length("margin", margin, 30.0 * scale, strict=False)
    repulsion_range = _length("repulsion_range", repulsion_range, 20.0 * scale)
    routes, zones_, obstacles = _straight_or_planned(origins, destinations, zones, margin, 10.0 * scale)
    return Scenario(
        name=name,
        routes=routes,
        params=params,
        pipeline=_pipeline(
            routes, obstacles, repulsion_range, migration, protected=None if vehicle is None else protected
        ),
        zones=zones_,
        obstacles=obstacles,
        margin=margin if zones is not None else 0.0,
        protected_radius=protected,
        groups=groups,
        migration=migration,
        vehicle=vehicle,
        unbounded=vehicle is None,
    )


def circle_swap(
    n: int,
    radius: float | None = None,
    /,
    *,
    center: tuple[float, float] = (0.0, 0.0),
    rotation: float = 0.0,
    zones: Sequence[Any] | None = None,
    margin: float | None = None,
    repulsion_range: float | None = None,
    vehicle: Vehicle | None = PAV,
) -> Scenario:
    """`n` PAVs evenly spaced on a circle, each flying to the antipodal point: a symmetric swap.

    Without zones every route is the diameter through the centre, so all `n` PAVs meet there at once
    (the dense symmetric encounter of the collision-avoidance literature); with `zones` the routes are the
    shortest paths around them (:meth:`Routes.plan`) and the zone repulsion acts.

    Parameters
    ----------
    n : int
        Number of PAVs, >= 1.
    radius : float or None
        Radius of the circle in metres; default ``max(5, n / pi) * d`` (neighbours on the circle start at
        least two lattice distances apart).
    center : (2,) tuple of float, keyword-only
    rotation : float, keyword-only
        Angle of the first PAV on the circle, degrees.
    zones : sequence of zones or None, keyword-only
        Optional no-fly zones; no origin or destination may be inside one.
    margin, repulsion_range : float or None, keyword-only
        Planning margin and range of the repulsion, as for :func:`random_traffic`.
    vehicle : Vehicle or None, keyword-only
        The vehicle (default :data:`~flocking.vehicles.PAV`); ``None``: the report-scale model.

    Returns
    -------
    Scenario
        ``groups`` is each PAV's index on the circle.

    Raises
    ------
    InvalidParameterError
        If `n` or `radius` is out of range, or an end lies in a zone.

    Examples
    --------
    >>> sc = circle_swap(4)
    >>> len(sc.routes), round(float(sc.routes.lengths[0]) / sc.params.d, 6)
    (4, 10.0)
    """
    n = _count("n", n, low=1)
    params, _, _, _ = _vehicle_physics(vehicle)
    radius = _length("radius", radius, max(5.0, n / math.pi) * params.d)
    c = np.array([_real("center[0]", center[0]), _real("center[1]", center[1])])
    theta = math.radians(_real("rotation", rotation)) + 2.0 * np.pi * np.arange(n) / n
    unit = np.column_stack([np.cos(theta), np.sin(theta)])
    return _scenario(
        f"circle swap of {n}", c + radius * unit, c - radius * unit, np.arange(n, dtype=np.intp),
        vehicle, zones, margin, repulsion_range,
    )  # fmt: skip


def crossing_streams(
    per_stream: int = 5,
    /,
    *,
    angle: float = 90.0,
    spacing: float | None = None,
    length: float | None = None,
    zones: Sequence[Any] | None = None,
    margin: float | None = None,
    repulsion_range: float | None = None,
    vehicle: Vehicle | None = PAV,
) -> Scenario:
    """Two single-file streams of PAVs whose straight tracks cross at the origin at `angle` degrees.

    Stream 0 flies along +x, stream 1 along the direction `angle` degrees from it. In each stream the
    PAVs fly in file `spacing` apart, the first starting `length` before the crossing; every PAV flies
    ``2 length`` plus the file's length, so the file keeps its order and spacing when alone.

    Parameters
    ----------
    per_stream : int
        PAVs per stream, >= 1.
    angle : float, keyword-only
        Angle between the tracks, degrees (180 is head-on).
    spacing : float or None, keyword-only
        Along-track spacing in metres; default two lattice distances.
    length : float or None, keyword-only
        Distance of each stream's first PAV from the crossing, metres; default ``10 d``.
    zones, margin, repulsion_range, vehicle : keyword-only
        As for :func:`circle_swap`.

    Returns
    -------
    Scenario
        ``groups`` is the stream of each PAV.
    """
    per_stream = _count("per_stream", per_stream, low=1)
    params, _, _, _ = _vehicle_physics(vehicle)
    a = math.radians(_real("angle", angle))
    spacing = _length("spacing", spacing, 2.0 * params.d)
    length = _length("length", length, 10.0 * params.d)
    trip = 2.0 * length + per_stream * spacing
    origins, destinations, groups = [], [], []
    for stream, heading in enumerate((0.0, a)):
        u = np.array([math.cos(heading), math.sin(heading)])
        for k in range(per_stream):
            start = -(length + k * spacing) * u
            origins.append(start)
            destinations.append(start + trip * u)
            groups.append(stream)
    return _scenario(
        f"crossing streams at {angle:g} degrees", np.array(origins), np.array(destinations),
        np.array(groups, dtype=np.intp), vehicle, zones, margin, repulsion_range,
    )  # fmt: skip


def random_zones(
    count: int, *, extent: float = 1600.0, radius: tuple[float, float] = (90.0, 170.0), seed: int = 0
) -> list[FloatArray]:
    """`count` disjoint star-shaped zones (5-9 vertices) on a jittered grid inside ``[0, extent]^2``.

    Returns
    -------
    list of (m, 2) ndarray
        Counter-clockwise vertex arrays.
    """
    count = _count("count", count)
    extent = _real("extent", extent, low=0.0, strict=True)
    if len(radius) != 2 or not 0 < _real("radius[0]", radius[0]) <= _real("radius[1]", radius[1]):
        raise InvalidParameterError(
            f"`radius` must be (low, high) with 0 < low <= high, but found {radius!r}."
        )
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(count))
    cell = extent / (side + 1)
    centres = [((i + 1) * cell, (j + 1) * cell) for j in range(side) for i in range(side)]
    chosen = rng.permutation(len(centres))[:count]
    zones = []
    for k in chosen:
        cx, cy = centres[k] + rng.uniform(-0.15, 0.15, 2) * cell
        m = int(rng.integers(5, 10))
        angles = np.sort(rng.uniform(0, 2 * np.pi, m))
        r = rng.uniform(*radius) * rng.uniform(0.6, 1.0, m)
        r = np.minimum(r, 0.4 * cell)
        zones.append(np.column_stack([cx + r * np.cos(angles), cy + r * np.sin(angles)]))
    return zones


def _spaced_points(
    n: int,
    bounds: tuple[float, float, float, float],
    far_from: Obstacles | None,
    clearance: float,
    spacing: float,
    rng: np.random.Generator,
) -> FloatArray:
    """`n` random points in `bounds`, at least `clearance` from the zones and `spacing` from each other.

    Uniform candidates come in batches of ``4 n``; those near the zones are dropped, and the rest are
    taken greedily in order, each kept when it is `spacing` or more from every point kept before it (the
    same points, in the same order, as a loop over the candidates would keep), until `n` are kept.

    Time complexity: O(m log m) per batch of m candidates, for a bounded density of points.
    """
    x0, y0, x1, y1 = bounds
    if n == 0:
        return np.zeros((0, 2))
    chosen = np.zeros((0, 2))
    for _ in range(200):
        cand = rng.uniform([x0, y0], [x1, y1], (4 * n, 2))
        if far_from is not None and far_from.n_zones:
            near = far_from.nearest(cand, within=clearance)
            bad = np.zeros(len(cand), dtype=bool)
            bad[near.agent] = True
            bad |= far_from.contains(cand).any(axis=1)
            cand = cand[~bad]
        chosen = _greedy_spaced(chosen, cand, spacing, n)
        if len(chosen) == n:
            return chosen
    raise InvalidParameterError(
        f"could not place {n} points {spacing:g} m apart outside the zones in [{x0:g}, {x1:g}] x "
        f"[{y0:g}, {y1:g}] (only {len(chosen)} fitted after 200 batches of candidates): lower `n` or "
        "enlarge the area."
    )


def _greedy_spaced(kept: FloatArray, cand: FloatArray, spacing: float, n: int) -> FloatArray:
    """`kept` followed by the candidates a greedy pass in order keeps (each kept when its distance,
    :func:`numpy.hypot`, to every point kept before it is at least `spacing`), up to `n` points in all.

    Candidates closer than `spacing` to a kept point are dropped first; the greedy pass over the rest is
    done in rounds over their conflict graph: a candidate with a kept earlier neighbour is dropped, one
    whose earlier neighbours are all dropped is kept, until every candidate is decided (each round
    decides at least the first undecided one). Close pairs are found with k-d trees, asking for slightly
    more than `spacing` (the trees' distances may differ from ``hypot``'s in the last bits), and decided
    by the same ``hypot`` test.
    """
    from scipy.spatial import cKDTree

    reach = spacing * (1.0 + 1e-9)
    tree = cKDTree(cand)
    if len(kept):
        near = cKDTree(kept).sparse_distance_matrix(tree, reach, output_type="ndarray")
        i, j = near["i"], near["j"]
        beaten = np.zeros(len(cand), dtype=bool)
        beaten[j[np.hypot(*(cand[j] - kept[i]).T) < spacing]] = True
        cand = cand[~beaten]
        tree = cKDTree(cand)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    early, late = pairs.min(axis=1), pairs.max(axis=1)
    close = np.hypot(*(cand[late] - cand[early]).T) < spacing
    early, late = early[close], late[close]
    status = np.zeros(len(cand), dtype=np.int8)  # 1 kept, -1 dropped, 0 undecided
    while True:
        undecided = status == 0
        if not undecided.any():
            break
        active = undecided[late]
        early, late = early[active], late[active]
        beaten = np.bincount(late[status[early] == 1], minlength=len(cand)) > 0
        status[undecided & beaten] = -1
        waiting = np.bincount(late[status[early] == 0], minlength=len(cand)) > 0
        status[(status == 0) & ~waiting] = 1
    return np.concatenate([kept, cand[status == 1]])[:n]


def random_traffic(
    n: int,
    *,
    zones: Sequence[Any] | None = None,
    n_zones: int = 6,
    extent: float | None = None,
    bounds: ArrayLike | None = None,
    margin: float | None = None,
    repulsion_range: float | None = None,
    min_trip: float = 0.0,
    max_trip: float = math.inf,
    scale: float | None = None,
    seed: int = 0,
    vehicle: Vehicle | None = PAV,
) -> Scenario:
    """`n` PAVs with random origins and destinations among no-fly zones (the report's Fig. 18).

    Origins and destinations are uniform in the area, outside the zones inflated by ``margin + d``, and
    at least ``3 d`` from each other; routes are the exact shortest paths around the zones inflated by
    `margin` (:class:`nfz.VisibilityGraph`); the zone repulsion acts within `repulsion_range` of a zone.

    Parameters
    ----------
    n : int
        Number of PAVs.
    zones : sequence of zones or None, keyword-only
        The map; ``None`` draws `n_zones` :func:`random_zones` in ``[0, extent]^2`` (their radii, 90-170 m
        at report scale, stretched by the vehicle's length scale).
    extent : float or None, keyword-only
        Side of the square area in metres (default 1600 m times the vehicle's length scale).
    bounds : (4,) array_like or None, keyword-only
        ``(xmin, ymin, xmax, ymax)`` of the origins and destinations; default the square of `extent`.
    margin, repulsion_range : float or None, keyword-only
        Planning margin and range of the repulsion (below the margin), in metres (default 30 and 20 m
        times the vehicle's length scale).
    min_trip, max_trip : float, keyword-only
        Bounds on the straight-line distance between an origin and its destination.
    scale : float or None, keyword-only
        Legacy: the unbounded physics of :func:`pav_physics` (``scale=5``: 25 m/s, 35 m lattice) instead
        of `vehicle`; the protected radius and the default lengths scale with it (3 m at scale 1).
    seed : int, keyword-only
        Seed of the zones, origins and destinations.
    vehicle : Vehicle or None, keyword-only
        The vehicle (default :data:`~flocking.vehicles.PAV`); ``None``: the report-scale model.

    Returns
    -------
    Scenario
    """
    n = _count("n", n)
    if scale is not None:
        params, migration = pav_physics(scale, dt=PAV_PARAMS.dt)
        # the legacy path keeps the report's default lengths and capture radius, as it always did
        length, protected, vehicle, unbounded = 1.0, 3.0 * scale, None, True
    else:
        params, migration, length, protected = _vehicle_physics(vehicle)
        unbounded = vehicle is None
    extent = _length("extent", extent, 1600.0 * length)
    margin = _length("margin", margin, 30.0 * length, strict=False)
    repulsion_range = _length("repulsion_range", repulsion_range, 20.0 * length)
    min_trip = _real("min_trip", min_trip, low=0.0)
    if isinstance(max_trip, bool) or not isinstance(max_trip, int | float | np.floating | np.integer):
        raise InvalidParameterError(f"`max_trip` must be a real number, but found {max_trip!r}.")
    if not max_trip >= min_trip:  # also NaN
        raise InvalidParameterError(f"`max_trip` must be >= min_trip={min_trip!r}, but found {max_trip!r}.")
    if bounds is not None:
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (4,) or not np.isfinite(b).all() or not (b[0] < b[2] and b[1] < b[3]):
            raise InvalidParameterError(
                f"`bounds` must be finite (xmin, ymin, xmax, ymax) with min < max, but found {bounds!r}."
            )
    rng = np.random.default_rng(seed)
    if zones is None:
        zones = random_zones(n_zones, extent=extent, radius=(90.0 * length, 170.0 * length), seed=seed)
    zones = tuple(zones)
    obstacles = Obstacles(zones)
    box = (0.0, 0.0, extent, extent) if bounds is None else tuple(float(b) for b in np.asarray(bounds))
    clearance = margin + params.d
    spacing = 3.0 * params.d
    origins = _spaced_points(n, box, obstacles, clearance, spacing, rng)  # type: ignore[arg-type]
    destinations = _spaced_points(n, box, obstacles, clearance, spacing, rng)  # type: ignore[arg-type]
    if min_trip > 0 or max_trip < math.inf:
        for _ in range(1000):
            trip = np.hypot(*(destinations - origins).T)
            short = np.flatnonzero((trip < min_trip) | (trip > max_trip))
            if not len(short):
                break
            for i in short:  # swap with a random other destination: the set stays spaced
                j = int(rng.integers(n))
                destinations[[i, j]] = destinations[[j, i]]
        else:
            # the random swaps did not converge: swap each agent out of range with a partner for which
            # both trips fit (only then, so that scenarios whose random swaps converge are unchanged)
            for _ in range(100):
                trip = np.hypot(*(destinations - origins).T)
                short = np.flatnonzero((trip < min_trip) | (trip > max_trip))
                if not len(short):
                    break
                for i in short:
                    mine = np.hypot(*(destinations - origins[i]).T)  # i takes j's destination
                    theirs = np.hypot(*(destinations[i] - origins).T)  # j takes i's destination
                    fits = (
                        (mine >= min_trip) & (mine <= max_trip) & (theirs >= min_trip) & (theirs <= max_trip)
                    )
                    good = np.flatnonzero(fits)
                    j = int(rng.choice(good)) if len(good) else int(rng.integers(n))
                    destinations[[i, j]] = destinations[[j, i]]
        trip = np.hypot(*(destinations - origins).T)
        short = np.flatnonzero((trip < min_trip) | (trip > max_trip))
        if len(short):
            raise InvalidParameterError(
                f"could not pair the origins and destinations with trips between min_trip={min_trip!r} and "
                f"max_trip={max_trip!r} m ({len(short)} of {n} out of range after 1100 rounds of swaps)."
            )
    routes = Routes.plan(origins, destinations, zones, margin=margin, capture_radius=10.0 * length)
    return Scenario(
        name=f"{n} PAVs among {obstacles.n_zones} zones",
        routes=routes,
        params=params,
        pipeline=_pipeline(
            routes, obstacles, repulsion_range, migration, protected=None if vehicle is None else protected
        ),
        zones=zones,
        obstacles=obstacles,
        margin=margin,
        protected_radius=protected,
        groups=np.zeros(n, dtype=np.intp),
        migration=migration,
        vehicle=vehicle,
        unbounded=unbounded,
    )


#: Standard deviations at which :func:`with_sensor_noise` bounds Gaussian sensor errors.
NOISE_SIGMAS = 4.0


def with_sensor_noise(
    scenario: Scenario, position_noise: float, velocity_noise: float, /, *, sigmas: float = NOISE_SIGMAS
) -> Scenario:
    """`scenario` with Gaussian sensor noise, and its safety layer planning with bounds derived from it.

    The sensors add independent Gaussian errors of standard deviation `position_noise` (m) and
    `velocity_noise` (m/s) per coordinate to each relative position and velocity an agent measures
    (``Params.position_noise``, ``velocity_noise``). The scenario's :class:`~flocking.SafetyFilter` is
    replaced by the same filter with ``position_error = sigmas * position_noise`` and ``velocity_error =
    sigmas * velocity_noise``, and the sensing range is raised to the barrier's reach with those errors
    (for a scenario with a vehicle). A Gaussian error is not bounded, so the filter's guarantee becomes a
    probabilistic one: the norm of a measurement's error exceeds ``k`` standard deviations with
    probability ``exp(-k^2 / 2)`` in 2-D (3.4e-4 at the default ``k = 4``) and ``2 (1 - Phi(k)) + k
    sqrt(2 / pi) exp(-k^2 / 2)`` in 3-D (1.1e-3 at ``k = 4``), independently in each step; such a
    measurement can loosen that agent's row in that step.

    Parameters
    ----------
    scenario : Scenario
    position_noise, velocity_noise : float
        Standard deviations, >= 0.
    sigmas : float, keyword-only
        The bounds in standard deviations, > 0 (default :data:`NOISE_SIGMAS`).

    Returns
    -------
    Scenario

    Raises
    ------
    InvalidParameterError
        If a value is out of range.

    Examples
    --------
    >>> sc = with_sensor_noise(circle_swap(4), 10.0, 1.0)
    >>> sc.params.position_noise, sc.pipeline.safety.position_error, sc.pipeline.safety.velocity_error
    (10.0, 40.0, 4.0)
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError(
            f"`scenario` must be a flocking.scenarios.Scenario, but found {scenario!r}."
        )
    position_noise = _real("position_noise", position_noise, low=0.0, strict=False)
    velocity_noise = _real("velocity_noise", velocity_noise, low=0.0, strict=False)
    sigmas = _real("sigmas", sigmas, low=0.0, strict=True)
    params = replace(scenario.params, position_noise=position_noise, velocity_noise=velocity_noise)
    layer = scenario.pipeline.safety
    if not isinstance(layer, SafetyFilter):
        return replace(scenario, params=params)
    noisy = layer.replace(position_error=sigmas * position_noise, velocity_error=sigmas * velocity_noise)
    if scenario.vehicle is not None:
        reach = scenario.vehicle.barrier_reach(
            max(params.dt, 1e-3), position_error=noisy.position_error, velocity_error=noisy.velocity_error
        )
        params = replace(params, sensor_range=max(params.sensor_range, reach))
    return replace(scenario, params=params, pipeline=replace(scenario.pipeline, safety=noisy))
