"""Which zones are obstacles for a given flight: altitude band, time and restriction type.

The readers of :mod:`nfz.io` put the same normalised keys on every :attr:`nfz.Zone.properties`, and these
filters read only those keys:

``lower_m``, ``upper_m`` : float
    The zone's floor and ceiling in metres (``upper_m`` is ``inf`` for "unlimited").
``lower_ref``, ``upper_ref`` : ``"AGL"`` or ``"AMSL"``
    What each limit is measured from.  ``GND``/``SFC`` is 0 m AGL; a flight level ``FL n`` is read as
    ``n * 100`` ft AMSL (pressure altitude taken as altitude, i.e. the standard atmosphere).
``restriction`` : str
    The zone's restriction type, upper case: ED-269 ``restriction`` (``PROHIBITED``,
    ``REQ_AUTHORISATION``, ``CONDITIONAL``, ``NO_RESTRICTION``), OpenAir's ``AC`` class (``R``, ``Q``,
    ``P``, ``CTR``, ``D``...), or a GeoJSON feature's ``restriction``/``type``/``class`` property.
``applicability`` : tuple of :class:`Applicability`
    When the zone is active; absent or empty means permanently.

A zone missing a key is kept by the corresponding filter (it may apply; nothing says it does not).

Ground elevation
----------------
Comparing an AGL flight band with an AMSL zone limit (or the reverse) needs the elevation of the ground
under the flight, which pavnav does not know.  ``ground`` gives it as metres AMSL, exactly or as a
``(min, max)`` range over the area.  The comparison is done in interval arithmetic over that range, and a
zone is kept whenever it *may* overlap the band for some ground elevation in the range.  When ``ground``
is ``None`` the range is unbounded, so every zone whose floor or ceiling is on the other reference is
kept: unknown ground never lets a flight under or over a zone.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime, time, timedelta
from typing import Any

from .errors import InvalidArgumentError, InvalidTypeError
from .zones import Zone, as_zones

__all__ = [
    "Applicability",
    "DailyWindow",
    "active_at",
    "applies_at_altitude",
    "filter_zones",
    "has_restriction",
]

_REFS = ("AGL", "AMSL")
#: The restriction types that are not obstacles unless asked for.
DEFAULT_EXCLUDED = ("NO_RESTRICTION",)


@dataclass(frozen=True)
class DailyWindow:
    """Active on ``days`` (0 = Monday ... 6 = Sunday) from ``start`` to ``end`` (UTC times, inclusive).

    A window whose ``end`` is before its ``start`` runs past midnight into the next day.

    Examples
    --------
    >>> w = DailyWindow(frozenset({5, 6}), time(17), time(23, 59, 59))
    >>> w.contains(datetime(2026, 12, 12, 18, tzinfo=UTC)), w.contains(datetime(2026, 12, 11, 18, tzinfo=UTC))
    (True, False)
    """

    days: frozenset[int]
    start: time
    end: time

    def __post_init__(self) -> None:
        bad = sorted(d for d in self.days if not (isinstance(d, int) and 0 <= d <= 6))
        if bad or not self.days:
            raise InvalidArgumentError(
                f"`days` must be a non-empty set of weekdays 0-6, but found {sorted(self.days)}."
            )

    def contains(self, when: datetime, /) -> bool:
        """Whether the aware datetime ``when`` falls in the window."""
        t = _as_utc(when, "when")
        clock = t.time()
        if self.start <= self.end:
            return t.weekday() in self.days and self.start <= clock <= self.end
        # Overnight: the evening part on a listed day, or the morning after one.
        yesterday = (t - timedelta(days=1)).weekday()
        return (t.weekday() in self.days and clock >= self.start) or (
            yesterday in self.days and clock <= self.end
        )


@dataclass(frozen=True)
class Applicability:
    """One period when a zone is active: from ``start`` (inclusive) to ``end`` (exclusive), either bound
    open when ``None``, and within it only during ``schedule`` when that is not empty.

    Examples
    --------
    >>> a = Applicability(start=datetime(2022, 6, 15, tzinfo=UTC), end=datetime(2023, 6, 15, tzinfo=UTC))
    >>> a.contains(datetime(2022, 12, 1, tzinfo=UTC)), a.contains(datetime(2024, 1, 1, tzinfo=UTC))
    (True, False)
    """

    start: datetime | None = None
    end: datetime | None = None
    schedule: tuple[DailyWindow, ...] = ()

    def __post_init__(self) -> None:
        if self.start is not None:
            object.__setattr__(self, "start", _as_utc(self.start, "start"))
        if self.end is not None:
            object.__setattr__(self, "end", _as_utc(self.end, "end"))
        if self.start is not None and self.end is not None and self.end <= self.start:
            raise InvalidArgumentError(
                f"`end` {self.end.isoformat()} must be after `start` {self.start.isoformat()}."
            )
        object.__setattr__(self, "schedule", tuple(self.schedule))

    @property
    def permanent(self) -> bool:
        return self.start is None and self.end is None and not self.schedule

    def contains(self, when: datetime, /) -> bool:
        """Whether the aware datetime ``when`` falls in this period (and its schedule)."""
        t = _as_utc(when, "when")
        if (self.start is not None and t < self.start) or (self.end is not None and t >= self.end):
            return False
        return not self.schedule or any(w.contains(t) for w in self.schedule)


def _as_utc(value: Any, argument: str) -> datetime:
    if not isinstance(value, datetime):
        raise InvalidTypeError(f"`{argument}` must be a datetime, but found {type(value).__name__}.")
    if value.tzinfo is None or value.utcoffset() is None:
        raise InvalidArgumentError(
            f"`{argument}` must be timezone-aware (e.g. UTC), but found {value.isoformat()}."
        )
    return value.astimezone(UTC)


def active_at(zone: Zone, when: datetime, /) -> bool:
    """Whether ``zone`` is active at the aware datetime ``when`` (always, without ``applicability``).

    Examples
    --------
    >>> z = Zone([(0, 0), (1, 0), (1, 1)], properties={"applicability": (Applicability(
    ...     schedule=(DailyWindow(frozenset({5, 6}), time(17), time(23, 59, 59)),)),)})
    >>> saturday, monday = datetime(2026, 12, 12, 17, 30, tzinfo=UTC), datetime(2026, 12, 14, tzinfo=UTC)
    >>> active_at(z, saturday), active_at(z, monday)
    (True, False)
    """
    periods = zone.properties.get("applicability") or ()
    return not periods or any(p.contains(when) for p in periods)


def _band(value: Any, argument: str) -> tuple[float, float]:
    try:
        lo, hi = (float(value), float(value)) if not isinstance(value, Iterable) else map(float, value)
    except (TypeError, ValueError) as err:
        raise InvalidArgumentError(
            f"`{argument}` must be a number or a (low, high) pair, but found {value!r}."
        ) from err
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        raise InvalidArgumentError(
            f"`{argument}` must be a finite number or a (low, high) pair with low <= high, "
            f"but found {value!r}."
        )
    return lo, hi


def _limit(zone: Zone, which: str, default: float) -> tuple[float, str | None]:
    value = zone.properties.get(f"{which}_m")
    ref = zone.properties.get(f"{which}_ref")
    if value is None or ref not in _REFS or math.isnan(float(value)):  # NaN: unknown, so open
        return default, None
    return float(value), str(ref)


def applies_at_altitude(
    zone: Zone, band: float | tuple[float, float], /, *, ref: str = "AGL", ground: Any = None
) -> bool:
    """Whether a flight in the altitude ``band`` may enter the zone's floor-ceiling range.

    Parameters
    ----------
    zone : Zone
        With ``lower_m``/``lower_ref``/``upper_m``/``upper_ref`` properties (a missing limit is open).
    band : float or (low, high)
        The flight's altitudes in metres; one number is a flight at that altitude.
    ref : {"AGL", "AMSL"}, default "AGL"
        What ``band`` is measured from.
    ground : float or (min, max), optional
        Ground elevation under the flight in metres AMSL, exact or as a range; ``None`` is unknown
        (unbounded), see the module notes.

    Returns
    -------
    bool
        True when the closed intervals may overlap for some ground elevation in the range (touching counts:
        a flight at exactly a zone's ceiling is in the zone).

    Examples
    --------
    >>> tma = Zone([(0, 0), (1, 0), (1, 1)], properties={"lower_m": 1700.0, "lower_ref": "AMSL",
    ...                                                  "upper_m": 3950.0, "upper_ref": "AMSL"})
    >>> applies_at_altitude(tma, 120), applies_at_altitude(tma, 120, ground=(350, 1200))
    (True, False)
    """
    if ref not in _REFS:
        raise InvalidArgumentError(f"`ref` must be one of {list(_REFS)}, but found {ref!r}.")
    f_lo, f_hi = _band(band, "band")
    g_lo, g_hi = (-math.inf, math.inf) if ground is None else _band(ground, "ground")
    lo, lo_ref = _limit(zone, "lower", -math.inf)
    hi, hi_ref = _limit(zone, "upper", math.inf)

    def in_flight_ref(value: float, value_ref: str | None) -> tuple[float, float]:
        if value_ref is None or value_ref == ref or math.isinf(value):
            return value, value
        if value_ref == "AMSL":  # to AGL: value - ground
            return value - g_hi, value - g_lo
        return value + g_lo, value + g_hi  # AGL to AMSL

    floor_min, _ = in_flight_ref(lo, lo_ref)
    _, ceiling_max = in_flight_ref(hi, hi_ref)
    return bool(f_lo <= ceiling_max and floor_min <= f_hi)


def has_restriction(zone: Zone, restrictions: Iterable[str], /) -> bool:
    """Whether the zone's ``restriction`` property is one of ``restrictions`` (case-insensitive)."""
    value = zone.properties.get("restriction")
    return value is not None and str(value).upper() in {str(r).upper() for r in restrictions}


def filter_zones(
    zones: Any,
    /,
    *,
    altitude: float | tuple[float, float] | None = None,
    altitude_ref: str = "AGL",
    ground: Any = None,
    when: datetime | None = None,
    restrictions: Iterable[str] | None = None,
    exclude_restrictions: Iterable[str] = DEFAULT_EXCLUDED,
) -> tuple[Zone, ...]:
    """The zones that are obstacles for a flight.

    Parameters
    ----------
    zones : iterable of Zone
    altitude : float or (low, high), optional
        Flight band in metres (see :func:`applies_at_altitude`); ``None`` keeps every altitude.
    altitude_ref : {"AGL", "AMSL"}, default "AGL"
    ground : float or (min, max), optional
        Ground elevation in metres AMSL, exact or a range; ``None`` is unknown (conservative).
    when : aware datetime, optional
        Keep the zones active then (:func:`active_at`); ``None`` keeps every zone whatever its times.
    restrictions : iterable of str, optional
        Keep only zones of these restriction types; ``None`` keeps every type but the excluded ones.
    exclude_restrictions : iterable of str, default ("NO_RESTRICTION",)
        Restriction types that are not obstacles when ``restrictions`` is ``None``.

    Returns
    -------
    tuple of Zone
        In their original order.

    Examples
    --------
    >>> low = Zone([(0, 0), (1, 0), (1, 1)], name="low", properties={"upper_m": 100.0, "upper_ref": "AGL"})
    >>> [z.name for z in filter_zones([low], altitude=120)], [z.name for z in filter_zones([low], altitude=9)]
    ([], ['low'])
    """
    zs = as_zones(zones)
    if when is not None:
        _as_utc(when, "when")
    keep = []
    for z in zs:
        if altitude is not None and not applies_at_altitude(z, altitude, ref=altitude_ref, ground=ground):
            continue
        if when is not None and not active_at(z, when):
            continue
        if restrictions is not None and not has_restriction(z, restrictions):
            continue
        if restrictions is None and has_restriction(z, exclude_restrictions):
            continue
        keep.append(z)
    return tuple(keep)
