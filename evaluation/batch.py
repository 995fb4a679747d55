"""Prepare one map, plan many routes on it: the planning loop every planner measurement of the suite runs.

:func:`plan_pairs` plans every start/goal pair of a map with one planner and times each step the same
way everywhere: the visibility planner prepares the map once (:class:`nfz.VisibilityGraph`, timed
``repeat`` times, the median kept) and answers each pair from the prepared graph; every other planner
plans each pair through :func:`nfz.plan`, which verifies the route exactly.  The planners experiment,
the maps experiment and ``python -m evaluation.planner_benchmark`` all call it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import nfz

from .runner import EvaluationError

__all__ = ["Batch", "Planned", "plan_pairs"]


@dataclass(frozen=True)
class Planned:
    """One start/goal pair planned.

    Attributes
    ----------
    route : nfz.Route or None
        The planner's route; for a :class:`nfz.NoPathError` the route the error carries (None when the
        planner found none).
    valid : bool
        The route passed the exact verification (for the visibility planner with ``verify=False``: it
        was found).
    error : nfz.NoPathError or None
        The error the planner raised.
    seconds : float
        Planning time of this pair (with ``verify=True``, the visibility query plus its verification).
    """

    route: nfz.Route | None
    valid: bool
    error: nfz.NoPathError | None
    seconds: float


@dataclass(frozen=True)
class Batch:
    """Every pair of one map planned with one planner (:func:`plan_pairs`).

    Attributes
    ----------
    planner : str
        The planner's name (:func:`nfz.planners`).
    prepare_s : float
        Median preparation time of the visibility graph; NaN for the other planners.
    graph : nfz.VisibilityGraph or None
        The prepared graph (visibility planner only).
    results : tuple of Planned
        One per pair, in order.
    """

    planner: str
    prepare_s: float
    graph: nfz.VisibilityGraph | None
    results: tuple[Planned, ...]

    @property
    def seconds(self) -> list[float]:
        """Each pair's planning time, in order."""
        return [p.seconds for p in self.results]


def plan_pairs(
    zones: Any,
    pairs: Sequence[Any],
    /,
    *,
    planner: str = "visibility",
    margin: float = 0.0,
    boundary: Any = None,
    options: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
    max_depth: int | None = None,
    all_pairs: bool = False,
    repeat: int = 1,
    verify: bool = False,
) -> Batch:
    """Plan every ``(start, goal)`` of ``pairs`` among ``zones`` with one planner, timing each.

    Parameters
    ----------
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays
        The map, as :func:`nfz.plan` takes it.
    pairs : sequence of (start, goal)
        The endpoints, each a point ``(x, y)``.
    planner : str, default "visibility"
        Any of :func:`nfz.planners`.  ``"visibility"`` prepares the map once and queries the graph.
    margin, boundary
        As in :func:`nfz.plan`.
    options : mapping, or a sequence of one mapping (or None) per pair, optional
        The planner's ``options`` (:func:`nfz.plan`); not used by the prepared visibility planner.
    max_depth : int, optional
        The roadmap planners' recursion limit; None keeps :func:`nfz.plan`'s default.
    all_pairs : bool, default False
        Prepare the visibility graph with its all-pairs table.
    repeat : int, default 1
        Preparations of the visibility graph timed (the median is ``prepare_s``).
    verify : bool, default False
        Check each visibility-graph route with :func:`nfz.validate_route`, inside its timing (the
        other planners' routes are always verified by :func:`nfz.plan`).

    Returns
    -------
    Batch

    Raises
    ------
    EvaluationError
        For an unknown planner, a non-positive ``repeat`` or per-pair ``options`` of the wrong length.

    Notes
    -----
    A :class:`nfz.NoPathError` is recorded in its pair's :class:`Planned`; every other error propagates.
    Time complexity: one preparation plus one query per pair.
    """
    if planner not in nfz.planners():
        raise EvaluationError(
            f"`planner` must be one of {', '.join(sorted(nfz.planners()))}, but found {planner!r}."
        )
    if not isinstance(repeat, int) or isinstance(repeat, bool) or repeat < 1:
        raise EvaluationError(f"`repeat` must be a positive integer, but found {repeat!r}.")
    if options is None or isinstance(options, Mapping):
        per_pair: list[Any] = [options] * len(pairs)
    else:
        per_pair = list(options)
        if len(per_pair) != len(pairs):
            raise EvaluationError(
                f"`options` must be one mapping or one per pair ({len(pairs)}), but found {len(per_pair)}."
            )
    if planner == "visibility":
        return _prepared(zones, pairs, margin, boundary, all_pairs, repeat, verify)
    depth = {} if max_depth is None else {"max_depth": max_depth}
    results = []
    for (s, g), opts in zip(pairs, per_pair, strict=True):
        t = time.perf_counter()
        route: nfz.Route | None
        error: nfz.NoPathError | None = None
        try:
            route = nfz.plan(
                s, g, zones, margin=margin, boundary=boundary, planner=planner, options=opts, **depth
            )
        except nfz.NoPathError as err:
            route, error = err.route, err
        results.append(Planned(route, error is None, error, time.perf_counter() - t))
    return Batch(planner, math.nan, None, tuple(results))


def _prepared(
    zones: Any, pairs: Sequence[Any], margin: float, boundary: Any, all_pairs: bool, repeat: int, verify: bool
) -> Batch:
    """The visibility planner: the graph prepared ``repeat`` times (median time), then one query a pair."""
    preps = []
    for _ in range(repeat):
        t = time.perf_counter()
        graph = nfz.VisibilityGraph(zones, margin=margin, boundary=boundary, all_pairs=all_pairs)
        preps.append(time.perf_counter() - t)
    results = []
    for s, g in pairs:
        t = time.perf_counter()
        try:
            route = graph.shortest_path(s, g)
        except nfz.NoPathError as err:
            results.append(Planned(err.route, False, err, time.perf_counter() - t))
            continue
        valid = True
        if verify:
            valid = not nfz.validate_route(route.waypoints, zones, margin=margin, boundary=boundary)
        results.append(Planned(route, valid, None, time.perf_counter() - t))
    return Batch("visibility", float(np.median(preps)), graph, tuple(results))
