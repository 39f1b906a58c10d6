"""Streaming client: publish A-scan frames of a cart over Zenoh, follow a survey's events.

The events (keys in :mod:`schemas.keys`) are what the service says back: a frame's rejection
(:class:`~schemas.api.FrameRejectedMsg`), a committed frame (:class:`~schemas.api.FramesStoredMsg`,
published after its transaction) and a stored analysis (:class:`~schemas.api.AnalysisStoredMsg`).
:class:`SurveyEvents` follows all three for one survey; a cart waits on it until what it sent
is stored.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable, Iterator

import zenoh

from schemas.api import AnalysisStoredMsg, FrameRejectedMsg, FramesStoredMsg
from schemas.frames import AscanFrame, encode_frame
from schemas.keys import (
    ANALYSES,
    ERRORS,
    STORED,
    ascan_key,
    error_key,
    event_kind,
    survey_event_subscriptions,
)
from schemas.zenoh_config import BLOCK_CLOSE_S, LEASE_S, ZenohTls, zenoh_config_json5

TLS_ENV = (
    "SCANCLOUD_ZENOH_TLS_ROOT_CA",
    "SCANCLOUD_ZENOH_TLS_CERTIFICATE",
    "SCANCLOUD_ZENOH_TLS_PRIVATE_KEY",
)
"""Environment of a client's Zenoh TLS: the CA, and its own certificate and key (mutual TLS)."""


def tls_from_env() -> ZenohTls | None:
    """The TLS of :data:`TLS_ENV`, or None when no root CA is set."""
    ca, cert, key = (os.environ.get(name) or None for name in TLS_ENV)
    return None if ca is None else ZenohTls(ca, cert, key)


def open_session(
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    mode: str = "peer",
    tls: ZenohTls | None = None,
    block_close_s: float = BLOCK_CLOSE_S,
    lease_s: float = LEASE_S,
) -> zenoh.Session:
    """A Zenoh session configured the ScanCloud way (explicit endpoints, no multicast).

    ``tls`` (default :func:`tls_from_env`) for ``tls/`` endpoints (docs/security.md);
    ``block_close_s``, ``lease_s``: how long a blocked put waits, and how long a silent link
    lasts, before Zenoh gives the link up (:func:`schemas.zenoh_config.zenoh_config_json5`).
    """
    conf = zenoh_config_json5(
        listen or [],
        connect or [],
        mode,
        tls=tls or tls_from_env(),
        block_close_s=block_close_s,
        lease_s=lease_s,
    )
    return zenoh.open(zenoh.Config.from_json5(conf))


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

    @property
    def matching(self) -> bool:
        """Whether an ingest subscribes to this cart's key now."""
        return bool(self._pub.matching_status.matching)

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


SurveyEvent = FramesStoredMsg | FrameRejectedMsg | AnalysisStoredMsg
_EVENT_TYPES = {STORED: FramesStoredMsg, ERRORS: FrameRejectedMsg, ANALYSES: AnalysisStoredMsg}


class SurveyEvents:
    """Follows every event of one survey: stored frames, rejections, analyses.

    Events queue up (at most ``max_events``; beyond that the oldest are dropped and counted in
    :attr:`dropped`) until read with :meth:`get` or iteration. It also keeps, per cart, the
    sequence numbers announced as stored, for :meth:`wait_stored`.

    Parameters
    ----------
    session : zenoh.Session
        An open session (:func:`open_session`) that reaches the service.
    survey : str
        The survey to follow.
    max_events : int
        Bound of the queue of unread events.
    """

    def __init__(self, session: zenoh.Session, survey: str, max_events: int = 100_000) -> None:
        self.survey = survey
        self._events: queue.Queue[SurveyEvent] = queue.Queue(maxsize=max_events)
        self._lock = threading.Condition()
        self._stored: dict[str, int] = {}  # cart -> traces announced stored or duplicate
        self._rejected: list[FrameRejectedMsg] = []
        self.dropped = 0
        self._subs = [
            session.declare_subscriber(key, self._on_sample)
            for key in survey_event_subscriptions(survey)
        ]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        kind = event_kind(str(sample.key_expr))
        event = _EVENT_TYPES[kind].model_validate_json(sample.payload.to_bytes())
        with self._lock:
            if isinstance(event, FramesStoredMsg):
                self._stored[event.cart] = (
                    self._stored.get(event.cart, 0) + event.stored + event.duplicates
                )
            elif isinstance(event, FrameRejectedMsg):
                self._rejected.append(event)
            self._lock.notify_all()
        while True:
            try:
                self._events.put_nowait(event)
                return
            except queue.Full:
                try:
                    self._events.get_nowait()
                    self.dropped += 1
                except queue.Empty:
                    pass

    def get(self, timeout_s: float | None = None) -> SurveyEvent | None:
        """The next event, or None after ``timeout_s`` without one."""
        try:
            return self._events.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def __iter__(self) -> Iterator[SurveyEvent]:
        """Events as they come (blocks; end it by closing or breaking out)."""
        while True:
            event = self.get(timeout_s=0.5)
            if event is not None:
                yield event

    def stored_traces(self, cart: str) -> int:
        """Traces of ``cart`` the service announced as committed (new or duplicate)."""
        with self._lock:
            return self._stored.get(cart, 0)

    @property
    def rejections(self) -> list[FrameRejectedMsg]:
        """Every rejection seen so far."""
        with self._lock:
            return list(self._rejected)

    def wait_stored(
        self,
        cart: str,
        traces: int,
        timeout_s: float,
        check: Callable[[], bool] | None = None,
        check_every_s: float = 0.5,
    ) -> bool:
        """Block until ``traces`` traces of ``cart`` are announced committed (False on timeout).

        Events are announcements, not a ledger: one sent before this subscription reached the
        service is never seen. ``check`` (a REST count, say) is asked every ``check_every_s``
        without an event, and its True ends the wait too.
        """
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while self._stored.get(cart, 0) < traces:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                if not self._lock.wait(min(left, check_every_s)) and check is not None:
                    self._lock.release()
                    try:
                        if check():
                            return True
                    finally:
                        self._lock.acquire()
            return True

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._subs = []

    def __enter__(self) -> SurveyEvents:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
