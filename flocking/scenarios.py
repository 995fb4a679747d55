"""Ready-made multi-PAV scenarios (report D5.5 §3.2 and §4.5): routes, parameters and pipeline together.

A :class:`Scenario` bundles what a run needs: the agents' :class:`~flocking.Routes`, the
:class:`~flocking.Params`, the :class:`~flocking.Pipeline` (route following, bounded migration, zone
repulsion) and the zones. The builders make the report's cases:

- :func:`two_streams`: two streams of PAVs whose routes share a leg (§3.2, joining and leaving flocks), the
  second flying it in the same or in the opposite direction;
- :func:`encounter`: two PAVs whose straight routes cross at an angle (180 degrees is head-on);
- :func:`random_traffic`: PAVs with random origins and destinations among no-fly zones (Fig. 18), on
  random zones or on a given map.

The default physics, :data:`PAV_PARAMS` and :data:`PAV_MIGRATION`, keep Olfati-Saber's lattice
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
a larger lattice for faster PAVs.
"""

from __future__ import annotations

import math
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
from .routes import Migration, Routes
from .sim import DEFAULT_PIPELINE, Pipeline, simulate
from .state import State, Trajectory

__all__ = [
    "PAV_MIGRATION",
    "PAV_PARAMS",
    "Scenario",
    "encounter",
    "pav_physics",
    "random_traffic",
    "random_zones",
    "two_streams",
]

FloatArray = NDArray[np.float64]

#: The model's parameters for route following: Olfati-Saber's lattice, repulsion ``b = 20``, no
#: normalisation by the neighbour count, no linear migration (see :class:`~flocking.Migration`), a 6 m/s
#: speed bound.
PAV_PARAMS = Params(b=20.0, normalise=False, c1=0.0, c2=0.0, max_speed=6.0)

#: Bounded migration towards the current waypoint: cruise at 5 m/s.
PAV_MIGRATION = Migration(c1=1.0, c2=0.2)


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

    def start(self) -> State:
        """The agents at their origins, at cruise speed along their first legs."""
        speed = min(self.migration.cruise_speed, self.params.max_speed)
        return self.routes.start(speed=speed)

    def steps_for(self, slack: float = 3.0) -> int:
        """Steps enough for the longest route at cruise speed, times `slack`."""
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
        pipeline = metrics.alone(self.pipeline) if alone else self.pipeline
        return simulate(
            self.start(),
            self.params,
            steps=self.steps_for() if steps is None else steps,
            pipeline=pipeline,
            save_every=save_every,
            rng=rng,
        )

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


def _pipeline(
    routes: Routes, obstacles: Obstacles | None, repulsion_range: float, migration: Migration
) -> Pipeline:
    terms: list[Any] = [migration]
    if obstacles is not None and obstacles.n_zones:
        terms.append(ZoneRepulsion(obstacles, range=repulsion_range))
    return routes.pipeline(DEFAULT_PIPELINE, terms=terms)


def _block(n: int, spacing: float, rng: np.random.Generator) -> FloatArray:
    """`n` offsets in a compact hexagonal patch of the given spacing, slightly jittered, centred."""
    side = math.ceil(math.sqrt(n))
    cells = np.array([(i + 0.5 * (j % 2), j * math.sqrt(3) / 2) for j in range(side) for i in range(side)])
    cells = cells[np.argsort(np.hypot(*(cells - cells.mean(axis=0)).T))][:n] * spacing
    return cells - cells.mean(axis=0) + rng.uniform(-0.3, 0.3, cells.shape)


def two_streams(
    *,
    per_stream: int = 5,
    opposite: bool = False,
    direction: str = "heading",
    shared: float = 600.0,
    approach: float = 300.0,
    lane: float = 0.0,
    seed: int = 0,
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
    shared, approach : float, keyword-only
        Length of the shared leg and of the legs to and from it, in metres.
    lane : float, keyword-only
        With `opposite`, stream 1 flies its leg this far to the side (a parallel lane), in metres.
    seed : int, keyword-only
        Jitter of the start positions.

    Returns
    -------
    Scenario
        ``groups`` is the stream of each agent.
    """
    _count("per_stream", per_stream, low=1)
    shared = _real("shared", shared, low=0.0, strict=True)
    approach = _real("approach", approach, low=0.0, strict=True)
    lane = _real("lane", lane)
    rng = np.random.default_rng(seed)
    params = replace(PAV_PARAMS, direction=direction)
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
        for offset in _block(per_stream, params.d, rng):
            # origins in a lattice patch, destinations in a patch three times wider, waypoints in common
            goal = w[-1] + 3.0 * (params.d * last + offset)
            routes.append(np.vstack([w[0] + back + offset, w[1:-1], goal]))
            groups.append(stream)
    routes_ = Routes(routes, capture_radius=10.0)
    return Scenario(
        name=f"two streams ({'opposite' if opposite else 'same way'}, c_d {direction})",
        routes=routes_,
        params=params,
        pipeline=_pipeline(routes_, None, 0.0, PAV_MIGRATION),
        protected_radius=3.0,
        groups=np.array(groups, dtype=np.intp),
    )


def encounter(angle: float, *, offset: float = 0.5, length: float = 150.0) -> Scenario:
    """Two PAVs on straight routes of equal length whose midpoints meet (up to `offset`) at `angle` degrees.

    ``angle = 180`` is head-on, 90 a right-angle crossing, small angles a converging encounter. Exact
    symmetry (``offset = 0``) is a potential-field deadlock: the pair stops face to face, so the default
    offsets the second route sideways by half a metre.
    """
    a = math.radians(_real("angle", angle))
    offset = _real("offset", offset)
    length = _real("length", length, low=0.0, strict=True)
    heading = np.array([math.cos(a), math.sin(a)])
    side = np.array([-heading[1], heading[0]])
    r0 = np.array([(-length, 0.0), (length, 0.0)])
    r1 = np.array([-length * heading + offset * side, length * heading + offset * side])
    routes = Routes([r0, r1], capture_radius=10.0)
    return Scenario(
        name=f"encounter at {angle:g} degrees",
        routes=routes,
        pipeline=_pipeline(routes, None, 0.0, PAV_MIGRATION),
        groups=np.array([0, 1], dtype=np.intp),
    )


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
    """`n` random points in `bounds`, at least `clearance` from the zones and `spacing` from each other."""
    x0, y0, x1, y1 = bounds
    if n == 0:
        return np.zeros((0, 2))
    chosen: list[FloatArray] = []
    for _ in range(200):
        cand = rng.uniform([x0, y0], [x1, y1], (4 * n, 2))
        if far_from is not None and far_from.n_zones:
            near = far_from.nearest(cand, within=clearance)
            bad = np.zeros(len(cand), dtype=bool)
            bad[near.agent] = True
            bad |= far_from.contains(cand).any(axis=1)
            cand = cand[~bad]
        for c in cand:
            if all(np.hypot(*(c - p)) >= spacing for p in chosen):
                chosen.append(c)
                if len(chosen) == n:
                    return np.array(chosen)
    raise InvalidParameterError(f"could not place {n} points {spacing} m apart outside the zones.")


def random_traffic(
    n: int,
    *,
    zones: Sequence[Any] | None = None,
    n_zones: int = 6,
    extent: float = 1600.0,
    bounds: ArrayLike | None = None,
    margin: float = 30.0,
    repulsion_range: float = 20.0,
    min_trip: float = 0.0,
    max_trip: float = math.inf,
    scale: float = 1.0,
    seed: int = 0,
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
        The map; ``None`` draws `n_zones` :func:`random_zones` in ``[0, extent]^2``.
    bounds : (4,) array_like or None, keyword-only
        ``(xmin, ymin, xmax, ymax)`` of the origins and destinations; default the square of `extent`.
    margin, repulsion_range : float, keyword-only
        Planning margin and range of the repulsion (below the margin), in metres.
    min_trip, max_trip : float, keyword-only
        Bounds on the straight-line distance between an origin and its destination.
    scale : float, keyword-only
        Physics of :func:`pav_physics` (``scale=5``: 25 m/s, 35 m lattice); the protected radius scales
        with it (3 m at scale 1).
    seed : int, keyword-only
        Seed of the zones, origins and destinations.

    Returns
    -------
    Scenario
    """
    n = _count("n", n)
    extent = _real("extent", extent, low=0.0, strict=True)
    margin = _real("margin", margin, low=0.0)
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
    params, migration = pav_physics(scale, dt=PAV_PARAMS.dt)
    if zones is None:
        zones = random_zones(n_zones, extent=extent, seed=seed)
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
    routes = Routes.plan(origins, destinations, zones, margin=margin, capture_radius=10.0)
    return Scenario(
        name=f"{n} PAVs among {obstacles.n_zones} zones",
        routes=routes,
        params=params,
        pipeline=_pipeline(routes, obstacles, repulsion_range, migration),
        zones=zones,
        obstacles=obstacles,
        margin=margin,
        protected_radius=3.0 * scale,
        groups=np.zeros(n, dtype=np.intp),
        migration=migration,
    )
