"""The argument checks of :mod:`flocking`, in one place (private).

Every public function of the package checks its numbers and arrays with these helpers, so the kinds of
error and the wording of the messages (``"`dt` must be positive, but found -1.0."``) live here. Scalar
checks cost a few isinstance tests and comparisons; the array checks are two reductions (no temporaries),
cheap enough for the simulator's hot path.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidParameterError, InvalidStateError, InvalidTypeError

__all__ = [
    "MAX_MAGNITUDE",
    "as_vectors",
    "at_least",
    "bounded",
    "count",
    "flag",
    "gain",
    "positive",
    "real",
    "too_large",
    "unit_interval",
    "workers",
]

FloatArray = NDArray[np.float64]

#: Largest magnitude of a coordinate of a position, velocity or goal (and of a length or rate parameter,
#: see :class:`~flocking.Params`): the model squares differences of coordinates and sums the squares over
#: the dimensions, which must stay finite (``(2e150)^2 = 4e300``). Beyond it the arithmetic would overflow
#: and silently turn forces into 0 or NaN. (Far below it, coordinates much larger than ``2^52 d`` already
#: cannot resolve the lattice distance ``d``.)
MAX_MAGNITUDE = 1e150


def real(name: str, value: object, /, *, allow_inf: bool = False) -> float:
    """`value` as a float: a real number (not a bool), finite unless `allow_inf` (never NaN).

    Raises
    ------
    InvalidParameterError
        ``"`name` must be a real number, ..."`` or ``"`name` must be finite, ..."``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise InvalidParameterError(f"`{name}` must be finite, but found {value!r}.")
    return number


def positive(name: str, value: object, /, *, allow_inf: bool = False) -> float:
    """`value` as a float > 0 (infinity only with `allow_inf`).

    Raises
    ------
    InvalidParameterError
        ``"`name` must be a real number, ..."``, ``"`name` must be positive, ..."`` (also for NaN) or
        ``"`name` must be finite, ..."``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    number = float(value)
    if not number > 0.0:
        raise InvalidParameterError(f"`{name}` must be positive, but found {value!r}.")
    if math.isinf(number) and not allow_inf:
        raise InvalidParameterError(f"`{name}` must be finite, but found {value!r}.")
    return number


def gain(name: str, value: object, /, *, positive: bool = False, high: float = MAX_MAGNITUDE) -> float:
    """`value` as a float in ``[0, high]`` (``(0, high]`` if `positive`): a gain, a radius or a length.

    Raises
    ------
    InvalidParameterError
        ``"`name` must be non-negative and finite (at most 1e+150), ..."`` (``positive`` for `positive`;
        without the bound when `high` is infinite).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    number = float(value)
    if not number <= high or number < 0.0 or (positive and number == 0.0) or math.isinf(number):
        kind = "positive" if positive else "non-negative"
        bound = f" (at most {high:g})" if math.isfinite(high) else ""
        raise InvalidParameterError(f"`{name}` must be {kind} and finite{bound}, but found {value!r}.")
    return number


def at_least(name: str, value: object, /, low: float = -math.inf, *, strict: bool = False) -> float:
    """`value` as a finite float ``>= low`` (``> low`` if `strict`).

    Raises
    ------
    InvalidParameterError
        ``"`name` must be finite >= low, ..."``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    number = float(value)
    if not math.isfinite(number) or number < low or (strict and number == low):
        bound = "" if low == -math.inf else f" {'>' if strict else '>='} {low:g}"
        raise InvalidParameterError(f"`{name}` must be finite{bound}, but found {value!r}.")
    return number


def unit_interval(name: str, value: object, /) -> float:
    """`value` as a float in ``[0, 1)``, as the bump parameter ``h``.

    Raises
    ------
    InvalidParameterError
        ``"`name` must satisfy 0 <= name < 1, ..."``.
    """
    number = real(name, value)
    if not 0.0 <= number < 1.0:
        raise InvalidParameterError(f"`{name}` must satisfy 0 <= {name} < 1, but found {value!r}.")
    return number


def count(name: str, value: object, /, *, low: int = 0) -> int:
    """`value` as an int ``>= low`` (a Python or numpy integer, not a bool).

    Raises
    ------
    InvalidParameterError
        ``"`name` must be a non-negative integer, ..."`` (``a positive integer`` for ``low = 1``,
        ``an integer >= low`` otherwise).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < low:
        kind = {0: "a non-negative integer", 1: "a positive integer"}.get(low, f"an integer >= {low}")
        raise InvalidParameterError(f"`{name}` must be {kind}, but found {value!r}.")
    return int(value)


def workers(value: object, /) -> int:
    """`value` as a number of threads, 1 or 2.

    Raises
    ------
    InvalidParameterError
        ``"`workers` must be 1 or 2, ..."``.
    """
    if isinstance(value, bool | np.bool_) or value not in (1, 2):
        raise InvalidParameterError(f"`workers` must be 1 or 2, but found {value!r}.")
    return int(value)  # type: ignore[call-overload]


def flag(name: str, value: object, /) -> bool:
    """`value` as a bool (Python or numpy).

    Raises
    ------
    InvalidTypeError
        ``"`name` must be a bool, ..."``.
    """
    if not isinstance(value, bool | np.bool_):
        raise InvalidTypeError(f"`{name}` must be a bool, but found {value!r}.")
    return bool(value)


def bounded(array: FloatArray, /) -> bool:
    """Whether every entry is within ``MAX_MAGNITUDE`` (False for NaN): two reductions, no temporary."""
    return array.size == 0 or bool(array.max() <= MAX_MAGNITUDE and array.min() >= -MAX_MAGNITUDE)


def too_large(name: str, array: FloatArray, /) -> InvalidStateError:
    """The error for the first entry of `array` that is not finite or exceeds ``MAX_MAGNITUDE``."""
    bad = np.argwhere(~(np.abs(array) <= MAX_MAGNITUDE))[0]
    value = array[tuple(bad)]
    index = tuple(bad.tolist())
    if not np.isfinite(value):
        return InvalidStateError(f"`{name}` must be finite, but found {value!r} at index {index}.")
    return InvalidStateError(
        f"`{name}` must be at most {MAX_MAGNITUDE:g} in magnitude, but found {value!r} at index {index}."
    )


def as_vectors(name: str, value: ArrayLike, /, shape: tuple[int, ...] | None = None) -> FloatArray:
    """`value` as an (n, dim) float64 array of finite entries within ``MAX_MAGNITUDE`` (of `shape`, if
    given), or an :class:`InvalidStateError` naming `name`."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidStateError(f"`{name}` must be an (n, dim) array of reals, but found {value!r}.") from err
    if array.ndim != 2 or array.shape[1] < 1:
        raise InvalidStateError(f"`{name}` must be an (n, dim) array, but found shape {array.shape}.")
    if shape is not None and array.shape != shape:
        raise InvalidStateError(
            f"`{name}` must have shape {shape} like `positions`, but found {array.shape}."
        )
    if not bounded(array):
        raise too_large(name, array)
    return array
