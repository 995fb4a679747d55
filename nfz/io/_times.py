"""ED-269 ``applicability`` (permanent, date ranges, weekly schedules) to and from
:class:`nfz.filters.Applicability` (private; shared by the ED-269 and GeoJSON readers)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime, time
from typing import Any

from ..filters import SUN_EVENTS, Applicability, DailyWindow
from ._common import FormatError

__all__ = ["applicability_from_json", "applicability_to_json"]

DAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN")
_EVENT_ALIASES = {"SUNRISE": "SR", "SUNSET": "SS"}


def _datetime(text: Any, key: str) -> datetime:
    if not isinstance(text, str):
        raise FormatError(f"{key} must be an ISO 8601 date-time string, but found {text!r}")
    try:
        value = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError as err:
        raise FormatError(f"{key} is not an ISO 8601 date-time: {text!r}") from err
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def _time(text: Any, key: str) -> time:
    if not isinstance(text, str):
        raise FormatError(f"{key} must be a time string such as '17:00:00.00Z', but found {text!r}")
    try:
        value = time.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError as err:
        raise FormatError(f"{key} is not a time: {text!r}") from err
    if value.tzinfo is not None and value.utcoffset():
        raise FormatError(f"{key} must be in UTC, but found {text!r}")
    return value.replace(tzinfo=None)


def _days(value: Any) -> frozenset[int]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise FormatError(f"schedule day must be a day name or a list of them, but found {value!r}")
    if any(n.upper() == "ANY" for n in names):
        return frozenset(range(7))
    bad = [n for n in names if n.upper() not in DAYS]
    if bad or not names:
        raise FormatError(f"schedule day must be one of {[*DAYS, 'ANY']}, but found {names!r}")
    return frozenset(DAYS.index(n.upper()) for n in names)


def _event(value: Any, key: str) -> str | None:
    """An ED-269 schedule event (``BMCT``, ``SR``, ``SS``, ``EECT``; ``SUNRISE``/``SUNSET`` accepted)."""
    if value is None:
        return None
    code = _EVENT_ALIASES.get(value.upper(), value.upper()) if isinstance(value, str) else value
    if code not in SUN_EVENTS:
        raise FormatError(f"{key} must be one of {list(SUN_EVENTS)}, but found {value!r}")
    return code


def applicability_from_json(items: Sequence[Any]) -> tuple[Applicability, ...]:
    """Parse an ED-269 ``applicability`` list; an empty tuple means permanently active.

    Raises
    ------
    InvalidArgumentError
        For a malformed entry.  Schedule events (``startEvent``/``endEvent``: ``BMCT``, ``SR``,
        ``SS``, ``EECT``) replace ``startTime``/``endTime`` and are evaluated at the zone
        (:class:`nfz.filters.DailyWindow`).
    """
    if not isinstance(items, list | tuple):
        raise FormatError(f"applicability must be a list, but found {type(items).__name__}")
    out = []
    for entry in items:
        if not isinstance(entry, dict):
            raise FormatError(f"applicability entry must be an object, but found {entry!r}")
        permanent = entry.get("permanent", "NO")
        permanent = permanent.upper() if isinstance(permanent, str) else permanent
        if permanent not in ("YES", "NO"):
            raise FormatError(f"permanent must be 'YES' or 'NO', but found {entry.get('permanent')!r}")
        if permanent == "YES":
            return ()
        windows = []
        schedule = entry.get("schedule")
        schedule = [] if schedule is None else schedule
        if not isinstance(schedule, list) or not all(isinstance(x, dict) for x in schedule):
            raise FormatError(f"schedule must be a list of objects, but found {schedule!r}")
        for sched in schedule:
            windows.append(
                DailyWindow(
                    _days(sched.get("day")),
                    _time(sched.get("startTime", "00:00:00Z"), "startTime"),
                    _time(sched.get("endTime", "23:59:59.999999Z"), "endTime"),
                    _event(sched.get("startEvent"), "startEvent"),
                    _event(sched.get("endEvent"), "endEvent"),
                )
            )
        start = entry.get("startDateTime")
        end = entry.get("endDateTime")
        out.append(
            Applicability(
                start=None if start is None else _datetime(start, "startDateTime"),
                end=None if end is None else _datetime(end, "endDateTime"),
                schedule=tuple(windows),
            )
        )
    return tuple(out)


def applicability_to_json(periods: Sequence[Applicability]) -> list[dict[str, Any]]:
    """The inverse of :func:`applicability_from_json` (times written in UTC with a ``Z``)."""
    if not periods:
        return [{"permanent": "YES"}]
    out = []
    for p in periods:
        entry: dict[str, Any] = {"permanent": "NO"}
        if p.start is not None:
            entry["startDateTime"] = p.start.isoformat().replace("+00:00", "Z")
        if p.end is not None:
            entry["endDateTime"] = p.end.isoformat().replace("+00:00", "Z")
        if p.schedule:
            entry["schedule"] = [
                {
                    "day": [DAYS[d] for d in sorted(w.days)],
                    "startTime": w.start.isoformat() + "Z",
                    "endTime": w.end.isoformat() + "Z",
                    **({"startEvent": w.start_event} if w.start_event else {}),
                    **({"endEvent": w.end_event} if w.end_event else {}),
                }
                for w in p.schedule
            ]
        out.append(entry)
    return out
