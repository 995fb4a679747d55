"""The planner API: :func:`plan` one route around zones with any registered planner."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import as_point, check_endpoints, check_extent, check_margin, check_quad_segs
from .errors import InvalidArgumentError, NoPathError
from .ompl_planners import OMPL_PLANNERS, ompl_path
from .roadmap import furthest_vertex, furthest_vertex_robust
from .route import Route
from .trips import warn_if_lonlat
from .validation import _sliver_exit, validate_route
from .visibility import VisibilityGraph
from .zones import Zone, as_zones

__all__ = ["PlanRequest", "PlannerFn", "PlannerResult", "plan", "planners"]


@dataclass(frozen=True)
class PlanRequest:
    """One planning problem as a registered planner receives it (endpoints already checked).

    Attributes
    ----------
    start, goal : (2,) float64 ndarray
        Free endpoints, distinct.
    zones : tuple of Zone
        The obstacles: the zones already inflated by the margin.
    boundary : Zone or None
        The flying corridor, if any.
    max_depth : int
        Recursion guard of the roadmap planners.
    options : mapping of str to Any
        Planner-specific options as given to :func:`plan`.
    """

    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    zones: tuple[Zone, ...]
    boundary: Zone | None
    max_depth: int
    options: Mapping[str, Any]


class PlannerResult(NamedTuple):
    """What a planner returns: the route's waypoints and what it reports about its run.

    Attributes
    ----------
    waypoints : (m, 2) float64 ndarray
        From ``start`` to ``goal``.
    info : mapping of str to Any
        Planner-specific figures (for example graph sizes or the detours taken), copied into
        :attr:`nfz.Route.info`.
    """

    waypoints: NDArray[np.float64]
    info: Mapping[str, Any]


class PlannerFn(Protocol):
    """A registered planner: a :class:`PlanRequest` in, a :class:`PlannerResult` out (raising
    :class:`nfz.NoPathError` when it finds no route)."""

    def __call__(self, request: PlanRequest, /) -> PlannerResult: ...


class _Planner(NamedTuple):
    run: PlannerFn
    description: str


def _no_options(name: str, options: Mapping[str, Any]) -> None:
    if options:
        raise InvalidArgumentError(f"planner {name!r} takes no options, but found {sorted(options)}.")


def _run_furthest_vertex(r: PlanRequest, /) -> PlannerResult:
    _no_options("furthest-vertex", r.options)
    return PlannerResult(furthest_vertex(r.start, r.goal, r.zones, max_depth=r.max_depth), {})


def _run_robust(r: PlanRequest, /) -> PlannerResult:
    _no_options("furthest-vertex-robust", r.options)
    info: dict[str, Any] = {}
    waypoints = furthest_vertex_robust(
        r.start, r.goal, r.zones, boundary=r.boundary, max_depth=r.max_depth, info=info
    )
    return PlannerResult(waypoints, info)


def _run_ompl(name: str) -> PlannerFn:
    def run(r: PlanRequest, /) -> PlannerResult:
        waypoints = ompl_path(r.start, r.goal, r.zones, planner=name, boundary=r.boundary, options=r.options)
        return PlannerResult(waypoints, dict(r.options))

    return run


def _run_visibility(r: PlanRequest, /) -> PlannerResult:
    _no_options("visibility", r.options)
    graph = VisibilityGraph(r.zones, boundary=r.boundary)
    waypoints = graph.waypoints(r.start, r.goal)
    return PlannerResult(waypoints, {"nodes": len(graph.nodes), "edges": len(graph.edges)})


_PLANNERS: dict[str, _Planner] = {
    "furthest-vertex": _Planner(
        _run_furthest_vertex,
        "the report's recursive furthest-vertex roadmap, one zone after another, exactly as published",
    ),
    "furthest-vertex-robust": _Planner(
        _run_robust,
        "furthest-vertex with merged hulls, two-sided taut detours, pocket handling: always valid",
    ),
    "visibility": _Planner(
        _run_visibility,
        "exact shortest route: bitangent visibility graph on the zones' true shapes (nfz.VisibilityGraph)",
    ),
    **{name: _Planner(_run_ompl(name), description) for name, (_, description) in OMPL_PLANNERS.items()},
}


def planners() -> dict[str, str]:
    """Every planner name accepted by :func:`plan`, with a one-line description.

    Examples
    --------
    >>> sorted(planners())  # doctest: +NORMALIZE_WHITESPACE
    ['furthest-vertex', 'furthest-vertex-robust', 'ompl-bitstar', 'ompl-informedrrtstar', 'ompl-prmstar',
     'ompl-rrtstar', 'visibility']
    """
    return {name: p.description for name, p in _PLANNERS.items()}


def plan(
    start: ArrayLike,
    goal: ArrayLike,
    zones: Any,
    /,
    *,
    margin: float = 0.0,
    planner: str = "furthest-vertex",
    boundary: Any = None,
    max_depth: int = 64,
    quad_segs: int = 8,
    options: Mapping[str, Any] | None = None,
) -> Route:
    """Plan a route from ``start`` to ``goal`` around no-fly zones.

    Every route returned is verified exactly before it is handed back: no segment enters a zone's open
    interior (touching a boundary is allowed), every point keeps a distance of at least ``margin`` from
    every zone, and the route stays inside ``boundary``.

    Parameters
    ----------
    start, goal : (2,) array_like
        Endpoints; they may lie on a zone's boundary, but not inside it or within its margin.
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays, or a GeoDataFrame (:func:`as_zones`)
    margin : float, default 0.0
        Safety margin (§4.3): zones are inflated by an outer polygonal approximation of this offset.
        An endpoint is refused only if its true distance to a zone is below the margin (decided
        exactly); an endpoint in the thin sliver between the true offset and its polygonal
        approximation is joined to the planned route by a short straight exit, checked exactly, so
        the route may then be slightly longer than the planner's optimum.
    planner : str, default "furthest-vertex"
        One of :func:`planners`.
    boundary : Zone or polygon, optional
        A flying corridor (§4.5) the route must stay inside.
    max_depth : int, default 64
        Recursion guard of the roadmap planners.
    quad_segs : int, default 8
        Chords per quarter circle of the inflated zones' rounded corners.
    options : mapping, optional
        Planner-specific options, passed through to the planner: the OMPL planners take ``time_limit``
        (seconds, default 1.0), ``seed`` and ``padding`` (see :func:`nfz.ompl_planners.ompl_path`); the
        others take none.

    Returns
    -------
    Route
        With ``timings`` ``{"prepare", "plan", "verify"}`` in seconds and planner ``info``.

    Raises
    ------
    InvalidArgumentError
        For non-finite or misshapen endpoints, a margin that is not a non-negative finite number (or is
        too small for the float resolution at the zones' coordinates), ``quad_segs`` outside
        ``[1, nfz.zones.MAX_QUAD_SEGS]``, a bad ``max_depth``, or coordinates beyond
        ``nfz.zones.MAX_COORDINATE`` (2**500), where differences and lengths could overflow.
    InvalidArgumentError
        For an unknown planner (the message lists the valid names) or bad planner options.
    InvalidZoneError
        For an invalid zone, naming it.
    EndpointInZoneError
        If ``start`` or ``goal`` lies inside a zone, within its margin, or outside the boundary.
    NoPathError
        If the goal is unreachable, or the planner's route breaks a rule; then ``.route`` holds the
        offending route and ``.zones`` the zones it violates.

    Examples
    --------
    >>> square = [(0, 0), (2, 0), (2, 2), (0, 2)]
    >>> route = plan((-1, 1), (3, 1), [square], planner="furthest-vertex-robust")
    >>> route.waypoints.tolist(), round(route.length, 6)
    ([[-1.0, 1.0], [0.0, 2.0], [2.0, 2.0], [3.0, 1.0]], 4.828427)
    >>> plan((-1, 1), (3, 1), [square], planner="astar")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.InvalidArgumentError: `planner` must be one of ['furthest-vertex', ...], but found 'astar'.
    """
    if not isinstance(planner, str) or planner not in _PLANNERS:
        raise InvalidArgumentError(f"`planner` must be one of {sorted(_PLANNERS)}, but found {planner!r}.")
    p0 = as_point(start, "start")
    p1 = as_point(goal, "goal")
    margin = check_margin(margin)
    quad_segs = check_quad_segs(quad_segs)
    if isinstance(max_depth, bool) or not isinstance(max_depth, int) or max_depth < 1:
        raise InvalidArgumentError(f"`max_depth` must be a positive integer, but found {max_depth!r}.")
    check_extent("start", p0)
    check_extent("goal", p1)
    t0 = time.perf_counter()
    zs = as_zones(zones)
    bnd = None if boundary is None else as_zones([boundary], argument="boundary")[0]
    for z in zs:
        check_extent("zones", z.vertices, zone=z)
    warn_if_lonlat([p0, p1], zs, margin)
    if bnd is not None:
        check_extent("boundary", bnd.vertices)
    inflated = tuple(z.inflate(margin, quad_segs=quad_segs) for z in zs)
    slivers = check_endpoints({"start": p0, "goal": p1}, zs, inflated, margin, bnd)
    t1 = time.perf_counter()
    if np.array_equal(p0, p1):
        result = PlannerResult(np.array([p0, p1]), {})
    else:
        ends = {
            which: _sliver_exit(which, p, [zs[i] for i in slivers[which]], zs, inflated, margin, bnd)
            if slivers[which]
            else p
            for which, p in (("start", p0), ("goal", p1))
        }
        request = PlanRequest(ends["start"], ends["goal"], inflated, bnd, max_depth, dict(options or {}))
        result = _PLANNERS[planner].run(request)
        head = [p0] if slivers["start"] else []
        tail = [p1] if slivers["goal"] else []
        result = PlannerResult(
            np.concatenate([np.reshape(head, (-1, 2)), result.waypoints, np.reshape(tail, (-1, 2))]),
            result.info,
        )
    waypoints, info = result.waypoints, dict(result.info)
    if any(slivers.values()):
        info["exits"] = [which for which in slivers if slivers[which]]
    t2 = time.perf_counter()
    if not np.all(np.isfinite(waypoints)):
        raise NoPathError(f"planner {planner!r} returned non-finite waypoints")
    violations = validate_route(waypoints, zs, margin=margin, boundary=bnd)
    t3 = time.perf_counter()
    info["violations"] = violations
    route = Route(
        waypoints,
        planner=planner,
        timings={"prepare": t1 - t0, "plan": t2 - t1, "verify": t3 - t2},
        info=info,
    )
    if violations:
        names = tuple(dict.fromkeys(v.zone for v in violations))
        raise NoPathError(
            f"planner {planner!r} returned an invalid route: {violations[0].detail}"
            + (f" (and {len(violations) - 1} more violations)" if len(violations) > 1 else "")
            + f"; zones involved: {', '.join(names)}",
            route=route,
            zones=names,
        )
    return route
