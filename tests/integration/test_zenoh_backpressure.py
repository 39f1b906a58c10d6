"""Back-pressure never turns into loss: an ingest that stops reading for longer than Zenoh's
defaults allow (a blocked put closes the link after 5 s, a silent peer's link is closed after
its 10 s lease) must not lose the cart's frames.

Two real Zenoh sessions on loopback, configured as every ScanCloud process configures them
(:func:`clients.stream.open_session`). The subscriber reads through a small FIFO channel, as
the ingest does, and stops reading for a while after a few frames (a long checkpoint); the
publisher puts fragmented (100 kB) frames with blocking congestion control meanwhile. The
control case proves the test can fail: with Zenoh's defaults the same stall loses frames.
(Which of the two closes the link first varies from run to run under the defaults; a blocked
put alone did not close it reliably within 8 s. A second control, a 4-8 s stall under a 2 s
lease, was dropped: with both cores busy the link stayed open in 2 of 6 runs, so it could not
tell a working test from a broken one.)

The stall only tests something if the puts really block, so the publisher sends more than the
kernel's socket buffers can hold: Linux grows a loopback receive buffer up to ``tcp_rmem``'s
maximum (32 MiB here), which swallowed all of a 12 MB stream in one CI run, so that no put
waited and the control found nothing lost. Both tests now also check that a put did wait
longer than Zenoh's default allows.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from pathlib import Path

import zenoh

from clients.local_service import free_port
from clients.stream import CartPublisher, open_session
from schemas.keys import ASCAN_SUBSCRIPTION

FRAME_BYTES = 100_000  # over Zenoh's 64 kB batch: every frame travels in fragments
STALL_AFTER = 10
STALL_S = 11.0  # longer than Zenoh's default 5 s wait_before_close and 10 s lease
DRAIN_S = 20.0
ZENOH_DEFAULTS = {"block_close_s": 5.0, "lease_s": 10.0}


def _socket_buffer_bytes() -> int:
    """The most a loopback TCP link can hold in its kernel buffers: both maxima of Linux's
    autotuning (64 MiB where they cannot be read)."""
    try:
        return sum(
            int(Path(f"/proc/sys/net/ipv4/{name}").read_text().split()[2])
            for name in ("tcp_rmem", "tcp_wmem")
        )
    except (OSError, IndexError, ValueError):
        return 64 << 20


N_FRAMES = STALL_AFTER + math.ceil(2 * _socket_buffer_bytes() / FRAME_BYTES)
"""Twice what the kernel can buffer: the puts block for most of the stall."""


def _stream_through_a_stall(stall_s: float, **session: float) -> tuple[list[int], float]:
    """The frame indices the stalled subscriber received, in order, and the longest time
    one put waited."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sub_session = open_session(listen=[endpoint])
    pub_session = None
    received: list[int] = []
    try:
        sub = sub_session.declare_subscriber(ASCAN_SUBSCRIPTION, zenoh.handlers.FifoChannel(4))
        last_at = [time.monotonic()]

        def consume() -> None:
            for sample in sub:
                received.append(struct.unpack_from("<I", sample.payload.to_bytes())[0])
                last_at[0] = time.monotonic()
                if len(received) == STALL_AFTER:
                    time.sleep(stall_s)

        reader = threading.Thread(target=consume, daemon=True)
        reader.start()
        pub_session = open_session(connect=[endpoint], **session)
        pub = CartPublisher(pub_session, "s", "c")
        assert pub.wait_for_subscriber(10.0)
        filler = bytes(FRAME_BYTES - 4)
        longest_put = 0.0
        for i in range(N_FRAMES):
            started = time.monotonic()
            pub.publish_payload(struct.pack("<I", i) + filler, 1)
            longest_put = max(longest_put, time.monotonic() - started)
        deadline = time.monotonic() + DRAIN_S
        while len(received) < N_FRAMES and time.monotonic() < deadline:
            if time.monotonic() - last_at[0] > stall_s + 3.0:
                break  # nothing more is coming
            time.sleep(0.05)
        return list(received), longest_put
    finally:
        if pub_session is not None:
            pub_session.close()
        sub_session.close()


def test_a_stall_longer_than_zenohs_defaults_loses_nothing() -> None:
    received, longest_put = _stream_through_a_stall(STALL_S)
    assert longest_put > ZENOH_DEFAULTS["block_close_s"], "no put waited: the stall tested nothing"
    assert received == list(range(N_FRAMES))


def test_control_zenohs_default_close_and_lease_do_lose_frames() -> None:
    received, longest_put = _stream_through_a_stall(STALL_S, **ZENOH_DEFAULTS)
    assert len(received) < N_FRAMES, f"nothing lost; the longest put waited {longest_put:.1f} s"
    assert received[:STALL_AFTER] == list(range(STALL_AFTER))
