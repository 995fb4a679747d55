"""nfz.semantics: the one zone vocabulary on every code of the bundled files, profiles, authorisations."""

from __future__ import annotations

import collections
from datetime import UTC, datetime, timedelta

import pytest

from nfz import Applicability, InvalidArgumentError, Zone
from nfz.io import read_zones
from nfz.semantics import (
    CATEGORIES,
    PROFILES,
    Semantics,
    authorised_zones,
    classify,
    describe,
    get_profile,
    obstacles,
)

TRI = [(0, 0), (1, 0), (1, 1)]

#: Every (raw class, raw type, raw restriction) in the bundled files and what it must read as:
#: (category, airspace_class, kind, how many zones in that file).
TABLE = {
    "ch_flyland2016.openair.txt": {
        ("C", None, "C", "AWY"): ("controlled", "C", "AWY", 2),
        ("C", None, "C", "TMA"): ("controlled", "C", "TMA", 33),
        ("CTR", None, "CTR", "CTR"): ("controlled", None, "CTR", 2),
        ("D", None, "D", "CTR"): ("controlled", "D", "CTR", 32),
        ("D", None, "D", "TMA"): ("controlled", "D", "TMA", 41),
        ("E", None, "E", "TMA"): ("controlled", "E", "TMA", 10),
        ("P", None, "P", None): ("prohibited", None, None, 3),
        ("P", None, "P", "FIZ"): ("requires-authorisation", None, "FIZ", 2),
        ("P", None, "P", "aerodrome"): ("requires-authorisation", None, "aerodrome", 47),
        ("P", None, "P", "heliport"): ("requires-authorisation", None, "heliport", 24),
        ("P", None, "P", "nature"): ("restricted", None, "nature", 86),
        ("Q", None, "Q", None): ("danger", None, None, 11),
        ("R", None, "R", None): ("restricted", None, None, 22),
    },
    "ch_flyland2016_openair.geojson": {
        ("C", "C", "C", "AWY"): ("controlled", "C", "AWY", 2),
        ("C", "TMA", "TMA", "TMA"): ("controlled", "C", "TMA", 33),
        ("CTR", "CTR", "CTR", "CTR"): ("controlled", None, "CTR", 2),
        ("D", "CTR", "CTR", "CTR"): ("controlled", "D", "CTR", 32),
        ("D", "TMA", "TMA", "TMA"): ("controlled", "D", "TMA", 41),
        ("E", "TMA", "TMA", "TMA"): ("controlled", "E", "TMA", 10),
        ("P", "FIZ", "FIZ", "FIZ"): ("requires-authorisation", None, "FIZ", 2),
        ("P", "P", "P", None): ("prohibited", None, None, 3),
        ("P", "airfield", "AIRFIELD", "aerodrome"): ("requires-authorisation", None, "aerodrome", 47),
        ("P", "heliport", "HELIPORT", "heliport"): ("requires-authorisation", None, "heliport", 24),
        ("P", "wildlife_reserve", "WILDLIFE_RESERVE", "nature"): ("restricted", None, "nature", 86),
        ("Q", "D", "D", None): ("danger", None, None, 9),
        ("Q", "Q", "Q", None): ("danger", None, None, 2),
        ("R", "R", "R", None): ("restricted", None, None, 22),
    },
    "ch_lake_geneva_flyland2016.geojson": {
        ("C", "TMA", "TMA", "TMA"): ("controlled", "C", "TMA", 8),
        ("D", "CTR", "CTR", "CTR"): ("controlled", "D", "CTR", 1),
        ("E", "TMA", "TMA", "TMA"): ("controlled", "E", "TMA", 2),
        ("P", "airfield", "AIRFIELD", "aerodrome"): ("requires-authorisation", None, "aerodrome", 5),
        ("P", "heliport", "HELIPORT", "heliport"): ("requires-authorisation", None, "heliport", 2),
        ("Q", "D", "D", None): ("danger", None, None, 3),
        ("R", "R", "R", None): ("restricted", None, None, 1),
    },
    "ch_interuss_geo_awareness_synthetic.ed269.json": {
        (None, "COMMON", "NO_RESTRICTION", "nature"): ("information", None, "nature", 1),
        (None, "COMMON", "PROHIBITED", "air_traffic"): ("prohibited", None, "air_traffic", 3),
        (None, "COMMON", "PROHIBITED", "air_traffic,other"): ("prohibited", None, "air_traffic,other", 3),
        (None, "COMMON", "PROHIBITED", "other"): ("prohibited", None, "other", 1),
        (None, "COMMON", "REQ_AUTHORISATION", "nature"): ("requires-authorisation", None, "nature", 2),
    },
    "uk_london_nats_eaip_20221229.geojson": {
        ("Danger", "D", "D", None): ("danger", None, None, 1),
        ("Restricted", "FRZ", "FRZ", "FRZ"): ("requires-authorisation", None, "FRZ", 10),
        ("Restricted", "FRZ_RPZ", "FRZ_RPZ", "RPZ"): ("requires-authorisation", None, "RPZ", 24),
        ("Restricted", "R", "R", None): ("restricted", None, None, 4),
    },
    "uk_nats_eaip_20221229.geojson": {
        ("Danger", "D", "D", None): ("danger", None, None, 191),
        ("Prohibited", "P", "P", None): ("prohibited", None, None, 2),
        ("Restricted", "FRZ", "FRZ", "FRZ"): ("requires-authorisation", None, "FRZ", 169),
        ("Restricted", "FRZ_RPZ", "FRZ_RPZ", "RPZ"): ("requires-authorisation", None, "RPZ", 527),
        ("Restricted", "R", "R", None): ("restricted", None, None, 35),
    },
}


@pytest.mark.parametrize("name", sorted(TABLE))
def test_category_table_covers_every_code_of_the_bundled_files(shared_data, name):
    """Each raw code reads as the table says, with the raw values kept; the zones that fall to ``other``
    are listed (none in the bundled files)."""
    zf = read_zones(shared_data / name, invalid="repair")
    found: dict[tuple, collections.Counter] = collections.defaultdict(collections.Counter)
    other = []
    for z in zf:
        p = z.properties
        assert p["category"] in CATEGORIES and describe(z).category == p["category"]
        found[(p.get("class"), p.get("type"), p.get("restriction"), p["kind"])][
            (p["category"], p["airspace_class"], p["kind"])
        ] += 1
        if p["category"] == "other":
            other.append((z.name, p.get("class"), p.get("type"), p.get("restriction")))
    assert other == []
    got = {k: (*c.most_common(1)[0][0], sum(c.values())) for k, c in found.items()}
    assert all(len(c) == 1 for c in found.values())
    assert got == TABLE[name]


def test_openair_class_d_and_uk_danger_d_differ(shared_data):
    """The issue's case: OpenAir ``AC D`` is a class D CTR (Dubendorf), the UK file's ``D`` a danger area."""
    ch = read_zones(shared_data / "ch_flyland2016.openair.txt", invalid="repair")
    uk = read_zones(shared_data / "uk_nats_eaip_20221229.geojson")
    dueb = next(z for z in ch if z.name == "DUEBENDOR CTR 118.975")
    danger = next(z for z in uk if z.properties.get("type") == "D")
    assert dueb.properties["restriction"] == danger.properties["restriction"] == "D"  # raw values kept
    assert describe(dueb) == Semantics("controlled", "D", "CTR", "category")
    assert describe(danger).category == "danger"


@pytest.mark.parametrize(
    ("props", "name", "expected"),
    [
        ({"class": "D"}, "BERN CTR 121.025", ("controlled", "D", "CTR")),
        ({"class": "C"}, "A9.1 AIRWAY", ("controlled", "C", "AWY")),
        ({"class": "G"}, "SOMEWHERE ATZ", ("controlled", "G", "ATZ")),
        ({"class": "CTR"}, "FRIEDRICH CTR", ("controlled", None, "CTR")),
        ({"class": "P"}, "THUN FF 123.25", ("requires-authorisation", None, "aerodrome")),
        ({"class": "P"}, "ZERMATT HP 130.0", ("requires-authorisation", None, "heliport")),
        ({"class": "P"}, "SCHUTZ Pilatus", ("restricted", None, "nature")),
        ({"class": "P"}, "Flugverbotszone Engel", ("prohibited", None, None)),
        ({"class": "GP"}, "x", ("prohibited", None, None)),
        ({"class": "Q"}, "LS-D12 SIHLTAL", ("danger", None, None)),
        ({"class": "RMZ"}, "x", ("conditional", None, "RMZ")),
        ({"class": "W"}, "x", ("information", None, "wave window")),
        ({"type": "D", "class": "Danger"}, "x", ("danger", None, None)),
        ({"type": "D", "class": "D"}, "ZURICH CTR", ("controlled", "D", "CTR")),
        ({"type": "D"}, "x", ("danger", None, None)),  # NATS vocabulary when nothing else is said
        ({"type": "TMA", "class": "E"}, "x", ("controlled", "E", "TMA")),
        ({"type": "FRZ_RPZ"}, "x", ("requires-authorisation", None, "RPZ")),
        ({"restriction": "CONDITIONAL", "type": "COMMON"}, "x", ("conditional", None, None)),
        ({"restriction": "PROHIBITED", "reason": ["SENSITIVE"]}, "x", ("prohibited", None, "sensitive")),
        ({"restriction": "R"}, "x", ("restricted", None, None)),
        ({"class": "UKN"}, "x", ("other", None, None)),
        ({}, None, ("other", None, None)),
    ],
)
def test_classify_rules(props, name, expected):
    sem = classify(props, name)
    assert (sem.category, sem.airspace_class, sem.kind) == expected


def test_profiles_decide_obstacles():
    ctr = Zone(TRI, name="BERN CTR", properties={"class": "D"})
    tma_e = Zone(TRI, name="X TMA", properties={"class": "E"})
    ctr_e = Zone(TRI, name="Y CTR", properties={"class": "E"})
    danger = Zone(TRI, name="D1", properties={"type": "D", "class": "Danger"})
    info = Zone(TRI, name="N", properties={"restriction": "NO_RESTRICTION"})
    bare = Zone(TRI, name="bare")
    zs = [ctr, tma_e, ctr_e, danger, info, bare]
    names = {p: [z.name for z in obstacles(zs, profile=p)] for p in PROFILES}
    assert names["strict"] == ["BERN CTR", "X TMA", "Y CTR", "D1", "bare"]
    assert names["drone-open"] == ["BERN CTR", "Y CTR", "D1", "bare"]  # class E TMA: no clearance needed
    assert names["pav-atc"] == ["D1", "bare"]
    assert obstacles(zs, profile=get_profile("pav-atc")) == obstacles(zs, profile="pav-atc")


def test_unknown_profile_lists_the_valid_ones():
    with pytest.raises(InvalidArgumentError, match=r"`profile` must be one of \['drone-open', 'pav-atc', "):
        obstacles([], profile="drone")


def test_authorised_by_name_id_and_category():
    zs = [
        Zone(TRI, name="BERN CTR 121.025", properties={"class": "D"}),
        Zone(TRI, name="Sion Nend CTR 118.275", properties={"class": "D"}),
        Zone(TRI, name="Sion Nend CTR 118.275", properties={"class": "D"}),
        Zone(TRI, name="EGLL FRZ", properties={"type": "FRZ", "ident": "EGLL"}),
    ]
    assert authorised_zones(zs, ["bern   ctr 121.025"]) == {0}
    assert authorised_zones(zs, ["SION NEND CTR 118.275"]) == {1, 2}  # every zone of that name
    assert authorised_zones(zs, ["EGLL"]) == {3}
    assert authorised_zones(zs, ["controlled"]) == {0, 1, 2}
    assert [z.name for z in obstacles(zs, authorised=["controlled"])] == ["EGLL FRZ"]


def test_unknown_authorisation_lists_close_matches():
    zs = [Zone(TRI, name="BERN CTR 121.025", properties={"class": "D"}), Zone(TRI, name="BERN 1 TMA")]
    with pytest.raises(
        InvalidArgumentError, match=r"`authorised` 'BERN CTR' matches no zone.*'BERN CTR 121.025'"
    ):
        authorised_zones(zs, ["BERN CTR"])
    with pytest.raises(InvalidArgumentError, match=r"Close matches: \['BERN CTR 121.025'"):
        authorised_zones(zs, ["BERN CRT 121.025"])  # a typo: difflib finds it
    with pytest.raises(InvalidArgumentError, match=r"`authorised` must hold zone names"):
        authorised_zones(zs, [""])


def test_obstacles_window_keeps_zones_active_at_some_moment_of_it():
    t = datetime(2026, 12, 14, 12, tzinfo=UTC)
    period = Applicability(start=t + timedelta(minutes=10), end=t + timedelta(minutes=20))
    timed = Zone(TRI, name="timed", properties={"restriction": "PROHIBITED", "applicability": (period,)})
    always = Zone(TRI, name="always", properties={"restriction": "PROHIBITED"})
    names = lambda window: [z.name for z in obstacles([timed, always], window=window)]  # noqa: E731
    assert names(None) == ["timed", "always"]  # no window: times ignored
    assert names(t) == names((t, t + timedelta(minutes=9))) == ["always"]
    assert names((t, t + timedelta(minutes=10))) == names(t + timedelta(minutes=15)) == ["timed", "always"]
    with pytest.raises(InvalidArgumentError, match=r"`window` must be \(start, end\) with end not before"):
        obstacles([always], window=(t, t - timedelta(seconds=1)))
    with pytest.raises(InvalidArgumentError, match=r"`window` must be an aware datetime or a \(start, end\)"):
        obstacles([always], window=(t,))
    with pytest.raises(InvalidArgumentError, match=r"`window\[1\]` must be timezone-aware"):
        obstacles([always], window=(t, datetime(2026, 12, 14)))
