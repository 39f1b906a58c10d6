"""Malformed frames are rejected whole with a reason; the valid frames around them are kept.

Real parts only: a service process, Zenoh sessions on loopback, the HTTP upload path.
"""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pyarrow as pa
import pytest
import zenoh

from clients.rest import ApiError, ScanCloudClient
from clients.stream import CartPublisher, follow_rejections, open_session
from schemas.api import SurveyCreate
from schemas.frames import encode_frame
from schemas.keys import ascan_key


def _counter(metrics: str, name: str, reason: str | None = None) -> float:
    label = f'{{reason="{reason}"}}' if reason else ""
    m = re.search(rf"^{name}_total{re.escape(label)} (\S+)$", metrics, re.M)
    return float(m.group(1)) if m else 0.0


def _bad_payloads(frame_factory) -> dict[str, bytes]:
    """One payload per rejection reason (built by hand where the encoder would refuse)."""
    good = encode_frame(frame_factory(seq0=10_000, n=5))
    reader = pa.ipc.open_stream(good)
    batch = reader.read_next_batch()

    def with_meta(**changes: str) -> bytes:
        meta = {k.decode(): v.decode() for k, v in batch.schema.metadata.items()}
        meta.update(changes)
        b = batch.replace_schema_metadata(meta)
        sink = pa.BufferOutputStream()
        with pa.ipc.new_stream(sink, b.schema) as w:
            w.write_batch(b)
        return sink.getvalue().to_pybytes()

    def with_samples(values: np.ndarray) -> bytes:
        ns = values.shape[1]
        col = pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), ns)
        b = batch.set_column(batch.schema.get_field_index("samples"), "samples", col)
        b = b.replace_schema_metadata(batch.schema.metadata)
        sink = pa.BufferOutputStream()
        with pa.ipc.new_stream(sink, b.schema) as w:
            w.write_batch(b)
        return sink.getvalue().to_pybytes()

    nan = frame_factory(seq0=10_000, n=5).samples.copy()
    nan[2, 7] = np.nan
    return {
        "malformed": good[: len(good) // 2],
        "unsupported_version": with_meta(**{"scancloud.version": "99"}),
        "non_finite": with_samples(nan),
        "bad_size": with_samples(np.zeros((5, 4), np.float32)),
        "not_a_frame": with_meta(**{"scancloud.kind": "something.else"}),
    }


def test_http_rejects_each_bad_frame_with_its_reason(service_factory, frame_factory) -> None:
    svc = service_factory()
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1"))
        for reason, payload in _bad_payloads(frame_factory).items():
            with pytest.raises(ApiError) as exc:
                api.post_frame(payload)
            assert exc.value.status == 422 and exc.value.code == f"frame_{reason}", exc.value
            assert exc.value.message
        with pytest.raises(ApiError) as exc:
            api.post_frame(encode_frame(frame_factory(survey="ghost")))
        assert exc.value.code == "frame_unknown_survey" and "ghost" in exc.value.message
        assert api.post_frame(encode_frame(frame_factory(n=5))).stored == 5


def test_zenoh_stream_with_bad_frames_keeps_every_valid_one(service_factory, frame_factory) -> None:
    svc = service_factory()
    bad = _bad_payloads(frame_factory)
    rejections: list = []
    got_all = threading.Event()
    with ScanCloudClient(svc.url) as api:
        api.create_survey(SurveyCreate(id="s1"))
        session = open_session(connect=[svc.zenoh_endpoint])
        try:

            def on_rejection(msg) -> None:
                rejections.append(msg)
                if len(rejections) >= 3 * len(bad):
                    got_all.set()

            follow_rejections(session, "s1", "c1", on_rejection)
            pub = CartPublisher(session, "s1", "c1")
            # blocking like the cart's own publisher: Zenoh's default (drop) loses a put now
            # and then under load, which is the transport's choice, not the ingest's
            raw = session.declare_publisher(
                ascan_key("s1", "c1"), congestion_control=zenoh.CongestionControl.BLOCK
            )
            assert pub.wait_for_subscriber()
            n_valid = 0
            for i in range(30):  # 30 valid frames of 10 traces with bad frames between them
                pub.publish(frame_factory(seq0=i * 10, n=10))
                n_valid += 10
                if i % 10 == 5:
                    for payload in bad.values():
                        raw.put(payload)
            pub.publish(frame_factory(seq0=100, n=10))  # a duplicate: stored once
            deadline = time.monotonic() + 30
            while api.stats("s1").traces < n_valid and time.monotonic() < deadline:
                time.sleep(0.05)
            got_all.wait(10)
            stored = api.query(
                "SELECT count(*), count(DISTINCT seq), min(seq), max(seq) "
                "FROM ascans WHERE survey_id = 's1'"
            ).rows[0]
            assert stored == [n_valid, n_valid, 0, n_valid - 1]
            metrics = api.metrics()
            for reason in bad:
                assert _counter(metrics, "scancloud_frames_rejected", reason) == 3, reason
            assert _counter(metrics, "scancloud_traces_duplicate") == 10
            assert sorted({r.reason for r in rejections}) == sorted(bad)
            assert api.http.get("/readyz").status_code == 200
        finally:
            session.close()
