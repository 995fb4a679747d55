"""What the command line's ``--plot`` map adds to the zones and the route (private to :mod:`nfz.cli`):
the names of the zones near the route, the margin around them, and a scale bar."""

from __future__ import annotations

import math
from typing import Any

import shapely
from pyproj import Geod

__all__ = ["annotate_map", "nice_length"]

_GEOD = Geod(ellps="WGS84")


def nice_length(metres: float, /) -> float:
    """The largest 1, 2 or 5 times a power of ten that is at most ``metres`` (positive).

    Examples
    --------
    >>> nice_length(7300.0), nice_length(180.0), nice_length(1000.0)
    (5000.0, 100.0, 1000.0)
    """
    power = 10.0 ** math.floor(math.log10(metres))
    return max(m * power for m in (1.0, 2.0, 5.0) if m * power <= metres * (1 + 1e-12))


def _scale_text(metres: float) -> str:
    return f"{metres / 1e3:g} km" if metres >= 1000 else f"{metres:g} m"


def annotate_map(ax: Any, route: Any, zones: Any, /, *, labels: int = 12) -> None:
    """Label the zones nearest the route that the view shows (at most ``labels``, nearest first, leaving
    out a label that would overlap an earlier one), outline their margin (dashed) and draw a scale bar
    in the lower left corner.

    ``route`` is a :class:`~nfz.GeoRoute`; the axes' limits must be set (lon/lat degrees).  Its
    ``zones`` (the obstacles near the route) and their projections in ``info["metric_zones"]`` give
    the margin: each projected zone grown by ``route.margin`` metres and mapped back to lon/lat.
    """
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    view = shapely.box(x0, y0, x1, y1)
    metric = list(route.info.get("metric_zones", ()))
    near = list(route.zones) if len(metric) == len(route.zones) else []
    line = route.metric.linestring
    ranked = sorted(range(len(near)), key=lambda k: float(shapely.distance(metric[k].geometry, line)))
    drawn_margin = False
    shown = 0
    placed: list[tuple[float, float]] = []
    for k in ranked:
        outline = route.frame.unproject(metric[k].geometry)
        if not shapely.intersects(outline, view):
            continue
        if route.margin > 0:
            grown = route.frame.unproject(shapely.buffer(metric[k].geometry, route.margin, quad_segs=8))
            for part in getattr(grown, "geoms", [grown]):
                xy = shapely.get_coordinates(part.exterior)
                ax.plot(
                    xy[:, 0], xy[:, 1], ls=(0, (3, 2)), color="#a01010", lw=0.7,
                    label=None if drawn_margin else f"margin {route.margin:g} m",
                )  # fmt: skip
                drawn_margin = True
        if shown < labels and near[k].name:
            inside = shapely.intersection(outline, view)
            if inside.is_empty:
                continue
            spot = shapely.point_on_surface(inside)
            crowded = any(
                abs(spot.x - x) < 0.18 * (x1 - x0) and abs(spot.y - y) < 0.035 * (y1 - y0) for x, y in placed
            )
            if not spot.is_empty and not crowded:  # labels that would overlap an earlier one are left out
                placed.append((spot.x, spot.y))
                name = near[k].name if len(near[k].name) <= 28 else near[k].name[:27] + "…"
                ax.text(
                    spot.x, spot.y, name, fontsize=7, ha="center", va="center", color="#600000",
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
                )  # fmt: skip
                shown += 1
    _scale_bar(ax, x0, x1, y0, y1)


def _scale_bar(ax: Any, x0: float, x1: float, y0: float, y1: float) -> None:
    lat = y0 + 0.06 * (y1 - y0)
    lon = x0 + 0.04 * (x1 - x0)
    width = float(_GEOD.inv(x0, lat, x1, lat)[2])
    length = nice_length(width / 5)
    end = _GEOD.fwd(lon, lat, 90.0, length)[0]
    tick = 0.012 * (y1 - y0)
    ax.plot([lon, end], [lat, lat], color="black", lw=2.0, solid_capstyle="butt")
    ax.plot([lon, lon], [lat - tick, lat + tick], color="black", lw=1.0)
    ax.plot([end, end], [lat - tick, lat + tick], color="black", lw=1.0)
    ax.text((lon + end) / 2, lat + 1.5 * tick, _scale_text(length), fontsize=7, ha="center", va="bottom")
