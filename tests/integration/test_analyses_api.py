"""Analyses, rewards and the A-scan index over the REST API of a real service process."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from clients.local_service import LocalService
from clients.rest import ApiError, ScanCloudClient
from schemas.api import AnalysisCreate, AnalysisPublic, RewardIn, RoiBox, SurveyCreate
from schemas.frames import encode_frame
from tests.conftest import make_frame

ServiceFactory = Callable[..., LocalService]


def _analysis(last_point_id: int, rewards: list[RewardIn] | None = None) -> AnalysisCreate:
    return AnalysisCreate(
        last_point_id=last_point_id,
        n_points=1000 + last_point_id,
        roi_n_points=120,
        roi_box=RoiBox(x_min=0.5, x_max=1.5, y_min=-0.2, y_max=0.2, depth_min=0.3, depth_max=0.5),
        thresholds={"x": [0.6, 1.4], "depth": [0.31, 0.48]},
        entropies={"x": [0.9, 0.5, None], "depth": [0.7]},
        volume_m3=0.0123,
        class_probs={"pipe": 0.8, "void": 0.15, "rock": 0.05},
        label="pipe",
        class_entropy=0.61,
        r_roi=0.4,
        r_sc=-0.1,
        properties={"materials": {"pvc": 0.7, "steel": 0.3}, "depth_m": 0.4, "size_m": 0.1},
        rewards=rewards or [],
    )


def _rewards(cart: str, steps: range, base: float = 0.0) -> list[RewardIn]:
    return [
        RewardIn(cart=cart, step=s, seq=10 * s, r_amp=0.1, r_roi=0.2, r_sc=None, reward=base + s)
        for s in steps
    ]


@pytest.fixture
def served(service_factory: ServiceFactory) -> tuple[LocalService, ScanCloudClient]:
    svc = service_factory()
    api = ScanCloudClient(svc.url)
    api.create_survey(SurveyCreate(id="s1", x_max_m=5, y_max_m=5))
    yield svc, api
    api.close()


def _post_raw(api: ScanCloudClient, url: str, body: dict) -> httpx.Response:
    """POST JSON with NaN / Infinity written as Python's json writes them (httpx refuses)."""
    return api.http.post(
        url, content=json.dumps(body), headers={"content-type": "application/json"}
    )


def _count(api: ScanCloudClient, table: str) -> int:
    return api.query(f"SELECT count(*) FROM {table}").rows[0][0]


def test_analysis_round_trip_with_rewards(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    body = _analysis(500, _rewards("c1", range(3)))
    stored = api.post_analysis("s1", body)
    assert stored.id >= 1 and stored.survey_id == "s1" and stored.created_at is not None
    sent = body.model_dump(exclude={"rewards"})
    assert stored.model_dump(include=set(sent)) == sent
    assert api.latest_analysis("s1") == stored
    assert api.analyses("s1").items == [stored]
    page = api.rewards("s1", cart="c1")
    assert [(r.cart, r.step, r.reward) for r in page.items] == [
        ("c1", s, float(s)) for s in range(3)
    ]
    assert {r.analysis_id for r in page.items} == {stored.id}
    assert page.items[0].r_sc is None and page.items[0].seq == 0 and page.next_cursor is None
    # the analysis and its rewards are visible to SQL (and the stable views)
    assert _count(api, "analyses") == 1 and _count(api, "rewards") == 3
    res = api.query("SELECT analysis_id, n_rewards, label FROM v_analyses")
    assert res.rows == [[stored.id, 3, "pipe"]]


def test_reposting_an_analysis_is_idempotent(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    body = _analysis(700, _rewards("c1", range(5)))
    first = api.http.post("/v1/surveys/s1/analyses", json=body.model_dump(mode="json"))
    assert first.status_code == 201
    # the same last_point_id again (a worker restarted, an answer was lost), even with other
    # content and more rewards: the stored analysis comes back and nothing is added
    changed = _analysis(700, _rewards("c1", range(8), base=100.0))
    changed.label = "void"
    again = api.http.post("/v1/surveys/s1/analyses", json=changed.model_dump(mode="json"))
    assert again.status_code == 200
    assert again.json() == first.json()
    assert api.post_analysis("s1", body).id == first.json()["id"]
    assert len(api.analyses("s1").items) == 1
    assert _count(api, "analyses") == 1 and _count(api, "rewards") == 5
    assert [r.reward for r in api.rewards("s1").items] == [0.0, 1.0, 2.0, 3.0, 4.0]
    # a new analysis whose rewards overlap stored steps: those are ignored, not an error
    second = api.post_analysis("s1", _analysis(900, _rewards("c1", range(3, 7), base=50.0)))
    assert second.id > first.json()["id"]
    rewards = api.rewards("s1").items
    assert [r.step for r in rewards] == list(range(7))
    assert [r.reward for r in rewards][3:] == [3.0, 4.0, 55.0, 56.0]
    assert [r.analysis_id for r in rewards][4:] == [first.json()["id"], second.id, second.id]


def test_concurrent_reposts_store_one_analysis(
    served: tuple[LocalService, ScanCloudClient],
) -> None:
    _, api = served
    body = _analysis(42, _rewards("c1", range(4))).model_dump(mode="json")

    def post(_: int) -> tuple[int, int]:
        with httpx.Client(base_url=api.http.base_url, timeout=30) as http:
            r = http.post("/v1/surveys/s1/analyses", json=body)
            return r.status_code, r.json()["id"]

    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(post, range(16)))
    assert sorted(code for code, _ in answers) == [200] * 15 + [201]
    assert len({i for _, i in answers}) == 1
    assert _count(api, "analyses") == 1 and _count(api, "rewards") == 4


def test_rewards_batch_counts_duplicates(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    got = api.post_rewards("s1", _rewards("c1", range(4)) + _rewards("c2", range(2)))
    assert (got.stored, got.duplicates) == (6, 0)
    repeated = _rewards("c1", range(2, 6), base=9.0) + _rewards("c1", range(5, 6))
    got = api.post_rewards("s1", repeated)
    assert (got.stored, got.duplicates) == (2, 3)  # steps 4, 5 new; 2, 3 stored; 5 twice
    assert _count(api, "rewards") == 8
    assert api.rewards("s1", cart="c1", after_step=3).items[0].reward == 13.0
    assert {r.analysis_id for r in api.rewards("s1").items} == {None}


def test_rewards_listing_by_cart_after_step_and_cursor(
    served: tuple[LocalService, ScanCloudClient],
) -> None:
    _, api = served
    api.post_rewards("s1", _rewards("c2", range(5)) + _rewards("c1", range(5)))
    everything = [(r.cart, r.step) for r in api.rewards("s1").items]
    assert everything == [("c1", s) for s in range(5)] + [("c2", s) for s in range(5)]
    assert [r.step for r in api.rewards("s1", cart="c2", after_step=2).items] == [3, 4]
    assert [(r.cart, r.step) for r in api.rewards("s1", after_step=3).items] == [
        ("c1", 4),
        ("c2", 4),
    ]
    pages, cursor = [], None
    while True:
        page = api.rewards("s1", cursor=cursor, limit=3)
        pages.extend((r.cart, r.step) for r in page.items)
        cursor = page.next_cursor
        if cursor is None:
            break
    assert pages == everything
    r = api.http.get("/v1/surveys/s1/rewards", params={"cursor": "c1"})
    assert r.status_code == 400 and "cursor" in r.json()["message"]
    r = api.http.get("/v1/surveys/s1/rewards", params={"cart": "bad/cart"})
    assert r.status_code == 422 and "cart" in r.json()["message"]


def test_latest_and_pagination_after_id(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    assert api.latest_analysis("s1") is None
    r = api.http.get("/v1/surveys/s1/analyses/latest")
    assert r.status_code == 404
    assert r.json()["error"] == "not_found" and "no analysis" in r.json()["message"]
    ids = [api.post_analysis("s1", _analysis(100 * i)).id for i in range(1, 8)]
    assert ids == sorted(ids) and len(set(ids)) == 7
    assert api.latest_analysis("s1").last_point_id == 700
    pages, after = [], 0
    while True:
        page = api.analyses("s1", after_id=after, limit=3)
        pages.extend(a.id for a in page.items)
        if page.next_cursor is None:
            break
        after = page.next_cursor
    assert pages == ids
    assert [a.id for a in api.analyses("s1", after_id=ids[4]).items] == ids[5:]
    r = api.http.get("/v1/surveys/s1/analyses", params={"limit": 100_000})
    assert r.status_code == 422 and "limit" in r.json()["message"]


def test_unknown_survey_is_404(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    for method, url, kw in [
        ("POST", "/v1/surveys/nope/analyses", {"json": _analysis(1).model_dump(mode="json")}),
        ("GET", "/v1/surveys/nope/analyses", {}),
        ("GET", "/v1/surveys/nope/analyses/latest", {}),
        ("POST", "/v1/surveys/nope/rewards", {"json": {"rewards": []}}),
        ("GET", "/v1/surveys/nope/rewards", {}),
        ("GET", "/v1/surveys/nope/ascans", {}),
    ]:
        r = api.http.request(method, url, **kw)
        assert r.status_code == 404, (method, url)
        assert r.json() == {"error": "not_found", "message": "survey 'nope' does not exist"}
    with pytest.raises(ApiError) as exc:
        api.latest_analysis("nope")
    assert exc.value.status == 404 and "nope" in exc.value.message


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"volume_m3": math.nan}, "volume_m3"),
        ({"volume_m3": math.inf}, "volume_m3"),
        ({"volume_m3": -1.0}, "volume_m3"),
        ({"class_probs": {"pipe": 1.5}}, "class_probs"),
        ({"class_probs": {"pipe": -0.1}}, "class_probs"),
        ({"entropies": {"x": [0.5, math.nan]}}, "entropies"),
        ({"thresholds": {"x": [0.5]}}, "thresholds"),
        ({"properties": {"depth_m": math.inf}}, "properties"),
        ({"roi_box": {**_analysis(1).roi_box.model_dump(), "x_min": 3.0}}, "roi_box"),
        ({"last_point_id": -1}, "last_point_id"),
        ({"rewards": [{"cart": "bad/cart", "step": 0, "reward": 1.0}]}, "cart"),
        ({"rewards": [{"cart": "c1", "step": -1, "reward": 1.0}]}, "step"),
        ({"rewards": [{"cart": "c1", "step": 0, "reward": math.nan}]}, "reward"),
        ({"unknown_field": 1}, "unknown_field"),
    ],
)
def test_invalid_analyses_are_422_naming_the_field(
    served: tuple[LocalService, ScanCloudClient], change: dict, field: str
) -> None:
    _, api = served
    body = {**_analysis(1).model_dump(mode="json"), **change}
    r = _post_raw(api, "/v1/surveys/s1/analyses", body)
    assert r.status_code == 422, r.text
    assert r.json()["error"] == "invalid_request" and field in r.json()["message"], r.json()
    assert _count(api, "analyses") == 0 and _count(api, "rewards") == 0


def test_invalid_rewards_are_422(served: tuple[LocalService, ScanCloudClient]) -> None:
    _, api = served
    for reward, word in [
        ({"cart": "bad/cart", "step": 0, "reward": 1.0}, "cart"),
        ({"cart": "c1", "step": 0, "reward": math.inf}, "finite"),
        ({"cart": "c1", "step": 0, "r_amp": math.nan, "reward": 1.0}, "r_amp"),
    ]:
        r = _post_raw(api, "/v1/surveys/s1/rewards", {"rewards": [reward]})
        assert r.status_code == 422 and word in r.json()["message"], r.json()
    assert _count(api, "rewards") == 0


def test_ascans_listing_after_streaming_frames(
    served: tuple[LocalService, ScanCloudClient],
) -> None:
    _, api = served
    assert api.ascans("s1").items == []
    for i in range(3):  # seq 40..69 cross the synthetic reflector at x = 1 m (seq 50)
        api.post_frame(encode_frame(make_frame(seq0=40 + i * 10, n=10)))
    api.post_frame(encode_frame(make_frame(cart="c2", seq0=100, n=5)))
    page = api.ascans("s1", limit=100)
    assert [(a.cart, a.seq) for a in page.items] == [("c1", s) for s in range(40, 70)] + [
        ("c2", s) for s in range(100, 105)
    ]
    assert page.next_cursor is None
    first = page.items[0]
    assert first.x_m == pytest.approx(0.8) and first.y_m == 0.0 and first.stacks == 1
    assert first.t_s == pytest.approx(1.8e9 + 0.04) and first.heading_rad == 0.0
    # the index agrees with the points of each A-scan: n_points, and r_amp the strongest
    res = api.query(
        "SELECT cart, seq, count(*), max(amplitude) FROM points GROUP BY ALL ORDER BY ALL"
    )
    per_ascan = {(c, s): (n, a) for c, s, n, a in res.rows}
    assert per_ascan and max(a for _, a in per_ascan.values()) > 0.05
    for a in page.items:
        n, strongest = per_ascan.get((a.cart, a.seq), (0, 0.0))
        assert a.n_points == n and a.r_amp == pytest.approx(strongest, rel=1e-6)
    assert [a.seq for a in api.ascans("s1", cart="c1", after_seq=65).items] == [66, 67, 68, 69]
    pages, cursor = [], None
    while True:
        p = api.ascans("s1", cursor=cursor, limit=7)
        pages.extend((a.cart, a.seq) for a in p.items)
        if p.next_cursor is None:
            break
        cursor = p.next_cursor
    assert pages == [(a.cart, a.seq) for a in page.items]
    # the per-cart routes still answer beside the listing
    assert api.ascan("s1", "c1", 45).seq == 45


def test_analyses_survive_a_restart(service_factory: ServiceFactory, tmp_path: Path) -> None:
    data = tmp_path / "restart-data"
    svc = service_factory(data)
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1"))
        stored = [
            api.post_analysis("s1", _analysis(10, _rewards("c1", range(3)))),
            api.post_analysis("s1", _analysis(20)),
        ]
    svc.stop(kill=True)  # a crash: what was answered is committed
    svc = service_factory(data)
    with ScanCloudClient(svc.url) as api:
        assert api.analyses("s1").items == stored
        assert api.latest_analysis("s1") == stored[-1]
        assert [r.step for r in api.rewards("s1", cart="c1").items] == [0, 1, 2]
        # still idempotent after the restart; ids keep growing
        r = api.http.post("/v1/surveys/s1/analyses", json=_analysis(10).model_dump(mode="json"))
        assert r.status_code == 200 and AnalysisPublic.model_validate(r.json()) == stored[0]
        assert api.post_analysis("s1", _analysis(30)).id > stored[-1].id
        assert _count(api, "analyses") == 3
