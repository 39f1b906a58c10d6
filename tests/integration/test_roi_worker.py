"""The RoI worker against the real service: analyses, rewards per cart step, restarts.

A mechanics test: the classifier is an untrained :class:`scancloud.classifier.SignatureNet` of
the shipped architecture saved to ``tmp_path`` with ``save_checkpoint``, so its labels mean
nothing; what is checked is what the worker posts, when, and that a restart of the service
(SIGKILL) and of the worker neither loses nor repeats an analysis or a reward. The survey is
the simulated cart's (default scene: a metal sphere in dry sand), its frames posted over HTTP.
"""

from __future__ import annotations

import dataclasses
import logging
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from clients.local_service import LocalService
from clients.rest import ScanCloudClient
from scancloud.analysis import SCALAR_NAMES, AnalysisConfig, analysis_config
from scancloud.classifier import ClassifierConfig, SignatureNet, save_checkpoint
from scancloud.medium import DEFAULT_MEDIA
from scancloud.migration import MigrationConfig
from scancloud.scene import default_scene
from schemas.frames import AscanFrame, encode_frame
from tests.conftest import REPO
from workers.roi_worker import (
    TRAIN_COMMAND,
    ClassifierMissingError,
    RoiWorker,
    RoiWorkerSettings,
    default_classifier_path,
)
from workers.simulator import SimulatorSettings, frames, plan, survey_body

ServiceFactory = Callable[..., LocalService]
SURVEY = "roi"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ckpt") / "untrained.pt"
    net = SignatureNet(ClassifierConfig(m=8, in_channels=20, n_scalars=len(SCALAR_NAMES)))
    save_checkpoint(path, net, {"note": "untrained, for the worker's mechanics test"})
    return path


def _cart(cart: str, stacks: int = 4) -> tuple[SimulatorSettings, list[AscanFrame]]:
    settings = SimulatorSettings(
        survey=SURVEY, cart=cart, line_spacing_m=0.2, frame_traces=200, stacks=stacks
    )
    scene = default_scene()
    return settings, list(frames(settings, scene, plan(settings, scene), start_s=1.8e9))


def _post(api: ScanCloudClient, batch: list[AscanFrame]) -> None:
    for frame in batch:
        assert api.post_frame(encode_frame(frame)).stored == frame.n_traces


def _worker(url: str, checkpoint: Path, **settings: float) -> RoiWorker:
    return RoiWorker(
        RoiWorkerSettings(
            **settings,
            service_url=url,
            classifier_path=checkpoint,
            every_points=1,
            every_s=0.0,
            poll_s=0.05,
            backoff_s=0.05,
            backoff_max_s=0.2,
            timeout_s=5.0,
        )
    )


def _row(api: ScanCloudClient, sql: str) -> list:
    return api.query(sql).rows[0]


def _rewards(api: ScanCloudClient) -> list:
    items, cursor = [], None
    while True:
        page = api.rewards(SURVEY, cursor=cursor, limit=100_000)
        items.extend(page.items)
        if (cursor := page.next_cursor) is None:
            return items


def _check_rewards(api: ScanCloudClient, w_amp: float = 1.0) -> None:
    """Every A-scan rewarded once; each reward follows Algorithm 1 from the stored r_sc."""
    ascans = {
        (a.cart, a.seq): a.r_amp
        for a in api.ascans(SURVEY, limit=100_000).items  # one page holds the test's
    }
    rewards = _rewards(api)
    assert {(r.cart, r.step) for r in rewards} == set(ascans)
    assert len(rewards) == len(ascans)
    carried: dict[str, float] = {}
    for r in rewards:  # (cart, step) order
        assert r.seq == r.step
        # cart-2's first 3 frames came without points: rewarded without an analysis
        assert (r.analysis_id is None) == (r.cart == "cart-2" and r.step < 600)
        assert r.r_amp == pytest.approx(ascans[(r.cart, r.step)])
        if r.r_sc is None:  # an ordinary step: w_amp r_amp + C
            assert r.r_roi is None
            assert r.reward == pytest.approx(w_amp * r.r_amp + carried.get(r.cart, 0.0))
        else:  # the analysed step of its analysis
            assert r.r_roi is not None
            assert r.reward == pytest.approx(w_amp * r.r_amp + r.r_sc + r.r_roi)
            carried[r.cart] = r.r_sc


def test_worker_analyses_rewards_and_resumes_after_a_kill(
    service_factory: ServiceFactory, tmp_path: Path, checkpoint: Path, caplog
) -> None:
    caplog.set_level(logging.INFO, logger="workers.roi_worker")
    data = tmp_path / "data"
    svc = service_factory(data)
    settings, cart1 = _cart("cart-1")
    # one shot a trace: its first frames, over clean ground, pick no point (at 4 stacks the
    # threshold falls to h / 2 and the scene's weak clutter shows)
    _, cart2 = _cart("cart-2", stacks=1)
    api = ScanCloudClient(svc.url)
    api.create_survey(survey_body(settings, default_scene()))

    # two analyses over the first half of cart-1's survey (its first frames pick no point)
    worker = _worker(svc.url, checkpoint)
    half = len(cart1) // 2
    _post(api, cart1[:5])
    assert worker.run_once() == 1
    _post(api, cart1[5:half])
    assert worker.run_once() == 1
    stats = api.stats(SURVEY)
    latest = api.latest_analysis(SURVEY)
    assert latest.last_point_id == stats.last_point_id
    assert latest.n_points == stats.points
    assert latest.label is not None and set(latest.class_probs) >= {"none", "sphere"}
    assert latest.roi_box is not None and latest.roi_n_points > 0
    assert set(latest.entropies) == {"x", "y", "depth"}
    assert {"material_probs", "material", "depth_m"} <= set(latest.properties)
    assert _row(api, f"SELECT count(*) FROM rewards WHERE survey_id = '{SURVEY}'") == [stats.traces]
    assert _row(api, f"SELECT count(r_sc) FROM rewards WHERE survey_id = '{SURVEY}'") == [2]
    _check_rewards(api)
    assert any("analysis" in rec.getMessage() for rec in caplog.records)

    # nothing new: nothing posted
    assert worker.run_once() == 0
    assert len(api.analyses(SURVEY).items) == 2

    # the service dies: the loop logs, backs off and keeps going
    svc.stop(kill=True)
    stop = threading.Event()
    loop = threading.Thread(target=worker.run, args=(stop,), daemon=True)
    loop.start()
    stop.wait(0.5)
    assert loop.is_alive()
    stop.set()
    loop.join(5)
    assert not loop.is_alive()
    assert any("unreachable" in rec.getMessage() for rec in caplog.records)
    worker.close()
    api.close()

    # restart on the same data; more points arrive; a fresh worker resumes
    svc = service_factory(data)
    api = ScanCloudClient(svc.url)
    _post(api, cart1[half:])
    with _worker(svc.url, checkpoint, evict_idle_s=0.3) as fresh:
        assert fresh.run_once() == 1
        # a second cart over clean ground: A-scans without points, rewarded as ordinary steps
        _post(api, cart2[:3])
        assert fresh.run_once() == 0
        assert fresh.rewards_posted == len(_rewards(api)) - stats.traces
        # idle: the cloud leaves memory; points of cart-2 bring it back, whole
        time.sleep(0.4)
        assert fresh.run_once() == 0
        assert fresh.states[SURVEY].cloud is None
        _post(api, cart2[3:5])
        assert fresh.run_once() == 1
        assert fresh.run_once() == 0
    n_points, max_id = _row(
        api, f"SELECT count(*), max(id) FROM points WHERE survey_id = '{SURVEY}'"
    )
    n_ascans = _row(api, f"SELECT count(*) FROM ascans WHERE survey_id = '{SURVEY}'")[0]
    assert n_ascans == sum(f.n_traces for f in cart1) + sum(f.n_traces for f in cart2[:5])
    assert _row(
        api,
        f"SELECT count(*), count(DISTINCT last_point_id), max(last_point_id), max(n_points) "
        f"FROM analyses WHERE survey_id = '{SURVEY}'",
    ) == [4, 4, max_id, n_points]
    assert _row(
        api,
        f"SELECT count(*), count(DISTINCT cart || ':' || step), count(r_sc) "
        f"FROM rewards WHERE survey_id = '{SURVEY}'",
    ) == [n_ascans, n_ascans, 4]  # cart-1 analysed 3 times, cart-2 once
    assert _row(
        api,
        f"SELECT count(*) FROM (SELECT cart, min(step) AS lo, max(step) AS hi, count(*) AS n "
        f"FROM rewards WHERE survey_id = '{SURVEY}' GROUP BY cart) WHERE lo = 0 AND n = hi + 1",
    ) == [2]
    _check_rewards(api)  # incl. C carried across the restart from the stored r_sc
    api.close()


def test_a_missing_checkpoint_fails_at_start_naming_it(tmp_path: Path) -> None:
    missing = tmp_path / "nope.pt"
    with pytest.raises(ClassifierMissingError) as err:
        RoiWorker(RoiWorkerSettings(classifier_path=missing))
    assert str(missing) in str(err.value) and TRAIN_COMMAND in str(err.value)
    assert default_classifier_path().parts[-2:] == ("data", "classifier.pt")
    out = subprocess.run(
        [sys.executable, "-m", "cli.main", "roi-worker", "--once", "--checkpoint", str(missing)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 2, out.stdout + out.stderr
    assert TRAIN_COMMAND in " ".join(out.stdout.split())


def test_the_analysis_follows_the_checkpoint_s_training_config() -> None:
    extra = {"analysis": {"max_points": 2048, "m": 6, "roi": {"voxel_m": [0.1, 0.1, 0.05]}}}
    config = analysis_config(extra, m=8)
    assert (config.m, config.max_points, config.roi.voxel_m) == (8, 2048, (0.1, 0.1, 0.05))
    assert analysis_config({}, m=8, max_points=1024).max_points == 1024
    assert analysis_config({}, m=8) == AnalysisConfig()
    # the saved form of a whole config (dataclasses.asdict) comes back whole; the medium is
    # per survey, not the checkpoint's
    saved = dataclasses.asdict(
        AnalysisConfig(
            signature_scope="core",
            rotate_plan=False,
            migration=MigrationConfig(aperture_m=0.4, focus_share=0.5),
            medium=DEFAULT_MEDIA["pavement"],
        )
    )
    back = analysis_config({"analysis": saved}, m=8)
    assert (back.signature_scope, back.rotate_plan, back.medium) == ("core", False, None)
    assert back.migration == MigrationConfig(aperture_m=0.4, focus_share=0.5)
