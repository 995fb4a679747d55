"""End-to-end tests of the viewer in headless Chromium (Debian's chromium and chromedriver, driven by
Selenium): the page loads, agents are where the simulation has them, pause stops the clock and play
resumes it, clicking a PAV follows it, the replay slider shows the saved frame, zones are drawn (pixel
colours of screenshots), and a dropped connection and a second tab are handled. The README's screenshot
(docs/viewer.png) is the one taken while following a PAV (``PAVNAV_UPDATE_SCREENSHOT=1`` rewrites it)."""

from __future__ import annotations

import io
import os
import shutil
import time
from argparse import Namespace
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def _missing() -> str | None:
    """Why the browser tests cannot run here, or None."""
    if not (Path(CHROMIUM).is_file() and Path(CHROMEDRIVER).is_file()):
        return (
            f"Chromium and chromedriver are needed for the browser tests, but found {CHROMIUM!r} and "
            f"{CHROMEDRIVER!r} absent (apt-get install chromium chromium-driver; .ci/run does)"
        )
    for module, extra in (("selenium", "selenium (the dev extra)"), ("uvicorn", "the viewer extra")):
        try:
            __import__(module)
        except ImportError:
            return f"{extra} is not installed"
    return None


if (_reason := _missing()) is not None:
    if os.environ.get("PAVNAV_REQUIRE_BROWSER") == "1":  # CI (.ci/run): a skip here would hide the tests
        pytest.fail(f"PAVNAV_REQUIRE_BROWSER=1, but {_reason}", pytrace=False)
    pytest.skip(_reason, allow_module_level=True)
from PIL import Image  # noqa: E402
from selenium import webdriver  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402

import flocking  # noqa: E402
from flocking import scenarios  # noqa: E402
from flocking.viewer import LiveRun, Replay, Scene, Viewer, cli, decode_frame  # noqa: E402

README_SHOT = Path(__file__).resolve().parents[1] / "docs" / "viewer.png"


def _update_readme_shot() -> bool:
    """Write the README's screenshot when it is missing or PAVNAV_UPDATE_SCREENSHOT=1 (so that a test run
    does not rewrite a committed file every time)."""
    return not README_SHOT.is_file() or os.environ.get("PAVNAV_UPDATE_SCREENSHOT") == "1"


WIDTH, HEIGHT = 1000, 760


@pytest.fixture(scope="module")
def driver():
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={WIDTH},{HEIGHT}", "--force-device-scale-factor=1"):  # fmt: skip
        options.add_argument(arg)
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    d.set_script_timeout(10)
    yield d
    d.quit()


@pytest.fixture(scope="module")
def fig18():
    return cli.build_scenario(
        Namespace(scenario="fig18", agents=None, seed=None, zones=None, start=None, goal=None)
    )


def js(driver, expression):
    return driver.execute_script(f"return {expression};")


def wait_for(driver, expression, timeout=10.0):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        value = js(driver, expression)
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"page never had {expression}")


def open_page(driver, viewer):
    driver.get(viewer.url)
    wait_for(driver, "window.pavnav && pavnav.connected && pavnav.frame !== null && pavnav.drawn > 0")


def screenshot(driver, path=None):
    png = driver.get_screenshot_as_png()
    if path is not None:
        path.write_bytes(png)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def zone_pixels_are_red(driver, scene, image):
    """Each zone's interior point (away from its boundary) is drawn in the zones' red fill."""
    import shapely

    checked = 0
    for ring in scene.zones:
        inner = shapely.Polygon(ring).buffer(-50.0)
        if inner.is_empty:
            continue
        x, y = inner.representative_point().coords[0]
        px, py = (round(v) for v in js(driver, f"pavnav.toScreen({x}, {y})"))
        if (
            not (0 <= px < image.shape[1] and 0 <= py < image.shape[0])
            or js(driver, f"document.elementFromPoint({px}, {py}).id") != "map"
        ):
            continue  # off screen or under the panel
        r, g, b = image[py, px]
        assert r > g + 40 and r > b + 40, (px, py, (r, g, b))
        checked += 1
    return checked


def test_page_loads_and_agents_appear_where_the_simulation_has_them(driver, fig18):
    run = LiveRun(fig18, paused=True)
    with Viewer(run) as viewer:
        open_page(driver, viewer)
        start = fig18.start()
        ids = js(driver, "Array.from(pavnav.frame.ids)")
        pos = np.array(js(driver, "Array.from(pavnav.frame.pos)")).reshape(-1, 2)
        assert ids == start.ids.tolist()
        np.testing.assert_array_equal(pos, start.positions.astype(np.float32))
        image = screenshot(driver)
        assert zone_pixels_are_red(driver, run.scene, image) >= 2
        drawn_dark = visible = 0
        for x, y in start.positions:
            px, py = (round(v) for v in js(driver, f"pavnav.toScreen({x}, {y})"))
            if js(driver, f"document.elementFromPoint({px}, {py}).id") == "map":  # not under the panel
                visible += 1
                patch = image[py - 2 : py + 3, px - 2 : px + 3]
                drawn_dark += bool((patch.sum(axis=2) < 3 * 160).any())  # a grey or coloured agent there
        assert drawn_dark == visible >= 20
        assert js(driver, "document.getElementById('m-flying').textContent") == "30 / 0 of 30"


def test_pause_stops_the_clock_and_play_resumes_it(driver, fig18):
    run = LiveRun(fig18, speed=10.0)
    with Viewer(run) as viewer:
        open_page(driver, viewer)
        wait_for(driver, "pavnav.status.time > 1")
        driver.find_element(By.ID, "play").click()
        wait_for(driver, "pavnav.status.paused")
        time.sleep(0.3)  # the step under way when the pause came (at most one) lands
        t0 = js(driver, "pavnav.status.time")
        text0 = js(driver, "document.getElementById('m-time').textContent")
        time.sleep(0.6)
        assert js(driver, "pavnav.status.time") == t0 == run.snapshot().status["time"]
        assert js(driver, "document.getElementById('m-time').textContent") == text0
        assert zone_pixels_are_red(driver, run.scene, screenshot(driver)) >= 2  # paused: zones drawn
        driver.find_element(By.ID, "step").click()
        wait_for(driver, f"pavnav.frame.time > {t0}")
        assert js(driver, "pavnav.frame.time") == pytest.approx(t0 + fig18.params.dt)
        driver.find_element(By.ID, "play").click()
        wait_for(driver, f"pavnav.status.time > {t0} + 2")
        assert not js(driver, "pavnav.status.paused")
        trails = js(driver, "Array.from(pavnav.trails.values()).map((t) => t.length / 2)")
        assert len(trails) == fig18.start().n and min(trails) >= 2  # a trail behind every PAV
        assert zone_pixels_are_red(driver, run.scene, screenshot(driver)) >= 2  # playing: zones drawn
        driver.find_element(By.ID, "speedmax").click()
        wait_for(driver, "pavnav.status.speed === 'max'")
        assert "active" in driver.find_element(By.ID, "speedmax").get_attribute("class")


def test_clicking_a_pav_follows_it(driver, fig18):
    run = LiveRun(fig18, speed=10.0)
    with Viewer(run) as viewer:
        open_page(driver, viewer)
        driver.find_element(By.ID, "play").click()  # pause, to click a PAV that stays put
        wait_for(driver, "pavnav.status.paused")
        k = 5
        target = int(js(driver, f"pavnav.frame.ids[{k}]"))
        px, py = js(driver, f"pavnav.toScreen(pavnav.frame.pos[{2 * k}], pavnav.frame.pos[{2 * k + 1}])")
        canvas = driver.find_element(By.ID, "map")
        size = canvas.size
        ActionChains(driver).move_to_element_with_offset(
            canvas, int(px - size["width"] / 2), int(py - size["height"] / 2)
        ).click().perform()
        assert wait_for(driver, "pavnav.follow") == target
        clicked = np.array(
            [js(driver, f"pavnav.frame.pos[{2 * k}]"), js(driver, f"pavnav.frame.pos[{2 * k + 1}]")]
        )
        driver.find_element(By.ID, "play").click()
        t0 = js(driver, "pavnav.frame.time")
        wait_for(driver, f"pavnav.frame.time > {t0} + 3")
        driver.find_element(By.ID, "play").click()  # pause: the last frame stays, the view must be on it
        wait_for(driver, "pavnav.status.paused")
        time.sleep(0.2)
        served = decode_frame(run.snapshot().frame)
        where = served.positions[list(served.ids).index(target)].astype(np.float64)
        centre = np.array(js(driver, "[pavnav.view.cx, pavnav.view.cy]"))
        np.testing.assert_array_equal(centre, where)  # the view centre is the PAV's position in the run
        assert np.hypot(*(where - clicked)) > 50.0  # and it has moved since the click
        info = js(driver, "pavnav.followInfo")
        assert info["id"] == target and info["speed"] > 1.0 and info["acceleration"] >= 0.0
        k = list(served.ids).index(target)
        assert info["speed"] == pytest.approx(float(np.hypot(*served.velocities[k])), rel=1e-6)
        assert info["acceleration"] == pytest.approx(float(np.hypot(*served.accelerations[k])), rel=1e-6)
        near = np.hypot(*(served.positions - served.positions[k]).T) < run.scene.flock_radius
        near[k] = False
        assert sorted(info["neighbours"]) == sorted(served.ids[near].tolist())
        assert "speed" in driver.find_element(By.ID, "f-info").text
        image = screenshot(driver, README_SHOT if _update_readme_shot() else None)
        assert zone_pixels_are_red(driver, run.scene, image) >= 1  # following: zones drawn around it
        cx, cy = (round(v) for v in js(driver, "pavnav.toScreen(pavnav.view.cx, pavnav.view.cy)"))
        ring = image[cy - 13 : cy + 14, cx - 13 : cx + 14]
        blue = (ring[..., 2] > 150) & (ring[..., 0] < 90)
        assert blue.sum() > 20  # the followed PAV's ring
        driver.find_element(By.ID, "reset").click()
        assert wait_for(driver, "pavnav.follow === null ? 'reset' : ''") == "reset"


def test_replay_slider_shows_the_saved_frame(driver):
    sc = scenarios.random_traffic(8, n_zones=3, seed=2)
    traj = sc.run(steps=120, save_every=10)
    replay = Replay(traj, scene=Scene.from_scenario(sc), paused=True)
    with Viewer(replay) as viewer:
        open_page(driver, viewer)
        slider = driver.find_element(By.ID, "slider")
        assert slider.get_attribute("max") == str(len(traj.times) - 1)
        slider.send_keys(Keys.RIGHT)
        wait_for(driver, "pavnav.frame.step === 1")
        driver.execute_script(
            "const s = document.getElementById('slider'); s.value = 7; s.dispatchEvent(new Event('input'));"
        )
        wait_for(driver, "pavnav.frame.step === 7")
        alive = ~np.isnan(traj.positions[7, :, 0])
        pos = np.array(js(driver, "Array.from(pavnav.frame.pos)")).reshape(-1, 2)
        np.testing.assert_array_equal(pos, traj.positions[7, alive].astype(np.float32))
        assert js(driver, "pavnav.frame.time") == traj.times[7]
        assert (
            js(driver, "document.getElementById('frameno').textContent") == f"frame 7 / {len(traj.times) - 1}"
        )
        image = screenshot(driver)
        assert zone_pixels_are_red(driver, replay.scene, image) >= 1


def test_a_dropped_connection_and_a_second_tab(driver, fig18):
    run = LiveRun(fig18, speed=10.0)
    with Viewer(run) as viewer:
        open_page(driver, viewer)
        first = driver.current_window_handle
        driver.switch_to.new_window("tab")
        open_page(driver, viewer)
        assert viewer.clients == 2
        wait_for(driver, "pavnav.received > 3")
        seq_second = js(driver, "pavnav.frame.seq")
        driver.close()  # the second tab goes away
        driver.switch_to.window(first)
        end = time.perf_counter() + 5
        while viewer.clients != 1 and time.perf_counter() < end:
            time.sleep(0.05)
        assert viewer.clients == 1
        wait_for(driver, f"pavnav.frame.seq > {seq_second}")  # the first tab still watches the same run
        js(driver, "pavnav.socket().close()")  # the page's connection drops: it reconnects
        wait_for(driver, "!pavnav.connected", timeout=3)
        wait_for(driver, "pavnav.connected", timeout=5)
        seq = js(driver, "pavnav.frame.seq")
        wait_for(driver, f"pavnav.frame.seq > {seq}")
        assert not run.finished and run.error is None


def test_pan_zoom_and_reset(driver, fig18):
    with Viewer(LiveRun(fig18, paused=True)) as viewer:
        open_page(driver, viewer)
        home = js(driver, "[pavnav.view.cx, pavnav.view.cy, pavnav.view.scale]")
        canvas = driver.find_element(By.ID, "map")
        ActionChains(driver).move_to_element_with_offset(canvas, 200, 100).click_and_hold().move_by_offset(
            -60, 40
        ).move_by_offset(-40, 20).release().perform()
        cx, cy, scale = js(driver, "[pavnav.view.cx, pavnav.view.cy, pavnav.view.scale]")
        assert scale == home[2]
        assert cx - home[0] == pytest.approx(100 / scale, rel=0.05)  # dragged 100 px left: view moves right
        assert cy - home[1] == pytest.approx(60 / scale, rel=0.05)  # 60 px down: view moves up
        driver.execute_script(
            "document.getElementById('map').dispatchEvent(new WheelEvent('wheel', "
            "{deltaY: -400, clientX: 640, clientY: 380, bubbles: true, cancelable: true}));"
        )
        assert js(driver, "pavnav.view.scale") == pytest.approx(home[2] * np.exp(0.6), rel=1e-6)
        driver.find_element(By.ID, "reset").click()
        assert js(driver, "[pavnav.view.cx, pavnav.view.cy, pavnav.view.scale]") == pytest.approx(home)


def test_ten_thousand_agents_are_drawn_where_they_are(driver):
    n = 10_000
    side = 100
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), axis=-1).reshape(-1, 2) * 60.0
    q = np.stack([grid, grid + 20.0])
    v = np.full_like(q, 0.0)
    v[..., 0] = 20.0
    traj = flocking.Trajectory(times=np.array([0.0, 1.0]), ids=np.arange(n), positions=q, velocities=v,
                               arrival_times=np.full(n, np.nan), final=flocking.State(q[-1]))  # fmt: skip
    with Viewer(Replay(traj, paused=True)) as viewer:
        open_page(driver, viewer)
        assert js(driver, "pavnav.frame.n") == n
        image = screenshot(driver)
        rng = np.random.default_rng(0)
        hits = tried = 0
        for k in rng.choice(n, 200, replace=False):
            px, py = (round(c) for c in js(driver, f"pavnav.toScreen({q[0, k, 0]}, {q[0, k, 1]})"))
            if js(driver, f"document.elementFromPoint({px}, {py}).id") != "map":
                continue
            tried += 1
            hits += bool((image[py - 1 : py + 2, px - 1 : px + 2].sum(axis=2) < 3 * 160).any())
        assert tried > 100 and hits == tried
