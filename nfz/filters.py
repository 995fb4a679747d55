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

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, date, datetime, time, timedelta
from typing import Any

from .errors import InvalidArgumentError, InvalidTypeError, InvalidZoneError
from .zones import Zone, as_zones

__all__ = [
    "SUN_EVENTS",
    "Applicability",
    "DailyWindow",
    "active_at",
    "active_during",
    "applies_at_altitude",
    "filter_zones",
    "has_restriction",
]

_REFS = ("AGL", "AMSL")
#: The restriction types that are not obstacles unless asked for.
DEFAULT_EXCLUDED = ("NO_RESTRICTION",)


#: ED-269 schedule events: begin of morning civil twilight, sunrise, sunset, end of evening civil twilight.
SUN_EVENTS = ("BMCT", "SR", "SS", "EECT")
_ASTRAL_NAMES = {"BMCT": "dawn", "SR": "sunrise", "SS": "sunset", "EECT": "dusk"}


def _sun_event(event: str, day: date, at: tuple[float, float] | None) -> datetime | None:
    """The UTC time of a sun event on ``day`` at ``at`` = (lon, lat) (:mod:`astral`, civil twilight at 6
    degrees), or ``None`` when the sun does not reach that elevation that day (polar day or night)."""
    if at is None:
        raise InvalidArgumentError(
            f"a schedule with the sun event {event!r} needs a location: `at` must be (lon, lat), "
            "but found None."
        )
    from astral import Observer
    from astral import sun as _sun

    observer = Observer(latitude=float(at[1]), longitude=float(at[0]))
    try:
        return getattr(_sun, _ASTRAL_NAMES[event])(observer, day, tzinfo=UTC)
    except ValueError:
        return None


@dataclass(frozen=True)
class DailyWindow:
    """Active on ``days`` (0 = Monday ... 6 = Sunday) from ``start`` to ``end`` (UTC times, inclusive).

    A window whose ``end`` is before its ``start`` runs past midnight into the next day.  ``start_event``
    or ``end_event`` (one of :data:`SUN_EVENTS`, as in ED-269) replaces that bound by the sun's event
    that day at the zone (evaluated with :mod:`astral`; on a day without that event, polar day or night,
    the window is taken as the whole day, which keeps the zone an obstacle).

    Examples
    --------
    >>> w = DailyWindow(frozenset({5, 6}), time(17), time(23, 59, 59))
    >>> w.contains(datetime(2026, 12, 12, 18, tzinfo=UTC)), w.contains(datetime(2026, 12, 11, 18, tzinfo=UTC))
    (True, False)
    """

    days: frozenset[int]
    start: time
    end: time
    start_event: str | None = None
    end_event: str | None = None

    def __post_init__(self) -> None:
        bad = sorted(d for d in self.days if not (isinstance(d, int) and 0 <= d <= 6))
        if bad or not self.days:
            raise InvalidArgumentError(
                f"`days` must be a non-empty set of weekdays 0-6, but found {sorted(self.days)}."
            )
        for which in ("start_event", "end_event"):
            value = getattr(self, which)
            if value is not None and value not in SUN_EVENTS:
                raise InvalidArgumentError(
                    f"`{which}` must be one of {list(SUN_EVENTS)}, but found {value!r}."
                )

    def interval(self, day: date, /, *, at: tuple[float, float] | None = None) -> tuple[datetime, datetime]:
        """The UTC interval (both ends included) of the window that opens on ``day`` (whether or not
        ``day`` is one of ``days``); ``at`` = (lon, lat) is needed for sun events."""
        lo = datetime.combine(day, self.start, tzinfo=UTC)
        hi = datetime.combine(day, self.end, tzinfo=UTC)
        polar = False
        for which, attr in (("start", "start_event"), ("end", "end_event")):
            event = getattr(self, attr)
            if event is not None:
                t = _sun_event(event, day, at)
                polar |= t is None
                if t is not None and which == "start":
                    lo = t
                elif t is not None:
                    hi = t
        if polar:
            return datetime.combine(day, time(0), tzinfo=UTC), datetime.combine(day, time.max, tzinfo=UTC)
        if hi < lo:  # overnight: into the next day
            hi += timedelta(days=1)
        return lo, hi

    def overlaps(self, t0: datetime, t1: datetime, /, *, at: tuple[float, float] | None = None) -> bool:
        """Whether the window is open at some moment from ``t0`` to ``t1`` (aware datetimes, inclusive).

        Time complexity: O(days spanned).
        """
        a, b = _as_utc(t0, "t0"), _as_utc(t1, "t1")
        if b < a:
            raise InvalidArgumentError(f"`t1` {b.isoformat()} must not be before `t0` {a.isoformat()}.")
        day = a.date() - timedelta(days=1)
        while day <= b.date():
            if day.weekday() in self.days:
                lo, hi = self.interval(day, at=at)
                if lo <= b and hi >= a:
                    return True
            day += timedelta(days=1)
        return False

    def contains(self, when: datetime, /, *, at: tuple[float, float] | None = None) -> bool:
        """Whether the aware datetime ``when`` falls in the window (``at`` = (lon, lat) for sun events)."""
        t = _as_utc(when, "when")
        if self.start_event is not None or self.end_event is not None:
            return self.overlaps(t, t, at=at)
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

    def contains(self, when: datetime, /, *, at: tuple[float, float] | None = None) -> bool:
        """Whether the aware datetime ``when`` falls in this period (and its schedule); ``at`` = (lon,
        lat) is needed for a schedule with sun events."""
        t = _as_utc(when, "when")
        if (self.start is not None and t < self.start) or (self.end is not None and t >= self.end):
            return False
        return not self.schedule or any(w.contains(t, at=at) for w in self.schedule)

    def overlaps(self, t0: datetime, t1: datetime, /, *, at: tuple[float, float] | None = None) -> bool:
        """Whether this period is active at some moment from ``t0`` to ``t1`` (inclusive)."""
        a, b = _as_utc(t0, "t0"), _as_utc(t1, "t1")
        if b < a:
            raise InvalidArgumentError(f"`t1` {b.isoformat()} must not be before `t0` {a.isoformat()}.")
        if self.start is not None:
            a = max(a, self.start)
        if self.end is not None:
            b = min(b, self.end - timedelta(microseconds=1))  # `end` is excluded
        if b < a:
            return False
        return not self.schedule or any(w.overlaps(a, b, at=at) for w in self.schedule)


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
    periods = _periods(zone)
    return not periods or any(p.contains(when, at=_where(zone, periods)) for p in periods)


def _periods(zone: Zone) -> tuple[Applicability, ...]:
    """A zone's ``applicability`` as :class:`Applicability` periods: as the readers set it, or in
    ED-269's JSON form (a list of dicts, or its text) as a GeoDataFrame or a GDAL file brings it back.

    Raises
    ------
    InvalidZoneError
        For a value that is neither, naming the zone.
    """
    value = zone.properties.get("applicability")
    if value is None or (isinstance(value, list | tuple | str) and not value):
        return ()
    if isinstance(value, list | tuple) and all(isinstance(p, Applicability) for p in value):
        return tuple(value)
    from .io._times import applicability_from_json  # the io package imports this module

    message = (
        f"zone {zone.label}: `applicability` must be Applicability periods or ED-269's JSON form of them, "
        f"but found {value!r:.120}"
    )
    try:
        items = json.loads(value) if isinstance(value, str) else value
        if items is not None and not isinstance(items, list | tuple):
            raise InvalidZoneError(f"{message} (not a list of periods)")
        return () if items is None else applicability_from_json(items)
    except InvalidZoneError:
        raise
    except ValueError as err:  # json's JSONDecodeError and the ED-269 parser's FormatError
        raise InvalidZoneError(f"{message} ({err})") from err


def _where(zone: Zone, periods: Iterable[Applicability]) -> tuple[float, float] | None:
    """The (lon, lat) at which a zone's sun events are evaluated (a point inside it), when it has any."""
    events = any(w.start_event or w.end_event for p in periods for w in p.schedule)
    if not events:
        return None
    pt = zone.geometry.representative_point()
    return float(pt.x), float(pt.y)


def active_during(zone: Zone, start: datetime, end: datetime, /) -> bool:
    """Whether ``zone`` is active at some moment from ``start`` to ``end`` (aware datetimes, inclusive;
    always, without ``applicability``).  Sun events are evaluated at a point inside the zone.

    Examples
    --------
    >>> z = Zone([(0, 0), (1, 0), (1, 1)], properties={"applicability": (Applicability(
    ...     schedule=(DailyWindow(frozenset({5}), time(17), time(18)),)),)})
    >>> t = datetime(2026, 12, 12, 16, 30, tzinfo=UTC)  # a Saturday
    >>> active_at(z, t), active_during(z, t, t + timedelta(hours=1)), active_during(z, t, t)
    (False, True, False)
    """
    periods = _periods(zone)
    if not periods:
        _as_utc(start, "start"), _as_utc(end, "end")
        return True
    at = _where(zone, periods)
    return any(p.overlaps(start, end, at=at) for p in periods)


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
    """Whether the zone's raw ``restriction`` property or its normalised category
    (:func:`nfz.semantics.describe`, such as ``"controlled"``) is one of ``restrictions``
    (case-insensitive).

    Examples
    --------
    >>> ctr = Zone([(0, 0), (1, 0), (1, 1)], name="BERN CTR", properties={"class": "D", "restriction": "D"})
    >>> has_restriction(ctr, ["D"]), has_restriction(ctr, ["danger"]), has_restriction(ctr, ["Controlled"])
    (True, False, True)
    """
    from .semantics import describe  # semantics imports this module

    wanted = {str(r).upper() for r in restrictions}
    value = zone.properties.get("restriction")
    return (value is not None and str(value).upper() in wanted) or describe(zone).category.upper() in wanted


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
        Keep only zones of these raw restriction types or normalised categories (:func:`has_restriction`,
        such as ``["prohibited", "restricted", "danger"]``); ``None`` keeps every type but the excluded
        ones.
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
