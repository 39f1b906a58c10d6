"""The Python clients cover every REST endpoint of both apps, each through its typed method.

Every operation of the service's and the policy server's OpenAPI schema is called here through
the client against the real processes; an httpx hook records which route each call reached, and
the test fails when an endpoint has no client method (or a method reaches the wrong route).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from clients.local_service import LocalPolicyServer
from clients.policy import PolicyClient
from clients.rest import ScanCloudClient
from schemas.api import (
    AnalysisCreate,
    AnalysisPage,
    AnalysisPublic,
    AscanMetaPage,
    AscanPublic,
    BscanPublic,
    FrameAccepted,
    PointPage,
    QueryResult,
    RewardIn,
    RewardPage,
    RewardsStored,
    SurveyCreate,
    SurveyPublic,
    SurveyStats,
)
from schemas.frames import encode_frame
from schemas.policy import PolicyPublic, PolicyReloadPublic
from service.api.app import create_app
from service.policy.app import create_policy_app

SHIPPED_ACTOR = Path(__file__).resolve().parents[2] / "scancloud" / "data" / "policy.pt"
BROWSER_PAGES = ("/viewer",)  # HTML for people, not part of the REST API


def _operations(app) -> set[tuple[str, str]]:
    return {
        (method.upper(), path)
        for path, ops in app.openapi()["paths"].items()
        for method in ops
        if not path.startswith(BROWSER_PAGES)
    }


def _template(path: str, templates: set[str]) -> str:
    for t in sorted(templates, key=lambda t: -len(t)):
        if re.fullmatch(re.sub(r"\{[^}]+\}", "[^/]+", t), path):
            return t
    raise AssertionError(f"{path} is no route of the schema")


class _Recorder:
    def __init__(self, http, operations: set[tuple[str, str]]) -> None:
        self.templates = {p for _, p in operations}
        self.seen: set[tuple[str, str]] = set()
        http.event_hooks["request"].append(self._on_request)

    def _on_request(self, request) -> None:
        self.seen.add((request.method, _template(request.url.path, self.templates)))


def _call_all(calls: list[tuple[Callable[[], object], type | None]]) -> None:
    for call, expected in calls:
        out = call()
        if expected is not None:
            assert isinstance(out, expected), (call, type(out))


def test_the_rest_client_reaches_every_service_endpoint(service_factory, frame_factory) -> None:
    svc = service_factory()
    operations = _operations(create_app())
    with ScanCloudClient(svc.url) as api:
        rec = _Recorder(api.http, operations)
        frame = frame_factory(seq0=0, n=40)
        _call_all(
            [
                (api.health, dict),
                (api.ready, bool),
                (api.metrics, str),
                (lambda: api.create_survey(SurveyCreate(id="s1")), SurveyPublic),
                (api.surveys, list),
                (lambda: api.survey("s1"), SurveyPublic),
                (lambda: api.post_frame(encode_frame(frame)), FrameAccepted),
                (lambda: api.stats("s1"), SurveyStats),
                (lambda: api.points("s1"), PointPage),
                (lambda: api.ascan("s1", "c1", 3), AscanPublic),
                (lambda: api.bscan("s1", "c1", 0, 39), BscanPublic),
                (lambda: api.bscan_png("s1", "c1", 0, 39), bytes),
                (lambda: api.ascans("s1"), AscanMetaPage),
                (
                    lambda: api.post_analysis("s1", AnalysisCreate(last_point_id=0, n_points=1)),
                    AnalysisPublic,
                ),
                (lambda: api.analyses("s1"), AnalysisPage),
                (lambda: api.latest_analysis("s1"), AnalysisPublic),
                (
                    lambda: api.post_rewards("s1", [RewardIn(cart="c1", step=0, reward=0.5)]),
                    RewardsStored,
                ),
                (lambda: api.rewards("s1"), RewardPage),
                (lambda: api.query("SELECT 1 AS one"), QueryResult),
                (api.admin_settings, dict),
                (api.checkpoint, dict),
            ]
        )
        table, _ = api.points_table("s1")
        assert table.num_rows == api.stats("s1").points
        assert api.count_ascans("s1", "c1", 0, 39) == 40
        assert api.count_ascans("s1", "c1", 10, 100) == 30
        assert np.array_equal(np.asarray(api.ascan("s1", "c1", 3).samples), frame.samples[3])
    missing = operations - rec.seen
    assert not missing, f"endpoints without a client method: {sorted(missing)}"


@pytest.mark.timeout(120)
def test_the_policy_client_reaches_every_policy_endpoint(tmp_path: Path) -> None:
    operations = _operations(create_policy_app())
    with (
        LocalPolicyServer(SHIPPED_ACTOR, tmp_path / "policy.log") as server,
        PolicyClient(server.url) as client,
    ):
        rec = _Recorder(client.http, operations)
        info = client.info()
        assert isinstance(info, PolicyPublic)
        n_obs = info.observation_space.shape[0]
        action, version = client.act(np.zeros(n_obs))
        assert action.shape == tuple(info.action_space.shape) and version == info.model_version
        actions, _ = client.act_batch(np.zeros((3, n_obs)))
        assert actions.shape == (3, *info.action_space.shape)
        assert np.allclose(actions[0], action)
        reloaded = client.reload()
        assert isinstance(reloaded, PolicyReloadPublic)
        assert reloaded.previous_version == info.model_version
        assert client.health()["status"] == "ok"
        assert client.ready()
    missing = operations - rec.seen
    assert not missing, f"endpoints without a client method: {sorted(missing)}"
