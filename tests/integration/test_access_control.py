"""Tokens: who may write, query, administer and read, against the real service and policy server."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from clients.local_service import LocalPolicyServer, LocalService
from clients.rest import TOKEN_ENV, ApiError, ScanCloudClient, auth_headers
from schemas.api import SurveyCreate
from schemas.frames import encode_frame
from service.auth import DEV_MODE_HEADER
from tests.conftest import REPO

TOKENS = {
    "SCANCLOUD_WRITE_TOKEN": "w" * 24,
    "SCANCLOUD_SQL_TOKEN": "s" * 24,
    "SCANCLOUD_ADMIN_TOKEN": "a" * 24,
}
WRITE, SQL, ADMIN = (TOKENS[k] for k in TOKENS)
SHIPPED_ACTOR = REPO / "scancloud" / "data" / "policy.pt"


def _bearer(token: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"} if token else {}


def _serve(tmp_path: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    """``scancloud serve`` with only ``env``'s SCANCLOUD_* settings (it should refuse)."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SCANCLOUD_")}
    return subprocess.run(
        [sys.executable, "-m", "cli.main", "serve", "--data-dir", str(tmp_path / "d"), *args],
        cwd=REPO,
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


@pytest.mark.parametrize(
    ("env", "says"),
    [
        ({}, "SCANCLOUD_WRITE_TOKEN is the default 'change-me'"),
        ({**TOKENS, "SCANCLOUD_SQL_TOKEN": "short"}, "SCANCLOUD_SQL_TOKEN is shorter than 16"),
        ({**TOKENS, "SCANCLOUD_SQL_TOKEN": WRITE}, "two scopes share one token"),
        ({**TOKENS, "SCANCLOUD_ADMIN_TOKEN": "change-me"}, "SCANCLOUD_ADMIN_TOKEN is the default"),
    ],
)
def test_the_service_refuses_to_start_with_default_or_weak_secrets(
    tmp_path: Path, env: dict[str, str], says: str
) -> None:
    out = _serve(tmp_path, env)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "refusing to start outside dev mode" in out.stdout and says in out.stdout
    assert not (tmp_path / "d" / "scancloud.duckdb").exists()  # nothing was opened


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("guarded")
    svc = LocalService(tmp / "data", log_path=tmp / "service.log", env=TOKENS, dev_mode=False)
    svc.start().wait_ready()
    yield svc
    svc.stop()


def _status(svc, method: str, path: str, token: str | None, **kw) -> httpx.Response:
    return httpx.request(method, svc.url + path, headers=_bearer(token), timeout=10, **kw)


def test_writes_need_the_write_token(guarded, frame_factory) -> None:
    body = {"id": "g1"}
    r = _status(guarded, "POST", "/v1/surveys", None, json=body)
    assert r.status_code == 401 and r.headers["www-authenticate"].startswith("Bearer")
    assert r.json() == {
        "error": "unauthorized",
        "message": "POST /v1/surveys needs a write token: send 'Authorization: Bearer <token>'",
    }
    r = _status(guarded, "POST", "/v1/surveys", "x" * 24, json=body)
    assert r.status_code == 401 and "not one of this service's tokens" in r.json()["message"]
    r = _status(guarded, "POST", "/v1/surveys", SQL, json=body)
    assert r.status_code == 403
    assert (
        r.json()["message"] == "POST /v1/surveys needs the write scope; this token grants read, sql"
    )
    assert _status(guarded, "POST", "/v1/surveys", WRITE, json=body).status_code == 201
    assert _status(guarded, "POST", "/v1/surveys", ADMIN, json={"id": "g2"}).status_code == 201
    frame = encode_frame(frame_factory(survey="g1", n=10))
    headers = {"content-type": "application/vnd.apache.arrow.stream"}
    r = httpx.post(guarded.url + "/v1/frames", content=frame, headers=headers, timeout=10)
    assert r.status_code == 401
    r = httpx.post(
        guarded.url + "/v1/frames", content=frame, headers={**headers, **_bearer(WRITE)}, timeout=10
    )
    assert r.status_code == 201 and r.json()["stored"] == 10
    analysis = {"last_point_id": 0, "n_points": 1}
    assert (
        _status(guarded, "POST", "/v1/surveys/g1/analyses", None, json=analysis).status_code == 401
    )
    assert (
        _status(guarded, "POST", "/v1/surveys/g1/analyses", WRITE, json=analysis).status_code == 201
    )
    rewards = {"rewards": [{"cart": "c1", "step": 0, "reward": 0.1}]}
    assert _status(guarded, "POST", "/v1/surveys/g1/rewards", SQL, json=rewards).status_code == 403


def test_sql_needs_the_sql_token(guarded) -> None:
    sql = {"sql": "SELECT count(*) FROM v_surveys"}
    assert _status(guarded, "POST", "/v1/query", None, json=sql).status_code == 401
    r = _status(guarded, "POST", "/v1/query", WRITE, json=sql)
    assert r.status_code == 403 and "needs the sql scope" in r.json()["message"]
    assert _status(guarded, "POST", "/v1/query", SQL, json=sql).status_code == 200
    assert _status(guarded, "POST", "/v1/query", ADMIN, json=sql).status_code == 200


def test_admin_operations_need_the_admin_token(guarded) -> None:
    for token, status in ((None, 401), (WRITE, 403), (SQL, 403), (ADMIN, 200)):
        assert _status(guarded, "GET", "/v1/admin/settings", token).status_code == status
        assert _status(guarded, "POST", "/v1/admin/checkpoint", token).status_code == status
    shown = _status(guarded, "GET", "/v1/admin/settings", ADMIN).text
    assert all(t not in shown for t in TOKENS.values())  # masked
    assert '"write_token":"**********"' in shown and '"read_token":null' in shown


def test_reads_and_probes_are_open_without_a_read_token(guarded) -> None:
    for path in ("/healthz", "/readyz", "/v1/surveys", "/v1/surveys/g1/points", "/openapi.json"):
        assert _status(guarded, "GET", path, None).status_code == 200, path
    assert _status(guarded, "GET", "/readyz", None).json()["dev_mode"] is False
    assert DEV_MODE_HEADER.lower() not in _status(guarded, "GET", "/v1/surveys", None).headers
    schemes = _status(guarded, "GET", "/openapi.json", None).json()["components"]
    assert "HTTPBearer" in schemes["securitySchemes"]


def test_the_python_client_sends_its_token_or_the_environment_one(guarded, monkeypatch) -> None:
    with ScanCloudClient(guarded.url) as api, pytest.raises(ApiError) as refused:
        api.query("SELECT 1")
    assert refused.value.status == 401
    with ScanCloudClient(guarded.url, token=SQL) as api:
        assert api.query("SELECT 1 AS one").rows == [[1]]
    monkeypatch.setenv(TOKEN_ENV, WRITE)
    assert auth_headers(None) == {"Authorization": f"Bearer {WRITE}"}
    with ScanCloudClient(guarded.url) as api:
        api.create_survey(SurveyCreate(id="from-env"))
        assert api.count_ascans("g1", "c1", 0, 9) == 10  # a read: no SQL token needed
    assert auth_headers("given") == {"Authorization": "Bearer given"}


def test_a_read_token_closes_the_get_routes(tmp_path: Path) -> None:
    env = {**TOKENS, "SCANCLOUD_READ_TOKEN": "r" * 24}
    with LocalService(tmp_path / "d", log_path=tmp_path / "s.log", env=env, dev_mode=False) as svc:
        assert _status(svc, "GET", "/v1/surveys", None).status_code == 401
        assert _status(svc, "GET", "/v1/surveys", "r" * 24).status_code == 200
        assert _status(svc, "GET", "/v1/surveys", WRITE).status_code == 200  # write implies read
        assert _status(svc, "GET", "/viewer", None).status_code == 200  # no data; its calls ask
        assert _status(svc, "POST", "/v1/surveys", "r" * 24, json={"id": "x"}).status_code == 403
        assert _status(svc, "GET", "/readyz", None).status_code == 200  # probes stay open


def test_dev_mode_is_open_and_says_so(service_factory, tmp_path: Path) -> None:
    svc = service_factory()
    r = _status(svc, "POST", "/v1/query", None, json={"sql": "SELECT 1"})
    assert r.status_code == 200 and r.headers[DEV_MODE_HEADER] == "open"
    assert _status(svc, "GET", "/readyz", None).json()["dev_mode"] is True
    assert "DEV MODE: no token is asked" in (tmp_path / "service-0.log").read_text()


def test_the_policy_server_guards_its_reload(tmp_path: Path) -> None:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SCANCLOUD_")}
    refused = subprocess.run(
        [sys.executable, "-m", "cli.main", "policy", "--port", "1"],
        cwd=REPO,
        env=clean,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert refused.returncode == 2
    assert "SCANCLOUD_POLICY_ADMIN_TOKEN is the default" in refused.stdout + refused.stderr
    token = "p" * 24
    env = {"SCANCLOUD_POLICY_ADMIN_TOKEN": token}
    with LocalPolicyServer(SHIPPED_ACTOR, tmp_path / "p.log", env=env, dev_mode=False) as server:
        assert _status(server, "POST", "/v1/policy/reload", None).status_code == 401
        assert _status(server, "POST", "/v1/policy/reload", "q" * 24).status_code == 401
        assert _status(server, "POST", "/v1/policy/reload", token).status_code == 200
        info = _status(server, "GET", "/v1/policy", None).json()  # acting and reading stay open
        obs = [0.0] * info["observation_space"]["shape"][0]
        r = _status(server, "POST", "/v1/policy/act", None, json={"observation": obs})
        assert r.status_code == 200
