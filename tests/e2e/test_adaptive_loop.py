"""End to end: the closed loop. Service, policy server, RoI worker and the adaptive cart, each
a real process on loopback; every move is the policy server's, the rewards are stored."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
from gymnasium import spaces

from clients.local_service import LocalPolicyServer
from clients.policy import PolicyClient
from clients.rest import ScanCloudClient
from scancloud.ddpg import DDPGAgent
from scancloud.env import EnvConfig, decode_action, on_survey_line
from scancloud.observation import observation_bounds
from tests.actors import residual_config
from tests.conftest import REPO

pytestmark = pytest.mark.e2e

SURVEY = "adaptive-e2e"
STEPS = 20


def _actor(path) -> None:
    """An untrained residual actor on the frontier survey, as the shipped one is: its headings
    are the survey's, along x on the lines (recording) and along y between them (transit)."""
    low, high = observation_bounds(EnvConfig().observation)
    obs = spaces.Box(low, high, dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, (3,), np.float32)
    DDPGAgent(residual_config(), obs, act, seed=3).save(path)


def test_live_loop_moves_by_the_policy_and_stores_rewards(service_factory, tmp_path) -> None:
    svc = service_factory(tmp_path / "data")
    ckpt = tmp_path / "actor.pt"
    _actor(ckpt)
    policy = LocalPolicyServer(ckpt, tmp_path / "policy.log").start()
    worker = None
    try:
        policy.wait_ready()
        with PolicyClient(policy.url) as client:
            version = client.info().model_version
        worker = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "cli.main",
                "roi-worker",
                "--url",
                svc.url,
                "--survey",
                SURVEY,
                "--every-points",
                "200",
                "--every-s",
                "0.5",
            ],
            cwd=REPO,
            stdout=(tmp_path / "worker.log").open("wb"),
            stderr=subprocess.STDOUT,
        )
        report_path = tmp_path / "moves.json"
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "cli.main",
                "cart",
                "--survey",
                SURVEY,
                "--max-steps",
                str(STEPS),
                "--url",
                svc.url,
                "--policy-url",
                policy.url,
                "--zenoh-connect",
                svc.zenoh_endpoint,
                "--report",
                str(report_path),
            ],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=240,
            check=False,
        )
        assert out.returncode == 0, out.stdout + out.stderr + svc.log_tail()
        report = json.loads(report_path.read_text())
        moves = report["moves"]
        assert 1 <= len(moves) <= STEPS and report["ascans"] > 0
        # every move was the policy server's: its model, and the stored A-scans follow it
        assert {m["model_version"] for m in moves} == {version}
        cfg = EnvConfig()
        with ScanCloudClient(svc.url) as api:
            stats = api.stats(SURVEY)
            assert stats.traces == report["ascans"] == sum(m["ascans"] for m in moves)
            for m in moves:
                heading, _, stacks = decode_action(m["action"], cfg)
                # the environment's recording rule: nothing recorded in transit
                assert (m["ascans"] > 0) == on_survey_line(heading, cfg)
                if not m["ascans"]:
                    continue
                last = api.ascan(SURVEY, "cart-1", m["first_seq"] + m["ascans"] - 1)
                assert (last.x_m, last.y_m) == pytest.approx(tuple(m["end_m"]), abs=1e-6)
                assert last.stacks == stacks == m["stacks"]
                assert math.remainder(last.heading_rad - heading, 2 * math.pi) == (
                    pytest.approx(0.0, abs=1e-5)
                )
            # the worker analysed the survey and stored a reward per A-scan it covered
            deadline = time.monotonic() + 60
            rewards = []
            while time.monotonic() < deadline:
                rewards = api.rewards(SURVEY, limit=1000).items
                latest = api.latest_analysis(SURVEY)
                if (
                    rewards
                    and latest is not None
                    and latest.last_point_id >= (stats.last_point_id or 0)
                ):
                    break
                time.sleep(0.5)
            assert rewards, (tmp_path / "worker.log").read_text()[-3000:]
            assert all(np.isfinite(r.reward) for r in rewards)
            assert api.latest_analysis(SURVEY).class_probs is not None
    finally:
        if worker is not None:
            worker.terminate()
            worker.wait(30)
        policy.stop()
