"""Streaming client: publish A-scan frames of a cart over Zenoh, follow rejections."""

from __future__ import annotations

import threading
from collections.abc import Callable

import zenoh

from schemas.api import FrameRejectedMsg
from schemas.frames import AscanFrame, encode_frame
from schemas.keys import ascan_key, error_key
from schemas.zenoh_config import zenoh_config_json5


def open_session(
    listen: list[str] | None = None, connect: list[str] | None = None, mode: str = "peer"
) -> zenoh.Session:
    """A Zenoh session configured the ScanCloud way (explicit endpoints, no multicast)."""
    return zenoh.open(
        zenoh.Config.from_json5(zenoh_config_json5(listen or [], connect or [], mode))
    )


class CartPublisher:
    """Publishes one cart's frames; blocks (never drops) when the ingest pushes back."""

    def __init__(self, session: zenoh.Session, survey: str, cart: str) -> None:
        self.survey, self.cart = survey, cart
        self._pub = session.declare_publisher(
            ascan_key(survey, cart),
            congestion_control=zenoh.CongestionControl.BLOCK,
            reliability=zenoh.Reliability.RELIABLE,
        )
        self.frames_sent = 0
        self.traces_sent = 0

    def wait_for_subscriber(self, timeout_s: float = 10.0) -> bool:
        """True once an ingest subscribes to this cart's key (False after the timeout)."""
        if self._pub.matching_status.matching:
            return True
        matched = threading.Event()

        def on_status(status: zenoh.MatchingStatus) -> None:
            if status.matching:
                matched.set()

        listener = self._pub.declare_matching_listener(on_status)
        try:
            return matched.wait(timeout_s) or self._pub.matching_status.matching
        finally:
            listener.undeclare()

    def publish(self, frame: AscanFrame) -> None:
        self.publish_payload(encode_frame(frame), frame.n_traces)

    def publish_payload(self, payload: bytes, n_traces: int) -> None:
        """Send an already encoded frame (benchmarks pre-encode)."""
        self._pub.put(payload)
        self.frames_sent += 1
        self.traces_sent += n_traces

    def close(self) -> None:
        self._pub.undeclare()


def follow_rejections(
    session: zenoh.Session, survey: str, cart: str, callback: Callable[[FrameRejectedMsg], None]
) -> zenoh.Subscriber:
    """Call ``callback`` with each rejection the ingest publishes for this cart."""

    def on_sample(sample: zenoh.Sample) -> None:
        callback(FrameRejectedMsg.model_validate_json(sample.payload.to_bytes()))

    return session.declare_subscriber(error_key(survey, cart), on_sample)
