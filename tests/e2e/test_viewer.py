"""The live 3-D viewer: a real service process, the page in headless Chromium, frames and an
analysis posted over HTTP while the page is open."""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from selenium import webdriver
from selenium.common.exceptions import TimeoutException
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.remote.webdriver import WebDriver
from selenium.webdriver.support.ui import WebDriverWait

from clients.local_service import LocalService
from clients.rest import ScanCloudClient
from schemas.api import AnalysisCreate, RoiBox, SurveyCreate
from schemas.frames import encode_frame
from tests.conftest import make_frame

pytestmark = pytest.mark.e2e
log = logging.getLogger(__name__)

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
MISSING = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.is_file()]
needs_chromium = pytest.mark.skipif(
    bool(MISSING),
    reason=f"headless-browser test needs {' and '.join(MISSING)} "
    "(Debian packages chromium and chromium-driver; `make test` installs them)",
)
SURVEY = "viewer"
WAIT_S = 20.0

# what the page shows, read from its plotly graph divs and DOM
JS_CLOUD = """
const g = document.getElementById('cloud');
if (!g || !g.data) return null;
return {
  points: g.data[0].x.length,
  traces: g.data.map(t => ({name: t.name, type: t.type, n: (t.x || []).length})),
  canvases: g.querySelectorAll('canvas').length,
  webgl: [...g.querySelectorAll('canvas')].some(
    c => !!(c.getContext('webgl2') || c.getContext('webgl'))),
  drawn: Number(document.getElementById('status').dataset.pointsDrawn),
  fetched: Number(document.getElementById('status').dataset.pointsFetched),
  status: document.getElementById('status').textContent,
};
"""
JS_CLASSES = """
const g = document.getElementById('classes');
if (!g || !g.data || !g.data.length || !g.data[0].x.length) return null;
return {x: g.data[0].x, y: g.data[0].y,
        label: document.getElementById('analysis-label').dataset.label || null,
        bars: g.querySelectorAll('.bars .point').length};
"""
JS_BSCAN = """
const img = document.getElementById('bscan-img');
const g = document.getElementById('bscan');
return {natural: [img.naturalWidth, img.naturalHeight], complete: img.complete,
        trace: g && g.data && g.data.length ? g.data[0].type : null,
        images: g ? g.querySelectorAll('image').length : 0};
"""


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LocalService]:
    tmp = tmp_path_factory.mktemp("viewer")
    svc = LocalService(
        tmp / "data",
        log_path=tmp / "service.log",
        env={"SCANCLOUD_INGEST_MAX_LATENCY_MS": "20"},
    )
    svc.start().wait_ready()
    try:
        yield svc
    finally:
        svc.stop()


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[WebDriver]:
    opts = Options()
    opts.binary_location = str(CHROMIUM)
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'chromium'}",
        "--use-angle=swiftshader",  # WebGL on the CPU
        "--enable-unsafe-swiftshader",
        "--window-size=1400,900",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


def _wait(driver: WebDriver, js: str, ok, what: str):
    """Run ``js`` in the page until ``ok(result)``; the last result is in the failure."""
    seen: list = [None]

    def check(d: WebDriver):
        seen[0] = d.execute_script(js)
        return seen[0] if seen[0] is not None and ok(seen[0]) else False

    try:
        return WebDriverWait(driver, WAIT_S, poll_frequency=0.1).until(check)
    except TimeoutException as exc:
        raise AssertionError(f"{what}; the page showed {json.dumps(seen[0])[:2000]}") from exc


def _post(api: ScanCloudClient, cart: str, seq0: int, n: int, y_m: float = 0.0) -> None:
    frame = make_frame(survey=SURVEY, cart=cart, seq0=seq0, n=n, y_m=np.full(n, y_m))
    assert api.post_frame(encode_frame(frame)).stored == n


def test_viewer_serves_its_files_and_plotly_from_the_package(service: LocalService) -> None:
    with httpx.Client(base_url=service.url, timeout=30) as http:
        page = http.get("/viewer", params={"survey": SURVEY})
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert "/viewer/static/plotly.min.js" in page.text and "cdn" not in page.text.lower()
        js = http.get("/viewer/static/plotly.min.js")
        assert js.status_code == 200 and "javascript" in js.headers["content-type"]
        assert js.text.lstrip().startswith("/**\n* plotly.js v")
        assert http.get("/viewer/static/viewer.js").status_code == 200
        assert http.get("/viewer/static/viewer.css").headers["content-type"].startswith("text/css")
        missing = http.get("/viewer/static/nope.js")
        assert missing.status_code == 404
        assert missing.json() == {"error": "not_found", "message": "no viewer file 'nope.js'"}
        assert http.get("/viewer/static/.env").status_code == 404
        assert http.get("/viewer", params={"survey": "a/b"}).status_code == 422


@pytest.fixture
def api(service: LocalService) -> Iterator[ScanCloudClient]:
    with ScanCloudClient(service.url) as client:
        yield client


@needs_chromium
def test_viewer_draws_a_survey_while_it_streams(
    api: ScanCloudClient, service: LocalService, browser: WebDriver, tmp_path: Path
) -> None:
    api.create_survey(SurveyCreate(id=SURVEY, x_max_m=3.0, y_max_m=1.0))
    browser.get(f"{service.url}/viewer?survey={SURVEY}")
    _wait(browser, JS_CLOUD, lambda s: SURVEY in s["status"], "the page never polled the survey")

    # frames stored while the page is open: drawn on the next poll, only new points fetched
    _post(api, "c1", 0, 40)
    _post(api, "c1", 40, 40)
    first = api.stats(SURVEY).points
    assert first > 0
    shown = _wait(
        browser,
        JS_CLOUD,
        lambda s: s["points"] == first and s["drawn"] == first,
        f"the page never drew {first} points",
    )
    assert f"{first:,} points drawn" in shown["status"]
    assert shown["canvases"] >= 1 and shown["webgl"], "no WebGL canvas in the 3-D plot"
    paths = {t["name"]: t["n"] for t in shown["traces"] if t["name"].startswith("path")}
    assert paths.get("path c1", 0) >= 2, shown["traces"]

    _post(api, "c1", 80, 40)
    _post(api, "c2", 0, 60, y_m=0.5)
    second = api.stats(SURVEY).points
    assert second > first
    shown = _wait(
        browser,
        JS_CLOUD,
        lambda s: s["points"] == second and s["drawn"] == second,
        f"the page never grew from {first} to {second} points",
    )
    assert {"path c1", "path c2"} <= {t["name"] for t in shown["traces"]}
    assert shown["fetched"] == second, "the page fetched points it had already"

    api.post_analysis(
        SURVEY,
        AnalysisCreate(
            last_point_id=api.stats(SURVEY).last_point_id,
            n_points=second,
            roi_n_points=12,
            roi_box=RoiBox(
                x_min=0.7, x_max=1.3, y_min=-0.1, y_max=0.1, depth_min=0.3, depth_max=0.5
            ),
            class_probs={"pipe": 0.7, "void": 0.2, "rock": 0.1},
            label="pipe",
        ),
    )
    classes = _wait(browser, JS_CLASSES, lambda c: c["bars"] == 3, "no class-probability bars")
    assert classes["x"] == ["pipe", "void", "rock"] and classes["label"] == "pipe"
    assert classes["y"] == pytest.approx([0.7, 0.2, 0.1])
    roi = _wait(
        browser,
        JS_CLOUD,
        lambda s: "RoI box" in {t["name"] for t in s["traces"]},
        "the RoI box was never drawn",
    )
    inside = next(t for t in roi["traces"] if t["name"].startswith("RoI points"))
    assert inside["n"] > 0  # the synthetic reflector lies in the box

    bscan = _wait(
        browser,
        JS_BSCAN,
        lambda b: b["natural"][0] > 0 and b["trace"] == "image" and b["images"] >= 1,
        "the B-scan PNG never loaded into the plot",
    )
    assert bscan["natural"][1] == 256  # samples per trace of the frames

    shot = tmp_path / "viewer.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
    log.info("viewer screenshot: %s", shot)

    severe = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not severe, severe


@needs_chromium
def test_viewer_of_a_guarded_service_sends_the_token_it_was_given(
    browser: WebDriver, tmp_path: Path
) -> None:
    tokens = {
        "SCANCLOUD_WRITE_TOKEN": "w" * 20,
        "SCANCLOUD_SQL_TOKEN": "s" * 20,
        "SCANCLOUD_ADMIN_TOKEN": "a" * 20,
        "SCANCLOUD_READ_TOKEN": "r" * 20,
    }
    svc = LocalService(tmp_path / "d", log_path=tmp_path / "s.log", env=tokens, dev_mode=False)
    with svc, ScanCloudClient(svc.url, token="w" * 20) as api:
        api.create_survey(SurveyCreate(id=SURVEY, x_max_m=3.0, y_max_m=1.0))
        _post(api, "c1", 0, 60)
        stored = api.stats(SURVEY).points
        assert httpx.get(f"{svc.url}/v1/surveys/{SURVEY}/points").status_code == 401
        browser.get(f"{svc.url}/viewer?survey={SURVEY}#token={'r' * 20}")
        _wait(
            browser,
            JS_CLOUD,
            lambda s: s["points"] == stored and s["drawn"] == stored,
            f"the page never drew the {stored} points with its token",
        )
