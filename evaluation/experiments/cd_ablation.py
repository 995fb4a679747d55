"""The ``c_d`` ablation at PAV scale: do PAVs join and leave flocks, and pass opposite traffic, differently
with the report's direction coefficient and without it?

Scenarios (the PAV preset, :data:`flocking.vehicles.PAV`, with the safety layer and the right-hand rule,
as :func:`flocking.scenarios.two_streams` wires them), two streams of ``per_stream`` PAVs, each starting as
a compact hexagonal patch at lattice spacing ``d`` (jittered by up to ``0.1 d``):

- ``merge``: the streams converge at 20 degrees onto a shared leg of ``40 d`` (6 km), fly it the same
  way and diverge at 20 degrees to destinations spread three times wider (joining and leaving, §3.2).
  The second stream starts up to ``3 d`` further back (random per seed), so the streams meet at a random
  phase. The route following (:class:`flocking.RouteFollowing`) holds the shared leg, so the streams fly
  it together.
- ``merge-shallow``: the same at 5 degrees.
- ``head-on``: the streams fly straight at each other on one lane, ``50 d`` (7.5 km) each.
- ``side-by-side``: the same on parallel lanes whose nearest agents start ``0.8 d`` apart (120 m: the
  repulsion pushes them out to between the lattice distance and the range ``r = 1.2 d``, where the
  attraction and the velocity matching that ``c_d`` weighs act across the streams).

The geometry is its own, not that of :func:`flocking.scenarios.two_streams` (45 degree corners), so that
the merge angle, the streams' phase and the lanes' gap are set per scenario and seed. (Before the route
following, until 2026-12-16, two_streams' streams overshot their corners by about 1.2 km, each to its own
side, and its opposite streams passed 1.8 km apart, beyond the range of the flocking terms.)

Each task is one (scenario, ``c_d`` reading, seed) run; the readings share the seed's geometry, so they
are compared pairwise. Per run: :meth:`flocking.scenarios.Scenario.summary` (extra time against every PAV
alone) and the cross-stream metrics of :func:`cross_metrics` (who joins the other stream's flock, when,
how long after the fork it leaves, how long it flies within ``r`` of the other stream).
:func:`report` gives, per scenario, the mean of each metric with a 95 % bootstrap confidence interval, and
the paired difference of each reading from ``heading`` with its interval: a difference is called
measurable when its interval excludes 0 and it is at least 1 % of the ``heading`` mean (:func:`measurable`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..runner import Task
from ..tables import markdown_table
from .base import Experiment, bootstrap_interval

__all__ = [
    "DIRECTIONS",
    "EXPERIMENT",
    "KINDS",
    "METRICS",
    "RESOLUTION",
    "build",
    "cross_metrics",
    "measurable",
    "report",
    "run",
    "summarise",
    "tasks",
]

KINDS = ("merge", "merge-shallow", "head-on", "side-by-side")
DIRECTIONS = ("heading", "bearing", "none")

#: The metrics compared, in table order.
METRICS = (
    "arrival_rate",
    "min_separation",
    "los_events",
    "extra_time_mean",
    "extra_time_max",
    "efficiency_mean",
    "accel_max",
    "jerk_max",
    "join_fraction",
    "join_time_mean",
    "leave_delay_mean",
    "near_time_mean",
    "inter_min",
)

_SIZES = {
    "tiny": {"seeds": 2, "per_stream": 3, "kinds": ("merge", "head-on"), "directions": ("heading", "none")},
    "quick": {"seeds": 4, "per_stream": 5, "kinds": KINDS, "directions": DIRECTIONS},
    "full": {"seeds": 10, "per_stream": 5, "kinds": KINDS, "directions": ("heading", "none")},
}

#: The angle in degrees at which each stream joins and leaves the shared leg, by scenario.
MERGE_ANGLES = {"merge": 20.0, "merge-shallow": 5.0}
SIDE_GAP = 0.8  # lattice distances between the nearest agents of the two lanes


def _patch(n: int, spacing: float, rng: np.random.Generator, jitter: float) -> np.ndarray:
    """`n` offsets of a compact hexagonal patch at `spacing`, centred, jittered by up to `jitter`."""
    side = math.ceil(math.sqrt(n))
    cells = np.array([(i + 0.5 * (j % 2), j * math.sqrt(3) / 2) for j in range(side) for i in range(side)])
    cells = cells[np.argsort(np.hypot(*(cells - cells.mean(axis=0)).T), kind="stable")][:n] * spacing
    return cells - cells.mean(axis=0) + rng.uniform(-jitter, jitter, cells.shape)


def build(kind: str, direction: str, seed: int, *, per_stream: int = 5) -> Any:
    """The scenario `kind` (one of :data:`KINDS`) with the ``c_d`` reading `direction`.

    The physics, pipeline (route following, migration, right-hand rule, safety layer) and radii are those
    of :func:`flocking.scenarios.two_streams`; only the routes differ. ``groups`` is the stream of each
    PAV. The geometry depends on `seed` only, not on `direction`.
    """
    from flocking import Routes, scenarios

    if kind not in KINDS:
        raise ValueError(f"`kind` must be one of {KINDS}, but found {kind!r}")
    base = scenarios.two_streams(per_stream=per_stream, direction=direction, seed=seed)
    d = base.params.d
    rng = np.random.default_rng([seed, 13])
    offsets = [_patch(per_stream, d, rng, 0.1 * d) for _ in range(2)]
    delay = rng.uniform(0.0, 3.0 * d)
    routes = []
    if kind in MERGE_ANGLES:
        a, shared, t = 20.0 * d, 40.0 * d, math.radians(MERGE_ANGLES[kind])
        for stream, side in ((0, -1.0), (1, 1.0)):
            w = np.array([(-a * math.cos(t), side * a * math.sin(t)), (0.0, 0.0), (shared, 0.0),
                          (shared + a * math.cos(t), side * a * math.sin(t))])  # fmt: skip
            first = (w[1] - w[0]) / np.linalg.norm(w[1] - w[0])
            last = (w[3] - w[2]) / np.linalg.norm(w[3] - w[2])
            back = first * (2.0 * d + (delay if stream else 0.0))
            for offset in offsets[stream]:
                routes.append(np.vstack([w[0] - back + offset, w[1:3], w[3] + 3.0 * (d * last + offset)]))
    else:
        half = 25.0 * d
        # stream 1's patch is turned by 180 degrees: its lowest agent is max(y) of its offsets below its lane
        reach = float(offsets[0][:, 1].max() + offsets[1][:, 1].max())
        lane = 0.0 if kind == "head-on" else reach + SIDE_GAP * d
        for stream, sign in ((0, 1.0), (1, -1.0)):
            start = np.array([-sign * (half + (delay if stream else 0.0)), lane * stream])
            for offset in offsets[stream]:
                o = start + sign * offset  # stream 1's patch is stream 0's turned by 180 degrees
                routes.append(
                    np.array([o, o + (2.0 * half + (delay if stream else 0.0)) * np.array([sign, 0.0])])
                )
    groups = np.repeat([0, 1], per_stream)
    new = Routes(routes, capture_radius=base.routes.capture_radius)
    return base.with_routes(new, name=f"{kind} (c_d {direction}, seed {seed})", groups=groups)


def cross_metrics(
    traj: Any, groups: np.ndarray, *, radius: float, forks: np.ndarray | None = None,
    destinations: np.ndarray | None = None,
) -> dict[str, float]:  # fmt: skip
    """How the two streams of `traj` mix: flock membership across streams and time spent close.

    An agent is *joined* in a frame when its flock (:func:`flocking.metrics.flocks`: within `radius`,
    headings within 30 degrees) holds an agent of the other stream.

    Parameters
    ----------
    traj : Trajectory
    groups : (n0,) int array
        Each agent's stream, 0 or 1.
    radius : float
        The flock radius (the interaction range ``r``).
    forks, destinations : (n0, 2) arrays or None
        Each agent's fork (the waypoint where its route leaves the shared leg) and destination: an agent
        is past its fork from the first frame at which it is nearer its destination than its fork is.

    Returns
    -------
    dict
        ``join_fraction`` (agents ever joined), ``join_time_mean`` (mean over them of the first joined
        time, s from the start), ``leave_delay_mean`` (mean over them of the last joined time minus the
        time it passed its fork, s; NaN without `forks`), ``near_time_mean`` (mean over agents of the time
        within `radius` of an agent of the other stream, any heading, s) and ``inter_min`` (the closest
        approach of two agents of different streams, m).

    Time complexity: O(t n^2) for t frames of n agents.
    """
    from flocking import metrics

    groups = np.asarray(groups)
    t, n = traj.positions.shape[:2]
    labels = metrics.flocks(traj, radius=radius).labels
    key = np.where(labels >= 0, np.arange(t)[:, None] * n + labels, t * n)  # t * n: in no flock
    low, high = np.full(t * n + 1, 2), np.full(t * n + 1, -1)
    np.minimum.at(low, key.ravel(), np.tile(groups, t))
    np.maximum.at(high, key.ravel(), np.tile(groups, t))
    joined = (labels >= 0) & (low[key] != high[key])
    times = traj.times - traj.times[0]
    ever = joined.any(axis=0)
    first = times[np.argmax(joined, axis=0)]
    last = times[t - 1 - np.argmax(joined[::-1], axis=0)]
    q = traj.positions[..., :2]
    dist = np.linalg.norm(q[:, :, None, :] - q[:, None, :, :], axis=-1)
    dist = np.where((groups[:, None] != groups[None, :])[None] & ~np.isnan(dist), dist, np.inf)
    step = np.diff(traj.times, append=traj.times[-1])
    near = ((dist.min(axis=2) < radius) * step[:, None]).sum(axis=0)
    out = {
        "join_fraction": float(ever.mean()),
        "join_time_mean": float(first[ever].mean()) if ever.any() else math.nan,
        "leave_delay_mean": math.nan,
        "near_time_mean": float(near.mean()),
        "inter_min": float(dist.min()) if np.isfinite(dist).any() else math.nan,
    }
    if forks is not None and destinations is not None:
        dest = np.asarray(destinations, dtype=float)
        to_go = np.linalg.norm(q - dest[None], axis=-1)
        past = to_go < np.linalg.norm(np.asarray(forks, dtype=float) - dest, axis=-1)[None]
        passed = past.any(axis=0) & ever
        if passed.any():
            out["leave_delay_mean"] = float((last - times[np.argmax(past, axis=0)])[passed].mean())
    return out


def tasks(size: str) -> list[Task]:
    """A task per (scenario, ``c_d`` reading, seed)."""
    cfg = _SIZES[size]
    return [
        Task(
            "cd",
            f"{kind}-{direction}-s{seed}",
            f"{__name__}:run",
            {"kind": kind, "direction": direction, "seed": seed, "per_stream": cfg["per_stream"]},
        )
        for kind in cfg["kinds"]
        for direction in cfg["directions"]
        for seed in range(cfg["seeds"])
    ]


def run(kind: str, direction: str, seed: int, per_stream: int = 5) -> list[dict[str, Any]]:
    """One run: the summary (extra time against every PAV alone) and :func:`cross_metrics`."""
    sc = build(kind, direction, seed, per_stream=per_stream)
    baseline = sc.run(alone=True)
    traj = sc.run()
    summary = sc.summary(traj, baseline=baseline)
    w, counts = sc.routes.waypoints, sc.routes.counts
    k = np.arange(len(counts))
    forks = w[k, counts - 2] if kind in MERGE_ANGLES else None
    assert sc.params.r is not None
    cross = cross_metrics(traj, sc.groups, radius=sc.params.r, forks=forks, destinations=w[k, counts - 1])
    layer = sc.pipeline.safety
    safety = {"fallbacks": layer.record.fallbacks, "short_range": layer.record.short_range} if layer else {}
    return [{"kind": kind, "direction": direction, "seed": seed, **summary, **cross, **safety}]


def _paired(rows: list[dict[str, Any]], kind: str, direction: str, m: str) -> tuple[float, float, float]:
    """Mean [95 % CI] over seeds of `m` under `direction` minus `m` under ``heading``, same seed."""
    ref = {r["seed"]: r.get(m, math.nan) for r in rows if r["kind"] == kind and r["direction"] == "heading"}
    diff = [r.get(m, math.nan) - ref[r["seed"]] for r in rows
            if r["kind"] == kind and r["direction"] == direction and r["seed"] in ref]  # fmt: skip
    return bootstrap_interval(np.array(diff, dtype=float))


def _fmt(mean: float, lo: float, hi: float) -> str:
    if not math.isfinite(mean):
        return "-"
    digits = 3 if abs(mean) < 10 else 1
    return f"{mean:.{digits}f}" if lo == hi else f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per (scenario, reading): runs, each metric's mean with its 95 % CI, and for the readings other
    than ``heading`` the paired difference from ``heading`` (``<metric>_diff``, ``_diff_lo``,
    ``_diff_hi``)."""
    out = []
    for kind in dict.fromkeys(r["kind"] for r in rows):
        for direction in dict.fromkeys(r["direction"] for r in rows if r["kind"] == kind):
            sel = [r for r in rows if r["kind"] == kind and r["direction"] == direction]
            row: dict[str, Any] = {"kind": kind, "direction": direction, "runs": len(sel)}
            for m in METRICS:
                row[m], row[f"{m}_lo"], row[f"{m}_hi"] = bootstrap_interval(
                    np.array([r.get(m, math.nan) for r in sel], dtype=float)
                )
                if direction != "heading":
                    ref = [
                        r.get(m, math.nan) for r in rows if r["kind"] == kind and r["direction"] == "heading"
                    ]
                    row[f"{m}_ref"] = float(np.nanmean(ref)) if np.isfinite(ref).any() else math.nan
                    row[f"{m}_diff"], row[f"{m}_diff_lo"], row[f"{m}_diff_hi"] = _paired(
                        rows, kind, direction, m
                    )
            out.append(row)
    return out


#: The smallest paired difference called measurable, as a fraction of the ``heading`` mean.
RESOLUTION = 0.01


def measurable(row: dict[str, Any], m: str) -> bool:
    """Whether the paired difference of `m` from ``heading`` has a 95 % interval that excludes 0 and a mean
    of at least :data:`RESOLUTION` times the ``heading`` mean (so that rounding-level differences, such as
    a peak acceleration at the bound in both runs, do not count)."""
    lo, hi = row.get(f"{m}_diff_lo", math.nan), row.get(f"{m}_diff_hi", math.nan)
    diff, ref = row.get(f"{m}_diff", math.nan), row.get(f"{m}_ref", math.nan)
    floor = RESOLUTION * abs(ref) if math.isfinite(ref) else 0.0
    return bool(math.isfinite(lo) and math.isfinite(hi) and (lo > 0 or hi < 0) and abs(diff) >= floor)


def report(rows: list[dict[str, Any]], plots: Path) -> tuple[str, list[Path]]:
    """Markdown: per scenario, the mean [95 % CI] of each metric by reading, then the paired differences
    from ``heading`` (a ``*`` marks a measurable one, :func:`measurable`)."""
    table = summarise(rows)
    parts = [
        "Mean over seeds [95 % bootstrap CI]; `none` is c_d ablated (c_d = 1). Differences are paired by "
        "seed (same geometry), reading minus `heading`; `*`: measurable, the interval excludes 0 and the "
        "mean is at least 1 % of the `heading` mean. PAV preset, safety layer on.\n"
    ]
    for kind in dict.fromkeys(t["kind"] for t in table):
        sel = [t for t in table if t["kind"] == kind]
        shown = [{"c_d": t["direction"], "runs": t["runs"],
                  **{m: _fmt(t[m], t[f"{m}_lo"], t[f"{m}_hi"]) for m in METRICS}} for t in sel]  # fmt: skip
        diffs = [{"c_d": f"{t['direction']} - heading", **{
            m: _fmt(t[f"{m}_diff"], t[f"{m}_diff_lo"], t[f"{m}_diff_hi"]) + ("*" if measurable(t, m) else "")
            for m in METRICS}} for t in sel if t["direction"] != "heading"]  # fmt: skip
        parts.append(f"\n**{kind}**\n\n" + markdown_table(shown) + "\n" + markdown_table(diffs))
    return "".join(parts), []


EXPERIMENT = Experiment(
    "cd",
    "the c_d ablation at PAV scale: joining, leaving and passing flocks with c_d on and off, paired seeds",
    lambda size, options: tasks(size),
    title="The c_d ablation at PAV scale",
    report=report,
)
