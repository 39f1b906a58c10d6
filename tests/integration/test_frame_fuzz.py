"""Ten thousand generated bad frames with valid ones between them: the service stays up.

One real service process; bad frames go raw over Zenoh (a few over ``POST /v1/frames``),
valid ones through :class:`~clients.stream.CartPublisher`. Every bad frame must be counted
in ``scancloud_frames_rejected_total`` under the reason it is tagged with, logged and
announced on its cart's error key; every valid A-scan must be stored once.

The bad frames are :func:`tests.strategies.frames.examples` of each defect (Hypothesis,
derandomized: the same frames on every run), shuffled with a seeded ``random.Random``.
"""

from __future__ import annotations

import math
import random
import re
import threading
import time
from collections import Counter
from dataclasses import replace

import pytest
import zenoh

from clients.rest import ApiError, ScanCloudClient
from clients.stream import CartPublisher, follow_rejections, open_session
from schemas.api import FrameRejectedMsg, SurveyCreate
from schemas.frames import RejectReason
from schemas.keys import ascan_key
from tests.strategies.frames import (
    DEFECTS,
    HUGE_DEFECTS,
    BadFrame,
    Target,
    bad_frames,
    examples,
    oversized_compressed_frame,
)

pytestmark = pytest.mark.timeout(300)

SURVEY, CART = "fuzz", "c1"
UNKNOWN_SURVEYS = ("ghost", "no-such-survey")  # never created
N_BAD = 10_000
VALID_EVERY = 50  # one valid frame before every 50 bad ones
VALID_TRACES, VALID_SAMPLES = 10, 64
HTTP_EVERY = 500  # every 500th bad frame goes over HTTP (unless only a key can refuse it)
SHUFFLE_SEED = 20_240_611
_REJECTED = re.compile(
    r'^scancloud_frames_rejected_total\{reason="(?P<reason>[^"]+)"\} (?P<value>\S+)$', re.M
)
_RECEIVED = re.compile(r"^scancloud_frames_received_total (\S+)$", re.M)
_LOGGED = "service.ingest.pipeline: rejected frame ("


def _bad_frames() -> list[BadFrame]:
    """At least N_BAD bad frames, as many of each defect, plus a few multi-megabyte ones."""
    target = Target(SURVEY, CART, UNKNOWN_SURVEYS)
    small = [d for d in DEFECTS if d not in HUGE_DEFECTS]
    per_defect = math.ceil(N_BAD / len(small))
    frames = [b for d in small for b in examples(bad_frames(target, (d,)), per_defect)]
    frames += examples(bad_frames(replace(target, huge=True), tuple(HUGE_DEFECTS)), 2)
    payload = oversized_compressed_frame(SURVEY, CART)
    frames.append(BadFrame(payload, RejectReason.BAD_SIZE, SURVEY, CART, "oversized_compressed"))
    random.Random(SHUFFLE_SEED).shuffle(frames)
    return frames


def _rejected(metrics: str) -> Counter[str]:
    return Counter({m["reason"]: int(float(m["value"])) for m in _REJECTED.finditer(metrics)})


def _received(metrics: str) -> int:
    m = _RECEIVED.search(metrics)
    return int(float(m.group(1))) if m else 0


class _Rejections:
    """Counts the rejections announced on the error keys, by (survey, reason)."""

    def __init__(self) -> None:
        self.seen: Counter[tuple[str, str]] = Counter()
        self._changed = threading.Condition()

    def __call__(self, msg: FrameRejectedMsg) -> None:
        with self._changed:
            self.seen[(msg.survey, msg.reason)] += 1
            self._changed.notify_all()

    def wait(self, total: int, timeout_s: float) -> Counter[tuple[str, str]]:
        with self._changed:
            self._changed.wait_for(lambda: self.seen.total() >= total, timeout_s)
            return Counter(self.seen)


def test_ten_thousand_bad_frames_leave_the_service_up_and_the_valid_ones_stored(
    service_factory, frame_factory
) -> None:
    bad = _bad_frames()
    assert len(bad) >= N_BAD and {b.defect for b in bad} >= set(DEFECTS)
    svc = service_factory()
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id=SURVEY))
        metrics = api.metrics()
        rejected_before, received_before = _rejected(metrics), _received(metrics)
        session = open_session(connect=[svc.zenoh_endpoint])
        try:
            announced = _Rejections()
            for survey in (SURVEY, *UNKNOWN_SURVEYS):
                follow_rejections(session, survey, CART, announced)
            cart = CartPublisher(session, SURVEY, CART)
            assert cart.wait_for_subscriber()
            raw = {  # blocking, like a cart: Zenoh's default (drop) may lose a put under load
                survey: session.declare_publisher(
                    ascan_key(survey, CART), congestion_control=zenoh.CongestionControl.BLOCK
                )
                for survey in (SURVEY, *UNKNOWN_SURVEYS)
            }
            assert all(p.matching_status.matching for p in raw.values())

            sent: Counter[str] = Counter()  # bad frames by reason
            # on the error key of the key a frame came on, by (survey, reason); a frame sent
            # over HTTP has no key: only those refused after decoding (unknown survey) are
            to_announce: Counter[tuple[str, str]] = Counter()
            n_valid = 0
            for i, frame in enumerate(bad):
                if i % VALID_EVERY == 0:
                    cart.publish(
                        frame_factory(SURVEY, CART, seq0=n_valid, n=VALID_TRACES, ns=VALID_SAMPLES)
                    )
                    n_valid += VALID_TRACES
                reason = frame.reason.value
                if i % HTTP_EVERY == 0 and frame.reason is not RejectReason.KEY_MISMATCH:
                    with pytest.raises(ApiError) as refused:
                        api.post_frame(frame.payload)
                    assert refused.value.status == 422, (frame.defect, refused.value)
                    assert refused.value.code == f"frame_{reason}", (frame.defect, refused.value)
                    to_announce[(frame.survey, reason)] += frame.decodes
                else:
                    raw[frame.survey].put(frame.payload)
                    to_announce[(frame.survey, reason)] += 1
                sent[reason] += 1

            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:  # the counters are the ledger; events may lag
                metrics = api.metrics()
                rejected = _rejected(metrics) - rejected_before
                if rejected.total() >= len(bad) and api.stats(SURVEY).traces >= n_valid:
                    break
                time.sleep(0.2)

            assert svc.alive and api.http.get("/readyz").status_code == 200
            assert rejected == sent, f"counted {rejected}, sent {sent}"
            assert rejected.total() == len(bad)
            n_frames = len(bad) + math.ceil(len(bad) / VALID_EVERY)
            assert _received(metrics) - received_before == n_frames
            stored = api.query(
                "SELECT count(*), count(DISTINCT seq), min(seq), max(seq) FROM ascans "
                f"WHERE survey_id = '{SURVEY}' AND cart = '{CART}'"
            ).rows[0]
            assert stored == [n_valid, n_valid, 0, n_valid - 1]
            others = api.query(
                f"SELECT count(*) FROM ascans WHERE survey_id <> '{SURVEY}' OR cart <> '{CART}'"
            ).rows[0]
            assert others == [0]
            assert [s.id for s in api.surveys()] == [SURVEY]

            seen = announced.wait(to_announce.total(), timeout_s=30)
            assert seen == to_announce, f"announced {seen}, expected {to_announce}"
        finally:
            session.close()
    svc.stop()
    assert svc.log_path.read_text(errors="replace").count(_LOGGED) == len(bad)
