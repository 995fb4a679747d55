"""The result of planning: a :class:`Route` with its waypoints, length, planner and timings."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import LineString

from .errors import InvalidArgumentError

__all__ = ["Route"]


@dataclass(frozen=True, eq=False)
class Route:
    """A planned route: a polyline from start to goal.

    Attributes
    ----------
    waypoints : (m, 2) float64 ndarray
        Read-only; the start first and the goal last (``m >= 2``; a zero-length route repeats the point).
    planner : str
        The planner's registry name (see :func:`nfz.planners`).
    timings : mapping of str to float
        Seconds spent per phase, for example ``{"plan": ..., "verify": ...}``.
    info : mapping of str to Any
        Planner-specific facts (fallbacks taken, number of recursions, ...).

    Examples
    --------
    >>> r = Route(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]]), planner="demo")
    >>> r.length
    6.0
    >>> r.linestring.wkt
    'LINESTRING (0 0, 3 4, 3 5)'
    """

    waypoints: NDArray[np.float64]
    planner: str
    timings: Mapping[str, float] = field(default_factory=dict)
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints, dtype=np.float64)
        if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2:
            raise InvalidArgumentError(
                f"`waypoints` must have shape (m >= 2, 2), but found shape {wp.shape}."
            )
        if not np.all(np.isfinite(wp)):
            k = int(np.argmax(~np.all(np.isfinite(wp), axis=1)))
            raise InvalidArgumentError(
                f"`waypoints` must have finite coordinates, but waypoint {k} is {tuple(wp[k].tolist())}."
            )
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "timings", dict(self.timings))
        object.__setattr__(self, "info", dict(self.info))

    @property
    def start(self) -> NDArray[np.float64]:
        return self.waypoints[0]

    @property
    def goal(self) -> NDArray[np.float64]:
        return self.waypoints[-1]

    @cached_property
    def length(self) -> float:
        """Euclidean length of the polyline.

        A segment whose coordinate differences overflow is measured from the halved coordinates (exact
        scaling by a power of two), so the length is ``inf`` only when it truly exceeds the float range.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            seg = np.hypot(*np.diff(self.waypoints, axis=0).T)
            big = ~np.isfinite(seg)
            if big.any():
                half = np.diff(self.waypoints * 0.5, axis=0)[big]
                seg[big] = 2.0 * np.hypot(half[:, 0], half[:, 1])
            return float(np.sum(seg))

    @property
    def linestring(self) -> LineString:
        """The route as a shapely LineString."""
        return LineString(self.waypoints)

    def __len__(self) -> int:
        return len(self.waypoints)

    @property
    def __geo_interface__(self) -> dict[str, Any]:
        """The route as a GeoJSON-like Feature: a LineString in the planner's (planar) coordinates, with
        ``planner`` and ``length`` in its properties.

        Examples
        --------
        >>> Route(np.array([[0.0, 0.0], [3.0, 4.0]]), planner="demo").__geo_interface__["geometry"]
        {'type': 'LineString', 'coordinates': ((0.0, 0.0), (3.0, 4.0))}
        """
        coords = tuple((float(x), float(y)) for x, y in self.waypoints)
        return {
            "type": "Feature",
            "properties": {"planner": self.planner, "length": self.length},
            "geometry": {"type": "LineString", "coordinates": coords},
        }
