"""One zone vocabulary across formats, operation profiles and authorisations: which zones are obstacles.

Every reader of :mod:`nfz.io` sets three normalised keys on :attr:`nfz.Zone.properties` (the raw values,
``class``, ``type``, ``restriction``, ``reason``, stay as they were):

``category`` : str
    One of :data:`CATEGORIES`.
``airspace_class`` : str or None
    The ICAO airspace class ``"A"`` ... ``"G"`` of a ``controlled`` zone, when the file says it.
``kind`` : str or None
    What sort of zone it is within its category: ``CTR``, ``TMA``, ``ATZ``, ``CTA``, ``AWY`` (airway) for
    controlled airspace; ``FRZ``, ``RPZ`` (UK flight restriction and runway protection zones),
    ``aerodrome``, ``heliport``, ``FIZ`` (flight information zone) for zones that need an authorisation;
    ``nature`` for a wildlife reserve; for ED-269 zones the ``reason`` list in lower case, such as
    ``air_traffic,other`` (ED-269 ``type``, COMMON or CUSTOMIZED, says nothing of the category).

The table (first matching rule wins; codes compared in upper case):

===================================  ===============================================================
raw value                            category (airspace_class, kind)
===================================  ===============================================================
ED-269 ``restriction`` PROHIBITED     prohibited
ED-269 ``restriction`` REQ_AUTHOR..   requires-authorisation
ED-269 ``restriction`` CONDITIONAL    conditional
ED-269 ``restriction`` NO_RESTRIC..   information
``type`` CTR, TMA, ATZ, CTA, AWY      controlled (class from ``class`` A-G or the name; kind = type)
``type`` P / PROHIBITED               prohibited
``type`` R / RESTRICTED               restricted
``type`` D / Q / DANGER               danger (NATS ``D``; a ``type`` D whose ``class`` is D is class D)
``type`` FRZ / FRZ_RPZ                requires-authorisation (FRZ / RPZ)
``type`` AIRFIELD, HELIPORT, FIZ      requires-authorisation (aerodrome / heliport / FIZ)
``type`` WILDLIFE_RESERVE             restricted (nature)
OpenAir ``AC`` A-G                    controlled (that class; kind from the name: CTR, TMA, ...)
OpenAir ``AC`` CTR                    controlled (class unknown, CTR)
OpenAir ``AC`` P, name ``.. FF ..``   requires-authorisation (aerodrome): flyland's airfields
OpenAir ``AC`` P, name ``.. HP ..``   requires-authorisation (heliport)
OpenAir ``AC`` P, name ``.. FIZ``     requires-authorisation (FIZ)
OpenAir ``AC`` P, name ``SCHUTZ ..``  restricted (nature): flyland's wildlife reserves
OpenAir ``AC`` P, GP / PROHIBITED     prohibited
OpenAir ``AC`` R / RESTRICTED         restricted
OpenAir ``AC`` Q / DANGER             danger
OpenAir ``AC`` RMZ, TMZ               conditional (RMZ / TMZ)
OpenAir ``AC`` W                      information (wave window)
anything else, or nothing             other
===================================  ===============================================================

So OpenAir ``AC D`` (airspace class D, such as ``BERN CTR``) is ``controlled`` class D, while the UK
file's ``D`` (``type`` D, ``class`` Danger) is ``danger``.

Operation profiles (:data:`PROFILES`) say which categories are obstacles:

``strict``
    Every category but ``information`` (what pavnav did before profiles: ED-269 NO_RESTRICTION zones
    were never obstacles by default).
``drone-open``
    A drone in the EU open category (Regulation (EU) 2019/947): prohibited, restricted, danger,
    requires-authorisation, conditional and other zones, and controlled airspace of class A-D (or of
    unknown class), and any CTR or ATZ; class E-G TMAs, CTAs and airways (no clearance needed for VFR)
    are not obstacles.  Simplified: the 120 m height limit is an altitude band (``--altitude``), not part
    of the profile.
``pav-atc``
    A personal aerial vehicle flying with an ATC clearance: controlled airspace of every class is
    crossable; prohibited, restricted, danger, requires-authorisation, conditional and other zones are
    not.

An authorisation (``authorised=``) names zones that are passable anyway: a zone's name (case and runs of
blanks ignored), its identifier (ED-269 ``identifier``, NATS ``ident``) or a category.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from .errors import InvalidArgumentError
from .filters import _as_utc, active_during
from .zones import Zone, as_zones

__all__ = [
    "CATEGORIES",
    "PROFILES",
    "Profile",
    "Semantics",
    "authorised_zones",
    "classify",
    "describe",
    "get_profile",
    "obstacles",
    "summarise",
]

#: The normalised categories, most restrictive first.
CATEGORIES = (
    "prohibited",
    "restricted",
    "danger",
    "requires-authorisation",
    "conditional",
    "controlled",
    "information",
    "other",
)

_CODE_KEYS = ("restriction", "type", "class")
_CLASSES = frozenset("ABCDEFG")
_KINDS = {"CTR": "CTR", "TMA": "TMA", "ATZ": "ATZ", "CTA": "CTA", "AWY": "AWY", "AIRWAY": "AWY"}
_KIND_IN_NAME = re.compile(r"\b(CTR|TMA|ATZ|CTA|AWY|AIRWAY)\b")
_ED269 = {
    "PROHIBITED": "prohibited",
    "REQ_AUTHORISATION": "requires-authorisation",
    "REQ_AUTHORIZATION": "requires-authorisation",
    "CONDITIONAL": "conditional",
    "NO_RESTRICTION": "information",
}
#: ``type`` codes (GeoJSON ``type``, OpenAir ``AY``) other than the controlled kinds.
_TYPES: dict[str, tuple[str, str | None]] = {
    "P": ("prohibited", None),
    "PROHIBITED": ("prohibited", None),
    "R": ("restricted", None),
    "RESTRICTED": ("restricted", None),
    "D": ("danger", None),
    "Q": ("danger", None),
    "DANGER": ("danger", None),
    "FRZ": ("requires-authorisation", "FRZ"),
    "FRZ_RPZ": ("requires-authorisation", "RPZ"),
    "RPZ": ("requires-authorisation", "RPZ"),
    "AIRFIELD": ("requires-authorisation", "aerodrome"),
    "AERODROME": ("requires-authorisation", "aerodrome"),
    "HELIPORT": ("requires-authorisation", "heliport"),
    "FIZ": ("requires-authorisation", "FIZ"),
    "WILDLIFE_RESERVE": ("restricted", "nature"),
}
#: OpenAir ``AC`` codes (and GeoJSON ``class`` words) other than the classes A-G and CTR.
_AC: dict[str, tuple[str, str | None]] = {
    "P": ("prohibited", None),
    "GP": ("prohibited", None),
    "PROHIBITED": ("prohibited", None),
    "R": ("restricted", None),
    "RESTRICTED": ("restricted", None),
    "Q": ("danger", None),
    "DANGER": ("danger", None),
    "RMZ": ("conditional", "RMZ"),
    "TMZ": ("conditional", "TMZ"),
    "W": ("information", "wave window"),
}
#: flyland.ch's OpenAir file files airfields, heliports, FIZs and wildlife reserves under ``AC P``.
_P_BY_NAME = (
    (re.compile(r"\bFF\b"), ("requires-authorisation", "aerodrome")),
    (re.compile(r"\bHP\b"), ("requires-authorisation", "heliport")),
    (re.compile(r"\bFIZ\b"), ("requires-authorisation", "FIZ")),
    (re.compile(r"^SCHUTZ\b"), ("restricted", "nature")),
)


@dataclass(frozen=True)
class Semantics:
    """What a zone is, in the one vocabulary: ``category`` (one of :data:`CATEGORIES`), the ICAO
    ``airspace_class`` and ``kind`` when known, and ``rule``, the raw value that decided it."""

    category: str
    airspace_class: str | None = None
    kind: str | None = None
    rule: str = ""

    @property
    def detail(self) -> str:
        """Class and kind, such as ``"class D CTR"`` (empty when neither is known)."""
        return " ".join(x for x in (self.airspace_class and f"class {self.airspace_class}", self.kind) if x)

    def __str__(self) -> str:
        return f"{self.category}: {self.detail}" if self.detail else self.category


def _code(value: Any) -> str | None:
    return value.strip().upper() if isinstance(value, str) and value.strip() else None


def _controlled(cls: str | None, kind: str | None, name: str, rule: str) -> Semantics:
    if kind is None:
        m = _KIND_IN_NAME.search(name)
        kind = _KINDS[m[1]] if m else None
    return Semantics("controlled", cls if cls in _CLASSES else None, kind, rule)


def classify(properties: Mapping[str, Any], name: str | None = None) -> Semantics:
    """The :class:`Semantics` of a zone from its raw properties (see the module's table).

    Parameters
    ----------
    properties : mapping
        A zone's raw attributes: ``restriction`` (ED-269), ``type`` (GeoJSON ``type``, OpenAir ``AY``),
        ``class`` (OpenAir ``AC``, GeoJSON ``class``).
    name : str, optional
        The zone's name, read for the kind of controlled airspace and flyland's ``AC P`` zones.

    Examples
    --------
    >>> str(classify({"class": "D"}, "BERN CTR 121.025")), str(classify({"class": "Danger", "type": "D"}))
    ('controlled: class D CTR', 'danger')
    >>> classify({"restriction": "REQ_AUTHORISATION"}).category
    'requires-authorisation'
    """
    label = (name or "").upper()
    restriction, typ, cls = (_code(properties.get(k)) for k in _CODE_KEYS)
    if restriction in _ED269:  # ED-269: the reasons (NATURE, AIR_TRAFFIC, ...) are the kind
        reasons = properties.get("reason")
        reasons = [reasons] if isinstance(reasons, str) else reasons
        ok = isinstance(reasons, list | tuple) and reasons and all(isinstance(r, str) for r in reasons)
        kind = ",".join(r.lower() for r in reasons) if ok else None
        return Semantics(_ED269[restriction], None, kind, f"restriction={restriction}")
    if typ is None and cls is None and restriction is not None:  # a bare code: read it as a type
        typ = restriction
    if typ is not None and not (typ == cls and typ in _CLASSES):  # a `type` that only repeats the class
        rule = f"type={typ}" + (f", class={cls}" if cls else "")
        if typ in _KINDS:
            return _controlled(cls, _KINDS[typ], label, rule)
        if typ == "D" and cls == "D":
            return _controlled(cls, None, label, rule)
        if typ in _TYPES:
            category, kind = _TYPES[typ]
            return Semantics(category, None, kind, rule)
    if cls is not None:
        rule = f"class={cls}"
        if cls in _CLASSES:
            return _controlled(cls, None, label, rule)
        if cls == "CTR":
            return _controlled(None, "CTR", label, rule)
        if cls == "P":
            for pattern, (category, kind) in _P_BY_NAME:
                if pattern.search(label):
                    return Semantics(category, None, kind, f"class=P, name {pattern.pattern}")
        if cls in _AC:
            category, kind = _AC[cls]
            return Semantics(category, None, kind, rule)
    raw = ", ".join(f"{k}={v}" for k, v in (("restriction", restriction), ("type", typ), ("class", cls)) if v)
    return Semantics("other", rule=raw or "no code")


def annotate(properties: Mapping[str, Any], name: str | None = None) -> dict[str, Any]:
    """``properties`` with ``category``, ``airspace_class`` and ``kind`` set by :func:`classify` (the raw
    values kept, and a file's own ``category``/``kind``/``airspace_class`` attribute moved to
    ``<key>_raw``); a ``category`` already among :data:`CATEGORIES` is kept as given, and properties
    without any code (``restriction``, ``type``, ``class``) are returned as they are (:func:`describe`
    reads such a zone as ``other``).

    Examples
    --------
    >>> annotate({"class": "D", "kind": "airport"}, "BERN CTR")
    {'class': 'D', 'kind': 'CTR', 'category': 'controlled', 'airspace_class': 'D', 'kind_raw': 'airport'}
    """
    out = dict(properties)
    if out.get("category") in CATEGORIES or all(_code(out.get(k)) is None for k in _CODE_KEYS):
        return out
    sem = classify(properties, name)
    for key, value in (
        ("category", sem.category),
        ("airspace_class", sem.airspace_class),
        ("kind", sem.kind),
    ):
        if key in out:  # a file's own attribute of that name: kept as `<key>_raw`
            out[f"{key}_raw"] = out[key]
        out[key] = value
    return out


def describe(zone: Zone, /) -> Semantics:
    """The :class:`Semantics` of a zone: its ``category`` properties when a reader set them, else
    :func:`classify` of its properties."""
    p = zone.properties
    if p.get("category") in CATEGORIES:
        return Semantics(p["category"], p.get("airspace_class"), p.get("kind"), "category")
    return classify(p, zone.name)


@dataclass(frozen=True)
class Profile:
    """An operation profile: which categories are obstacles.

    Attributes
    ----------
    name : str
    description : str
    categories : frozenset of str
        Categories that are obstacles.
    controlled_classes : frozenset of str
        For ``controlled`` zones when ``"controlled"`` is not in ``categories``: the classes (``"?"``
        for unknown) that are obstacles anyway; ``controlled_kinds`` likewise by kind.
    """

    name: str
    description: str
    categories: frozenset[str]
    controlled_classes: frozenset[str] = frozenset()
    controlled_kinds: frozenset[str] = frozenset()

    def is_obstacle(self, sem: Semantics, /) -> bool:
        """Whether a zone of these semantics is an obstacle under this profile (before authorisations)."""
        if sem.category in self.categories:
            return True
        if sem.category != "controlled":
            return False
        return (sem.airspace_class or "?") in self.controlled_classes or sem.kind in self.controlled_kinds


_NOT_CONTROLLED = frozenset(c for c in CATEGORIES if c not in ("controlled", "information"))
#: The operation profiles by name.
PROFILES: dict[str, Profile] = {
    "strict": Profile(
        "strict", "every zone but information (no-restriction) ones", frozenset(CATEGORIES) - {"information"}
    ),
    "drone-open": Profile(
        "drone-open",
        "EU 2019/947 open category: no prohibited, restricted, danger, authorisation or conditional "
        "zones, no controlled airspace of class A-D, no CTR/ATZ",
        _NOT_CONTROLLED,
        frozenset("ABCD?"),
        frozenset({"CTR", "ATZ"}),
    ),
    "pav-atc": Profile(
        "pav-atc",
        "a PAV with an ATC clearance: controlled airspace crossable; prohibited, restricted, danger, "
        "authorisation and conditional zones not",
        _NOT_CONTROLLED,
    ),
}


def get_profile(profile: str | Profile, /) -> Profile:
    """The :class:`Profile` named ``profile`` (or ``profile`` itself).

    Raises
    ------
    InvalidArgumentError
        For an unknown name, listing the valid ones.
    """
    if isinstance(profile, Profile):
        return profile
    if isinstance(profile, str) and profile in PROFILES:
        return PROFILES[profile]
    raise InvalidArgumentError(f"`profile` must be one of {sorted(PROFILES)}, but found {profile!r}.")


def _norm(text: Any) -> str:
    return " ".join(str(text).split()).casefold()


def _ids(zone: Zone) -> list[str]:
    p = zone.properties
    return [str(p[k]) for k in ("identifier", "ident", "id") if p.get(k) not in (None, "")]


def authorised_zones(
    zones: Any, authorised: Iterable[str], /, *, argument: str = "authorised"
) -> frozenset[int]:
    """The positions in ``zones`` of the zones that ``authorised`` makes passable.

    Parameters
    ----------
    zones : iterable of Zone
    authorised : iterable of str
        Zone names (compared without case, runs of blanks as one), identifiers or categories.
    argument : str, default "authorised"
        The argument's name in the messages (a command-line flag such as ``--authorised`` as it is).

    Raises
    ------
    InvalidArgumentError
        For a name that matches no zone, listing the closest names (:mod:`difflib`, and the names that
        contain it).

    Examples
    --------
    >>> z = [Zone([(0, 0), (1, 0), (1, 1)], name="BERN CTR 121.025", properties={"class": "D"})]
    >>> sorted(authorised_zones(z, ["bern  ctr 121.025"])), sorted(authorised_zones(z, ["controlled"]))
    ([0], [0])
    """
    zs = as_zones(zones)
    if isinstance(authorised, str):
        authorised = [authorised]
    arg = argument if argument.startswith("-") else f"`{argument}`"
    keys: dict[str, set[int]] = {}
    for i, z in enumerate(zs):
        for key in [*([z.name] if z.name else []), *_ids(z), describe(z).category]:
            keys.setdefault(_norm(key), set()).add(i)
    out: set[int] = set()
    for item in authorised:
        if not isinstance(item, str) or not item.strip():
            raise InvalidArgumentError(
                f"{arg} must hold zone names, identifiers or categories, but found {item!r}."
            )
        found = keys.get(_norm(item))
        if found is None:
            names = sorted({z.name for z in zs if z.name} | {i for z in zs for i in _ids(z)})
            q = _norm(item)
            close = [n for n in names if q in _norm(n)][:5]
            close += [n for n in difflib.get_close_matches(item, names, n=5, cutoff=0.6) if n not in close]
            hint = f" Close matches: {close[:6]}." if close else ""
            raise InvalidArgumentError(
                f"{arg} {item!r} matches no zone name, identifier or category.{hint} "
                f"Categories: {list(CATEGORIES)}."
            )
        out |= found
    return frozenset(out)


Window = datetime | tuple[datetime, datetime] | None


def obstacles(
    zones: Any,
    /,
    *,
    profile: str | Profile = "strict",
    authorised: Iterable[str] = (),
    window: Window = None,
) -> tuple[Zone, ...]:
    """The zones that are obstacles for a flight under ``profile``, with ``authorised`` zones passable,
    active at any moment of ``window``: a pure function of its arguments.

    Parameters
    ----------
    zones : iterable of Zone
    profile : str or Profile, default "strict"
        One of :data:`PROFILES`.
    authorised : iterable of str
        See :func:`authorised_zones`.
    window : aware datetime or (start, end), optional
        The flight's time: a zone is an obstacle if it is active at any moment of it
        (:func:`nfz.filters.active_during`); ``None`` keeps every zone whatever its times.

    Returns
    -------
    tuple of Zone
        In their original order.

    Raises
    ------
    InvalidArgumentError
        For an unknown profile or authorisation, or a window that ends before it starts.

    Time complexity: O(n) for n zones, plus the days the window spans for each scheduled zone.

    Examples
    --------
    >>> ctr = Zone([(0, 0), (1, 0), (1, 1)], name="BERN CTR", properties={"class": "D"})
    >>> danger = Zone([(2, 0), (3, 0), (3, 1)], name="D1", properties={"class": "Danger", "type": "D"})
    >>> [z.name for z in obstacles([ctr, danger], profile="pav-atc")]
    ['D1']
    >>> [z.name for z in obstacles([ctr, danger], profile="strict", authorised=["D1"])]
    ['BERN CTR']
    """
    prof = get_profile(profile)
    zs = as_zones(zones)
    passable = authorised_zones(zs, authorised)
    if window is None:
        start = end = None
    elif isinstance(window, datetime):
        start = end = _as_utc(window, "window")
    elif isinstance(window, tuple) and len(window) == 2:
        start, end = _as_utc(window[0], "window[0]"), _as_utc(window[1], "window[1]")
        if end < start:
            raise InvalidArgumentError(
                f"`window` must be (start, end) with end not before start, but found "
                f"({start.isoformat()}, {end.isoformat()})."
            )
    else:
        raise InvalidArgumentError(
            f"`window` must be an aware datetime or a (start, end) pair of them, but found {window!r}."
        )
    keep = []
    for i, z in enumerate(zs):
        if i in passable or not prof.is_obstacle(describe(z)):
            continue
        if start is not None and not active_during(z, start, end):
            continue
        keep.append(z)
    return tuple(keep)


def summarise(zones: Any, /) -> list[tuple[str, int, str]]:
    """Per category (in the order of :data:`CATEGORIES`, present ones only): the number of zones and
    a breakdown by class and kind, such as ``"class D CTR 32, class D TMA 41"``.

    Examples
    --------
    >>> z = [Zone([(0, 0), (1, 0), (1, 1)], name="BERN CTR", properties={"class": "D"})]
    >>> summarise(z)
    [('controlled', 1, 'class D CTR 1')]
    """
    counts: dict[str, dict[str, int]] = {}
    for z in as_zones(zones):
        sem = describe(z)
        detail = sem.detail or "-"
        row = counts.setdefault(sem.category, {})
        row[detail] = row.get(detail, 0) + 1
    return [
        (c, sum(counts[c].values()), ", ".join(f"{k} {n}" for k, n in sorted(counts[c].items())))
        for c in CATEGORIES
        if c in counts
    ]
