"""OpenAir airspace text (the gliding and paragliding community's format) to zones in lon/lat.

Records read: ``AC`` class, ``AN`` name, ``AL``/``AH`` floor and ceiling (ft, m, FL, GND/SFC, UNL, AGL,
AMSL), ``AY`` type, ``AF``/``AG`` frequency and station (kept as properties), ``AT``/``SP``/``SB``
(labels and styles, ignored), ``V X=`` centre, ``V D=`` arc direction, ``V W=``/``V Z=`` (ignored),
``DP`` points, ``DA`` arcs by radius and angles, ``DB`` arcs between two points, ``DC`` circles.
Distances are nautical miles, as the format says; arcs and circles are drawn geodesically on WGS84.

Coordinates follow the OpenAir grammar exactly: latitude then longitude, each ``D:M:S[.s]`` or ``D:M[.m]``
followed by its hemisphere (``N``/``S``, ``E``/``W``), separated by blanks or a comma, with minutes and
seconds below 60, ``|lat| <= 90`` and ``|lon| <= 180``.  ``DP`` and ``V X=`` hold one coordinate, ``DB``
two separated by a comma, ``DA`` a radius and two angles; anything before, between or after is an error.
OpenAir has no third coordinate: the limits are ``AL``/``AH``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from pyproj import Geod
from shapely.geometry import Polygon

from ..errors import InvalidArgumentError, ZoneFileError
from ._common import FormatError, ReadIssue, ZoneBuilder, ZoneFile, parse_altitude, read_source

__all__ = ["read_openair"]

_NM = 1852.0
_GEOD = Geod(ellps="WGS84")
# OpenAir coordinates: D:M:S[.s] or D:M[.m], each with its hemisphere letter, latitude first, the two
# separated by blanks or a comma.  Records are matched in full (``re.fullmatch``): nothing before, between or
# after the parts.
_ANGLE = r"\d{1,3}:\d{1,2}(?::\d{1,2}(?:\.\d+)?|\.\d+)?"


def _pair_pattern(k: int) -> str:
    return (
        rf"(?P<lat{k}>{_ANGLE})\s*(?P<ns{k}>[NS])\s*(?:,\s*|\s+|(?<=[NS]))"
        rf"(?P<lon{k}>{_ANGLE})\s*(?P<ew{k}>[EW])"
    )


_COORD = re.compile(_pair_pattern(0), re.IGNORECASE)
_TWO_COORDS = re.compile(rf"{_pair_pattern(0)}\s*,\s*{_pair_pattern(1)}", re.IGNORECASE)
_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)"
_POSITIVE = re.compile(r"\+?(?:\d+(?:\.\d*)?|\.\d+)")
_DA = re.compile(rf"(?P<r>{_NUMBER})\s*,\s*(?P<a0>{_NUMBER})\s*,\s*(?P<a1>{_NUMBER})")
#: The largest radius read, 5,400 NM (10,000 km, a quarter meridian): a larger circle is drawn around the
#: antipode, with no meaningful inside.
_MAX_RADIUS_NM = 5400.0
_IGNORED = {"AT", "SP", "SB"}
_KEPT = {"AY": "type", "AF": "frequency", "AG": "station"}


def _angle(text: str) -> float:
    parts = [float(p) for p in text.split(":")]
    if any(p >= 60 for p in parts[1:]):
        raise FormatError(f"minutes and seconds must be less than 60, but found {text!r}")
    return sum(p / 60**k for k, p in enumerate(parts))


def _pair(m: re.Match[str], k: int, text: str) -> tuple[float, float]:
    lat = _angle(m[f"lat{k}"]) * (-1 if m[f"ns{k}"].upper() == "S" else 1)
    lon = _angle(m[f"lon{k}"]) * (-1 if m[f"ew{k}"].upper() == "W" else 1)
    if abs(lat) > 90 or abs(lon) > 180:
        raise FormatError(f"coordinate out of range (|lat| <= 90, |lon| <= 180): {text.strip()!r}")
    return lon, lat


def _parse_coord(text: str) -> tuple[float, float]:
    """One OpenAir coordinate, such as ``46:35:00.5 N 006:35:00 E``, as ``(lon, lat)``; the whole text must
    be that coordinate, else FormatError."""
    m = _COORD.fullmatch(text.strip())
    if not m:
        raise FormatError(f"not a coordinate (D:M:S[.s] or D:M[.m] with N/S, then E/W): {text.strip()!r}")
    return _pair(m, 0, text)


def _parse_two_coords(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    m = _TWO_COORDS.fullmatch(text.strip())
    if not m:
        raise FormatError(f"DB needs two coordinates separated by a comma, but found {text.strip()!r}")
    return _pair(m, 0, text), _pair(m, 1, text)


def _radius(text: str) -> float:
    """A radius in nautical miles, as metres; raises FormatError unless a finite positive decimal."""
    value = float(text) if _POSITIVE.fullmatch(text.strip()) else math.nan
    if not (0 < value <= _MAX_RADIUS_NM):
        raise FormatError(
            f"radius must be a positive number of nautical miles up to {_MAX_RADIUS_NM}, but found "
            f"{text.strip()!r}"
        )
    return value * _NM


def _arc(
    centre: tuple[float, float],
    radius0: float,
    radius1: float,
    az0: float,
    az1: float,
    clockwise: bool,
    step: float,
) -> list[tuple[float, float]]:
    """Points on a geodesic arc from azimuth ``az0`` to ``az1`` (degrees clockwise from north)."""
    sweep = (az1 - az0) % 360.0 if clockwise else -((az0 - az1) % 360.0)
    if sweep == 0.0:
        sweep = 360.0 if clockwise else -360.0
    n = max(1, math.ceil(abs(sweep) / step))
    t = np.linspace(0.0, 1.0, n + 1)
    az = az0 + sweep * t
    r = radius0 + (radius1 - radius0) * t
    lon, lat, _ = _GEOD.fwd(np.full(n + 1, centre[0]), np.full(n + 1, centre[1]), az, r)
    lon = centre[0] + (np.asarray(lon) - centre[0] + 180.0) % 360.0 - 180.0  # no wrap at +-180
    return list(zip(lon.tolist(), np.asarray(lat).tolist(), strict=True))


class _Airspace:
    def __init__(self, line: int, index: int, cls: str) -> None:
        self.line, self.index = line, index
        self.props: dict[str, Any] = {
            "class": cls,
            "restriction": cls.upper(),
            "line": line,
            "src_index": index,
        }
        self.name: str | None = None
        self.points: list[tuple[float, float]] = []
        self.circle: tuple[tuple[float, float], float] | None = None


def read_openair(
    source: str | Path, /, *, invalid: str = "raise", circle_vertices: int = 64, text: bool = False
) -> ZoneFile:
    """Read an OpenAir file (or, with ``text=True``, OpenAir text) as zones in lon/lat degrees.

    Parameters
    ----------
    source : str or Path
        The file, or the text itself when ``text`` is true.
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid (self-intersecting) polygon: raise :class:`~nfz.ZoneFileError`,
        repair it with ``shapely.make_valid``, or leave it out; repaired and left-out zones are listed in
        :attr:`ZoneFile.issues` with shapely's reason.
    circle_vertices : int, default 64
        Vertices of a full ``DC`` circle; arcs use the same angular step.
    text : bool, default False

    Returns
    -------
    ZoneFile
        Zones with properties ``name``, ``class`` (the ``AC`` value), ``restriction``, raw ``lower`` and
        ``upper``, the :mod:`nfz.filters` keys, ``line`` (of the ``AC`` record) and ``src_index`` (the
        airspace's position in the file, counting those that are not areas).  Airspaces with fewer than
        three points (cable obstacles drawn as two-point lines) are not zones: each is listed as a
        ``"not-an-area"`` issue.

    Raises
    ------
    ZoneFileError
        For an unreadable file, an unknown record, a coordinate that does not match the grammar above (or
        is out of range), a bad altitude or number (a radius must be positive and at most 5,400 NM), or an
        invalid polygon under ``invalid="raise"``; the message and ``.line`` give the line.

    Examples
    --------
    >>> zf = read_openair('''AC R
    ... AN TEST R1
    ... AL GND
    ... AH 3000 ft
    ... DP 46:30:00 N 006:30:00 E
    ... DP 46:30:00 N 006:40:00 E
    ... DP 46:35:00 N 006:35:00 E''', text=True)
    >>> z = zf.zones[0]
    >>> z.name, z.properties["upper_m"], z.properties["upper_ref"]
    ('TEST R1', 914.4, 'AMSL')
    """
    if not isinstance(circle_vertices, int) or circle_vertices < 8:
        raise InvalidArgumentError(
            f"`circle_vertices` must be an integer >= 8, but found {circle_vertices!r}."
        )
    path = None if text else str(source)
    builder = ZoneBuilder(path, invalid)
    content = read_source(source, text, builder, errors="replace")
    step = 360.0 / circle_vertices
    state: dict[str, Any] = {"centre": None, "clockwise": True}
    current: _Airspace | None = None
    count = 0

    def finish(a: _Airspace | None) -> None:
        if a is None:
            return
        where = f"line {a.line}"
        if a.circle is not None and not a.points:
            (lon, lat), radius = a.circle
            ring = _arc((lon, lat), radius, radius, 0.0, 360.0, True, step)[:-1]
            builder.add(Polygon(ring), a.name, a.props, where=where, line=a.line)
            return
        distinct = len(dict.fromkeys(a.points))
        if distinct < 3:
            what = "no geometry" if not distinct else f"{distinct} point{'s' if distinct > 1 else ''}"
            builder.issues.append(
                ReadIssue("not-an-area", where, a.name, f"{what}: a line or point, not an area")
            )
            return
        builder.add(Polygon(a.points), a.name, a.props, where=where, line=a.line)

    for number, raw in enumerate(content.splitlines(), start=1):
        line = raw.strip().lstrip("\ufeff")
        if not line or line.startswith("*") or line.startswith("#"):
            continue
        record, rest = [*line.split(None, 1), ""][:2]  # a tab after the record, too
        record = record.upper()
        rest = rest.strip()
        try:
            if record == "AC":
                finish(current)
                current = _Airspace(number, count, rest)
                count += 1
                state = {"centre": None, "clockwise": True}
                continue
            if current is None:
                if record in _IGNORED:
                    continue
                raise FormatError(f"record {record!r} before the first AC record")
            if record == "AN":
                current.name = rest
                current.props["name"] = rest
            elif record in ("AL", "AH"):
                which = "lower" if record == "AL" else "upper"
                metres, ref = parse_altitude(rest)
                current.props.update({which: rest, f"{which}_m": metres, f"{which}_ref": ref})
            elif record in _KEPT:
                current.props[_KEPT[record]] = rest
            elif record in _IGNORED:
                pass
            elif record == "V":
                key, _, value = rest.partition("=")
                key = key.strip().upper()
                if key == "X":
                    state["centre"] = _parse_coord(value)
                elif key == "D":
                    if value.strip() not in ("+", "-"):
                        raise FormatError(f"V D= must be + or -, but found {value.strip()!r}")
                    state["clockwise"] = value.strip() == "+"
                elif key not in ("W", "Z"):
                    raise FormatError(f"unknown variable V {key}=")
            elif record in ("DP", "DA", "DB", "DC") and current.circle is not None:
                raise FormatError(
                    f"{record} after a DC circle in the same airspace (one shape per AC record)"
                )
            elif record == "DP":
                current.points.append(_parse_coord(rest))
            elif record == "DC":
                if state["centre"] is None:
                    raise FormatError("DC circle without a centre (V X=)")
                if current.points:
                    raise FormatError(
                        "DC circle after DP/DA/DB points in the same airspace (one shape per AC)"
                    )
                current.circle = (state["centre"], _radius(rest))
            elif record in ("DA", "DB"):
                centre = state["centre"]
                if centre is None:
                    raise FormatError(f"{record} arc without a centre (V X=)")
                if record == "DA":
                    m = _DA.fullmatch(rest)
                    if not m:
                        raise FormatError(
                            f"DA needs a radius and two angles separated by commas, but found {rest!r}"
                        )
                    r, a0, a1 = _radius(m["r"]), float(m["a0"]), float(m["a1"])
                    if not (math.isfinite(a0) and math.isfinite(a1)):
                        raise FormatError(f"DA angles must be finite, but found {rest!r}")
                    current.points += _arc(centre, r, r, a0, a1, state["clockwise"], step)
                else:
                    p0, p1 = _parse_two_coords(rest)
                    az0, _, r0 = _GEOD.inv(centre[0], centre[1], p0[0], p0[1])
                    az1, _, r1 = _GEOD.inv(centre[0], centre[1], p1[0], p1[1])
                    arc = _arc(centre, r0, r1, az0, az1, state["clockwise"], step)
                    current.points += [p0, *arc[1:-1], p1]
            elif record == "DY":
                raise FormatError("airway records (DY) are not supported")
            else:
                raise FormatError(f"unknown record {record!r}")
        except ZoneFileError:
            raise
        except ValueError as err:
            raise builder.error(f"{err} in {line!r}", line=number) from err
    finish(current)
    return builder.result("openair")
