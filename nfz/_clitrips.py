"""The command line's checks of ``--restrictions`` and the map's obstacles (private to :mod:`nfz.cli`):
raw restriction codes and the normalised categories of :mod:`nfz.semantics` are both accepted, and a
raw code that names something else in this file than the category of the same letter (OpenAir ``D``,
airspace class D, is ``controlled``, not ``danger``) is pointed out; :func:`passable_zones` tells the
``--plot`` map which zones the route was allowed to cross.

Errors are :class:`~nfz.InvalidArgumentError` naming the flag and the value (exit status 2).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .errors import InvalidArgumentError
from .semantics import CATEGORIES, authorised_zones, describe, obstacles
from .zones import Zone

__all__ = ["authorised_among", "passable_zones", "restriction_notes"]

#: The category a one-letter raw code is usually read as (ICAO P, R, D areas).
_LETTERS = {"P": "prohibited", "R": "restricted", "D": "danger"}


def restriction_notes(zones: Sequence[Zone], restrictions: Sequence[str], text: str, /) -> list[str]:
    """Check ``--restrictions`` (``restrictions``, as typed: ``text``) against the file's ``zones``.

    Returns
    -------
    list of str
        Notes for the user: types that match no zone, and raw codes whose zones fall in another category
        than the code suggests (such as ``D`` matching class D control zones).

    Raises
    ------
    InvalidArgumentError
        When no item matches any zone's raw restriction type or category, listing both.
    """
    raw: dict[str, set[str]] = {}
    categories: set[str] = set()
    for z in zones:
        category = describe(z).category
        categories.add(category)
        value = z.properties.get("restriction")
        if value is not None:
            raw.setdefault(str(value).upper(), set()).add(category)
    known = set(raw) | {c.upper() for c in categories}
    missing = [r for r in restrictions if r.upper() not in known]
    if zones and len(missing) == len(restrictions):
        raise InvalidArgumentError(
            f"--restrictions {text!r}: no zone in the file has these types; its types are "
            f"{sorted(set(raw) - {'NONE'})} and its categories {[c for c in CATEGORIES if c in categories]}"
        )
    notes = [f"no zone in the file has restriction type {missing}"] if missing else []
    for r in restrictions:
        code = r.upper()
        meant = _LETTERS.get(code)
        found = raw.get(code, set())
        if meant is not None and found - {meant}:
            notes.append(
                f"--restrictions {r!r} selects the zones whose raw code is {code}, here of categories "
                f"{sorted(found)}; to select {meant} zones by meaning, name the category {meant!r}"
            )
    return notes


def passable_zones(route: Any, zones: Sequence[Zone], /) -> set[int]:
    """The ``id`` of every zone in ``zones`` that was not an obstacle for ``route`` (a
    :class:`~nfz.GeoRoute` of :func:`nfz.trips.plan_trip`): passable under its profile, authorised, or
    inactive for its whole flight window; empty for a route planned without a profile."""
    info = route.info
    if "profile" not in info:
        return set()
    kept = obstacles(
        zones, profile=info["profile"], authorised=info["authorised"], window=info.get("obstacle_window")
    )
    ids = {id(z) for z in kept}
    return {id(z) for z in zones if id(z) not in ids}


def authorised_among(zones: Sequence[Zone], names: Sequence[str], /) -> list[str]:
    """The ``--authorised`` names that match a zone of ``zones``: the command line checks every name
    against the whole file first, then ``--altitude``, ``--time`` or ``--restrictions`` may leave a
    named zone out, and an authorisation for a zone that is not there is no error."""
    keep = []
    for name in names:
        try:
            authorised_zones(zones, [name])
        except InvalidArgumentError:
            continue
        keep.append(name)
    return keep
