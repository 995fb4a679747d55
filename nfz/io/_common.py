"""What every reader shares: the :class:`ZoneFile` result, its :class:`ReadIssue` reports, the one place
where a geometry becomes a validated :class:`~nfz.Zone`, and altitude parsing."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from ..errors import InvalidArgumentError, InvalidZoneError, ZoneFileError
from ..semantics import annotate
from ..zones import Zone

__all__ = ["INVALID_POLICIES", "ReadIssue", "ZoneFile"]


class FormatError(InvalidArgumentError):
    """A malformed value of a zone file; the readers re-raise it as a :class:`ZoneFileError` that says
    where (private: the message is a fragment that the reader completes)."""


#: What a reader does with an invalid (self-intersecting) polygon.
INVALID_POLICIES = ("raise", "repair", "skip")
_FT = 0.3048


@dataclass(frozen=True)
class ReadIssue:
    """One thing a reader did not take as it was.

    ``kind`` is ``"repaired"`` (an invalid polygon repaired with ``shapely.make_valid``), ``"rejected"``
    (an invalid polygon left out, by ``invalid="skip"``) or ``"not-an-area"`` (a record that is a line or a
    point, such as an OpenAir cable obstacle, left out); ``where`` names the line or feature, ``name`` the
    zone, ``reason`` says why (for invalid polygons, shapely's ``is_valid_reason``); ``index`` is the
    repaired zone's position in :attr:`ZoneFile.zones` (``None`` for the other kinds).
    """

    kind: str
    where: str
    name: str | None
    reason: str
    index: int | None = None

    def __str__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"{self.where}{label}: {self.kind}: {self.reason}"


@dataclass(frozen=True)
class ZoneFile:
    """The zones read from a file (or string), in lon/lat degrees, with what the reader reported.

    Iterating yields the zones, so a ``ZoneFile`` can be passed wherever zones are expected.

    Attributes
    ----------
    zones : tuple of Zone
        Validated 2-D zones; ``properties`` carry the file's attributes and the keys of :mod:`nfz.filters`,
        and ``z_range_m``/``z_values_m`` when the geometry had Z (see the readers; never a limit).
    issues : tuple of ReadIssue
        Every record repaired, rejected or not read as an area.
    format : str
        ``"geojson"``, ``"openair"``, ``"ed269"``, ``"wkt"`` or ``"shapely"``.
    path : str or None
    """

    zones: tuple[Zone, ...]
    issues: tuple[ReadIssue, ...] = ()
    format: str = ""
    path: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __iter__(self) -> Iterator[Zone]:
        return iter(self.zones)

    def __len__(self) -> int:
        return len(self.zones)

    def __getitem__(self, i: int) -> Zone:
        return self.zones[i]

    @property
    def bounds(self) -> tuple[float, float, float, float] | None:
        """``(min_lon, min_lat, max_lon, max_lat)`` of every zone, ``None`` when there are none."""
        if not self.zones:
            return None
        return tuple(shapely.total_bounds([z.geometry for z in self.zones]).tolist())  # type: ignore[return-value]

    def issues_of(self, kind: str) -> tuple[ReadIssue, ...]:
        return tuple(i for i in self.issues if i.kind == kind)


def read_source(source: str | Path, text: bool, builder: ZoneBuilder, errors: str = "strict") -> str:
    """The text itself (``text`` true) or the file's content; an unreadable file is a ZoneFileError."""
    if text:
        return str(source)
    try:
        return Path(source).read_text(encoding="utf-8-sig", errors=errors)
    except OSError as err:
        raise builder.error(f"cannot read the file: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise builder.error(f"not a text file: {err.reason}") from err


def check_policy(invalid: str) -> str:
    if invalid not in INVALID_POLICIES:
        raise InvalidArgumentError(
            f"`invalid` must be one of {list(INVALID_POLICIES)}, but found {invalid!r}."
        )
    return invalid


class ZoneBuilder:
    """Turns geometries into zones under one ``invalid`` policy, collecting the issues (private)."""

    def __init__(self, path: str | None, invalid: str) -> None:
        self.path = path
        self.invalid = check_policy(invalid)
        self.zones: list[Zone] = []
        self.issues: list[ReadIssue] = []

    def error(self, message: str, *, line: int | None = None, feature: str | None = None) -> ZoneFileError:
        return ZoneFileError(message, path=self.path, line=line, feature=feature)

    def add(
        self,
        geom: BaseGeometry,
        name: str | None,
        properties: Mapping[str, Any],
        *,
        where: str,
        line: int | None = None,
        feature: str | None = None,
    ) -> None:
        """Validate ``geom`` and keep it as a zone, or raise / repair / reject it by the policy."""
        if name is not None and not isinstance(name, str):
            raise self.error(
                f"a zone's name must be a string, but found {name!r}", line=line, feature=feature
            )
        properties = annotate(properties, name)  # the one vocabulary: category, airspace_class, kind
        try:
            geom, properties = planar(geom, properties)
        except ValueError as err:
            raise self.error(f"zone {name!r} has a {err}", line=line, feature=feature) from err
        coords = shapely.get_coordinates(geom)
        if not np.all(np.isfinite(coords)):
            raise self.error(f"zone {name!r} has non-finite coordinates", line=line, feature=feature)
        outside = (np.abs(coords[:, 1]) > 90) | (np.abs(coords[:, 0]) > 540)
        if np.any(outside):
            raise self.error(
                f"zone {name!r} has coordinates outside longitude/latitude range, e.g. "
                f"{tuple(coords[np.argmax(outside)].tolist())}",
                line=line,
                feature=feature,
            )
        lo, hi = properties.get("lower_m"), properties.get("upper_m")
        same_ref = properties.get("lower_ref") == properties.get("upper_ref") is not None
        numbers = isinstance(lo, int | float) and isinstance(hi, int | float)
        if same_ref and numbers and lo > hi:  # it would apply at no altitude
            raise self.error(
                f"zone {name!r} has its floor {properties.get('lower', lo)!r} above its ceiling "
                f"{properties.get('upper', hi)!r}",
                line=line,
                feature=feature,
            )
        try:
            self.zones.append(Zone(geom, name=name, properties=properties))
            return
        except InvalidZoneError as err:
            if geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon") or geom.is_valid:
                raise self.error(str(err), line=line, feature=feature) from err
        reason = shapely.is_valid_reason(geom)
        if self.invalid == "raise":
            raise self.error(
                f"zone {name!r} is invalid: {reason}; repair it (invalid='repair', pavnav --invalid repair) "
                "or leave it out (invalid='skip')",
                line=line,
                feature=feature,
            )
        if self.invalid == "skip":
            self.issues.append(ReadIssue("rejected", where, name, reason))
            return
        try:
            self.zones.append(Zone(geom, name=name, properties=properties, repair=True))
        except InvalidZoneError as err:
            raise self.error(
                f"zone {name!r} could not be repaired: {err}", line=line, feature=feature
            ) from err
        self.issues.append(ReadIssue("repaired", where, name, reason, len(self.zones) - 1))

    def result(self, fmt: str, metadata: Mapping[str, Any] | None = None) -> ZoneFile:
        return ZoneFile(tuple(self.zones), tuple(self.issues), fmt, self.path, dict(metadata or {}))


def planar(geom: BaseGeometry, properties: Mapping[str, Any]) -> tuple[BaseGeometry, Mapping[str, Any]]:
    """``geom`` in 2-D (lon/lat only), with what its Z values said kept in the properties.

    M values (measures) are dropped.  Z values are never taken as vertical limits: a zone with Z gets
    ``z_range_m`` ``(min, max)``, and ``z_values_m`` (the distinct Z values, sorted) when every ring has
    one constant Z and the zone has no ``lower_m``/``upper_m`` limits.  Raises FormatError for a
    non-finite Z.
    """
    if not (geom.has_z or getattr(geom, "has_m", False)):
        return geom, properties
    flat = shapely.force_2d(geom)
    if not geom.has_z:
        return flat, properties
    rings = [
        ring
        for part in getattr(geom, "geoms", [geom])
        for ring in (part.exterior, *part.interiors)
        if not part.is_empty
    ]
    zs = [shapely.get_coordinates(r, include_z=True)[:, 2] for r in rings]
    every = np.concatenate(zs) if zs else np.empty(0)
    if every.size == 0:
        return flat, properties
    if not np.all(np.isfinite(every)):
        raise FormatError(f"non-finite Z coordinate {float(every[~np.isfinite(every)][0])!r}")
    out = {**properties, "z_range_m": (float(every.min()), float(every.max()))}
    constant = all(np.all(z == z[0]) for z in zs)
    limits = properties.get("lower_m") is not None or properties.get("upper_m") is not None
    if constant and not limits:
        out["z_values_m"] = tuple(sorted({float(z[0]) for z in zs}))
    return flat, out


def float_or_nan(value: int | float) -> float:
    """``float(value)``, or NaN for an integer too large for a float (so callers reject it)."""
    try:
        return float(value)
    except OverflowError:
        return math.nan


def positions(value: Any, what: str) -> np.ndarray:
    """A JSON list of positions ``[x, y, ...]`` as an ``(n, d)`` float array, ``d`` 2 or 3 (a third
    coordinate is Z; further ones are dropped); raises FormatError naming ``what`` unless every position is
    a list of at least two numbers and all have the same length."""
    if not isinstance(value, list):
        raise FormatError(f"{what} must be a list of positions, but found {value!r}")
    dims = set()
    for p in value:
        if (
            not isinstance(p, list)
            or len(p) < 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
        ):
            raise FormatError(f"{what}: a position must be a list of at least 2 numbers, but found {p!r}")
        dims.add(len(p))
    if len(dims) > 1:
        raise FormatError(f"{what} mixes positions of {sorted(dims)} coordinates")
    d = min(3, dims.pop()) if dims else 2
    try:
        return np.array([p[:d] for p in value], dtype=np.float64).reshape(-1, d)
    except OverflowError as err:  # an integer too large for a float
        raise FormatError(f"{what}: a coordinate is too large: {err}") from None


_ALT = re.compile(
    r"^\s*(?:(?P<fl>FL)\s*(?P<flv>\d+(?:\.\d+)?)|(?P<v>[-+]?\d+(?:\.\d+)?)\s*(?P<unit>FT|F|M)?)"
    r"\s*(?P<ref>AGL|AMSL|MSL|ASL|ASFC|AAL|ALT|SFC|GND)?\s*$",
    re.IGNORECASE,
)


def parse_altitude(text: str) -> tuple[float, str]:
    """An altitude such as ``"GND"``, ``"12959 ft"``, ``"984 ft AGL"``, ``"FL95"``, ``"1500 m AMSL"``,
    ``"UNL"`` as ``(metres, "AGL" | "AMSL")``.

    A bare number without a reference is AMSL (OpenAir's convention), feet unless ``m`` is given.

    Raises
    ------
    InvalidArgumentError
        For text that is not an altitude, naming it.

    Examples
    --------
    >>> parse_altitude("GND"), parse_altitude("984 ft AGL"), parse_altitude("FL95")
    ((0.0, 'AGL'), (299.9232, 'AGL'), (2895.6, 'AMSL'))
    """
    s = text.strip().upper()
    if s in {"GND", "SFC", "SURFACE", "0"}:
        return 0.0, "AGL"
    if s in {"UNL", "UNLIM", "UNLIMITED"}:
        return math.inf, "AMSL"
    m = _ALT.match(s)
    if not m:
        raise FormatError(f"not an altitude: {text!r}")
    if m["fl"]:
        return round(float(m["flv"]) * 100 * _FT, 6), "AMSL"
    value = float(m["v"])
    metres = value if (m["unit"] or "FT").upper() == "M" else value * _FT
    ref = (m["ref"] or "AMSL").upper()
    return round(metres, 6), "AGL" if ref in {"AGL", "ASFC", "AAL", "SFC", "GND"} else "AMSL"
