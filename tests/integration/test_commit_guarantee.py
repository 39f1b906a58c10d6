"""The commit guarantee of docs/store.md, on a real store and a real service killed with -9."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import duckdb
import httpx
import numpy as np

from clients.rest import ApiError, ScanCloudClient
from schemas.api import SurveyCreate
from schemas.frames import encode_frame
from service.store import queries, raw_segments
from service.store.database import Store
from tests.conftest import make_frame


def _segment_files(raw: Path) -> set[str]:
    return {p.relative_to(raw).as_posix() for p in raw.glob("survey=*/cart=*/seg-*")}


def test_uncommitted_segments_are_removed_when_the_store_opens(tmp_path: Path) -> None:
    raw = tmp_path / "raw"
    store = Store(tmp_path / "db.duckdb", raw)
    with store.reading() as cur:
        queries.create_survey(cur, SurveyCreate(id="s1"))
    store.close()
    frame = make_frame(n=4)
    table = raw_segments.segment_table(
        99, frame.seq, frame.t_s, frame.x_m, frame.y_m, frame.samples, {}
    )
    raw_segments.write_segment(raw, raw_segments.segment_relative_path("s1", "c1", 99), table)
    (raw / "survey=s1" / "cart=c1" / "seg-000000000100.parquet.tmp").write_bytes(b"half")
    assert len(_segment_files(raw)) == 2
    Store(tmp_path / "db.duckdb", raw).close()
    assert _segment_files(raw) == set()


def test_a_killed_service_keeps_whole_batches_and_takes_the_rest_again(
    service_factory, tmp_path: Path
) -> None:
    data = tmp_path / "data"
    svc = service_factory(data)
    frames = [encode_frame(make_frame(seq0=i * 50, n=50, ns=512)) for i in range(200)]
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1"))

    def flood() -> None:
        with ScanCloudClient(svc.url, timeout_s=5) as client:
            for payload in frames:
                try:
                    client.post_frame(payload)
                except (ApiError, httpx.HTTPError):  # the server is killed mid-way
                    return

    sender = threading.Thread(target=flood)
    sender.start()
    deadline = time.monotonic() + 60
    with ScanCloudClient(svc.url) as api:
        while api.stats("s1").traces < 2000 and time.monotonic() < deadline:
            time.sleep(0.02)
    svc.stop(kill=True)
    sender.join(30)

    # after the crash: every stored A-scan has its samples, and no file is unaccounted for
    con = duckdb.connect(str(data / "scancloud.duckdb"))
    stored = con.execute("SELECT count(*) FROM ascans").fetchall()[0][0]
    committed = {r[0] for r in con.execute("SELECT path FROM segments").fetchall()}
    con.close()
    assert 2000 <= stored < 10_000 and stored % 50 == 0
    assert committed <= _segment_files(data / "raw")

    again = service_factory(data)
    assert _segment_files(data / "raw") == committed  # orphans of the crash are gone
    with ScanCloudClient(again.url) as api:
        results = [api.post_frame(p) for p in frames]
        assert sum(r.duplicates for r in results) == stored
        assert sum(r.stored for r in results) == 10_000 - stored
        counts = api.query("SELECT count(*), count(DISTINCT seq) FROM ascans").rows[0]
        assert counts == [10_000, 10_000]
        with_samples = api.query("SELECT count(*) FROM v_ascan_samples").rows[0][0]
        assert with_samples == 10_000
        a = api.ascan("s1", "c1", 4321)
        sent = make_frame(seq0=4300, n=50, ns=512).samples[21]
        assert np.array_equal(np.asarray(a.samples, np.float32), sent)
