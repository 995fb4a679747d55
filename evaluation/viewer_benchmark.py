"""Cost of watching a run live: ``python -m evaluation.viewer_benchmark [--sizes 1000 10000] [--seconds 8]``.

For each N, a crowd of N PAVs (:data:`flocking.vehicles.PAV` physics, the route following yielding to the
right-hand rule, the rule and the safety filter, as the scenario builders fly them): a jittered square grid
at twice the lattice distance, each PAV on a straight 40 km route heading east within about 10 degrees,
so that the flock evolves but the run never ends during the measurement; ``--dt`` sets the step (the
preset's 0.25 s by default: at real time the simulation then makes 4 states a second, ``--dt 0.1`` 10).
Two measurements, in one process:

1. *server cost per frame*, timed in process, best of `repeat` rounds: the simulation step itself (the
   peer every cost is compared with), the live metrics of each step (:class:`flocking.viewer.LiveMetrics`),
   and what publishing a frame adds (:func:`flocking.viewer.flock_labels` and
   :func:`flocking.viewer.encode_frame`); printed in ms and as ratios to the step;
2. *the page in headless Chromium* (Debian's chromium and chromedriver, through Selenium), served by
   :class:`flocking.viewer.Viewer`: at real time (x1) for `seconds`, the frames the page drew per second
   (it draws agents moved by dead reckoning between frames, so it can draw more often than frames arrive),
   the frames it received per second (each a distinct simulated state: the server sends a frame only
   when a new step was published), the steps simulated per second, and the simulation's real-time factor
   (simulated seconds per wall second: 1.0 keeps real time); then the same as fast as possible
   (``max``), where the frames received per second measure the whole pipe (step, metrics, encoding,
   WebSocket, decoding, drawing).

The issue's target ("10,000 PAVs live at >= 10 frames/s while the simulation keeps real time") is judged
on the distinct states: at x1 the page must receive 10 of them a second (>= 9.5 measured) at a
real-time factor of at least 0.95, which needs ``dt <= 0.1`` (at the preset's 0.25 s real time makes
only 4 states a second, however often the page redraws them). Each x1 line ends with that verdict.

It prints the load average first: the machine is shared, and the figures scale with what else runs.
"""

from __future__ import annotations

import argparse
import os
import shutil
import time
from dataclasses import replace

import numpy as np

from flocking import Routes, SafetyFilter, scenarios, simulate
from flocking.scenarios import Scenario
from flocking.vehicles import PAV, physics
from flocking.viewer import LiveMetrics, LiveRun, Viewer, encode_frame, flock_labels


def crowd(n: int, *, dt: float = 0.25, seed: int = 0) -> Scenario:
    """`n` PAVs on a jittered grid at twice the lattice distance, flying 40 km roughly east, stepped at
    `dt` (the PAV preset's 0.25 s by default), with the control terms and safety filter of the scenario
    builders' PAV preset (:class:`flocking.RouteFollowing` yielding to the right-hand rule, and the rule)."""
    params, migration = physics(PAV, dt=dt)
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), axis=-1).reshape(-1, 2)[:n]
    start = grid * 2.0 * params.d + rng.uniform(-0.2, 0.2, (n, 2)) * params.d
    heading = rng.normal(0.0, np.radians(5.0), n)
    goal = start + 40_000.0 * np.column_stack([np.cos(heading), np.sin(heading)])
    routes = Routes([np.array([a, b]) for a, b in zip(start, goal, strict=True)], capture_radius=150.0)
    pipeline = routes.pipeline(terms=scenarios.preset_terms(routes, migration))
    pipeline = replace(pipeline, safety=SafetyFilter(PAV.protected_radius))
    return Scenario(
        name=f"crowd of {n} PAVs",
        routes=routes,
        params=params,
        pipeline=pipeline,
        protected_radius=PAV.protected_radius,
        groups=np.zeros(n, dtype=np.intp),
        migration=migration,
        vehicle=PAV,
    )


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def server_costs(sc: Scenario, repeat: int) -> dict[str, float]:
    """Seconds per call of the step, the live metrics and publishing (as :class:`flocking.viewer.LiveRun`
    does them: one neighbour query within the flocking radius serves both), on the crowd after 4 steps."""
    state = simulate(sc.start(), sc.params, steps=4, pipeline=sc.pipeline, save_every=4).final
    r = float(sc.params.r)
    live = LiveMetrics(state.n, protected_radius=sc.protected_radius, search_radius=r)
    live.update(state.positions, state.ids)

    def publish() -> bytes:
        labels = flock_labels(state.positions, state.velocities, state.ids, radius=r, pairs=live.pairs)
        return encode_frame(state.ids, state.positions, state.velocities, state.accelerations, labels)

    return {
        "step": _best(lambda: simulate(state, sc.params, steps=1, pipeline=sc.pipeline), repeat),
        "metrics": _best(lambda: live.update(state.positions, state.ids), repeat),
        "publish": _best(publish, repeat),
    }


def _driver(width: int, height: int):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={width},{height}", "--force-device-scale-factor=1"):  # fmt: skip
        options.add_argument(arg)
    return webdriver.Chrome(
        service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=options
    )


def page_rates(driver, viewer: Viewer, seconds: float) -> dict[str, float]:
    """Frames drawn and received per second by the page, steps simulated per second of page time, and
    simulated seconds per wall second."""
    js = driver.execute_script
    t0 = time.perf_counter()
    while (
        not js("return window.pavnav && pavnav.connected && pavnav.drawn > 2")
        and time.perf_counter() - t0 < 30
    ):
        time.sleep(0.05)
    time.sleep(1.0)  # settle
    a = js("return [performance.now(), pavnav.drawn, pavnav.received, pavnav.status.time, pavnav.frame.step]")
    wall0 = time.perf_counter()
    time.sleep(seconds)
    b = js("return [performance.now(), pavnav.drawn, pavnav.received, pavnav.status.time, pavnav.frame.step]")
    wall = time.perf_counter() - wall0
    page = (b[0] - a[0]) / 1000.0
    return {
        "drawn": (b[1] - a[1]) / page,
        "received": (b[2] - a[2]) / page,
        "stepped": (b[4] - a[4]) / page,
        "realtime": (b[3] - a[3]) / wall,
    }


def verdict(rates: dict[str, float]) -> str:
    """The issue's target judged on a real-time (x1) measurement of :func:`page_rates`: 10 distinct
    states received a second while the simulation keeps real time, both within the 5 % a measurement
    over a few seconds allows (>= 9.5 states/s, >= 0.95 x real time; at ``dt = 0.1`` real time makes
    exactly 10 a second). Frames drawn by dead reckoning do not count."""
    met = rates["received"] >= 9.5 and rates["realtime"] >= 0.95
    return f"target {'met' if met else 'NOT met'} (>= 9.5 distinct states/s at >= 0.95 x real time)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.viewer_benchmark", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[1_000, 10_000])
    parser.add_argument("--dt", type=float, default=0.25, help="time step, s (0.25: the PAV preset's)")
    parser.add_argument("--seconds", type=float, default=8.0, help="seconds of page measurement per speed")
    parser.add_argument(
        "--repeat", type=int, default=5, help="rounds of the in-process timings; the best is kept"
    )
    parser.add_argument("--no-browser", action="store_true", help="only the in-process costs")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    driver = None if args.no_browser else _driver(1280, 900)
    try:
        for n in args.sizes:
            sc = crowd(n, dt=args.dt)
            c = server_costs(sc, args.repeat)
            print(
                f"N={n:>6}  dt={sc.params.dt} s  step {1e3 * c['step']:7.1f} ms  "
                f"metrics {1e3 * c['metrics']:6.1f} ms ({c['metrics'] / c['step']:.2f} x step)  "
                f"publish {1e3 * c['publish']:6.1f} ms ({c['publish'] / c['step']:.2f} x step)  "
                f"frame {(32 + 32 * n) / 1e3:.0f} kB"
            )
            if driver is None:
                continue
            for speed in ("1", "max"):
                run = LiveRun(sc, speed=speed)
                with Viewer(run) as viewer:
                    driver.get(viewer.url)
                    r = page_rates(driver, viewer, args.seconds)
                print(
                    f"          x{speed:<4} page drew {r['drawn']:6.1f} frames/s, received "
                    f"{r['received']:6.1f} distinct states/s of {r['stepped']:6.1f} steps/s; simulation at "
                    f"{r['realtime']:6.2f} x real time" + (f"; {verdict(r)}" if speed == "1" else "")
                )
    finally:
        if driver is not None:
            driver.quit()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
