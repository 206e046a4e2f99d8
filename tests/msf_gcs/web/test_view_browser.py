"""The browser view in headless Debian Chromium (playwright through ``executable_path``, WebGL by SwiftShader): no
console errors, no request leaves the machine, a WebGL canvas, the expected traces, a live track, a screenshot."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import httpx
import pytest

from msf_gcs.api import create_app
from msf_gcs.api.server import ServiceThread
from msf_gcs.embedded_sim import EmbeddedSim
from msf_gcs.settings import Settings
from tests.msf_gcs.api.helpers import SCENARIOS, scenario_doc, thread_executor

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--headless=new", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
SPEEDUP = 1.0  # a real-time flight outlasts a slow first render on a loaded machine

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="no chromium (make test installs it as root)")


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, int]]:
    folder = tmp_path_factory.mktemp("view")
    with EmbeddedSim(SCENARIOS / "paper-dynamic.json", speedup=SPEEDUP) as sim:
        settings = Settings(db_url=f"sqlite:///{folder / 'view.db'}", vehicles=(sim.vehicle_url,),
                            link_time_scale=1 / SPEEDUP)  # fmt: skip
        with ServiceThread(create_app(settings, executor_factory=thread_executor)) as base:
            deadline = time.monotonic() + 20
            while not httpx.get(f"{base}/v1/vehicles").json()["items"] and time.monotonic() < deadline:
                time.sleep(0.1)
            yield base, httpx.get(f"{base}/v1/vehicles").json()["items"][0]["sysid"]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield instance
        instance.close()


def _open(browser: Any, url: str) -> tuple[Any, list[str], list[str]]:
    page = browser.new_page(viewport={"width": 800, "height": 500})
    errors: list[str] = []
    outside: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def guard(route: Any) -> None:
        host = urlparse(route.request.url).hostname or ""
        if host in ("127.0.0.1", "localhost", "::1") or route.request.url.startswith("data:"):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", guard)
    page.goto(url)
    page.wait_for_function("window.msfView && (window.msfView.ready || window.msfView.error)", timeout=90_000)
    return page, errors, outside


def _pixel_std(path: Path) -> float:
    import matplotlib.image

    return float(matplotlib.image.imread(str(path))[..., :3].std() * 255)


def test_plan_view_draws_obstacles_and_the_three_stages(service: tuple[str, int], browser: Any, tmp_path: Path) -> None:
    base, _ = service
    plan = httpx.post(f"{base}/v1/plans", json={"scenario": scenario_doc("paper-map4")}, timeout=60).json()
    page, errors, outside = _open(browser, f"{base}/view/plans/{plan['id']}")
    view = page.evaluate("window.msfView")
    assert view["error"] is None
    assert view["traces"] == [
        "obstacles: box",
        "grid search",
        "inflection-point corrected",
        "tangent-circle smoothed",
        "start / goal",
    ]  # map4: 500 boxes in one mesh
    webgl = page.evaluate("Array.from(document.querySelectorAll('canvas')).some(c => !!c.getContext('webgl'))")
    assert webgl
    shot = tmp_path / "plan-view.png"
    page.screenshot(path=str(shot), timeout=90_000)
    assert _pixel_std(shot) > 10
    assert (errors, outside) == ([], [])
    page.close()


def test_flight_view_follows_the_live_track(service: tuple[str, int], browser: Any, tmp_path: Path) -> None:
    base, sysid = service
    plan = httpx.post(f"{base}/v1/plans", json={"scenario": scenario_doc("paper-dynamic")}, timeout=60).json()
    flight = httpx.post(f"{base}/v1/flights", json={"vehicle": sysid, "plan_id": plan["id"], "mode": "mission"}).json()
    page, errors, outside = _open(browser, f"{base}/view/flights/{flight['id']}")
    view = page.evaluate("window.msfView")
    assert "moving obstacle dyn-1" in view["traces"] and view["traces"][-1] == "flown"
    page.wait_for_function("window.msfView.live >= 3", timeout=90_000)
    httpx.post(f"{base}/v1/flights/{flight['id']}/abort", timeout=60)  # the stream ends: the page settles
    page.wait_for_function("document.getElementById('status').textContent === 'flight aborted'", timeout=90_000)
    shot = tmp_path / "flight-view.png"
    page.screenshot(path=str(shot), timeout=90_000)
    assert _pixel_std(shot) > 10
    assert (errors, outside) == ([], [])
    page.close()


@pytest.fixture
def offboard_service(tmp_path: Path) -> Iterator[tuple[str, int]]:
    """A vehicle of its own for the offboard flight (real time: the flight outlasts a slow first render)."""
    with EmbeddedSim(SCENARIOS / "paper-dynamic.json", speedup=1.0) as sim:
        settings = Settings(db_url=f"sqlite:///{tmp_path / 'offboard.db'}", vehicles=(sim.vehicle_url,),
                            link_time_scale=1.0)  # fmt: skip
        with ServiceThread(create_app(settings, executor_factory=thread_executor)) as base:
            deadline = time.monotonic() + 20
            while not httpx.get(f"{base}/v1/vehicles").json()["items"] and time.monotonic() < deadline:
                time.sleep(0.1)
            yield base, httpx.get(f"{base}/v1/vehicles").json()["items"][0]["sysid"]


def test_offboard_flight_view_follows_the_track_and_the_moving_obstacles(
    offboard_service: tuple[str, int], browser: Any, tmp_path: Path
) -> None:
    base, sysid = offboard_service
    plan = httpx.post(f"{base}/v1/plans", json={"scenario": scenario_doc("paper-dynamic")}, timeout=60).json()
    flight = httpx.post(
        f"{base}/v1/flights", json={"vehicle": sysid, "plan_id": plan["id"], "mode": "offboard-apf"}
    ).json()
    assert flight["mode"] == "offboard-apf"
    page, errors, outside = _open(browser, f"{base}/view/flights/{flight['id']}")
    view = page.evaluate("window.msfView")
    assert view["traces"][-2:] == ["movers (ADS-B)", "flown"]
    assert "moving obstacle dyn-1" in view["traces"]  # the scenario's motion, beside what ADS-B shows
    page.wait_for_function("window.msfView.live >= 3 && window.msfView.movers >= 1", timeout=90_000)
    shown = page.evaluate(
        "(() => { const t = document.getElementById('view').data.find(d => d.name === 'movers (ADS-B)');"
        " return [t.text, t.x.length]; })()"
    )
    assert shown == [["dyn-1", "dyn-2"], 2]  # both movers, drawn where their ADS-B reports put them
    httpx.post(f"{base}/v1/flights/{flight['id']}/abort", timeout=60)
    page.wait_for_function("document.getElementById('status').textContent === 'flight aborted'", timeout=90_000)
    shot = tmp_path / "offboard-view.png"
    page.screenshot(path=str(shot), timeout=90_000)
    assert _pixel_std(shot) > 10
    assert (errors, outside) == ([], [])
    page.close()
