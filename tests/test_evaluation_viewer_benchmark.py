"""Tests of evaluation.viewer_benchmark (without the browser part, which the viewer's browser tests cover)."""

from __future__ import annotations

import numpy as np

from evaluation import viewer_benchmark
from flocking import RightHandRule, RouteFollowing, scenarios
from flocking.vehicles import PAV
from tests.test_evaluation_safety_benchmark import control_signature


def test_crowd_is_n_pavs_with_the_safety_layer():
    sc = viewer_benchmark.crowd(50)
    start = sc.start()
    assert start.n == 50 and sc.pipeline.safety is not None and sc.params.max_accel < np.inf
    gaps = np.hypot(*(start.positions[:, None] - start.positions[None]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() > 1.5 * sc.params.d > 2 * PAV.protected_radius  # no loss of separation at the start
    np.testing.assert_allclose(sc.routes.lengths, 40_000.0)
    assert sc.params.dt == 0.25 and viewer_benchmark.crowd(10, dt=0.1).params.dt == 0.1


def test_main_prints_the_costs(capsys):
    assert viewer_benchmark.main(["--sizes", "30", "--repeat", "1", "--no-browser"]) == 0
    out = capsys.readouterr().out
    assert "load average" in out and "N=    30" in out and "x step" in out


def test_verdict_counts_distinct_states_not_redraws():
    """Regression: 38 frames drawn a second at dt 0.25 (4 states a second) was reported as the target met."""
    redraws = {"drawn": 38.0, "received": 4.0, "stepped": 4.0, "realtime": 0.99}
    assert "NOT met" in viewer_benchmark.verdict(redraws)
    assert "NOT met" in viewer_benchmark.verdict(redraws | {"received": 10.0, "realtime": 0.9})
    assert "NOT met" in viewer_benchmark.verdict(redraws | {"received": 9.4, "stepped": 10.0})
    assert "target met" in viewer_benchmark.verdict(redraws | {"received": 10.0, "stepped": 10.0})


def test_crowd_flies_the_scenario_builders_control():
    """Regression: the crowd flew Migration; it now flies the PAV preset's terms of the scenario builders
    (the route following of its own routes yielding to the right-hand rule, and the rule), same gains."""
    sc = viewer_benchmark.crowd(20)
    terms = sc.pipeline.terms
    assert [type(t) for t in terms] == [RouteFollowing, RightHandRule]
    assert terms[0].routes is sc.routes and terms[0].yield_to is terms[1]
    assert control_signature(terms) == control_signature(scenarios.two_streams(vehicle=PAV).pipeline.terms)
