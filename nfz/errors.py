"""Exceptions raised by :mod:`nfz`.

Every error derives from :class:`NFZError`; each subclass also derives from the builtin a caller would
naturally catch (``ValueError`` for bad input, ``RuntimeError`` for a planning failure).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .route import Route

__all__ = [
    "EndpointInZoneError",
    "InvalidArgumentError",
    "InvalidZoneError",
    "NFZError",
    "NoPathError",
    "ProjectionError",
    "RecursionDepthError",
    "ZoneFileError",
]


class NFZError(Exception):
    """Base class of every exception raised by :mod:`nfz`."""


class InvalidArgumentError(NFZError, ValueError):
    """An argument (a point, a route, a margin, an option) is malformed, non-finite or out of range."""


class InvalidZoneError(NFZError, ValueError):
    """A zone's geometry is empty, non-finite, zero-area or self-intersecting."""


class EndpointInZoneError(NFZError, ValueError):
    """A start or goal lies inside a zone's interior or outside the flying boundary."""

    def __init__(self, message: str, *, zone: Any = None, endpoint: str | None = None) -> None:
        super().__init__(message)
        self.zone = zone
        self.endpoint = endpoint


class NoPathError(NFZError, RuntimeError):
    """No valid route was found; ``.route`` keeps the offending route when a planner produced one."""

    def __init__(self, message: str, *, route: Route | None = None, zones: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.route = route
        self.zones = zones


class RecursionDepthError(NoPathError):
    """A recursive planner exceeded its depth guard before every segment was clear."""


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
