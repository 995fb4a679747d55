"""The exception hierarchy of :mod:`nfz`: one base, builtin twins, kinds carried by class and attributes."""

from __future__ import annotations

import ast
import datetime
import inspect
import math
import pathlib

import numpy as np
import pytest

import nfz
import nfz.errors
from nfz import (
    EndpointInZoneError,
    InflationError,
    InvalidArgumentError,
    InvalidTypeError,
    NFZError,
    Zone,
    plan,
)
from nfz._checks import check_endpoints
from nfz.io._common import FormatError

BUILTINS = (ValueError, TypeError, RuntimeError)
NFZ = pathlib.Path(nfz.__file__).parent


def _error_classes() -> list[type[NFZError]]:
    found = {cls for _, cls in inspect.getmembers(nfz.errors, inspect.isclass) if issubclass(cls, NFZError)}
    found |= {cls for _, cls in inspect.getmembers(nfz, inspect.isclass) if issubclass(cls, NFZError)}
    return sorted(found | {FormatError}, key=lambda c: c.__name__)


@pytest.mark.parametrize("cls", [c for c in _error_classes() if c is not NFZError], ids=lambda c: c.__name__)
def test_every_subclass_derives_from_a_builtin(cls):
    assert issubclass(cls, NFZError)
    assert any(issubclass(cls, b) for b in BUILTINS), f"{cls.__name__} derives from no builtin of {BUILTINS}"
    assert cls.__doc__ and cls.__doc__.strip()


def test_every_error_class_is_exported():
    public = {c for c in _error_classes() if c is not FormatError}
    exported = {getattr(nfz, name, None) for name in nfz.errors.__all__}
    assert public == {cls for cls in exported if isinstance(cls, type)}
    assert all(name in nfz.__all__ for name in (c.__name__ for c in public))


def test_the_builtin_is_the_one_a_caller_would_catch():
    assert issubclass(InvalidArgumentError, ValueError) and issubclass(InvalidTypeError, TypeError)
    assert issubclass(EndpointInZoneError, ValueError) and issubclass(nfz.ZoneFileError, ValueError)
    assert issubclass(nfz.NoPathError, RuntimeError) and issubclass(InflationError, RuntimeError)
    assert issubclass(nfz.RecursionDepthError, nfz.NoPathError)
    assert issubclass(nfz.UnsafeRouteError, RuntimeError)
    assert nfz.geo.UnsafeRouteError is nfz.UnsafeRouteError  # the old home still names it


def _raised_names(path: pathlib.Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            if isinstance(exc, ast.Name):
                out.append((node.lineno, exc.id))
    return out


def test_no_bare_builtin_is_raised():
    """Every ``raise`` in the package names an NFZError subclass (or re-raises), never a bare builtin."""
    bare = {"ValueError", "TypeError", "RuntimeError", "Exception", "KeyError", "IndexError"}
    found = [
        f"{p.relative_to(NFZ)}:{line} {name}"
        for p in sorted(NFZ.rglob("*.py"))
        for line, name in _raised_names(p)
        if name in bare
    ]
    assert found == []


def test_kinds_are_not_parsed_from_messages():
    """No module decides an error's kind by looking into its text."""
    for p in sorted(NFZ.rglob("*.py")):
        text = p.read_text()
        assert "in str(err)" not in text, p
        assert "str(err).replace" not in text, p


SQUARE = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]


@pytest.mark.parametrize(
    ("start", "margin", "boundary", "reason"),
    [
        ((1.0, 1.0), 0.0, None, "inside"),
        ((2.2, 1.0), 0.5, None, "margin"),
        ((-5.0, 1.0), 0.0, [(-4, -4), (6, -4), (6, 6), (-4, 6)], "boundary"),
    ],
)
def test_endpoint_error_carries_its_reason(start, margin, boundary, reason):
    with pytest.raises(EndpointInZoneError) as info:
        plan(start, (10.0, 10.0), [Zone(SQUARE, name="sq")], margin=margin, boundary=boundary)
    err = info.value
    assert (err.reason, err.endpoint) == (reason, "start")
    assert err.zone is None if reason == "boundary" else err.zone.name == "sq"
    assert str(err) == f"`start` {err.detail}"  # the argument's name and the rest, kept apart
    assert str(err).endswith(".")


def test_endpoint_reason_is_a_closed_choice():
    assert nfz.errors.ENDPOINT_REASONS == ("inside", "margin", "boundary")
    with pytest.raises(InvalidArgumentError, match=r"`reason` must be one of .*'nearby'"):
        EndpointInZoneError("x", reason="nearby")


def test_check_endpoints_reports_slivers_without_error():
    z = Zone(SQUARE, name="sq")
    big = z.inflate(0.5, quad_segs=1)
    corner = np.array([2.0 + 0.5 / math.sqrt(2) + 1e-3, 2.0 + 0.5 / math.sqrt(2) + 1e-3])  # beyond the arc
    out = check_endpoints({"goal": corner}, (z,), (big,), 0.5, None)
    assert out == {"goal": [0]}  # inside the coarse polygon, but at least the margin away: a sliver


def test_lonlat_endpoint_error_keeps_reason_through_the_projection():
    zone = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    with pytest.raises(EndpointInZoneError) as inside:
        nfz.plan_lonlat((6.61, 46.51), (6.70, 46.51), [zone])
    assert inside.value.reason == "inside" and "lies inside zone 'box'" in str(inside.value)
    with pytest.raises(EndpointInZoneError) as near:
        nfz.plan_lonlat((6.6205, 46.51), (6.70, 46.51), [zone], margin=500)
    assert near.value.reason == "margin" and "lies within the 500 m margin of zone 'box'" in str(near.value)
    assert str(near.value) == f"`start` {near.value.detail}"


@pytest.mark.parametrize(
    ("call", "cls", "match"),
    [
        (lambda: nfz.graham_scan([(0, 0)], method="quick"), InvalidArgumentError, r"`method` must be one of"),
        (lambda: nfz.graham_scan([[0, 0, 0]]), InvalidArgumentError, r"`points` must be an \(n, 2\) array"),
        (lambda: nfz.as_zones(5), InvalidTypeError, r"`zones` must be an iterable of zones, but found int\."),
        (lambda: nfz.Applicability(start=datetime.datetime(2026, 1, 1)), InvalidArgumentError, "aware"),
        (lambda: nfz.Applicability(start="2026"), InvalidTypeError, r"`start` must be a datetime"),
        (lambda: nfz.plan((0, 0), (1, 1), [], planner="a*"), InvalidArgumentError, "`planner` must be one"),
        (lambda: nfz.plan_lonlat((0, 0), (0.1, 0), [], densify=0), InvalidArgumentError, r"`densify`"),
        (lambda: nfz.read_zones("x.json", format="kmz"), InvalidArgumentError, r"`format` must be one of"),
        (lambda: nfz.io.from_shapely(["POLYGON"]), InvalidTypeError, r"`geoms\[0\]` must be a shapely"),
        (
            lambda: nfz.io.read_openair("AC R", text=True, circle_vertices=4),
            InvalidArgumentError,
            "`circle_vertices`",
        ),
    ],
)
def test_bad_arguments_raise_typed_errors_ending_with_a_period(call, cls, match):
    """Each names the argument and ends like the style guide's "`margin` must be non-negative, ..."."""
    with pytest.raises(cls, match=match) as info:
        call()
    assert isinstance(info.value, NFZError)
    assert str(info.value).endswith("."), str(info.value)


def test_a_malformed_file_value_is_an_argument_error_outside_a_reader():
    """The io parsers' private FormatError is an InvalidArgumentError: a public helper fed a bad value
    (``parse_altitude``) raises it as such, and a reader turns it into a ZoneFileError saying where."""
    with pytest.raises(InvalidArgumentError, match="not an altitude: 'high'"):
        nfz.io.parse_altitude("high")
    with pytest.raises(nfz.ZoneFileError, match=r"line 2: coordinate out of range") as info:
        nfz.io.read_openair("AC R\nDP 91:00:00 N 000:00:00 E\n", text=True)
    assert info.value.line == 2 and not isinstance(info.value, FormatError)
