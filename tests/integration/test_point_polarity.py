"""The polarity of ScanCloud points, from the frames of a real service to every read path.

Two carts see the same synthetic reflector (tests/conftest.py ``make_frame``), one with its
amplitude +0.3 and one with -0.3. The expected polarities are computed by
``scancloud.amplitude.analyse`` on the same traces, so the test does not depend on the sign
convention of the wavelet, only on the service storing what the analysis picked.
"""

from __future__ import annotations

import io
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest

from clients.local_service import LocalService, free_port
from clients.rest import ScanCloudClient
from migrations import runner
from scancloud.wavelet import ricker
from schemas.api import SurveyCreate
from schemas.frames import AscanFrame, encode_frame
from service.settings import ServiceSettings
from tests.conftest import make_frame, service_picks

SURVEY = "pol"
VELOCITY_M_PER_NS = 0.1
N_TRACES = 100
SIGNS = {"pos": 1.0, "neg": -1.0}


def _frame(cart: str, sign: float) -> AscanFrame:
    """``make_frame`` with its reflector's amplitude 0.3 * sign (the same noise and geometry)."""
    f = make_frame(survey=SURVEY, cart=cart, n=N_TRACES)
    t = (np.arange(f.n_samples) - f.time_zero_sample) * f.dt_ns
    # the reflector term of make_frame: 0.3 * exp(-(x - 1)^2 / 0.05) * ricker(t - 8 ns)
    reflector = 0.3 * np.exp(-((f.x_m - 1.0) ** 2) / 0.05)[:, None] * ricker(t - 8.0, 5e8)
    samples = (f.samples + (sign - 1.0) * reflector).astype(np.float32)
    return make_frame(survey=SURVEY, cart=cart, n=N_TRACES, samples=samples)


def _expected(frame: AscanFrame) -> dict[tuple[int, int], tuple[int, float]]:
    """(seq, rank) -> (polarity, amplitude) that the service's analysis picks from ``frame``."""
    picks = service_picks(frame, VELOCITY_M_PER_NS)
    return {
        (int(frame.seq[t]), int(r)): (int(p), float(a))
        for t, r, p, a in zip(picks.trace, picks.rank, picks.polarity, picks.amplitude, strict=True)
    }


def _reflector_sign(expected: dict[tuple[int, int], tuple[int, float]]) -> int:
    """The one polarity of the strong points (at least half the strongest): the reflector's."""
    strongest = max(a for _, a in expected.values())
    signs = {p for p, a in expected.values() if a >= 0.5 * strongest}
    assert len(signs) == 1, signs
    return signs.pop()


@pytest.fixture(scope="module")
def expected() -> dict[str, dict[tuple[int, int], tuple[int, float]]]:
    return {cart: _expected(_frame(cart, sign)) for cart, sign in SIGNS.items()}


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("polarity")
    svc = LocalService(tmp / "data", log_path=tmp / "service.log").start()
    svc.wait_ready()
    client = ScanCloudClient(svc.url)
    client.create_survey(
        SurveyCreate(id=SURVEY, velocity_m_per_ns=VELOCITY_M_PER_NS, x_max_m=5, y_max_m=5)
    )
    for cart, sign in SIGNS.items():  # one frame per cart: one batch, as _expected analyses it
        client.post_frame(encode_frame(_frame(cart, sign)))
    try:
        yield client
    finally:
        client.close()
        svc.stop()


def _json_points(api: ScanCloudClient) -> list[dict]:
    page = api.points(SURVEY, limit=100_000)
    assert page.next_cursor is None
    return [p.model_dump() for p in page.items]


def test_the_two_reflectors_have_opposite_signs(expected: dict) -> None:
    assert _reflector_sign(expected["pos"]) in (-1, 1)
    assert _reflector_sign(expected["neg"]) == -_reflector_sign(expected["pos"])


def test_stored_points_carry_the_polarity_the_analysis_picked(
    api: ScanCloudClient, expected: dict
) -> None:
    pts = _json_points(api)
    for cart in SIGNS:
        got = {(p["seq"], p["rank"]): p["polarity"] for p in pts if p["cart"] == cart}
        assert got == {k: pol for k, (pol, _) in expected[cart].items()}
        sign = _reflector_sign(expected[cart])
        strongest = max(p["amplitude"] for p in pts if p["cart"] == cart)
        reflector = [p for p in pts if p["cart"] == cart and p["amplitude"] >= 0.5 * strongest]
        assert reflector and all(p["polarity"] == sign for p in reflector)
        assert all(abs(p["twt_ns"] - 8.0) < 0.5 for p in reflector)


@pytest.mark.parametrize("fmt", ["arrow", "parquet", "csv"])
def test_polarity_in_every_format(api: ScanCloudClient, fmt: str) -> None:
    rows = _json_points(api)
    r = api.http.get(f"/v1/surveys/{SURVEY}/points", params={"limit": 100_000, "format": fmt})
    assert r.status_code == 200
    if fmt == "arrow":
        table = pa.ipc.open_stream(r.content).read_all()
        assert table.schema.field("polarity").type == pa.int8()
    elif fmt == "parquet":
        table = pq.read_table(io.BytesIO(r.content))
        assert table.schema.field("polarity").type == pa.int8()
    else:
        table = pa_csv.read_csv(io.BytesIO(r.content))
    assert table.column("id").to_pylist() == [p["id"] for p in rows]
    assert table.column("polarity").to_pylist() == [p["polarity"] for p in rows]


def test_client_points_table_returns_polarity(api: ScanCloudClient) -> None:
    rows = {p["id"]: p["polarity"] for p in _json_points(api)}
    for fmt in ("arrow", "parquet"):
        table, cursor = api.points_table(SURVEY, fmt=fmt, cart="neg")
        assert cursor is None and table.num_rows > 0
        ids, pols = table.column("id").to_pylist(), table.column("polarity").to_pylist()
        got = dict(zip(ids, pols, strict=True))
        assert got == {i: rows[i] for i in got}
        assert set(got) == {p["id"] for p in _json_points(api) if p["cart"] == "neg"}


def test_v_points_exposes_polarity(api: ScanCloudClient, expected: dict) -> None:
    res = api.query(
        f"SELECT cart, seq, rank, polarity FROM v_points WHERE survey_id = '{SURVEY}' "
        "ORDER BY cart, seq, rank"
    )
    assert res.columns == ["cart", "seq", "rank", "polarity"]
    want = sorted(
        [cart, seq, rank, pol]
        for cart, picks in expected.items()
        for (seq, rank), (pol, _) in picks.items()
    )
    assert res.rows == want
    signs = api.query(
        "SELECT cart, polarity, count(*) AS n FROM v_points WHERE survey_id = "
        f"'{SURVEY}' AND amplitude >= 0.1 GROUP BY ALL ORDER BY ALL"
    ).rows
    assert {(c, p) for c, p, _ in signs} == {
        (cart, _reflector_sign(expected[cart])) for cart in SIGNS
    }


def test_offline_export_of_a_version_two_store_writes_polarity_zero(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from cli.exporting import export_parquet

    data_dir = tmp_path / "data"
    db_path = ServiceSettings(data_dir=data_dir).db_path
    db_path.parent.mkdir(parents=True)
    shipped = runner.available_migrations()
    monkeypatch.setattr(runner, "available_migrations", lambda: shipped[:2])
    with duckdb.connect(str(db_path)) as con:
        runner.migrate(con)
        con.execute(
            "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
            "amplitude, zkey) VALUES (1, 's1', 'c1', 7, 0, 0.2, 0.3, 8, 0.4, 0.4, 11)"
        )
    monkeypatch.undo()
    folder, n = export_parquet("s1", tmp_path / "out", f"http://127.0.0.1:{free_port()}", data_dir)
    table = pq.read_table(folder)
    assert n == 1 and table.column("polarity").to_pylist() == [0]
    assert table.schema.field("polarity").type == pa.int8()
