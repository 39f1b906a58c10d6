"""`scancloud bench soak --quick` as CI runs it: the shape and sanity of its result, no timings."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bench.soak import DUCKDB_MEMORY_LIMIT, QueryKind, TokenBucket
from tests.conftest import run_cli


def test_token_bucket_paces_and_catches_up_at_most_its_capacity() -> None:
    clock = [0.0]
    bucket = TokenBucket(
        100.0, 5.0, clock=lambda: clock[0], sleep=lambda s: clock.__setitem__(0, clock[0] + s)
    )
    for _ in range(101):
        bucket.take()
    assert clock[0] == pytest.approx(1.0)  # one token to start with, then 100 a second
    clock[0] += 10.0  # a long stall: only the bucket's 5 tokens are kept
    for _ in range(5):
        bucket.take()
    assert clock[0] == pytest.approx(11.0)
    bucket.take()
    assert clock[0] == pytest.approx(11.01)


@pytest.mark.e2e
def test_bench_soak_quick_stores_everything_and_reports_memory_and_p99() -> None:
    out = run_cli("bench", "soak", "--quick", timeout_s=240)
    text = " ".join(out.stdout.split())
    found = re.search(r"result written to (\S+\.json)", text)
    assert found, text
    path = Path(found.group(1))
    result = json.loads(path.read_text())
    path.unlink()

    assert result["mode"] == "quick" and result["duration_s"] == 60
    cap = result["capacity"]
    assert cap["stored_count"] == cap["ascans"] > 0 and cap["ascans_per_s"] > 0

    stream, stored = result["stream"], result["stored"]
    assert stream["load_fraction"] == 0.8
    assert stream["target_ascans_per_s"] == pytest.approx(0.8 * cap["ascans_per_s"])
    assert stream["ascans_sent"] == stream["frames_sent"] * result["frame"]["traces"] > 0
    assert stored["sent"] == stream["ascans_sent"]
    assert stored["count"] == stored["distinct_seq"] == stored["sent"]
    assert (stored["min_seq"], stored["max_seq"]) == (
        cap["ascans"],
        cap["ascans"] + stored["sent"] - 1,
    )
    assert stored["lost"] == 0 and stored["nothing_lost"] is True
    assert stored["frames_rejected"] == stored["batches_failed"] == 0 and stored["drained"]
    zlog = stream["publisher_zenoh_log"]
    assert zlog["links_closed"] == 0, zlog  # back-pressure never closed the cart's link
    assert 0 <= stream["longest_commit_gap_s"] <= stream["seconds"]
    assert "nothing lost: yes" in text

    mem = result["memory"]
    for key in ("ready_mb", "idle_mb", "window_first_mb", "window_last_mb", "stream_peak_mb"):
        assert mem[key] > 0, key
    assert mem["stream_peak_mb"] >= max(mem["window_last_mb"], mem["stream_end_mb"])
    assert mem["growth_pct"] == pytest.approx(
        (mem["window_last_mb"] / mem["window_first_mb"] - 1) * 100
    )
    assert min(mem["window_samples"]) >= 1 and mem["samples"] >= 30
    assert mem["target_growth_pct"] == 10
    assert mem["duckdb_memory_limit"] == DUCKDB_MEMORY_LIMIT
    assert mem["duckdb_by_tag_at_end_mb"] and all(
        v > 0 for v in mem["duckdb_by_tag_at_end_mb"].values()
    )
    assert mem["outside_duckdb_growth_pct"] is not None
    assert mem["met"] is (mem["growth_pct"] <= 10)
    assert len(mem["series"]) == mem["samples"]
    assert all(len(row) == len(mem["series_columns"]) for row in mem["series"])
    assert "memory growth" in text

    for phase in ("idle", "load"):
        queries = result["queries"][phase]
        for kind in [*(k.value for k in QueryKind), "all"]:
            q = queries[kind]
            assert q["n"] > 0 and q["errors"] == 0, (phase, kind, q)
            assert 0 < q["p50_ms"] <= q["p99_ms"] <= q["max_ms"], (phase, kind, q)
    assert result["queries"]["load"]["all"]["n"] == sum(
        result["queries"]["load"][k.value]["n"] for k in QueryKind
    )
    assert "query p99 under load" in text
