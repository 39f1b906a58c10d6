"""Exactly once under faults: the service and the RoI worker SIGKILLed again and again.

A journaled simulated cart (``scancloud simulate --journal``) streams one survey while the test
kills the service with SIGKILL and restarts it on the same store and ports at least five
times, and kills the RoI worker too. At the end every A-scan in the cart's own journal is
stored exactly once, and the analyses and rewards are each stored once, none lost.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from clients.journal import CartJournal
from clients.local_service import LocalService, free_port
from clients.rest import ScanCloudClient
from tests.conftest import REPO

SURVEY = "faults"
KILLS = 5


def _cli(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "cli.main", *args],
        cwd=REPO,
        stdout=log.open("ab"),
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},  # its log survives a SIGKILL
    )


def _worker(svc: LocalService, log: Path) -> subprocess.Popen:
    return _cli("roi-worker", "--url", svc.url, "--survey", SURVEY, "-I", "500", "-T", "1",
                "--poll-s", "0.2", log=log)  # fmt: skip


def _wait_streaming(svc: LocalService, timeout_s: float = 60) -> None:
    """Until the cart created its survey and some A-scans are stored (then the kills begin)."""
    deadline = time.monotonic() + timeout_s
    with ScanCloudClient(svc.url) as api:
        while time.monotonic() < deadline:
            if SURVEY in {s.id for s in api.surveys()} and api.stats(SURVEY).traces > 300:
                return
            time.sleep(0.2)
    raise AssertionError("the cart did not start streaming")


@pytest.fixture
def service(tmp_path: Path):
    """The service under test, on fixed ports so that it restarts where the cart looks."""
    svc = LocalService(
        tmp_path / "data", port=free_port(), zenoh_port=free_port(), log_path=tmp_path / "s.log"
    )
    svc.start().wait_ready()
    yield svc
    svc.stop(kill=True)


@pytest.mark.timeout(300)
def test_every_ascan_once_through_repeated_sigkills(service: LocalService, tmp_path: Path) -> None:
    rng = random.Random(7)
    svc, journal = service, tmp_path / "journal"
    cart = _cli(
        "simulate", "--survey", SURVEY, "--cart", "cart-1", "--rate", "400",
        "--frame-traces", "50", "--url", svc.url, "--zenoh-connect", svc.zenoh_endpoint,
        "--journal", str(journal), "--wait-stored-s", "120",
        log=tmp_path / "cart.log",
    )  # fmt: skip
    worker = None
    kills = worker_kills = 0
    try:
        _wait_streaming(svc)
        # the service: SIGKILLed and restarted KILLS times while the cart streams
        while cart.poll() is None and kills < KILLS:
            svc.stop(kill=True)  # SIGKILL: no shutdown, whatever was in flight
            kills += 1
            time.sleep(rng.uniform(0.1, 0.8))  # the cart goes on: its frames wait in the journal
            svc.start().wait_ready()
            time.sleep(rng.uniform(0.6, 1.2))
        # then the RoI worker, SIGKILLed mid-run twice while the stream goes on
        worker = _worker(svc, tmp_path / "worker.log")
        while worker_kills < 2:
            time.sleep(rng.uniform(2.5, 4.0))  # start-up, then an analysis or two in flight
            worker.kill()
            worker.wait()
            worker_kills += 1
            worker = _worker(svc, tmp_path / "worker.log")
        assert cart.wait(180) == 0, (tmp_path / "cart.log").read_text()[-3000:]
        time.sleep(2.0)
    finally:
        if cart.poll() is None:
            cart.kill()
        if worker is not None:
            worker.kill()
            worker.wait()
    assert kills >= KILLS and worker_kills >= 2, f"{kills} kills: the survey ended too soon"
    printed = (tmp_path / "cart.log").read_text()
    assert "0 A-scan(s) unacknowledged" in printed

    # the cart's own log: every frame it journaled, by sequence number
    log = CartJournal(journal / "cart-1")
    assert not log.pending
    sent = sorted(seq for e in log._scan() for seq in range(e.first_seq, e.last_seq + 1))
    log.close()
    assert sent == list(range(len(sent))) and len(sent) > 5_000
    with ScanCloudClient(svc.url) as api:
        n, distinct, lo, hi = api.query(
            "SELECT count(*), count(DISTINCT seq), min(seq), max(seq) FROM ascans "
            f"WHERE survey_id = '{SURVEY}'"
        ).rows[0]
        assert (n, distinct, lo, hi) == (len(sent), len(sent), 0, len(sent) - 1)  # 0 lost, 0 twice
        stats = api.stats(SURVEY)  # the running totals, committed with the rows
        n_points = api.query(f"SELECT count(*) FROM points WHERE survey_id = '{SURVEY}'").rows[0]
        assert (stats.traces, stats.points) == (len(sent), n_points[0])

    # the worker, killed mid-survey, finishes from its cursor: nothing lost, nothing twice
    with ScanCloudClient(svc.url) as api:
        during = len(api.analyses(SURVEY).items)
    done = subprocess.run(
        [sys.executable, "-m", "cli.main", "roi-worker", "--url", svc.url, "--survey", SURVEY,
         "-I", "1500", "-T", "0.1", "--once"],
        cwd=REPO, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    with ScanCloudClient(svc.url) as api:
        last_point = api.stats(SURVEY).last_point_id
        analyses = api.query(
            "SELECT count(*), count(DISTINCT last_point_id), max(last_point_id) FROM analyses "
            f"WHERE survey_id = '{SURVEY}'"
        ).rows[0]
        assert analyses[0] == analyses[1] >= max(during, 1) and analyses[2] == last_point
        rewards = api.query(
            "SELECT count(*), count(DISTINCT step), min(step), max(step) FROM rewards "
            f"WHERE survey_id = '{SURVEY}'"
        ).rows[0]
        assert rewards == [len(sent), len(sent), 0, len(sent) - 1]
