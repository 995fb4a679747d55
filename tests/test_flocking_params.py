"""Defaults and validation of :class:`flocking.Params`."""

from __future__ import annotations

import decimal
import math
import re
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flocking import Direction, InvalidParameterError, Params


def test_defaults_are_olfati_sabers() -> None:
    p = Params()
    assert (p.eps, p.h, p.a, p.b, p.d) == (0.1, 0.2, 5.0, 5.0, 7.0)
    assert p.r == pytest.approx(1.2 * 7.0)
    assert p.c == 0.0
    assert p.direction is Direction.HEADING and p.normalise and p.c2 == 0.0
    assert p.d_alpha == pytest.approx((math.sqrt(1 + 0.1 * 49) - 1) / 0.1)


def test_r_defaults_to_1_2_d() -> None:
    assert Params(d=10.0).r == pytest.approx(12.0)


def test_numpy_scalars_are_accepted() -> None:
    p = Params(d=np.float32(5.0), dt=np.float64(0.05), c1=np.int64(1))
    assert (p.d, p.dt, p.c1) == (5.0, 0.05, 1.0) and type(p.d) is float


def test_direction_accepts_strings() -> None:
    assert Params(direction="bearing").direction is Direction.BEARING


def test_c_is_offset_that_zeroes_phi() -> None:
    assert Params(a=1.0, b=4.0).c == pytest.approx(3.0 / 4.0)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"a": 6.0}, "`a` must not exceed `b`"),
        ({"a": 0.0}, "`a` must be positive, but found 0.0"),
        ({"r": 7.0}, "`r` must be greater than `d`, but found r=7.0, d=7.0"),
        ({"d": 10.0, "r": 8.0}, "`r` must be greater than `d`"),
        ({"dt": 0.0}, "`dt` must be positive, but found 0.0"),
        ({"dt": -0.1}, "`dt` must be positive, but found -0.1"),
        ({"eps": math.nan}, "`eps` must be finite, but found nan"),
        ({"h": 1.0}, "`h` must satisfy 0 <= h < 1, but found 1.0"),
        ({"c1": -1.0}, "`c1` must be non-negative, but found -1.0"),
        ({"tau": -0.5}, "`tau` must be non-negative"),
        ({"max_speed": 0.0}, "`max_speed` must be positive"),
        ({"position_noise": math.inf}, "`position_noise` must be finite"),
        ({"d": "7"}, "`d` must be a real number, but found '7'"),
        ({"dt": True}, "`dt` must be a real number, but found True"),
        ({"normalise": 1}, "`normalise` must be a bool, but found 1"),
        (
            {"direction": "sideways"},
            "`direction` must be one of 'heading', 'bearing', 'none', but found 'sideways'",
        ),
    ],
)
def test_invalid_parameter_raises_naming_it(kwargs: dict[str, object], fragment: str) -> None:
    with pytest.raises(InvalidParameterError, match="^" + fragment.replace("(", r"\(").replace(")", r"\)")):
        Params(**kwargs)  # type: ignore[arg-type]


def test_invalid_parameter_error_is_a_value_error() -> None:
    with pytest.raises(ValueError, match="dt"):
        Params(dt=-1.0)


def test_params_are_frozen() -> None:
    with pytest.raises(AttributeError):
        Params().d = 3.0  # type: ignore[misc]


# --- numeric edges (issue 11, item 8) ---------------------------------------------------------------------


def decimal_sigma(x: float, eps: float) -> float:
    """The sigma-norm ``(sqrt(1 + eps x^2) - 1) / eps`` of a distance in 60-digit decimal arithmetic: an
    oracle that shares no formula with :class:`Params`."""
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        e, s = Decimal(eps), Decimal(x) * Decimal(x)
        return float(((1 + e * s).sqrt() - 1) / e)


def test_tiny_eps_gives_the_limit_sigma_norms() -> None:
    p = Params(eps=1e-18)  # was ZeroDivisionError in the model: r_alpha came out 0
    assert p.d_alpha == pytest.approx(7.0**2 / 2, rel=1e-15)
    assert p.r_alpha == pytest.approx(8.4**2 / 2, rel=1e-15)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(1e-40, 1e8),
    st.floats(1e-3, 1e5),
    st.floats(1.0 + 2.0**-20, 10.0),
)
def test_derived_sigma_norms_match_a_decimal_oracle_or_raise(eps: float, d: float, ratio: float) -> None:
    try:
        p = Params(eps=eps, d=d, r=d * ratio)
    except InvalidParameterError as err:
        assert "eps" in str(err) or "alpha" in str(err)
        return
    assert p.r is not None
    assert p.d_alpha == pytest.approx(decimal_sigma(d, eps), rel=1e-14)
    assert p.r_alpha == pytest.approx(decimal_sigma(p.r, eps), rel=1e-14)
    assert 0.0 < p.d_alpha < p.r_alpha and math.isfinite(p.r_alpha)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"d": 1e160}, "`d` must be between 1e-150 and 1e+150, but found 1e+160"),  # was OverflowError
        ({"d": 1e-300}, "`d` must be between 1e-150 and 1e+150, but found 1e-300"),  # was ZeroDivisionError
        ({"r": 1e308, "d": 1.0}, "`r` must be between"),
        ({"a": 1e-300, "b": 1e300}, "`a` must be between"),  # was a silently wrong phi (s * s overflowed)
        ({"b": 1e200}, "`b` must be between"),
        ({"dt": 1e-200}, "`dt` must be between"),
        ({"max_speed": 1e200}, "`max_speed` must be between"),
        ({"sensor_range": 1e-200}, "`sensor_range` must be between"),
        ({"c1": 1e200}, "`c1` must be at most 1e+150, but found 1e+200"),
        ({"arrival_radius": 1e200}, "`arrival_radius` must be at most"),  # was OverflowError in `arrive`
        ({"position_noise": 1e151}, "`position_noise` must be at most"),
        ({"eps": 1e300}, "`eps` and `r` must satisfy eps * r**2 <= 1e+300"),
        ({"eps": 1e-200, "d": 1e90}, "the derived `d_alpha` must be between 1e-150 and 1e+150"),
        ({"d": 1e-76}, "the derived `d_alpha` must be between 1e-150 and 1e+150, but found d_alpha=4.99"),
        ({"d": 1e70, "r": math.nextafter(1e70, math.inf), "eps": 1e-100}, "the derived `r_alpha` must be"),
        ({"max_crowding": 0.5}, "`max_crowding` must be at least 1, but found 0.5"),
        ({"max_crowding": math.nan}, "`max_crowding` must be finite, but found nan"),
    ],
)
def test_out_of_range_or_degenerate_parameter_raises_naming_it(
    kwargs: dict[str, object], fragment: str
) -> None:
    with pytest.raises(InvalidParameterError, match=re.escape(fragment)):
        Params(**kwargs)  # type: ignore[arg-type]


def test_bounds_themselves_are_accepted() -> None:
    Params(d=1e-70, eps=1.0, dt=1e-150, max_speed=1e150, c1=1e150, max_crowding=math.inf)
    p = Params(d=1e74, eps=1e-160)
    assert p.r_alpha == pytest.approx(decimal_sigma(1.2e74, 1e-160), rel=1e-14)


@pytest.mark.parametrize(
    ("dim", "neighbours"), [(1, 2.4), (2, math.pi * 1.44), (3, 4.0 / 3.0 * math.pi * 1.728)]
)
def test_max_pairs_is_max_crowding_times_lattice_neighbours(dim: int, neighbours: float) -> None:
    p = Params()
    assert p.max_pairs(10**6, dim) == pytest.approx(32 * 10**6 * neighbours, rel=1e-12)
    assert p.max_pairs(10, dim) == 1e6  # the floor: small populations are never refused
    assert Params(max_crowding=math.inf).max_pairs(10**6, dim) == math.inf
    # the selection radius, not r, sets the neighbourhood, and k is at least 1
    assert Params(d=1.0, r=10.0, sensor_range=5.0).max_pairs(10**7, 2) == pytest.approx(
        32e7 * math.pi * 25.0, rel=1e-12
    )
    assert Params(sensor_range=3.5).max_pairs(10**7, 2) == 32e7
