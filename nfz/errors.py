"""Exceptions raised by :mod:`nfz`.

Every error derives from :class:`NFZError`; each subclass also derives from the builtin a caller would
naturally catch (``ValueError`` for bad input, ``TypeError`` for an argument of the wrong type,
``RuntimeError`` for a planning failure).  The kind of an error is carried by its class and attributes,
never by its message text.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .route import Route

__all__ = [
    "ENDPOINT_REASONS",
    "AirspaceFileError",
    "EndpointInZoneError",
    "InflationError",
    "InvalidArgumentError",
    "InvalidTypeError",
    "InvalidZoneError",
    "NFZError",
    "NoPathError",
    "OutsideCoverageError",
    "ProjectionError",
    "RecursionDepthError",
    "UnsafeRouteError",
    "ZoneFileError",
]


#: The values of :attr:`EndpointInZoneError.reason`.
ENDPOINT_REASONS = ("inside", "margin", "boundary")


class NFZError(Exception):
    """Base class of every exception raised by :mod:`nfz`."""


class AirspaceFileError(NFZError, ValueError):
    """A saved airspace file (:meth:`nfz.Airspace.save`) is foreign, corrupted or stale."""


class InvalidArgumentError(NFZError, ValueError):
    """An argument (a point, a route, a margin, an option) is malformed, non-finite or out of range."""


class InvalidZoneError(NFZError, ValueError):
    """A zone's geometry is empty, non-finite, zero-area or self-intersecting."""


class InvalidTypeError(NFZError, TypeError):
    """An argument has the wrong type (not a datetime, not iterable, not a geometry)."""


class EndpointInZoneError(NFZError, ValueError):
    """A start or goal lies inside a zone, within the safety margin of one, or outside the boundary.

    ``.endpoint`` is the argument's name (``"start"`` or ``"goal"``), ``.zone`` the zone (``None`` for the
    boundary), ``.reason`` one of :data:`ENDPOINT_REASONS` (``"inside"``, ``"margin"``, ``"boundary"``)
    and ``.detail`` the message without the argument's name, so that a caller can name the argument its
    own way (the CLI says ``--from``).
    """

    def __init__(
        self,
        message: str,
        *,
        zone: Any = None,
        endpoint: str | None = None,
        reason: str | None = None,
        detail: str | None = None,
    ) -> None:
        if reason is not None and reason not in ENDPOINT_REASONS:
            raise InvalidArgumentError(
                f"`reason` must be one of {list(ENDPOINT_REASONS)}, but found {reason!r}."
            )
        super().__init__(message)
        self.zone = zone
        self.endpoint = endpoint
        self.reason = reason
        self.detail = message if detail is None else detail


class InflationError(NFZError, RuntimeError):
    """A zone could not be inflated by a margin with guaranteed clearance (a numerical failure)."""


class NoPathError(NFZError, RuntimeError):
    """No valid route was found; ``.route`` keeps the offending route when a planner produced one."""

    def __init__(self, message: str, *, route: Route | None = None, zones: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.route = route
        self.zones = zones


class RecursionDepthError(NoPathError):
    """A recursive planner exceeded its depth guard before every segment was clear."""


class UnsafeRouteError(NFZError, RuntimeError):
    """A planned lon/lat route enters a zone: the independent check of :func:`check_lonlat_route` failed.

    ``.zone`` is the zone entered, ``.point`` the (lon, lat) deepest inside it and ``.depth`` that depth
    in metres.
    """

    def __init__(
        self, message: str, *, zone: Any = None, point: tuple[float, float] | None = None, depth: float = 0.0
    ) -> None:
        super().__init__(message)
        self.zone = zone
        self.point = point
        self.depth = depth


class ZoneFileError(NFZError, ValueError):
    """A zone file is malformed or holds a zone that cannot be used; ``.path``, ``.line`` and ``.feature``
    say where (each ``None`` when not known)."""

    def __init__(
        self, message: str, *, path: str | None = None, line: int | None = None, feature: str | None = None
    ) -> None:
        where = ", ".join(
            part
            for part in (
                path,
                None if line is None else f"line {line}",
                None if feature is None else f"feature {feature}",
            )
            if part
        )
        super().__init__(f"{where}: {message}" if where else message)
        self.path = path
        self.line = line
        self.feature = feature


class ProjectionError(NFZError, ValueError):
    """Geometry cannot be projected to a local metric frame faithfully (too far from its centre)."""


class OutsideCoverageError(InvalidArgumentError):
    """An endpoint lies outside a zone file's coverage, or looks like swapped latitude and longitude."""
