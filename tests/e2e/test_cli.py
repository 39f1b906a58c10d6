"""The CLI as a user runs it: `scancloud up --once`, `sql` and `export`, online and offline."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import duckdb
import pyarrow.parquet as pq
import pytest

from clients.local_service import free_port
from clients.rest import ScanCloudClient
from schemas.api import SurveyCreate
from schemas.frames import encode_frame
from tests.conftest import make_frame, run_cli

pytestmark = pytest.mark.e2e


def scancloud(*args: str, timeout_s: float = 240) -> subprocess.CompletedProcess:
    return run_cli(*args, timeout_s=timeout_s)


def test_up_once_runs_the_adaptive_cart_on_the_shipped_actor(tmp_path: Path) -> None:
    data = tmp_path / "data"
    out = scancloud(
        "up",
        "--once",
        "--port",
        str(free_port()),
        "--zenoh-port",
        str(free_port()),
        "--policy-port",
        str(free_port()),
        "--data-dir",
        str(data),
        "--survey",
        "adaptivesurvey",
    )
    text = " ".join(out.stdout.split())
    assert "survey adaptivesurvey done" in text
    assert "every move from the policy server" in text
    moves = json.loads((data / "adaptivesurvey-moves.json").read_text())
    assert moves["moves"] and moves["stop_reason"]
    assert f"{len(moves['moves'])} moves chosen by the policy server" in text
    stored = int(text.split("A-scans ingested : ")[1].split(" ")[0].replace(",", ""))
    assert stored == moves["ascans"] == sum(m["ascans"] for m in moves["moves"])
    assert "RoI analyses" in text and "the latest over" in text, text


def test_up_once_streams_a_survey_and_summarises(tmp_path: Path) -> None:
    data = tmp_path / "data"
    out = scancloud(
        "up",
        "--once",
        "--port",
        str(free_port()),
        "--zenoh-port",
        str(free_port()),
        "--data-dir",
        str(data),
        "--survey",
        "upsurvey",
        "--rate",
        "20000",
        "--lawnmower",
    )
    text = " ".join(out.stdout.split())
    assert "survey upsurvey done" in text
    sent = int(text.split("A-scans ingested : ")[1].split(" of ")[1].split(" ")[0].replace(",", ""))
    stored = int(text.split("A-scans ingested : ")[1].split(" of ")[0].replace(",", ""))
    assert stored == sent > 1000
    assert "SQL" in text and "/docs" in text
    # the roi worker analysed the survey with the shipped classifier checkpoint
    assert "RoI analyses" in text and "the latest over" in text, text
    con = duckdb.connect(str(data / "scancloud.duckdb"), read_only=True)
    assert con.execute("SELECT count(*) FROM ascans WHERE survey_id = 'upsurvey'").fetchall() == [
        (sent,)
    ]
    con.close()


def test_sql_and_export_through_the_service_and_from_the_file(
    service_factory, tmp_path: Path
) -> None:
    svc = service_factory(tmp_path / "data")
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1", velocity_m_per_ns=0.1))
        for i in range(4):
            api.post_frame(encode_frame(make_frame(seq0=i * 25, n=25)))
        n_points = api.stats("s1").points
    assert n_points > 0
    sql = "SELECT count(*) AS n FROM v_points WHERE survey_id = 's1'"
    online = json.loads(scancloud("sql", sql, "--url", svc.url, "--json").stdout)
    assert online["rows"] == [[n_points]]
    refused = run_cli("sql", "DROP TABLE points", "--url", svc.url, expect=2)
    assert "SELECT" in refused.stdout
    scancloud("export", "--survey", "s1", "--out", str(tmp_path / "online"), "--url", svc.url)
    svc.stop()
    dead_url = f"http://127.0.0.1:{free_port()}"
    offline = json.loads(
        scancloud(
            "sql", sql, "--url", dead_url, "--data-dir", str(tmp_path / "data"), "--json"
        ).stdout
    )
    assert offline["rows"] == [[n_points]]
    scancloud(
        "export",
        "--survey",
        "s1",
        "--out",
        str(tmp_path / "offline"),
        "--url",
        dead_url,
        "--data-dir",
        str(tmp_path / "data"),
    )
    for where in ("online", "offline"):
        folder = tmp_path / where / "points" / "survey=s1"
        table = pq.read_table(folder)
        assert table.num_rows == n_points
        got = duckdb.sql(
            f"SELECT count(*), count(DISTINCT id), any_value(survey) FROM read_parquet("
            f"'{tmp_path / where}/points/*/*.parquet', hive_partitioning = true)"
        ).fetchall()
        assert got == [(n_points, n_points, "s1")]
