"""nfz.filters: altitude bands against an oracle trying every ground elevation, schedules, restrictions."""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime, time, timedelta, timezone

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nfz import (
    Applicability,
    DailyWindow,
    InvalidArgumentError,
    InvalidZoneError,
    Zone,
    active_at,
    applies_at_altitude,
    filter_zones,
)
from nfz.filters import active_during

TRI = [(0, 0), (1, 0), (1, 1)]
REF = st.sampled_from(["AGL", "AMSL"])
HEIGHT = st.integers(-100, 3000).map(float)


def zone(lower=None, lower_ref="AGL", upper=None, upper_ref="AGL", **props):
    if lower is not None:
        props |= {"lower_m": lower, "lower_ref": lower_ref}
    if upper is not None:
        props |= {"upper_m": upper, "upper_ref": upper_ref}
    return Zone(TRI, name="z", properties=props)


def _in_ref(value, value_ref, ref, g):
    if value_ref == ref:
        return value
    return value - g if value_ref == "AMSL" else value + g


def oracle_applies(z, band, ref, grounds):
    """Closed-interval overlap, tried at each ground elevation in a fine sample of the range."""
    for g in grounds:
        lo = _in_ref(z.properties["lower_m"], z.properties["lower_ref"], ref, g)
        hi = _in_ref(z.properties["upper_m"], z.properties["upper_ref"], ref, g)
        if band[0] <= hi and lo <= band[1]:
            return True
    return False


@given(HEIGHT, REF, HEIGHT, REF, HEIGHT, HEIGHT, REF, st.integers(0, 2000), st.integers(0, 1500))
def test_altitude_matches_the_ground_oracle(lo, lo_ref, span, hi_ref, f0, fspan, ref, g0, gspan):
    """The interval arithmetic keeps a zone exactly when some ground elevation in the range makes the
    closed bands overlap (the oracle tries every metre of the range; all limits are whole metres)."""
    z = zone(lo, lo_ref, lo + abs(span), hi_ref)
    band = (f0, f0 + abs(fspan))
    grounds = np.arange(g0, g0 + gspan + 1, 1.0)
    assert applies_at_altitude(z, band, ref=ref, ground=(g0, g0 + gspan)) == oracle_applies(
        z, band, ref, grounds
    )


def test_unknown_ground_keeps_zones_on_the_other_reference():
    tma = zone(1700.0, "AMSL", 3950.0, "AMSL")
    assert applies_at_altitude(tma, 120)  # ground unknown: it may apply
    assert not applies_at_altitude(tma, 120, ground=(300, 1500))
    assert applies_at_altitude(tma, 120, ground=(300, 1600))  # 1600 + 120 reaches the floor
    assert not applies_at_altitude(tma, (0, 1000), ref="AMSL")  # same reference: no ground needed
    low = zone(0.0, "AGL", 120.0, "AGL")
    assert applies_at_altitude(low, 120) and not applies_at_altitude(low, 121)
    assert applies_at_altitude(low, 500, ref="AMSL")  # could be 0-120 m above unknown ground
    assert not applies_at_altitude(low, 500, ref="AMSL", ground=372)
    assert applies_at_altitude(zone(), 1e6)  # no limits: every altitude
    assert applies_at_altitude(zone(upper=math.inf, upper_ref="AMSL", lower=100.0), 1e6)


def test_nan_limits_are_unknown_not_never():
    """A NaN limit (a GeoJSON ``lower_m: NaN``) made every comparison false: the zone applied nowhere."""
    assert applies_at_altitude(zone(math.nan, "AGL", 500.0, "AGL"), 100)
    assert applies_at_altitude(zone(0.0, "AGL", math.nan, "AGL"), 100)
    assert not applies_at_altitude(zone(math.nan, "AGL", 50.0, "AGL"), 100)  # the known ceiling still counts
    assert [z.name for z in filter_zones([zone(math.nan, "AGL", 500.0, "AGL")], altitude=100)] == ["z"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"band": (10, 5)}, "band"),
        ({"band": "high"}, "band"),
        ({"band": 10, "ref": "MSL"}, r"`ref` must be one of \['AGL', 'AMSL'\]"),
        ({"band": 10, "ground": (1, float("nan"))}, "ground"),
    ],
)
def test_altitude_bad_arguments(kwargs, match):
    band = kwargs.pop("band")
    with pytest.raises(ValueError, match=match):
        applies_at_altitude(zone(0.0), band, **kwargs)


def test_daily_window_overnight():
    friday_night = DailyWindow(frozenset({4}), time(22), time(2))
    assert friday_night.contains(datetime(2026, 12, 11, 23, tzinfo=UTC))  # Friday 23:00
    assert friday_night.contains(datetime(2026, 12, 12, 1, 59, tzinfo=UTC))  # Saturday 01:59
    assert not friday_night.contains(datetime(2026, 12, 12, 23, tzinfo=UTC))  # Saturday 23:00
    assert not friday_night.contains(datetime(2026, 12, 11, 1, tzinfo=UTC))  # Friday 01:00 (Thursday's night)
    cet = timezone(timedelta(hours=1))
    assert friday_night.contains(datetime(2026, 12, 12, 0, 30, tzinfo=cet))  # = Friday 23:30 UTC
    with pytest.raises(ValueError, match="weekdays"):
        DailyWindow(frozenset({7}), time(1), time(2))


def test_applicability_and_errors():
    start, end = datetime(2026, 1, 1, tzinfo=UTC), datetime(2026, 2, 1, tzinfo=UTC)
    period = Applicability(start=start, end=end)
    assert period.contains(start) and not period.contains(end) and not period.permanent
    assert Applicability().permanent
    with pytest.raises(ValueError, match="must be after"):
        Applicability(start=end, end=start)
    with pytest.raises(ValueError, match="timezone-aware"):
        period.contains(datetime(2026, 1, 5))
    with pytest.raises(TypeError, match="datetime"):
        period.contains("2026-01-05")


def test_filter_zones_combines_filters():
    weekend = (Applicability(schedule=(DailyWindow(frozenset({5, 6}), time(0), time(23, 59, 59)),)),)
    zones = [
        Zone(TRI, name="low", properties={"upper_m": 100.0, "upper_ref": "AGL", "restriction": "PROHIBITED"}),
        Zone(TRI, name="weekend", properties={"applicability": weekend, "restriction": "PROHIBITED"}),
        Zone(TRI, name="free", properties={"restriction": "NO_RESTRICTION"}),
        Zone(TRI, name="auth", properties={"restriction": "REQ_AUTHORISATION"}),
        Zone(TRI, name="plain"),
    ]
    saturday, monday = datetime(2026, 12, 12, 12, tzinfo=UTC), datetime(2026, 12, 14, 12, tzinfo=UTC)
    names = lambda zs: [z.name for z in zs]  # noqa: E731
    assert names(filter_zones(zones)) == ["low", "weekend", "auth", "plain"]
    assert names(filter_zones(zones, altitude=120, when=monday)) == ["auth", "plain"]
    assert names(filter_zones(zones, altitude=50, when=saturday)) == ["low", "weekend", "auth", "plain"]
    assert names(filter_zones(zones, restrictions=["prohibited", "no_restriction"])) == [
        "low",
        "weekend",
        "free",
    ]
    assert names(filter_zones(zones, exclude_restrictions=())) == ["low", "weekend", "free", "auth", "plain"]
    with pytest.raises(ValueError, match="timezone-aware"):
        filter_zones(zones, when=datetime(2026, 12, 12))
    assert active_at(zones[4], monday)


def test_sun_events_follow_the_sun_at_the_zone():
    """ED-269 ``SR``..``SS``: at Lausanne on 2026-06-20 (a Saturday) the sun rises near 03:40 UTC and sets
    near 19:30 UTC (published almanac times, to about 10 minutes): active at noon, not at 03:00 or 20:00."""
    day = DailyWindow(frozenset({5}), time(0), time(0), start_event="SR", end_event="SS")
    zone = Zone(
        [(6.60, 46.50), (6.62, 46.50), (6.62, 46.52)],
        properties={"applicability": (Applicability(schedule=(day,)),)},
    )
    lo, hi = day.interval(datetime(2026, 6, 20).date(), at=(6.61, 46.51))
    assert datetime(2026, 6, 20, 3, 30, tzinfo=UTC) < lo < datetime(2026, 6, 20, 3, 50, tzinfo=UTC)
    assert datetime(2026, 6, 20, 19, 20, tzinfo=UTC) < hi < datetime(2026, 6, 20, 19, 40, tzinfo=UTC)
    at = {h: active_at(zone, datetime(2026, 6, 20, h, tzinfo=UTC)) for h in (3, 12, 20)}
    assert at == {3: False, 12: True, 20: False}
    with pytest.raises(InvalidArgumentError, match="needs a location"):
        day.contains(datetime(2026, 6, 20, 12, tzinfo=UTC))
    with pytest.raises(InvalidArgumentError, match=r"`start_event` must be one of \['BMCT'"):
        DailyWindow(frozenset({5}), time(0), time(0), start_event="NOON")


def test_active_during_is_active_at_some_moment():
    """The base case (a zero-length window is ``active_at``) and the step: a window that opens and
    closes within the flight counts; a period that ended before the flight does not."""
    mid = DailyWindow(frozenset({5}), time(17), time(17, 10))
    zone = Zone([(0, 0), (1, 0), (1, 1)], properties={"applicability": (Applicability(schedule=(mid,)),)})
    t = datetime(2026, 12, 12, 16, 50, tzinfo=UTC)  # a Saturday
    for k in range(0, 40, 5):
        when = t + timedelta(minutes=k)
        assert active_during(zone, when, when) == active_at(zone, when)
    assert active_during(zone, t, t + timedelta(minutes=30)) and not active_during(zone, t, t)
    assert not active_during(zone, t + timedelta(minutes=21), t + timedelta(hours=2))
    ended = Zone([(0, 0), (1, 0), (1, 1)], properties={"applicability": (Applicability(end=t),)})
    assert not active_during(ended, t, t + timedelta(hours=1))
    assert active_during(ended, t - timedelta(seconds=1), t + timedelta(hours=1))
    with pytest.raises(InvalidArgumentError, match="must not be before"):
        active_during(zone, t, t - timedelta(minutes=1))


QUARTERS = st.integers(0, 95).map(lambda q: time(q // 4, 15 * (q % 4)))


@given(
    days=st.frozensets(st.integers(0, 6), min_size=1),
    lo=QUARTERS,
    hi=QUARTERS,
    period=st.tuples(st.integers(-200, 200), st.integers(1, 400)),
    flight=st.tuples(st.integers(-100, 300), st.integers(0, 200)),
)
def test_active_during_matches_sampling_every_boundary_step(days, lo, hi, period, flight):
    """Oracle: with every bound on a quarter hour, a flight meets the zone's active time iff the zone is
    active at one of the flight's quarter hours (a non-empty meet of closed and half-open intervals with
    such bounds starts on one), checked with ``active_at`` alone."""
    t = datetime(2026, 12, 14, tzinfo=UTC)
    q = timedelta(minutes=15)
    applic = Applicability(
        start=t + period[0] * q, end=t + (period[0] + period[1]) * q, schedule=(DailyWindow(days, lo, hi),)
    )
    z = zone(applicability=(applic,))
    t0, t1 = t + flight[0] * q, t + (flight[0] + flight[1]) * q
    oracle = any(active_at(z, t0 + k * q) for k in range(flight[1] + 1))
    assert active_during(z, t0, t1) == oracle


def test_restrictions_accept_categories_as_well_as_raw_codes():
    """OpenAir ``D`` (class D, a CTR) and the UK file's ``D`` (danger) share a raw code: the category
    tells them apart, so ``restrictions=["danger"]`` no longer keeps the control zone."""
    ctr = Zone(TRI, name="BERN CTR", properties={"class": "D", "restriction": "D"})
    danger = Zone(TRI, name="D133A", properties={"class": "Danger", "type": "D", "restriction": "D"})
    info = Zone(TRI, name="open", properties={"restriction": "NO_RESTRICTION"})
    names = lambda zs: [z.name for z in zs]  # noqa: E731
    assert names(filter_zones([ctr, danger, info], restrictions=["D"])) == ["BERN CTR", "D133A"]
    assert names(filter_zones([ctr, danger, info], restrictions=["danger"])) == ["D133A"]
    assert names(filter_zones([ctr, danger, info], restrictions=["Controlled", "information"])) == [
        "BERN CTR",
        "open",
    ]
    assert names(filter_zones([ctr, danger, info], exclude_restrictions=["controlled"])) == ["D133A", "open"]


def test_applicability_in_ed269_json_form_is_read_like_the_periods():
    """A GeoDataFrame (or a GDAL file) brings `applicability` back in ED-269's JSON form: a list of
    dicts or its text.  active_during crashed on it deep inside (AttributeError: 'dict' object has no
    attribute 'schedule'); it now reads it, and refuses anything else naming the zone."""
    weekend = [
        {"permanent": "NO", "schedule": [{"day": ["SAT"], "startTime": "17:00:00Z", "endTime": "18:00:00Z"}]}
    ]
    parsed = Zone(TRI, name="p", properties={"applicability": (Applicability(
        schedule=(DailyWindow(frozenset({5}), time(17), time(18)),)),)})  # fmt: skip
    as_list = Zone(TRI, name="l", properties={"applicability": weekend})
    as_text = Zone(TRI, name="t", properties={"applicability": json.dumps(weekend)})
    saturday = datetime(2026, 12, 12, 16, 30, tzinfo=UTC)
    for hours in (0.25, 1.0, 30.0):
        end = saturday + timedelta(hours=hours)
        assert (
            active_during(as_list, saturday, end)
            == active_during(as_text, saturday, end)
            == active_during(parsed, saturday, end)
            == (hours > 0.5)
        )
    assert active_at(as_text, saturday + timedelta(hours=1)) and not active_at(as_list, saturday)
    assert active_at(Zone(TRI, properties={"applicability": "[]"}), saturday)
    for bad in ("always", 7, [{"permanent": "MAYBE"}]):
        with pytest.raises(
            InvalidZoneError, match=r"zone 'bad': `applicability` must be Applicability periods"
        ):
            active_at(Zone(TRI, name="bad", properties={"applicability": bad}), saturday)
