"""The service picks each trace against the threshold of its stacks (``h * beta ** -0.5``).

Two carts send the same traces (tests/conftest.py ``make_frame`` with its reflector weakened to
an envelope of about 0.0015 of the direct wave, between ``h / 2 = 0.001`` and ``h = 0.002``);
one declares one shot per trace, the other four. Real parts: a ``scancloud serve`` process,
frames over HTTP, points read back through the REST API.
"""

from __future__ import annotations

import numpy as np
import pytest

from clients.local_service import LocalService
from clients.rest import ScanCloudClient
from scancloud.wavelet import ricker
from schemas.api import SurveyCreate
from schemas.frames import AscanFrame, encode_frame
from tests.conftest import make_frame, service_picks

SURVEY = "stk"
VELOCITY_M_PER_NS = 0.1
N_TRACES = 100
WEAK = 0.0015 / 0.3  # make_frame's reflector (0.3) scaled to an envelope of about 0.0015
STACKS = {"one": 1, "four": 4}


def _frame(cart: str, stacks: int) -> AscanFrame:
    f = make_frame(survey=SURVEY, cart=cart, n=N_TRACES)
    t = (np.arange(f.n_samples) - f.time_zero_sample) * f.dt_ns
    reflector = 0.3 * np.exp(-((f.x_m - 1.0) ** 2) / 0.05)[:, None] * ricker(t - 8.0, 5e8)
    samples = (f.samples - (1.0 - WEAK) * reflector).astype(np.float32)
    return make_frame(
        survey=SURVEY,
        cart=cart,
        n=N_TRACES,
        samples=samples,
        stacks=np.full(N_TRACES, stacks, np.uint16),
    )


def _expected(frame: AscanFrame) -> set[tuple[int, int]]:
    """(seq, rank) of the points the service's analysis picks from ``frame``."""
    picks = service_picks(frame, VELOCITY_M_PER_NS)
    return {(int(frame.seq[t]), int(r)) for t, r in zip(picks.trace, picks.rank, strict=True)}


@pytest.fixture(scope="module")
def points(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    tmp = tmp_path_factory.mktemp("stacked")
    svc = LocalService(tmp / "data", log_path=tmp / "service.log").start()
    svc.wait_ready()
    client = ScanCloudClient(svc.url)
    try:
        client.create_survey(
            SurveyCreate(id=SURVEY, velocity_m_per_ns=VELOCITY_M_PER_NS, x_max_m=5, y_max_m=5)
        )
        for cart, stacks in STACKS.items():
            client.post_frame(encode_frame(_frame(cart, stacks)))
        page = client.points(SURVEY, limit=100_000)
        assert page.next_cursor is None
        return [p.model_dump() for p in page.items]
    finally:
        client.close()
        svc.stop()


def _reflector(points: list[dict], cart: str) -> list[dict]:
    return [p for p in points if p["cart"] == cart and abs(p["twt_ns"] - 8.0) < 0.5]


def test_the_service_stores_what_the_analysis_picks_at_each_stack_count(
    points: list[dict],
) -> None:
    for cart, stacks in STACKS.items():
        got = {(p["seq"], p["rank"]) for p in points if p["cart"] == cart}
        assert got == _expected(_frame(cart, stacks))


def test_the_weak_echo_shows_in_the_stacked_traces_only(points: list[dict]) -> None:
    assert not _reflector(points, "one")
    seen = _reflector(points, "four")
    assert len(seen) >= 10
    assert all(0.001 < p["amplitude"] < 0.002 for p in seen)
    assert {p["x_m"] for p in seen} <= {x for x in _frame("four", 4).x_m if abs(x - 1.0) < 0.3}
