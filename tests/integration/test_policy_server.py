"""The policy server: a real process (uvicorn on loopback) serving DDPG checkpoints made here."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import numpy as np
import pytest
import torch
from gymnasium import spaces

from clients.local_service import LocalPolicyServer
from scancloud.ddpg import DDPGAgent, DDPGConfig
from scancloud.frontier import FrontierConfig, FrontierSurvey
from scancloud.observation import ObservationConfig, observation_bounds, observation_layout
from scancloud.survey_training import FRONTIER_BASE
from tests.actors import residual_config

OBS_DIM = 160
MAX_BATCH = 64
POLL_S = 0.2


@dataclass
class Served:
    http: httpx.Client
    tmp: Path
    serving: Path  # the checkpoint the server starts on (a copy of a.pt)
    a: Path
    b: Path
    bad: Path
    low: np.ndarray
    high: np.ndarray

    def version(self, path: Path) -> str:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:12]

    def act(self, obs: np.ndarray) -> dict:
        r = self.http.post("/v1/policy/act", json={"observation": obs.tolist()})
        assert r.status_code == 200, r.text
        return r.json()

    def now_serving(self) -> str:
        return self.http.get("/v1/policy").json()["model_version"]


def make_checkpoint(path: Path, seed: int) -> Path:
    low, high = observation_bounds(ObservationConfig())
    DDPGAgent(
        DDPGConfig(hidden=(64, 64), device="cpu"),
        spaces.Box(low, high, dtype=np.float32),
        spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
        seed=seed,
    ).save(path)
    return path


def agent(path: Path) -> DDPGAgent:
    return DDPGAgent.load(path, device="cpu", actor_only=True)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    tmp = tmp_path_factory.mktemp("policy")
    a, b = make_checkpoint(tmp / "a.pt", 0), make_checkpoint(tmp / "b.pt", 1)
    serving = tmp / "serving.pt"
    shutil.copyfile(a, serving)
    bad = tmp / "bad.pt"
    bad.write_text("this is not a checkpoint\n")
    env = {
        "SCANCLOUD_POLICY_MAX_BATCH": str(MAX_BATCH),
        "SCANCLOUD_POLICY_RELOAD_POLL_S": str(POLL_S),
    }
    server = LocalPolicyServer(serving, tmp / "policy.log", env=env).start()
    try:
        server.wait_ready()
        with httpx.Client(base_url=server.url, timeout=10.0) as http:
            low, high = observation_bounds(ObservationConfig())
            yield Served(http, tmp, serving, a, b, bad, low, high)
    finally:
        server.stop()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def _obs(s: Served, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    shape = (s.low.size,) if n is None else (n, s.low.size)
    return rng.uniform(s.low, s.high, shape).astype(np.float32)


@pytest.fixture
def back_to_serving(served: Served) -> Iterator[None]:
    """Whatever a test reloads, the next one finds the server on its first checkpoint."""
    yield
    r = served.http.post("/v1/policy/reload", json={"path": str(served.serving)})
    assert r.status_code == 200, r.text


def test_info_shows_the_checkpoint_spaces_and_layout(served: Served) -> None:
    info = served.http.get("/v1/policy").json()
    sha = hashlib.sha256(served.serving.read_bytes()).hexdigest()
    assert info["sha256"] == sha and info["model_version"] == sha[:12]
    assert info["checkpoint"] == str(served.serving.resolve())
    assert info["device"] == "cpu" and info["torch_threads"] == 1 and info["hidden"] == [64, 64]
    assert info["max_batch"] == MAX_BATCH and "0.2 s" in info["auto_reload"]
    assert info["observation_space"]["shape"] == [OBS_DIM]
    assert np.array_equal(info["observation_space"]["low"], served.low)
    assert np.array_equal(info["observation_space"]["high"], served.high)
    assert info["action_space"] == {"shape": [3], "low": [-1.0] * 3, "high": [1.0] * 3}
    layout = observation_layout(ObservationConfig())
    assert [(p["name"], p["start"], p["stop"]) for p in info["observation_layout"]] == [
        (name, s.start, s.stop) for name, s in layout.items()
    ]
    assert served.http.get("/v1/health").json() == {"status": "ok"}
    assert served.http.get("/readyz").json()["model_version"] == sha[:12]
    assert "/v1/policy/act" in served.http.get("/openapi.json").json()["paths"]


def test_act_for_one_and_for_a_batch_matches_the_agent(
    served: Served, rng: np.random.Generator
) -> None:
    ref = agent(served.a)
    obs = _obs(served, rng)
    one = served.act(obs)
    assert one["model_version"] == served.version(served.a)
    assert np.allclose(one["action"], ref.act(obs), atol=1e-6)
    batch = _obs(served, rng, 8)
    batch[0] *= 3.0  # beyond the bounds: allowed, the actor's business
    r = served.http.post("/v1/policy/act", json={"observations": batch.tolist()})
    assert r.status_code == 200, r.text
    actions = np.asarray(r.json()["actions"])
    assert actions.shape == (8, 3) and r.json()["model_version"] == one["model_version"]
    assert np.allclose(actions, [ref.act(o) for o in batch], atol=1e-6)
    assert np.all(np.abs(actions) <= 1.0)


def _nan_at(i: int) -> list[float]:
    values = [0.0] * OBS_DIM
    values[i] = float("nan")
    return values


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({"observation": [0.5] * 12}, "observation has 12 values, the model expects 160"),
        ({"observation": _nan_at(5)}, "observation[5] is nan; observation values must be finite"),
        (
            {"observations": [[0.0] * OBS_DIM, [0.0] * 9 + [float("inf")] + [0.0] * 150]},
            "observations[1][9] is inf",
        ),
        ({"observation": ["a"] * OBS_DIM}, "observation[0] is not a number (got 'a')"),
        (
            {"observation": [0.0] * OBS_DIM, "observations": [[0.0] * OBS_DIM]},
            "either observation or observations, not both",
        ),
        ({}, "the body needs observation (a list of numbers) or observations"),
        ({"observations": []}, "observations is empty; send 1 to 64 observations"),
        (
            {"observations": [[0.0] * OBS_DIM] * (MAX_BATCH + 1)},
            "observations holds 65 observations, at most 64 per request",
        ),
        (
            {"observations": [[0.0] * OBS_DIM, [0.0] * 3]},
            "observations[1] has 3 values, the model expects 160",
        ),
        ({"observation": [0.0] * OBS_DIM, "x": 1}, "unknown field 'x'"),
        ("{not json", "the body is not valid JSON"),
        (
            '{"observation": [' + " " * 700_000 + "]}",
            "the body is larger than the 656,384 bytes that 64 observations of 160 values",
        ),
    ],
    ids=[
        "wrong-length",
        "nan",
        "inf-in-batch",
        "strings",
        "both",
        "neither",
        "empty-batch",
        "too-big",
        "ragged",
        "unknown-field",
        "not-json",
        "too-many-bytes",
    ],
)
def test_bad_observations_are_422_saying_what_was_wrong(
    served: Served, body: object, message: str
) -> None:
    content = body if isinstance(body, str) else json.dumps(body)  # NaN and Infinity as tokens
    r = served.http.post(
        "/v1/policy/act", content=content, headers={"content-type": "application/json"}
    )
    assert r.status_code == 422
    assert r.json()["error"] == "bad_observation"
    assert message in r.json()["message"]


@pytest.mark.usefixtures("back_to_serving")
def test_reload_to_a_second_checkpoint_changes_version_and_actions(
    served: Served, rng: np.random.Generator
) -> None:
    obs = _obs(served, rng)
    before = served.act(obs)
    r = served.http.post("/v1/policy/reload", json={"path": str(served.b)})
    assert r.status_code == 200, r.text
    assert r.json()["previous_version"] == before["model_version"]
    assert r.json()["model_version"] == served.version(served.b) != before["model_version"]
    after = served.act(obs)
    assert after["model_version"] == served.version(served.b)
    assert np.allclose(after["action"], agent(served.b).act(obs), atol=1e-6)
    assert not np.allclose(after["action"], before["action"], atol=1e-6)
    # no body: the current file again
    r = served.http.post("/v1/policy/reload")
    assert r.status_code == 200 and r.json()["model_version"] == served.version(served.b)


def test_reload_of_a_bad_file_keeps_the_old_model_serving(
    served: Served, rng: np.random.Generator
) -> None:
    version = served.now_serving()
    r = served.http.post("/v1/policy/reload", json={"path": str(served.bad)})
    assert r.status_code == 422 and r.json()["error"] == "bad_checkpoint"
    assert str(served.bad) in r.json()["message"]
    assert "not a DDPG actor checkpoint" in r.json()["message"]
    missing = served.tmp / "missing.pt"
    r = served.http.post("/v1/policy/reload", json={"path": str(missing)})
    assert r.status_code == 422 and r.json()["error"] == "checkpoint_missing"
    assert str(missing) in r.json()["message"] and "scancloud train" in r.json()["message"]
    assert served.now_serving() == version
    assert served.act(_obs(served, rng))["model_version"] == version


@pytest.mark.usefixtures("back_to_serving")
def test_requests_in_flight_during_reloads_all_succeed(
    served: Served, rng: np.random.Generator
) -> None:
    obs = _obs(served, rng)
    expected = {served.version(p): agent(p).act(obs) for p in (served.a, served.b)}
    results: list[tuple[int, dict | str]] = []
    stop = threading.Event()

    def fire() -> None:
        with httpx.Client(base_url=served.http.base_url, timeout=10.0) as http:
            while not stop.is_set():
                try:
                    r = http.post("/v1/policy/act", json={"observation": obs.tolist()})
                    results.append((r.status_code, r.json()))
                except httpx.HTTPError as exc:
                    results.append((0, repr(exc)))

    firing = threading.Thread(target=fire)
    firing.start()
    try:
        for path in (served.b, served.a, served.b, served.a, served.b):
            time.sleep(0.05)
            r = served.http.post("/v1/policy/reload", json={"path": str(path)})
            assert r.status_code == 200, r.text
        time.sleep(0.05)
    finally:
        stop.set()
        firing.join(10)
    failures = [res for res in results if res[0] != 200]
    assert not failures and len(results) > 20
    versions = {body["model_version"] for _, body in results}
    assert versions == set(expected)
    for _, body in results:  # each answer came from the model it names
        assert np.allclose(body["action"], expected[body["model_version"]], atol=1e-6)


@pytest.mark.usefixtures("back_to_serving")
def test_a_changed_checkpoint_file_is_reloaded_and_a_broken_one_ignored(
    served: Served, rng: np.random.Generator
) -> None:
    watched = served.tmp / "watched.pt"
    shutil.copyfile(served.a, watched)
    assert served.http.post("/v1/policy/reload", json={"path": str(watched)}).status_code == 200
    shutil.copyfile(served.b, watched.with_name("next.pt"))
    os.replace(watched.with_name("next.pt"), watched)  # as DDPGAgent.save writes it
    want = served.version(served.b)
    deadline = time.monotonic() + 10 * POLL_S + 5
    while served.now_serving() != want and time.monotonic() < deadline:
        time.sleep(POLL_S / 2)
    assert served.now_serving() == want
    watched.write_bytes(b"half a file")  # in place, not loadable
    time.sleep(3 * POLL_S)
    assert served.now_serving() == want
    assert served.act(_obs(served, rng))["model_version"] == want


def test_a_missing_checkpoint_stops_the_server_at_start(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    missing = tmp_path / "nope" / "policy.pt"
    env = {
        **os.environ,
        "SCANCLOUD_POLICY_CHECKPOINT": str(missing),
        "SCANCLOUD_POLICY_DEV_MODE": "true",  # the checkpoint is what this test is about
    }
    done = subprocess.run(
        [sys.executable, "-m", "service.policy.main"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    assert str(missing) in done.stderr and "scancloud train" in done.stderr

    import typer

    from cli.policy import policy_command

    with pytest.raises(typer.Exit) as exc:
        policy_command(missing, "127.0.0.1", 0, "cpu", 1, dev=True)
    assert exc.value.exit_code == 2
    err = capsys.readouterr().err
    assert str(missing) in err.replace("\n", "") and "scancloud train" in err


def test_a_residual_actor_is_served_with_its_base(
    served: Served, rng: np.random.Generator, back_to_serving: None
) -> None:
    low, high = observation_bounds(ObservationConfig())
    cfg = residual_config()
    path = served.tmp / "residual.pt"
    DDPGAgent(
        cfg,
        spaces.Box(low, high, dtype=np.float32),
        spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
        seed=2,
    ).save(path, actor_only=True)
    r = served.http.post("/v1/policy/reload", json={"path": str(path)})
    assert r.status_code == 200, r.text
    info = served.http.get("/v1/policy").json()
    assert info["base_policy"] == FRONTIER_BASE and info["residual_scale"] == [0.0, 0.5, 0.5]
    assert info["base_args"]["distance_offset"] == FrontierConfig().distance_offset
    obs = _obs(served, rng, 8)
    r = served.http.post("/v1/policy/act", json={"observations": obs.tolist()})
    assert r.status_code == 200, r.text
    actions = np.asarray(r.json()["actions"])
    np.testing.assert_allclose(actions, [agent(path).act(o) for o in obs], atol=1e-6)
    # the heading is the frontier survey's alone (scale 0)
    survey = FrontierSurvey(FrontierConfig())
    with torch.no_grad():
        np.testing.assert_array_equal(actions[:, 0], survey(torch.as_tensor(obs)).numpy()[:, 0])
