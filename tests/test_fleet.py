"""nfz.fleet: a batch gives the same outcomes in this process, on local worker processes and on a real
Dask LocalCluster (by address and by client), bad trips and all."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

import nfz
from nfz import Airspace, Zone

from .test_airspace import generated_map, walls


def _batch() -> tuple[Airspace, list]:
    zones = [*generated_map(11), *walls(6.20, 46.60, 6.28, 46.68, 0.02)]
    air = Airspace(zones, margin=150)
    rng = np.random.default_rng(11)
    pairs: list = [tuple(map(tuple, rng.uniform([6.3, 46.4], [6.85, 46.65], (2, 2)))) for _ in range(14)]
    pairs += [
        ((5.9, 46.45), (8.5, 46.5)),  # 200 km: planned in a frame of its own
        ((math.nan, 46.5), (6.5, 46.5)),  # bad input
        ((6.24, 46.64), (6.2, 46.5)),  # start enclosed by the walls
        "not a pair",
    ]
    return air, pairs


def _same(a: list[nfz.TripOutcome], b: list[nfz.TripOutcome], owner: Airspace | None = None) -> None:
    """``b`` has the outcomes of ``a``; its routes hold the zone objects of ``owner``, the airspace that
    planned them (not copies)."""
    own = {id(z) for z in owner.zones} if owner is not None else None
    assert [o.id for o in a] == [o.id for o in b]
    assert [o.reason for o in a] == [o.reason for o in b]
    assert [o.message for o in a] == [o.message for o in b]
    for x, y in zip(a, b, strict=True):
        if x.ok:
            assert np.array_equal(x.route.waypoints, y.route.waypoints)
            assert x.route.length == y.route.length
            assert x.route.geodesic_length == y.route.geodesic_length
            assert x.route.info.keys() == y.route.info.keys()
            assert [z.label for z in x.route.zones] == [z.label for z in y.route.zones]
            assert own is None or all(id(z) in own for z in y.route.zones)
            assert np.array_equal(
                x.route.frame.forward(x.route.waypoints), y.route.frame.forward(x.route.waypoints)
            )


@pytest.fixture(scope="module")
def batch():
    air, pairs = _batch()
    return air, pairs, air.routes(pairs)


def test_the_batch_has_every_kind_of_outcome(batch):
    _, pairs, here = batch
    assert len(here) == len(pairs)
    assert sum(o.ok for o in here) >= 5
    assert here[-4].ok and here[-4].route.info["frame"] == "trip"
    assert [o.reason for o in here[-3:]] == ["bad-input", "no-path", "bad-input"]


def test_local_processes_give_the_same_outcomes(batch):
    air, pairs, here = batch
    _same(here, air.routes(pairs, workers=2, chunksize=3), air)
    fresh, _ = _batch()  # its tiles are prepared on the workers, then gathered
    assert fresh.prepared == ()
    _same(here, fresh.routes(pairs, workers=2), fresh)
    assert fresh.prepared == air.prepared


def test_dask_local_cluster_gives_the_same_outcomes(batch):
    distributed = pytest.importorskip("distributed")
    air, pairs, here = batch
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        _same(here, air.routes(pairs, scheduler=cluster.scheduler_address, chunksize=4), air)
        _same(here, air.routes(pairs, scheduler=client), air)
        fresh, _ = _batch()
        _same(here, fresh.routes(pairs, scheduler=client), fresh)
        assert fresh.prepared == air.prepared
        assert client.status == "running"  # a client that was given is not closed


def test_bad_scheduler_is_named():
    air = Airspace([Zone(shapely.box(6.6, 46.5, 6.62, 46.52))])
    with pytest.raises(nfz.InvalidArgumentError, match="`scheduler` must be an address"):
        air.routes([((6.5, 46.5), (6.7, 46.5))], scheduler=42)
