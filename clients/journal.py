"""A cart that loses nothing: every frame journaled on disk, sent again until it is stored.

Guarantee (docs/security.md, "Exactly once"): every frame :meth:`ReliableCart.publish`
returned from is stored by the service exactly once, whatever the service does meanwhile
(crash, SIGKILL, restart, a network cut), provided the service comes back before the cart
gives up (:attr:`ReliableCart.give_up_s`, unbounded by default) and the journal's disk holds.
It is at-least-once delivery made exactly-once storage by the ingest's idempotence:

1. the frame is appended to the journal (``frames.log``) before it is published;
2. it is published, and published again every ``resend_after_s`` until the service announces
   it committed (the ``stored`` event of :mod:`schemas.keys`, sent after its transaction), and
   at once when the ingest's subscription comes back after a gap (a restart);
3. the ingest stores a ``(survey, cart, seq)`` once: a frame sent twice is counted as
   duplicates, and announced again, so its acknowledgement is never lost for good;
4. acknowledgements are appended to ``acks.log``; a cart restarted on the same journal sends
   what was never acknowledged again.

Back-pressure: while more than ``max_pending_traces`` traces wait for their acknowledgement,
:meth:`ReliableCart.publish` blocks (the journal and the resends keep going), so an outage
costs the journal's disk, never unbounded memory.
"""

from __future__ import annotations

import logging
import struct
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from clients.stream import CartPublisher
from schemas.api import FramesStoredMsg
from schemas.frames import AscanFrame, encode_frame
from schemas.keys import stored_key

log = logging.getLogger(__name__)

_RECORD = struct.Struct("<QqqI")  # offset check, first seq, last seq, payload bytes


@dataclass
class JournalEntry:
    """One journaled frame: where its payload lies in ``frames.log`` and its state."""

    first_seq: int
    last_seq: int
    n_traces: int
    offset: int
    length: int
    sent_at: float = 0.0  # time.monotonic() of the last send (0: not sent)
    sends: int = 0


@dataclass
class CartJournal:
    """The append-only journal of one cart's frames and their acknowledgements.

    ``frames.log`` holds records ``(offset, first_seq, last_seq, n_bytes)`` then the encoded
    frame; ``acks.log`` one ``first_seq`` per line. Opening an existing folder reads both and
    keeps the frames not acknowledged as pending.

    Parameters
    ----------
    folder : Path
        The journal of this cart (created).
    fsync : bool
        ``os.fsync``-free by default (a cart's crash keeps what the OS wrote; a power cut may
        lose the last frames); True syncs every frame.
    """

    folder: Path
    fsync: bool = False
    pending: dict[int, JournalEntry] = field(default_factory=dict, init=False)
    journaled_traces: int = field(default=0, init=False)
    acked_traces: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._frames_path = self.folder / "frames.log"
        self._acks_path = self.folder / "acks.log"
        acked = set()
        if self._acks_path.exists():
            acked = {int(line) for line in self._acks_path.read_text().split()}
        for entry in self._scan():
            self.journaled_traces += entry.n_traces
            if entry.first_seq in acked:
                self.acked_traces += entry.n_traces
            else:
                self.pending[entry.first_seq] = entry
        self._frames = self._frames_path.open("ab")
        self._acks = self._acks_path.open("a")
        self._reader = self._frames_path.open("rb")

    def _scan(self) -> Iterator[JournalEntry]:
        """Every whole record of ``frames.log`` (a torn last record, from a crash, is cut)."""
        if not self._frames_path.exists():
            return
        size = self._frames_path.stat().st_size
        with self._frames_path.open("rb") as f:
            pos = 0
            while pos + _RECORD.size <= size:
                check, first, last, length = _RECORD.unpack(f.read(_RECORD.size))
                if check != pos or pos + _RECORD.size + length > size:
                    break
                f.seek(length, 1)
                yield JournalEntry(first, last, last - first + 1, pos + _RECORD.size, length)
                pos += _RECORD.size + length
        if pos < size:
            log.warning("journal %s: cut a torn record at byte %d", self._frames_path, pos)
            with self._frames_path.open("r+b") as f:
                f.truncate(pos)

    def append(self, payload: bytes, first_seq: int, last_seq: int) -> JournalEntry:
        """Journal one encoded frame (before it is sent)."""
        pos = self._frames.tell()
        self._frames.write(_RECORD.pack(pos, first_seq, last_seq, len(payload)))
        self._frames.write(payload)
        self._frames.flush()
        if self.fsync:
            import os

            os.fsync(self._frames.fileno())
        entry = JournalEntry(
            first_seq, last_seq, last_seq - first_seq + 1, pos + _RECORD.size, len(payload)
        )
        self.pending[first_seq] = entry
        self.journaled_traces += entry.n_traces
        return entry

    def read(self, entry: JournalEntry) -> bytes:
        """The payload of a journaled frame."""
        self._reader.seek(entry.offset)
        return self._reader.read(entry.length)

    def ack(self, first_seq: int) -> JournalEntry | None:
        """Mark the frame starting at ``first_seq`` stored (None when it is not pending)."""
        entry = self.pending.pop(first_seq, None)
        if entry is not None:
            self._acks.write(f"{first_seq}\n")
            self._acks.flush()
            self.acked_traces += entry.n_traces
        return entry

    @property
    def pending_traces(self) -> int:
        return self.journaled_traces - self.acked_traces

    def close(self) -> None:
        for f in (self._frames, self._acks, self._reader):
            f.close()


class ReliableCart:
    """A cart publisher with a journal: see the module docstring for what it guarantees.

    Parameters
    ----------
    session : zenoh.Session
        An open session that reaches the ingest (``clients.stream.open_session``).
    survey, cart : str
        Ids of the frames' survey and cart.
    journal_dir : Path
        The cart's journal (``<journal_dir>`` is this cart's own folder).
    resend_after_s : float
        A frame not acknowledged this long after its last send is sent again.
    max_pending_traces : int
        :meth:`publish` blocks while more traces than this wait for their acknowledgement.
    give_up_s : float or None
        :meth:`publish` and :meth:`flush` raise ``TimeoutError`` after waiting this long
        (None: never).
    """

    def __init__(
        self,
        session: zenoh.Session,
        survey: str,
        cart: str,
        journal_dir: Path,
        resend_after_s: float = 2.0,
        max_pending_traces: int = 100_000,
        give_up_s: float | None = None,
    ) -> None:
        self.survey, self.cart = survey, cart
        self.resend_after_s = resend_after_s
        self.max_pending_traces = max_pending_traces
        self.give_up_s = give_up_s
        self.journal = CartJournal(journal_dir)
        self.publisher = CartPublisher(session, survey, cart)
        self.resent_frames = 0
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._sub = session.declare_subscriber(stored_key(survey, cart), self._on_stored)
        self._thread = threading.Thread(target=self._resend_loop, name="cart-resend", daemon=True)
        self._thread.start()

    def _on_stored(self, sample: zenoh.Sample) -> None:
        msg = FramesStoredMsg.model_validate_json(sample.payload.to_bytes())
        with self._cond:
            if self.journal.ack(msg.first_seq) is not None:
                self._cond.notify_all()

    def _send(self, entry: JournalEntry, payload: bytes | None = None) -> None:
        self.publisher.publish_payload(payload or self.journal.read(entry), entry.n_traces)
        entry.sent_at = time.monotonic()
        entry.sends += 1

    def publish(self, frame: AscanFrame) -> None:
        """Journal the frame and send it; blocks while too many traces await their ack."""
        payload = encode_frame(frame)
        deadline = None if self.give_up_s is None else time.monotonic() + self.give_up_s
        with self._cond:
            while self.journal.pending_traces + frame.n_traces > self.max_pending_traces:
                if not self._cond.wait(self._left(deadline)) and self._expired(deadline):
                    raise TimeoutError(f"{self.cart}: no acknowledgement for {self.give_up_s} s")
            entry = self.journal.append(payload, int(frame.seq[0]), int(frame.seq[-1]))
        self._send(entry, payload)  # outside the lock: a blocking put must not stall the acks

    def flush(self, timeout_s: float | None = None) -> bool:
        """Wait until every journaled frame is acknowledged (False after ``timeout_s``)."""
        timeout_s = self.give_up_s if timeout_s is None else timeout_s
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._cond:
            while self.journal.pending:
                self._cond.wait(self._left(deadline))
                if self._expired(deadline) and self.journal.pending:
                    return False
            return True

    @staticmethod
    def _left(deadline: float | None) -> float:
        return 0.5 if deadline is None else max(0.0, min(0.5, deadline - time.monotonic()))

    @staticmethod
    def _expired(deadline: float | None) -> bool:
        return deadline is not None and time.monotonic() >= deadline

    def _resend_loop(self) -> None:
        connected = True
        while not self._stop.wait(0.1):
            if not self.publisher.matching:
                connected = False
                continue
            back = not connected  # the ingest's subscription came back: a restart
            connected = True
            now = time.monotonic()
            with self._cond:
                due = [
                    (e, self.journal.read(e))
                    for e in self.journal.pending.values()
                    if back or now - e.sent_at >= self.resend_after_s
                ]
            for entry, payload in due:
                self._send(entry, payload)
            if due:
                self.resent_frames += len(due)
                log.info("%s: sent %d unacknowledged frame(s) again", self.cart, len(due))

    def close(self) -> None:
        """Stop resending (what is pending stays in the journal for the next run)."""
        self._stop.set()
        self._thread.join(5)
        self._sub.undeclare()
        self.publisher.close()
        self.journal.close()
