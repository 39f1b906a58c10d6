"""The REST API of a real service process (uvicorn on loopback), fed over HTTP."""

from __future__ import annotations

import io

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from PIL import Image

from clients.rest import ApiError, ScanCloudClient
from migrations.runner import available_migrations
from schemas.api import SurveyCreate
from schemas.frames import encode_frame


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory):
    from clients.local_service import LocalService
    from tests.conftest import make_frame

    tmp = tmp_path_factory.mktemp("api")
    svc = LocalService(tmp / "data", log_path=tmp / "service.log").start()
    svc.wait_ready()
    client = ScanCloudClient(svc.url)
    client.create_survey(SurveyCreate(id="s1", velocity_m_per_ns=0.1, x_max_m=5, y_max_m=5))
    for i in range(5):
        client.post_frame(encode_frame(make_frame(seq0=i * 20, n=20)))
    client.post_frame(encode_frame(make_frame(cart="c2", seq0=40, n=20)))
    try:
        yield client
    finally:
        client.close()
        svc.stop()


def test_surveys_create_list_get_and_conflict(api: ScanCloudClient) -> None:
    assert [s.id for s in api.surveys()] == ["s1"]
    assert api.survey("s1").velocity_m_per_ns == pytest.approx(0.1)
    with pytest.raises(ApiError) as exc:
        api.create_survey(SurveyCreate(id="s1"))
    assert exc.value.status == 409 and "exists" in exc.value.message
    with pytest.raises(ApiError) as exc:
        api.survey("nope")
    assert exc.value.status == 404 and "nope" in exc.value.message


def test_bad_request_bodies_say_what_was_wrong(api: ScanCloudClient) -> None:
    r = api.http.post("/v1/surveys", json={"id": "bad/id"})
    assert r.status_code == 422 and "id" in r.json()["message"]
    r = api.http.post("/v1/surveys", json={"id": "s9", "x_min_m": 5, "x_max_m": 1})
    assert r.status_code == 400 and "x_max_m" in r.json()["message"]


def test_points_are_on_the_reflector_at_its_depth(api: ScanCloudClient) -> None:
    page = api.points("s1", limit=10_000, cart="c1")
    pts = page.items
    assert pts and page.next_cursor is None
    strongest = max(pts, key=lambda p: p.amplitude)
    # the synthetic reflector: 8 ns two-way time, strongest at x = 1 m, v = 0.1 m/ns
    assert strongest.twt_ns == pytest.approx(8.0, abs=0.1)
    assert strongest.depth_m == pytest.approx(np.sqrt(0.4**2 - 0.05**2), abs=0.01)
    assert strongest.x_m == pytest.approx(1.0, abs=0.25)
    # every point carries the sign of its reflection, and the reflector has one (not 0)
    assert {p.polarity for p in pts} <= {-1, 0, 1} and strongest.polarity != 0


def test_points_filters_and_cursor_paging(api: ScanCloudClient) -> None:
    everything = api.points("s1", limit=100_000).items
    box = api.points(
        "s1",
        limit=100_000,
        x_min_m=0.8,
        x_max_m=1.2,
        depth_min_m=0.3,
        depth_max_m=0.5,
        min_amplitude=0.05,
    ).items
    expected = [
        p
        for p in everything
        if 0.8 <= p.x_m <= 1.2 and 0.3 <= p.depth_m <= 0.5 and p.amplitude >= 0.05
    ]
    assert box and [p.id for p in box] == [p.id for p in expected]
    pages, after = [], None
    while True:
        page = api.points("s1", limit=7, after=after)
        pages.extend(page.items)
        after = page.next_cursor
        if after is None:
            break
    assert [p.id for p in pages] == [p.id for p in everything]
    assert {p.cart for p in api.points("s1", cart="c2").items} == {"c2"}


@pytest.mark.parametrize("fmt", ["arrow", "parquet", "csv"])
def test_points_in_binary_formats_match_json(api: ScanCloudClient, fmt: str) -> None:
    rows = api.points("s1", limit=100_000).items
    r = api.http.get("/v1/surveys/s1/points", params={"limit": 100_000, "format": fmt})
    assert r.status_code == 200
    if fmt == "arrow":
        table = pa.ipc.open_stream(r.content).read_all()
    elif fmt == "parquet":
        table = pq.read_table(io.BytesIO(r.content))
    else:
        import pyarrow.csv as pa_csv

        table = pa_csv.read_csv(io.BytesIO(r.content))
    assert table.column("id").to_pylist() == [p.id for p in rows]
    assert np.allclose(table.column("depth_m").to_numpy(), [p.depth_m for p in rows], atol=1e-6)
    assert table.column("polarity").to_pylist() == [p.polarity for p in rows]


def test_ascan_and_bscan_return_the_raw_samples(api: ScanCloudClient) -> None:
    from tests.conftest import make_frame

    sent = make_frame(seq0=40, n=20).samples
    a = api.ascan("s1", "c1", 45)
    assert a.seq == 45 and a.dt_ns == pytest.approx(0.1)
    assert np.array_equal(np.asarray(a.samples, np.float32), sent[5])
    b = api.bscan("s1", "c1", seq_from=30, seq_to=59)
    assert b.seq == list(range(30, 60))
    assert np.allclose(np.asarray(b.traces)[10:30], sent, atol=1e-6)
    png = api.bscan_png("s1", "c1", seq_from=0, seq_to=99)
    img = Image.open(io.BytesIO(png))
    assert img.size == (100, sent.shape[1])
    with pytest.raises(ApiError) as exc:
        api.ascan("s1", "c1", 10_000)
    assert exc.value.status == 404


def test_stats_count_what_was_stored(api: ScanCloudClient) -> None:
    st = api.stats("s1")
    assert st.traces == 120 and st.carts == 2 and st.segments >= 2
    assert st.points == len(api.points("s1", limit=100_000).items)
    assert st.x_range_m[0] >= 0 and st.x_range_m[1] <= 2.0
    # the running totals equal the aggregates of the stored rows, field by field
    p = api.query(
        "SELECT count(*), min(x_m), max(x_m), min(y_m), max(y_m), min(depth_m), max(depth_m), "
        "max(amplitude), avg(amplitude), max(id) FROM points WHERE survey_id = 's1'"
    ).rows[0]
    a = api.query("SELECT count(*), min(t_s), max(t_s) FROM ascans WHERE survey_id = 's1'").rows[0]
    n_seg = api.query("SELECT count(*) FROM segments WHERE survey_id = 's1'").rows[0][0]
    assert (st.points, st.traces, st.segments, st.last_point_id) == (p[0], a[0], n_seg, p[9])
    assert st.x_range_m == pytest.approx((p[1], p[2])) and st.y_range_m == pytest.approx(
        (p[3], p[4])
    )
    assert st.depth_range_m == pytest.approx((p[5], p[6]))
    assert st.amplitude_max == pytest.approx(p[7]) and st.amplitude_mean == pytest.approx(p[8])
    assert (st.first_t_s, st.last_t_s) == pytest.approx((a[1], a[2]))


def test_sql_reads_and_refuses(api: ScanCloudClient) -> None:
    res = api.query("SELECT cart, count(*) AS n FROM v_ascans GROUP BY cart ORDER BY cart")
    assert res.columns == ["cart", "n"] and res.rows == [["c1", 100], ["c2", 20]]
    res = api.query("SELECT seq FROM ascans ORDER BY seq", limit=5)
    assert len(res.rows) == 5 and res.truncated
    samples = api.query("SELECT len(samples) FROM v_ascan_samples WHERE seq = 3 AND cart = 'c1'")
    assert samples.rows == [[256]]
    for bad, word in [
        ("DELETE FROM points", "SELECT"),
        ("SELECT 1; SELECT 2", "one statement"),
        ("SELECT * FROM read_csv('/etc/passwd')", "passwd"),
        ("ATTACH '/tmp/x.duckdb'", "SELECT"),
        ("SELEC 1", "parse"),
    ]:
        with pytest.raises(ApiError) as exc:
            api.query(bad)
        assert exc.value.status == 400 and word.lower() in exc.value.message.lower(), exc.value


def test_health_ready_metrics_and_docs(api: ScanCloudClient) -> None:
    assert api.http.get("/healthz").json() == {"status": "ok"}
    assert api.http.get("/readyz").json()["schema_version"] == len(available_migrations())
    text = api.metrics()
    assert "scancloud_traces_stored_total 120.0" in text
    assert api.http.get("/docs").status_code == 200
    paths = api.http.get("/openapi.json").json()["paths"]
    assert "/v1/surveys/{survey_id}/points" in paths and "/v1/query" in paths
