"""nfz.route.Route: the length against an exact oracle, read-only copied waypoints, and the degenerate shapes
that raise."""

from __future__ import annotations

import itertools
import math
import re
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import nfz
from nfz import Route

coordinates = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
points = st.tuples(coordinates, coordinates)
polylines = st.lists(points, min_size=2, max_size=12)


def exact_length(waypoints) -> Decimal:
    """The polyline's length to 40 digits: each squared segment length exact (Fraction), then its root."""
    total = Decimal(0)
    with localcontext() as ctx:
        ctx.prec = 40
        for (x0, y0), (x1, y1) in itertools.pairwise(waypoints):
            d2 = (Fraction(x1) - Fraction(x0)) ** 2 + (Fraction(y1) - Fraction(y0)) ** 2
            total += (Decimal(d2.numerator) / Decimal(d2.denominator)).sqrt()
    return total


def _close(found: float, exact: Decimal, segments: int) -> bool:
    """``found`` within a few roundings per segment of ``exact`` (float differences, hypot, the sum)."""
    tol = Decimal(8 * segments * 2.0**-52) * exact + Decimal("1e-300")
    return abs(Decimal(found) - exact) <= tol


@given(polylines)
def test_length_matches_the_exact_oracle(wps):
    route = Route(np.array(wps), planner="test")
    assert _close(route.length, exact_length(wps), len(wps) - 1)


@given(polylines)
def test_length_is_the_same_both_ways(wps):
    forward, backward = Route(np.array(wps), planner="a"), Route(np.array(wps[::-1]), planner="b")
    assert forward.length == pytest.approx(backward.length, rel=1e-12, abs=1e-300)


@given(polylines)
def test_length_is_at_least_the_straight_line(wps):
    route = Route(np.array(wps), planner="test")
    straight = math.dist(wps[0], wps[-1])
    assert route.length >= straight * (1 - 1e-12)


@given(polylines, polylines)
def test_joined_routes_add_their_lengths(a, b):
    first = Route(np.array(a), planner="test")
    second = Route(np.array([a[-1], *b]), planner="test")
    joined = Route(np.array(a + b), planner="test")
    assert joined.length == pytest.approx(first.length + second.length, rel=1e-12, abs=1e-9)


@given(polylines)
def test_start_goal_len_and_linestring_are_the_waypoints(wps):
    route = Route(np.array(wps), planner="test")
    assert tuple(route.start) == wps[0] and tuple(route.goal) == wps[-1] and len(route) == len(wps)
    assert np.array_equal(np.asarray(route.linestring.coords), route.waypoints)
    assert route.waypoints.dtype == np.float64 and route.waypoints.shape == (len(wps), 2)


def test_waypoints_are_a_read_only_copy():
    source = np.array([[0.0, 0.0], [3.0, 4.0]])
    timings, info = {"plan": 1.0}, {"fallback": False}
    route = Route(source, planner="demo", timings=timings, info=info)
    source[1] = (30.0, 40.0)
    timings["plan"], info["fallback"] = 2.0, True
    assert route.waypoints.tolist() == [[0.0, 0.0], [3.0, 4.0]] and route.length == 5.0
    assert route.timings == {"plan": 1.0} and route.info == {"fallback": False}
    with pytest.raises(ValueError, match="read-only"):
        route.waypoints[0, 0] = 1.0


def test_base_case_zero_length_route():
    route = Route([[2.0, 3.0], [2.0, 3.0]], planner="test")
    assert route.length == 0.0 and np.array_equal(route.start, route.goal)


@pytest.mark.parametrize(
    ("waypoints", "shape"),
    [
        ([[1.0, 2.0]], "(1, 2)"),  # one point is no route
        ([], "(0,)"),
        ([1.0, 2.0], "(2,)"),
        ([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], "(2, 3)"),
    ],
)
def test_degenerate_raises(waypoints, shape):
    with pytest.raises(ValueError, match=rf"`waypoints` must have shape .*{re.escape(shape)}"):
        Route(waypoints, planner="test")


def test_planned_route_is_a_route():
    route = nfz.plan((0, 0), (10, 0), [[(4, -1), (6, -1), (6, 1), (4, 1)]], planner="visibility")
    assert isinstance(route, Route) and route.planner == "visibility"
    assert _close(route.length, exact_length(route.waypoints.tolist()), len(route) - 1)
