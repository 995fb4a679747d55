"""Exceptions raised by :mod:`flocking`.

Every error derives from :class:`FlockingError`; each subclass also derives from the builtin a caller would
naturally catch (``ValueError`` for a bad value, ``TypeError`` for a value of the wrong kind).
"""

from __future__ import annotations

__all__ = [
    "FlockingError",
    "InvalidParameterError",
    "InvalidStateError",
    "InvalidTypeError",
]


class FlockingError(Exception):
    """Base class of every exception raised by :mod:`flocking`."""


class InvalidParameterError(FlockingError, ValueError):
    """A model or simulator parameter is out of its valid range or of the wrong kind."""


class InvalidStateError(FlockingError, ValueError):
    """An array of agent states has the wrong shape, is not finite, or is inconsistent with the others."""


class InvalidTypeError(FlockingError, TypeError):
    """An argument is of the wrong kind: not a State, a Params or a Pipeline, not callable, not a bool."""
