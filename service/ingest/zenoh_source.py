"""The Zenoh edge of the ingest: subscribe to every cart's frames, publish the survey events."""

from __future__ import annotations

import logging
import threading
import time

import zenoh
from pydantic import BaseModel

from schemas.api import AnalysisStoredMsg, FrameAccepted, FrameRejectedMsg, FramesStoredMsg
from schemas.frames import AscanFrame, FrameError
from schemas.keys import ASCAN_SUBSCRIPTION, analyses_key, error_key, stored_key
from schemas.zenoh_config import ZenohTls, zenoh_config_json5
from service.ingest.pipeline import IngestPipeline

log = logging.getLogger(__name__)


class ZenohSource:
    """Feeds every sample on ``scancloud/v1/*/*/ascans`` into the pipeline.

    The subscriber's handler is a bounded FIFO channel; a thread moves samples from it into
    the pipeline's bounded queue, blocking when that is full, so a slow store slows the
    carts down (their publishers use blocking congestion control) instead of losing frames.

    It publishes the survey events of :mod:`schemas.keys`: why a frame was rejected, what each
    committed frame stored, and each stored analysis (:meth:`publish_analysis`).
    """

    def __init__(
        self,
        pipeline: IngestPipeline,
        listen: list[str],
        connect: list[str],
        mode: str = "peer",
        channel_size: int = 64,
        tls: ZenohTls | None = None,
    ) -> None:
        self.pipeline = pipeline
        conf = zenoh.Config.from_json5(zenoh_config_json5(listen, connect, mode=mode, tls=tls))
        self.session = zenoh.open(conf)
        self._sub = self.session.declare_subscriber(
            ASCAN_SUBSCRIPTION, zenoh.handlers.FifoChannel(channel_size)
        )
        self._thread = threading.Thread(target=self._run, name="zenoh-source", daemon=True)
        pipeline.on_reject = self.publish_rejection
        pipeline.on_commit = self.publish_stored

    def start(self) -> None:
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        for sample in self._sub:  # ends when the subscriber is undeclared
            try:
                self.pipeline.submit(sample.payload.to_bytes(), key=str(sample.key_expr))
            except Exception:  # one sample's failure must not end the ingest's subscription
                log.exception("could not submit a sample of %s", sample.key_expr)

    def _put(self, key: str, msg: BaseModel) -> None:
        try:
            self.session.put(key, msg.model_dump_json())
        except zenoh.ZError:  # an event lost is logged; the data it announces is stored
            log.exception("could not publish the event on %s", key)

    def publish_rejection(self, survey: str | None, cart: str | None, exc: FrameError) -> None:
        """Tell the cart (and anyone listening) why its frame was refused."""
        if survey is None or cart is None:
            return
        msg = FrameRejectedMsg(
            survey=survey, cart=cart, reason=exc.reason.value, message=exc.message, t_s=time.time()
        )
        self._put(error_key(survey, cart), msg)

    def publish_stored(self, frame: AscanFrame, accepted: FrameAccepted) -> None:
        """Announce a committed frame (after its transaction: what it says is stored)."""
        msg = FramesStoredMsg(
            survey=frame.survey,
            cart=frame.cart,
            first_seq=int(frame.seq[0]),
            last_seq=int(frame.seq[-1]),
            traces=accepted.traces,
            stored=accepted.stored,
            duplicates=accepted.duplicates,
            points=accepted.points,
            t_s=time.time(),
        )
        self._put(stored_key(frame.survey, frame.cart), msg)

    def publish_analysis(self, analysis: dict) -> None:
        """Announce an analysis the service stored (``analysis`` as the API returns it)."""
        msg = AnalysisStoredMsg(
            survey=analysis["survey_id"],
            id=analysis["id"],
            last_point_id=analysis["last_point_id"],
            n_points=analysis["n_points"],
            label=analysis.get("label"),
            r_sc=analysis.get("r_sc"),
            t_s=time.time(),
        )
        self._put(analyses_key(msg.survey), msg)

    def stop_receiving(self) -> None:
        """Take no more frames (the pipeline then drains, announcing what it commits)."""
        self._sub.undeclare()
        self._thread.join(5)

    def close(self) -> None:
        """Close the session: after the pipeline stopped, so its last events go out."""
        self.pipeline.on_commit = None
        self.session.close()
