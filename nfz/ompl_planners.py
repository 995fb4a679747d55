"""OMPL's sampling-based planners behind pavnav's planner API (the optional ``ompl`` extra).

OMPL is imported lazily, on the first call: ``import nfz`` works without it, and a call without it raises
an :class:`ImportError` naming the extra to install.  Motions are validated exactly (a Python subclass of
``ompl.base.MotionValidator`` running the exact segment test of :mod:`nfz.validation`), not by OMPL's
default discrete checking, which lets paths cut zone corners; :func:`nfz.plan` verifies every route again.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidArgumentError, NoPathError
from .predicates import point_in_rings
from .validation import leaves_boundary
from .zones import Zone
from .zoneset import ZoneSet

__all__ = ["OMPL_PLANNERS", "ompl_path"]

#: pavnav planner name -> (OMPL geometric planner class, one-line description).
OMPL_PLANNERS: dict[str, tuple[str, str]] = {
    "ompl-rrtstar": ("RRTstar", "OMPL's RRT*, asymptotically optimal tree; exact motion checks"),
    "ompl-prmstar": ("PRMstar", "OMPL's PRM*, asymptotically optimal roadmap; exact motion checks"),
    "ompl-bitstar": ("BITstar", "OMPL's BIT*, batch informed trees; exact motion checks"),
    "ompl-informedrrtstar": ("InformedRRTstar", "OMPL's Informed RRT*; exact motion checks"),
}

_OPTIONS = ("time_limit", "seed", "iterations", "padding")
#: Planners whose runs a seed cannot make reproducible: OMPL's PRM* grows its roadmap in a second thread
#: (and a Python termination condition would deadlock there).
_THREADED = ("ompl-prmstar",)
_LOG = logging.getLogger("nfz")


def _import_ompl() -> tuple[Any, Any, Any]:
    try:
        from ompl import base, geometric, util
    except ImportError as err:
        raise ImportError(
            "the OMPL planners need the optional `ompl` package: install it with `pip install pavnav[ompl]`"
        ) from err
    return base, geometric, util


@contextlib.contextmanager
def _quiet(util: Any) -> Iterator[None]:
    previous = util.getLogLevel()
    util.setLogLevel(util.LOG_NONE)
    try:
        yield
    finally:
        util.setLogLevel(previous)


def _check_options(
    planner: str, options: Mapping[str, Any]
) -> tuple[float | None, int | None, int | None, float]:
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise InvalidArgumentError(
            f"planner {planner!r} accepts options {list(_OPTIONS)}, but found {unknown}."
        )
    iterations = options.get("iterations")
    if iterations is not None and (
        not isinstance(iterations, int) or isinstance(iterations, bool) or iterations <= 0
    ):
        raise InvalidArgumentError(f"`iterations` must be a positive integer, but found {iterations!r}.")
    if iterations is not None and planner in _THREADED:
        raise InvalidArgumentError(
            f"`iterations` cannot make planner {planner!r} reproducible (OMPL's PRM* grows its roadmap in a "
            f"second thread); use one of {sorted(set(OMPL_PLANNERS) - set(_THREADED))}."
        )
    time_limit = options.get("time_limit", 1.0 if iterations is None else None)
    if time_limit is not None and (
        not isinstance(time_limit, int | float) or not np.isfinite(time_limit) or time_limit <= 0
    ):
        raise InvalidArgumentError(
            f"`time_limit` must be a positive number of seconds, but found {time_limit!r}."
        )
    seed = options.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed <= 0):
        raise InvalidArgumentError(f"`seed` must be a positive integer, but found {seed!r}.")
    padding = options.get("padding", 0.05)
    if not isinstance(padding, int | float) or not np.isfinite(padding) or padding < 0:
        raise InvalidArgumentError(
            f"`padding` must be a non-negative fraction of the scene, but found {padding!r}."
        )
    return None if time_limit is None else float(time_limit), seed, iterations, float(padding)


def _bounds(
    points: Sequence[NDArray[np.float64]], zones: Sequence[Zone], boundary: Zone | None, padding: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Axis-aligned box of the scene, grown by ``padding`` times its size (at least a unit of scale)."""
    pts = [np.asarray(points)]
    pts += [np.array(z.bounds).reshape(2, 2) for z in zones]
    if boundary is not None:
        pts.append(np.array(boundary.bounds).reshape(2, 2))
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    size = float(np.max(hi - lo))
    if size == 0.0:
        size = max(1.0, float(np.max(np.abs(lo))))
    return lo - padding * size, hi + padding * size


def ompl_path(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    zones: Sequence[Zone],
    /,
    *,
    planner: str,
    boundary: Zone | None = None,
    options: Mapping[str, Any] | None = None,
) -> NDArray[np.float64]:
    """A route from one of OMPL's asymptotically optimal planners, with exact collision checks.

    Parameters
    ----------
    start, goal : (2,) float64 ndarray
        Free endpoints (checked by :func:`nfz.plan`).
    zones : sequence of Zone
        Zones already inflated by the margin.
    planner : str
        A key of :data:`OMPL_PLANNERS`, for example ``"ompl-rrtstar"``.
    boundary : Zone, optional
        Region the route must stay inside.
    options : mapping, optional
        ``time_limit`` (seconds, default 1.0 without ``iterations``, none with it: the planners refine
        their route until then), ``seed`` (positive int: OMPL's generators are re-seeded with it before
        the run), ``iterations`` (positive int: stop after the planner has asked this many times whether
        to stop, about once per sample, instead of after a time; not for ``"ompl-prmstar"``, whose
        roadmap grows in a second thread) and ``padding`` (default 0.05: the sampling box is the
        scene's bounding box grown by this fraction of its size).  With ``seed`` and ``iterations`` a run
        is reproducible: the same problem gives the same route, bit for bit, unless a ``time_limit``
        given too stops it first (logged as a warning on the ``nfz`` logger).

    Returns
    -------
    (m, 2) float64 ndarray

    Raises
    ------
    ImportError
        If OMPL is not installed (``pip install pavnav[ompl]``).
    InvalidArgumentError
        For an unknown planner or option, or a bad option value.
    NoPathError
        If no exact solution was found within the time limit (for example when the goal is enclosed).

    Notes
    -----
    The state space is OMPL's 2-D real vector space on the padded bounding box, the objective the path
    length.  A state is valid when it is outside every zone's open interior and inside the boundary; a
    motion when its closed segment meets no zone interior and does not leave the boundary, both decided
    exactly.  OMPL's console log is silenced while planning.

    Time complexity: bounded by ``time_limit`` (plus one exact segment test per motion OMPL checks).
    """
    if planner not in OMPL_PLANNERS:
        raise InvalidArgumentError(
            f"`planner` must be one of {sorted(OMPL_PLANNERS)}, but found {planner!r}."
        )
    time_limit, seed, iterations, padding = _check_options(planner, options or {})
    ob, og, ou = _import_ompl()
    index = ZoneSet(zones)
    lo, hi = _bounds([start, goal], zones, boundary, padding)
    _LOG.debug("%s: seed %s, iterations %s, time limit %s s", planner, seed, iterations, time_limit)
    with _quiet(ou):
        if seed is not None:  # re-seeds the generator of the seeds of every RNG OMPL creates from now on
            ou.RNG.setSeed(seed)
        return _solve(ob, og, start, goal, index, boundary, planner, lo, hi, time_limit, iterations)


def _solve(  # type: ignore[no-untyped-def]
    ob,
    og,
    start,
    goal,
    index: ZoneSet,
    boundary: Zone | None,
    planner: str,
    lo,
    hi,
    time_limit: float | None,
    iterations: int | None,
) -> NDArray[np.float64]:
    """Set up and run one OMPL problem; every OMPL object lives in this frame only, so all are freed
    on return (no nanobind leak warnings at exit)."""
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    for d in range(2):
        bounds.setLow(d, float(lo[d]))
        bounds.setHigh(d, float(hi[d]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    brings = list(boundary.rings) if boundary is not None else None

    def state_ok(state: Any) -> bool:
        p = np.array([state[0], state[1]])
        if index.containing(p[None]).size:
            return False
        if brings is None:
            return True
        return point_in_rings(p, brings) >= 0

    class ExactMotionValidator(ob.MotionValidator):  # type: ignore[misc, name-defined]
        def checkMotion(self, s1: Any, s2: Any, *last_valid: Any) -> bool:
            p, q = np.array([s1[0], s1[1]]), np.array([s2[0], s2[1]])
            return not index.crossed(p, q).size and not leaves_boundary(p, q, boundary)

    si.setStateValidityChecker(state_ok)
    si.setMotionValidator(ExactMotionValidator(si))
    si.setup()
    s, g = space.allocState(), space.allocState()
    s[0], s[1] = float(start[0]), float(start[1])
    g[0], g[1] = float(goal[0]), float(goal[1])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(s, g)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    algo = getattr(og, OMPL_PLANNERS[planner][0])(si)
    algo.setProblemDefinition(pdef)
    algo.setup()
    if iterations is None:
        algo.solve(float(time_limit))  # type: ignore[arg-type]
        budget = f"time_limit={time_limit:g} s"
    else:
        checks, deadline = [0], time.perf_counter() + (math.inf if time_limit is None else time_limit)

        def stop() -> bool:
            checks[0] += 1
            return checks[0] > iterations or time.perf_counter() > deadline

        algo.solve(ob.PlannerTerminationCondition(stop))
        budget = f"iterations={iterations}"
        if checks[0] <= iterations:
            _LOG.warning(
                "%s stopped by time_limit=%g s after %d of %d iterations: the run is not reproducible",
                planner,
                time_limit,
                checks[0],
                iterations,
            )
            budget += f" (cut by time_limit={time_limit:g} s)"
    if not pdef.hasExactSolution():
        raise NoPathError(
            f"planner {planner!r} found no route from {tuple(start.tolist())} to {tuple(goal.tolist())} "
            f"within {budget}"
        )
    states = pdef.getSolutionPath().getStates()
    out = np.array([[st[0], st[1]] for st in states], dtype=np.float64)
    # Return the endpoints bit for bit as given.
    out[0], out[-1] = start, goal
    return out
