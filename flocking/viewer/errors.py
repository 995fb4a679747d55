"""Exceptions raised by :mod:`flocking.viewer`; all derive from :class:`flocking.FlockingError`."""

from __future__ import annotations

from ..errors import FlockingError

__all__ = [
    "MissingExtraError",
    "PortError",
    "RunFileError",
    "ViewerError",
]


class ViewerError(FlockingError):
    """Base class of the viewer's errors."""


class MissingExtraError(ViewerError, ImportError):
    """A library of the optional ``viewer`` extra is not installed."""


class PortError(ViewerError, OSError):
    """The server's port (or host) cannot be bound."""


class RunFileError(ViewerError, ValueError):
    """A saved run file is missing, unreadable, foreign or of an unknown version."""
