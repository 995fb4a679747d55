"""What the page draws besides the agents: zones, their margins and the planned routes, in metres.

A :class:`Scene` is made from a :class:`~flocking.scenarios.Scenario` (:meth:`Scene.from_scenario`) and
travels as JSON to the page and inside a saved run file (:mod:`flocking.viewer.files`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..obstacles import Obstacles
from ..scenarios import Scenario

__all__ = ["Scene"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _rings_of(zones: Any) -> list[FloatArray]:
    if zones is None:
        return []
    obstacles = zones if isinstance(zones, Obstacles) else Obstacles(zones)
    return [np.asarray(ring, dtype=np.float64)[:, :2] for ring in obstacles.rings]


def _grown(rings: list[FloatArray], margin: float) -> list[FloatArray]:
    """Each ring's zone grown by `margin` (the planning margin), as exterior rings."""
    if margin <= 0 or not rings:
        return []
    import shapely

    out = []
    for ring in rings:
        grown = shapely.Polygon(ring).buffer(margin, quad_segs=8)
        for part in getattr(grown, "geoms", [grown]):
            out.append(np.asarray(part.exterior.coords, dtype=np.float64))
    return out


@dataclass(frozen=True)
class Scene:
    """The static drawing of a run.

    Attributes
    ----------
    name : str
    zones : tuple of (m, 2) ndarray
        Zone boundaries (exterior and hole rings).
    margins : tuple of (m, 2) ndarray
        The zones grown by the planning margin.
    routes : tuple of (w, 2) ndarray
        Planned route of each agent, in the order of `ids`.
    ids : (k,) int ndarray
        The agent of each route.
    groups : (k,) int ndarray
        A group label per agent (the stream it belongs to).
    protected_radius : float
        Losses of separation are counted within it, m.
    flock_radius : float
        Agents closer than this flying within `heading_tolerance` of each other are in one flock, m.
    heading_tolerance : float
        Degrees.
    dt : float
        Simulation step, s.
    """

    name: str = ""
    zones: tuple[FloatArray, ...] = ()
    margins: tuple[FloatArray, ...] = ()
    routes: tuple[FloatArray, ...] = ()
    ids: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    groups: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    protected_radius: float = 3.0
    flock_radius: float = 8.4
    heading_tolerance: float = 30.0
    dt: float = 0.1

    @classmethod
    def from_scenario(cls, scenario: Scenario, /) -> Scene:
        """The zones, margins and routes of `scenario`, and its radii.

        Examples
        --------
        >>> from flocking import scenarios
        >>> scene = Scene.from_scenario(scenarios.encounter(90.0))
        >>> len(scene.routes), scene.zones, round(scene.protected_radius)
        (2, (), 50)
        """
        zones = _rings_of(scenario.obstacles if scenario.obstacles is not None else scenario.zones or None)
        routes = scenario.routes
        return cls(
            name=scenario.name,
            zones=tuple(zones),
            margins=tuple(_grown(zones, scenario.margin)),
            routes=tuple(w[:c, :2].copy() for w, c in zip(routes.waypoints, routes.counts, strict=True)),
            ids=routes.ids.astype(np.intp),
            groups=np.asarray(scenario.groups, dtype=np.intp),
            protected_radius=float(scenario.protected_radius),
            flock_radius=float(
                scenario.params.r if scenario.params.r is not None else 1.2 * scenario.params.d
            ),
            dt=float(scenario.params.dt),
        )

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (coordinates rounded to centimetres)."""

        def rings(items: tuple[FloatArray, ...]) -> list[list[list[float]]]:
            return [np.round(r, 2).tolist() for r in items]

        return {
            "name": self.name,
            "zones": rings(self.zones),
            "margins": rings(self.margins),
            "routes": rings(self.routes),
            "ids": self.ids.tolist(),
            "groups": self.groups.tolist(),
            "protected_radius": self.protected_radius,
            "flock_radius": self.flock_radius,
            "heading_tolerance": self.heading_tolerance,
            "dt": self.dt,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any], /) -> Scene:
        """The inverse of :meth:`to_json`."""

        def rings(key: str) -> tuple[FloatArray, ...]:
            return tuple(np.asarray(r, dtype=np.float64).reshape(-1, 2) for r in data.get(key, []))

        return cls(
            name=str(data.get("name", "")),
            zones=rings("zones"),
            margins=rings("margins"),
            routes=rings("routes"),
            ids=np.asarray(data.get("ids", []), dtype=np.intp),
            groups=np.asarray(data.get("groups", []), dtype=np.intp),
            protected_radius=float(data.get("protected_radius", 3.0)),
            flock_radius=float(data.get("flock_radius", 8.4)),
            heading_tolerance=float(data.get("heading_tolerance", 30.0)),
            dt=float(data.get("dt", 0.1)),
        )

    def bounds(self, positions: FloatArray | None = None) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the zones, routes and `positions` ((n, 2), NaN rows ignored)."""
        parts = [*self.zones, *self.margins, *self.routes]
        if positions is not None and len(positions):
            parts.append(positions[~np.isnan(positions[:, 0]), :2])
        parts = [p for p in parts if len(p)]
        if not parts:
            return (-1.0, -1.0, 1.0, 1.0)
        xy = np.vstack(parts)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        if not (math.isfinite(lo[0]) and math.isfinite(hi[0])):
            return (-1.0, -1.0, 1.0, 1.0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
