"""validate_route: typed errors for broken input, and exact margin checks against a Fraction oracle."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nfz import InvalidArgumentError, NFZError, Route, validate_route

from .oracle import polyline_boundary_dist2 as oracle_d2

SQUARE = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]


# ---------------------------------------------------------------------------------------------------
# Broken input is refused, naming the argument and the value


@pytest.mark.parametrize(
    ("route", "margin", "match"),
    [
        (
            [(np.nan, 1.0), (3.0, 1.0)],
            0.0,
            r"`route` must have finite coordinates, but waypoint 0 is \(nan, 1.0\)",
        ),
        ([(-1.0, 1.0), (np.inf, 1.0)], 0.0, r"`route`.*waypoint 1 is \(-?inf, 1.0\)"),
        (np.empty((0, 2)), 0.0, r"`route` must have at least 2 waypoints.*found 0"),
        ([(5.0, 5.0)], 0.0, r"`route` must have at least 2 waypoints.*found 1"),
        ([(5.0, 5.0, 1.0), (6.0, 6.0, 1.0)], 0.0, r"`route` must have shape \(m, 2\)"),
        ("a route", 0.0, "`route`"),
        ([(-1.0, 1.0), (-1.0, 3.0)], float("nan"), "`margin`.*nan"),
        ([(-1.0, 1.0), (-1.0, 3.0)], -1.0, r"`margin` must be non-negative.*-1.0"),
        ([(-1.0, 1.0), (-1.0, 3.0)], "1", r"`margin` must be a non-negative real number, but found '1'"),
        ([(-1.0, 1.0), (-1.0, 3.0)], True, "`margin`"),
    ],
)
def test_degenerate_raises(route, margin, match):
    with pytest.raises(InvalidArgumentError, match=match) as info:
        validate_route(route, [SQUARE], margin=margin)
    assert isinstance(info.value, NFZError) and isinstance(info.value, ValueError)


def test_route_object_with_nan_is_refused_at_construction():
    with pytest.raises(InvalidArgumentError, match="waypoints"):
        Route(np.array([[0.0, np.nan], [1.0, 1.0]]), planner="demo")


def test_route_inside_a_zone_breaks_the_margin():
    kinds = [v.kind for v in validate_route([(0.9, 0.9), (1.1, 1.1)], [SQUARE], margin=0.5)]
    assert kinds == ["interior", "margin"]


def test_zero_length_route_is_a_point():
    assert validate_route([(5.0, 5.0), (5.0, 5.0)], [SQUARE], margin=1.0) == []
    assert [v.kind for v in validate_route([(1.0, 1.0), (1.0, 1.0)], [SQUARE])] == ["interior"]
    assert [v.kind for v in validate_route([(2.5, 1.0), (2.5, 1.0)], [SQUARE], margin=1.0)] == ["margin"]


def test_margin_violation_names_its_segment():
    (v,) = validate_route([(-3.0, -3.0), (-3.0, 5.0), (-0.5, 5.0), (-0.5, 1.0)], [SQUARE], margin=1.0)
    assert (v.kind, v.segment) == ("margin", 2)
    assert "0.5" in v.detail


def test_route_along_an_edge_violates_any_positive_margin():
    assert [v.kind for v in validate_route([(-1.0, 0.0), (3.0, 0.0)], [SQUARE], margin=1e-300)] == ["margin"]


def test_huge_coordinates_do_not_overflow_the_margin_check():
    big = 1e300
    zone = [(-big, -big), (big, -big), (big, big), (-big, big)]
    assert validate_route([(-1.7e308, -1.5e308), (1.7e308, -1.5e308)], [zone], margin=1e307) == []
    assert [
        v.kind for v in validate_route([(-1.7e308, -1.5e300), (1.7e308, -1.5e300)], [zone], margin=1e300)
    ] == ["margin"]


# ---------------------------------------------------------------------------------------------------
# Properties: the margin check is exact


ulps = st.integers(-6, 6)
margins = st.sampled_from([0.5, 1.0, 1e-3, 3.0, 0.1])


@given(margins, ulps, st.floats(-1.0, 3.0))
def test_margin_along_a_side_is_exact(margin, k, y):
    x = -margin * (1 + k * 2.0**-52)
    route = [(x, y), (x, y + 0.25)]
    flagged = bool(validate_route(route, [SQUARE], margin=margin))
    assert flagged == (oracle_d2(route, SQUARE) < Fraction(margin) ** 2)


@given(margins, ulps, st.floats(0.01, 1.56), st.floats(0.01, 1.56))
def test_margin_at_a_corner_is_exact(margin, k, theta, phi):
    r = margin * (1 + k * 2.0**-52)
    p = (-r * np.cos(theta / 1.57 * np.pi / 2), -r * np.sin(theta / 1.57 * np.pi / 2))
    q = (p[0] - np.cos(phi), p[1] - np.sin(phi) * 0.3)
    route = [(float(p[0]), float(p[1])), (float(q[0]), float(q[1]))]
    flagged = bool(validate_route(route, [SQUARE], margin=margin))
    assert flagged == (oracle_d2(route, SQUARE) < Fraction(margin) ** 2)


coord = st.floats(-4.0, 6.0, allow_nan=False)


@given(st.lists(st.tuples(coord, coord), min_size=2, max_size=4), st.sampled_from([0.25, 1.0, 2.0]))
def test_margin_matches_the_oracle_on_random_routes(route, margin):
    """Also routes wholly inside the zone: they come within 0 of it."""
    out = validate_route(route, [SQUARE], margin=margin)
    d2 = oracle_d2(route, SQUARE)
    assert any(v.kind == "margin" for v in out) == (d2 < Fraction(margin) ** 2 or _inside(route))


def _inside(route) -> bool:
    """Some waypoint strictly inside the square: the route meets the zone, so its distance is 0."""
    return any(0 < x < 2 and 0 < y < 2 for x, y in route)


@pytest.mark.parametrize("scale", [2.0**-450, 1e-150, 1.0, 1e150, 1e300])
@pytest.mark.parametrize("k", [-1, 0, 1])
def test_margin_is_exact_at_every_scale(scale, k):
    """A segment at distance margin (1 + k eps) from the square, the scene scaled; below 2**-400 and
    above 2**400 every edge is decided exactly."""
    square = [(0.0, 0.0), (2 * scale, 0.0), (2 * scale, 2 * scale), (0.0, 2 * scale)]
    margin = 0.5 * scale
    x = -margin * (1 + k * 2.0**-52)
    route = [(x, 0.5 * scale), (x - 3e-3 * scale, 1.5 * scale)]
    flagged = bool(validate_route(route, [square], margin=margin))
    assert flagged == (oracle_d2(route, square) < Fraction(margin) ** 2)


def test_margin_violation_detail_at_extreme_distances():
    big = 1e300
    zone = [(-big, -big), (big, -big), (big, big), (-big, big)]
    (v,) = validate_route([(-1.9 * big, 0.0), (-1.9 * big, big)], [zone], margin=big)
    assert v.kind == "margin" and "9e+299" in v.detail
