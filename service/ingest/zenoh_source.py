"""The Zenoh edge of the ingest: subscribe to every cart's frames, publish rejections."""

from __future__ import annotations

import logging
import threading
import time

import zenoh

from schemas.api import FrameRejectedMsg
from schemas.frames import FrameError
from schemas.keys import ASCAN_SUBSCRIPTION, error_key
from schemas.zenoh_config import zenoh_config_json5
from service.ingest.pipeline import IngestPipeline

log = logging.getLogger(__name__)


class ZenohSource:
    """Feeds every sample on ``scancloud/v1/*/*/ascans`` into the pipeline.

    The subscriber's handler is a bounded FIFO channel; a thread moves samples from it into
    the pipeline's bounded queue, blocking when that is full, so a slow store slows the
    carts down (their publishers use blocking congestion control) instead of losing frames.
    """

    def __init__(
        self,
        pipeline: IngestPipeline,
        listen: list[str],
        connect: list[str],
        mode: str = "peer",
        channel_size: int = 64,
    ) -> None:
        self.pipeline = pipeline
        conf = zenoh.Config.from_json5(zenoh_config_json5(listen, connect, mode=mode))
        self.session = zenoh.open(conf)
        self._sub = self.session.declare_subscriber(
            ASCAN_SUBSCRIPTION, zenoh.handlers.FifoChannel(channel_size)
        )
        self._thread = threading.Thread(target=self._run, name="zenoh-source", daemon=True)
        pipeline.on_reject = self.publish_rejection

    def start(self) -> None:
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        for sample in self._sub:  # ends when the subscriber is undeclared
            self.pipeline.submit(sample.payload.to_bytes(), key=str(sample.key_expr))

    def publish_rejection(self, survey: str | None, cart: str | None, exc: FrameError) -> None:
        """Tell the cart (and anyone listening) why its frame was refused."""
        if survey is None or cart is None:
            return
        msg = FrameRejectedMsg(
            survey=survey, cart=cart, reason=exc.reason.value, message=exc.message, t_s=time.time()
        )
        try:
            self.session.put(error_key(survey, cart), msg.model_dump_json())
        except zenoh.ZError:
            log.exception("could not publish a frame rejection")

    def close(self) -> None:
        self._sub.undeclare()
        self._thread.join(5)
        self.session.close()
