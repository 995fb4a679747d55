"""evaluation.fleet_benchmark at its tiny size: it runs on the real London and UK files and prints each
figure it promises (the ratio against plan_lonlat, the local batch, the UK tiles)."""

from __future__ import annotations

import re

from evaluation import fleet_benchmark


def test_tiny_run_prints_every_figure(shared_data, capsys):
    assert fleet_benchmark.main(["--tiny", "--no-dask"]) == 0
    out = capsys.readouterr().out
    ratio = re.search(r"plan_lonlat / Airspace = ([0-9.]+)x", out)
    assert ratio and float(ratio.group(1)) > 0
    assert re.search(r"60 trips on 2 local processes: [0-9.]+ s", out)
    assert re.search(r"UK: 924 zones read .* 20 trips of 5-40 km on 2 local processes in", out)
