"""evaluation.frame_bound at its tiny size: it runs on the three real maps and prints each figure it
promises (T/P, both sides of the bound between frames, the naive bound's failures)."""

from __future__ import annotations

import re

from evaluation import frame_bound


def test_tiny_run_prints_every_figure(shared_data, capsys):
    assert frame_bound.main(["--tiny"]) == 0
    out = capsys.readouterr().out
    for name in ("london", "switzerland", "uk"):
        row = re.search(rf"^\| {name} \| (\d+) \((\d+)\) \| (.*) \|$", out, re.M)
        assert row and int(row.group(1)) >= 1, out
        cells = row.group(3).split(" | ")
        assert len(cells) == 5
        for cell in cells[2:4]:  # both sides of the bound hold (or their premises fail)
            found = re.match(r"max (-[0-9.e+-]+) \(\d+ applied\)|not applied", cell)
            assert found, cell
