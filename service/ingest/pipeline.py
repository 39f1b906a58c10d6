"""The ingest pipeline: frames in, ScanCloud points and raw traces committed out.

One path for every source (Zenoh subscriber, HTTP upload, file replay): ``submit`` decodes and
validates a frame in the caller's thread (a bad frame is rejected whole, with a reason) and
puts it on a bounded queue (a full queue blocks the source, which is the back-pressure that
reaches the cart through Zenoh's blocking congestion control). Three threads follow, each
handing batches to the next in order through a queue of two:

* *prepare* batches frames up to ``batch_traces`` or ``max_latency_s``, refuses frames of
  unknown surveys, drops A-scans already stored, runs the amplitude analysis per cart (the
  per-trace peak picking on ``analysis_threads`` threads) and builds the batch's Arrow tables;
* *seal* writes the batch's raw Parquet segments (fsync + rename);
* *commit* inserts the batch's rows in one DuckDB transaction (:mod:`service.store.writer`).

Sealing batch n + 1 overlaps committing batch n; both release the GIL. A frame's submitter may
wait on a future that resolves to a :class:`FrameAccepted` once the batch holding it
committed, or to the :class:`FrameError` that rejected it.
"""

from __future__ import annotations

import itertools
import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa

from scancloud.amplitude import (
    Acquisition,
    AmplitudeConfig,
    CartState,
    Picks,
    clean_traces,
    pick_points,
)
from scancloud.spatial import morton_key
from schemas.api import FrameAccepted
from schemas.frames import AscanFrame, FrameError, RejectReason, decode_frame
from schemas.keys import parse_ascan_key
from service.ingest.metrics import IngestMetrics
from service.store import raw_segments
from service.store.database import Store
from service.store.rows import fetch_one, fetch_value
from service.store.writer import BatchWrite, SegmentWrite, commit_rows, seal_segments

log = logging.getLogger(__name__)

ZKEY_CELL_M = 0.05
MIN_CHUNK_TRACES = 1024  # smaller chunks are not worth a thread hand-off
RejectHook = Callable[[str | None, str | None, FrameError], None]
CommitHook = Callable[[AscanFrame, FrameAccepted], None]
"""Called from the commit thread after each committed frame (the Zenoh edge announces it)."""


@dataclass(frozen=True)
class IngestConfig:
    """Batching and analysis parameters of the pipeline."""

    batch_traces: int = 16384
    max_latency_s: float = 0.1
    queue_frames: int = 256
    analysis_threads: int = 2
    amplitude: AmplitudeConfig = field(default_factory=AmplitudeConfig)


@dataclass
class _Submission:
    payload: bytes
    key: str | None
    future: Future | None


@dataclass
class _Pending:
    frame: AscanFrame
    future: Future | None
    stored: int = 0
    duplicates: int = 0
    points: int = 0


@dataclass(frozen=True)
class _Survey:
    velocity_m_per_ns: float
    origin_m: tuple[float, float, float]


@dataclass
class _Prepared:
    write: BatchWrite
    pending: list[_Pending]
    received_at: float
    segment_rows: list[dict] | None = None
    error: BaseException | None = None


_STOP = object()


def _gather(parts: list[np.ndarray], order: np.ndarray | None) -> np.ndarray:
    """Concatenate per-frame arrays, then pick ``order`` (None: all, as they are; one copy)."""
    whole = np.concatenate(parts) if len(parts) > 1 else np.asarray(parts[0])
    return whole if order is None else whole[order]


class IngestPipeline:
    """Turns submitted frames into committed ScanCloud batches (see the module docstring)."""

    def __init__(
        self,
        store: Store,
        config: IngestConfig,
        metrics: IngestMetrics,
        on_reject: RejectHook | None = None,
        on_commit: CommitHook | None = None,
    ) -> None:
        self.store = store
        self.config = config
        self.metrics = metrics
        self.on_reject = on_reject
        self.on_commit = on_commit
        self._queue: queue.Queue = queue.Queue(maxsize=config.queue_frames)
        self._seals: queue.Queue = queue.Queue(maxsize=2)
        self._commits: queue.Queue = queue.Queue(maxsize=2)
        self._prepare_cur = store.cursor()
        self._commit_cur = store.cursor()
        self._surveys: dict[str, _Survey] = {}
        self._known_carts: set[tuple[str, str]] = set()
        self._hwm: dict[tuple[str, str], int] = {}
        self._states: dict[tuple, CartState] = {}
        self._invalidate = threading.Event()
        self._next_point_id, self._next_segment_id = self._load_counters()
        self._threads = [
            threading.Thread(target=self._prepare_loop, name="ingest-prepare", daemon=True),
            threading.Thread(target=self._seal_loop, name="ingest-seal", daemon=True),
            threading.Thread(target=self._commit_loop, name="ingest-commit", daemon=True),
        ]
        self.failed: BaseException | None = None
        self._sample_view = False
        self._pool = ThreadPoolExecutor(max(1, config.analysis_threads), "ingest-analysis")

    # -- public -------------------------------------------------------------------------
    def start(self) -> None:
        for t in self._threads:
            t.start()

    def stop(self, timeout: float = 30.0) -> None:
        """Flush what was submitted, commit it, and stop both threads."""
        self._queue.put(_STOP)
        for t in self._threads:
            t.join(timeout)
        self._pool.shutdown(wait=True)

    @property
    def alive(self) -> bool:
        return all(t.is_alive() for t in self._threads) and self.failed is None

    def queue_depth(self) -> int:
        return self._queue.qsize()

    def submit(self, payload: bytes, key: str | None = None, wait: bool = False) -> Future | None:
        """Decode and queue one frame (blocks while the queue is full); a future if ``wait``.

        Decoding and validation run in the caller's thread (the Zenoh source or an HTTP worker),
        so a bad frame is rejected before it takes a place in the queue.
        """
        future: Future | None = Future() if wait else None
        self.metrics.frames_received.inc()
        decoded = self._decode(_Submission(bytes(payload), key, future))
        if decoded is not None:
            self._queue.put(decoded)
        return future

    # -- prepare thread -----------------------------------------------------------------
    def _load_counters(self) -> tuple[int, int]:
        cur = self._prepare_cur
        point = fetch_value(cur, "SELECT coalesce(max(id), 0) + 1 FROM points")
        segment = fetch_value(cur, "SELECT coalesce(max(id), 0) + 1 FROM segments")
        return int(point), int(segment)

    def _prepare_loop(self) -> None:
        try:
            stopping = False
            while not stopping:
                pending, stopping, received_at = self._collect()
                if pending:
                    self._seals.put(self._prepare(pending, received_at))
        except BaseException as exc:  # the thread must not die silently
            log.exception("ingest prepare thread failed")
            self.failed = exc
        finally:
            self._seals.put(_STOP)

    def _collect(self) -> tuple[list[_Pending], bool, float]:
        """Block for the first frame, then gather until the batch is full or old enough."""
        try:
            item = self._queue.get(timeout=0.25)
        except queue.Empty:
            return [], False, 0.0
        received_at = time.monotonic()
        deadline = received_at + self.config.max_latency_s
        pending: list[_Pending] = []
        traces = 0
        while True:
            if item is _STOP:
                return pending, True, received_at
            if self._survey(item.frame.survey) is None:
                self._reject(
                    item.future,
                    item.frame.survey,
                    item.frame.cart,
                    FrameError(
                        RejectReason.UNKNOWN_SURVEY, f"survey {item.frame.survey!r} does not exist"
                    ),
                )
            else:
                pending.append(item)
                traces += item.frame.n_traces
            remaining = deadline - time.monotonic()
            if traces >= self.config.batch_traces or remaining <= 0:
                return pending, False, received_at
            try:
                item = self._queue.get(timeout=remaining)
            except queue.Empty:
                return pending, False, received_at

    def _decode(self, sub: _Submission) -> _Pending | None:
        survey = cart = None
        try:
            if sub.key is not None:
                try:
                    survey, cart = parse_ascan_key(sub.key)
                except ValueError as exc:  # a key that is not an A-scan key
                    raise FrameError(RejectReason.KEY_MISMATCH, str(exc)) from None
            frame = decode_frame(sub.payload)
            if sub.key is not None and (frame.survey, frame.cart) != (survey, cart):
                raise FrameError(
                    RejectReason.KEY_MISMATCH,
                    f"frame of {frame.survey}/{frame.cart} published on key {sub.key}",
                )
        except FrameError as exc:
            self._reject(sub.future, survey, cart, exc)
            return None
        except Exception as exc:  # a decoder defect: the frame is refused, never the service
            log.exception("frame decoder failed")
            self._reject(sub.future, survey, cart, FrameError(RejectReason.MALFORMED, repr(exc)))
            return None
        return _Pending(frame, sub.future)

    def _reject(
        self, future: Future | None, survey: str | None, cart: str | None, exc: FrameError
    ) -> None:
        self.metrics.frames_rejected.labels(reason=exc.reason.value).inc()
        log.warning("rejected frame (%s/%s): %s", survey or "?", cart or "?", exc)
        if self.on_reject is not None:
            self.on_reject(survey, cart, exc)
        if future is not None:
            future.set_exception(exc)

    def _survey(self, survey_id: str) -> _Survey | None:
        found = self._surveys.get(survey_id)
        if found is None:
            row = fetch_one(
                self._prepare_cur,
                "SELECT velocity_m_per_ns, x_min_m, y_min_m FROM surveys WHERE id = ?",
                [survey_id],
            )
            if row is None:
                return None
            found = self._surveys[survey_id] = _Survey(
                float(row[0]), (float(row[1]), float(row[2]), 0.0)
            )
        return found

    def _high_water_mark(self, survey: str, cart: str) -> int:
        key = (survey, cart)
        if self._invalidate.is_set():
            self._drain()
            self._hwm.clear()
            self._invalidate.clear()
        if key not in self._hwm:
            row = fetch_one(
                self._prepare_cur,
                "SELECT max(seq) FROM ascans WHERE survey_id = ? AND cart = ?",
                [survey, cart],
            )
            self._hwm[key] = -1 if row[0] is None else int(row[0])
        return self._hwm[key]

    def _stored_seqs(self, survey: str, cart: str, seq: np.ndarray) -> np.ndarray:
        """Mask of ``seq`` already committed (waits for batches in flight first)."""
        self._drain()
        rows = self._prepare_cur.execute(
            "SELECT seq FROM ascans WHERE survey_id = ? AND cart = ? AND seq BETWEEN ? AND ?",
            [survey, cart, int(seq.min()), int(seq.max())],
        ).fetchnumpy()["seq"]
        return np.isin(seq, rows)

    def _prepare(self, pending: list[_Pending], received_at: float) -> _Prepared:
        write = BatchWrite()
        groups: dict[tuple, list[_Pending]] = {}
        for p in pending:
            f = p.frame
            acq = (
                f.n_samples,
                f.samples.dtype.str,
                f.dt_ns,
                f.time_zero_sample,
                f.antenna_freq_hz,
                f.antenna_offset_m,
            )
            groups.setdefault((f.survey, f.cart, acq), []).append(p)
        for (survey, cart, _), items in groups.items():
            items.sort(key=lambda p: p.frame.first_seq)
            self._prepare_group(survey, cart, items, write)
        return _Prepared(write, pending, received_at)

    def _prepare_group(
        self, survey: str, cart: str, items: list[_Pending], write: BatchWrite
    ) -> None:
        frames = [p.frame for p in items]
        seq = np.concatenate([f.seq for f in frames])
        owner = np.repeat(np.arange(len(items)), [f.n_traces for f in frames])
        _, first = np.unique(seq, return_index=True)
        keep = np.zeros(seq.shape[0], bool)
        keep[first] = True
        hwm = self._high_water_mark(survey, cart)
        old = keep & (seq <= hwm)
        if old.any():
            keep[old] &= ~self._stored_seqs(survey, cart, seq[old])
        dup_counts = np.bincount(owner[~keep], minlength=len(items))
        idx = np.flatnonzero(keep)
        idx = idx[np.argsort(seq[idx], kind="stable")]
        stored_counts = np.bincount(owner[idx], minlength=len(items))
        for p, d, s in zip(items, dup_counts, stored_counts, strict=True):
            p.duplicates, p.stored = int(d), int(s)
        if idx.size == 0:
            return
        f0 = frames[0]
        order = None if idx.size == seq.size and bool(np.all(idx[1:] > idx[:-1])) else idx
        cols = {
            name: _gather([getattr(f, name) for f in frames], order)
            for name in ("seq", "t_s", "x_m", "y_m", "heading_rad", "stacks")
        }
        # in-order batches (the usual case) keep each frame's samples where decoding put them
        parts = [f.samples for f in frames]
        samples = parts if order is None else [_gather(parts, order)]
        info = self._surveys[survey]
        acq = Acquisition(
            f0.dt_ns,
            f0.time_zero_sample,
            f0.antenna_freq_hz,
            f0.antenna_offset_m,
            info.velocity_m_per_ns,
        )
        state_key = (survey, cart, f0.n_samples, f0.dt_ns, f0.time_zero_sample)
        state = self._states.setdefault(state_key, CartState())
        picks = self._analyse(samples, acq, state, cols["stacks"])
        if (survey, cart) not in self._known_carts:
            self._known_carts.add((survey, cart))
            write.new_carts.append((survey, cart, state.reference))
        self._hwm[(survey, cart)] = max(hwm, int(cols["seq"][-1]))
        seg_id = self._next_segment_id
        self._next_segment_id += 1
        self._add_segment(write, survey, cart, seg_id, cols, samples, f0)
        self._add_ascans(write, survey, cart, seg_id, cols, picks)
        self._add_points(write, survey, cart, cols, picks, info)
        point_owner = owner[idx][picks.trace]
        for p, c in zip(items, np.bincount(point_owner, minlength=len(items)), strict=True):
            p.points = int(c)

    def _analyse(
        self, samples: list[np.ndarray], acq: Acquisition, state: CartState, stacks: np.ndarray
    ) -> Picks:
        """The stateful cleaning in order, then the per-trace picking in parallel chunks (each
        trace against the threshold of its ``stacks``)."""
        cfg = self.config.amplitude
        n = sum(part.shape[0] for part in samples)
        cleaned = np.empty((n, samples[0].shape[1]), np.float32)
        offset = 0
        for part in samples:
            clean_traces(part, acq, cfg, state, out=cleaned[offset : offset + part.shape[0]])
            offset += part.shape[0]
        chunks = min(self.config.analysis_threads, max(1, n // MIN_CHUNK_TRACES))
        if chunks == 1:
            return pick_points(cleaned, acq, cfg, state.reference, stacks)
        bounds = np.linspace(0, n, chunks + 1).astype(int)
        ref = state.reference
        futures = [
            self._pool.submit(pick_points, cleaned[lo:hi], acq, cfg, ref, stacks[lo:hi])
            for lo, hi in itertools.pairwise(bounds)
        ]
        parts = [f.result() for f in futures]
        return Picks.concat(parts, bounds[:-1])

    def _add_segment(
        self,
        write: BatchWrite,
        survey: str,
        cart: str,
        seg_id: int,
        cols: dict[str, np.ndarray],
        samples: list[np.ndarray],
        f0: AscanFrame,
    ) -> None:
        meta = {
            "survey": survey,
            "cart": cart,
            "dt_ns": repr(f0.dt_ns),
            "time_zero_sample": repr(f0.time_zero_sample),
            "antenna_freq_hz": repr(f0.antenna_freq_hz),
            "antenna_offset_m": repr(f0.antenna_offset_m),
        }
        table = raw_segments.segment_table(
            seg_id, cols["seq"], cols["t_s"], cols["x_m"], cols["y_m"], samples, meta
        )
        row = {
            "id": seg_id,
            "survey_id": survey,
            "cart": cart,
            "n_traces": int(cols["seq"].shape[0]),
            "first_seq": int(cols["seq"][0]),
            "last_seq": int(cols["seq"][-1]),
            "n_samples": int(f0.n_samples),
            "sample_type": f0.samples.dtype.name,
            "dt_ns": f0.dt_ns,
            "time_zero_sample": f0.time_zero_sample,
            "antenna_freq_hz": f0.antenna_freq_hz,
            "antenna_offset_m": f0.antenna_offset_m,
        }
        path = raw_segments.segment_relative_path(survey, cart, seg_id)
        write.segments.append(SegmentWrite(path, table, row))

    def _add_ascans(
        self,
        write: BatchWrite,
        survey: str,
        cart: str,
        seg_id: int,
        cols: dict[str, np.ndarray],
        picks: Picks,
    ) -> None:
        n = cols["seq"].shape[0]
        n_points = np.bincount(picks.trace, minlength=n).astype(np.uint8)
        r_amp = np.zeros(n, np.float32)
        strongest = picks.rank == 0
        r_amp[picks.trace[strongest]] = picks.amplitude[strongest]
        write.ascans.append(
            pa.table(
                {
                    "survey_id": pa.repeat(survey, n),
                    "cart": pa.repeat(cart, n),
                    **{k: cols[k] for k in ("seq", "t_s", "x_m", "y_m", "heading_rad", "stacks")},
                    "segment_id": np.full(n, seg_id, np.int64),
                    "segment_row": np.arange(n, dtype=np.int32),
                    "n_points": n_points,
                    "r_amp": r_amp,
                }
            )
        )

    def _add_points(
        self,
        write: BatchWrite,
        survey: str,
        cart: str,
        cols: dict[str, np.ndarray],
        picks: Picks,
        info: _Survey,
    ) -> None:
        m = len(picks)
        if m == 0:
            return
        x = cols["x_m"][picks.trace]
        y = cols["y_m"][picks.trace]
        zkey = morton_key(np.column_stack([x, y, picks.depth_m]), info.origin_m, ZKEY_CELL_M)
        order = np.argsort(zkey, kind="stable")
        ids = np.arange(self._next_point_id, self._next_point_id + m, dtype=np.int64)
        self._next_point_id += m
        write.points.append(
            pa.table(
                {
                    "id": ids,
                    "survey_id": pa.repeat(survey, m),
                    "cart": pa.repeat(cart, m),
                    "seq": cols["seq"][picks.trace][order],
                    "rank": picks.rank[order],
                    "x_m": x[order],
                    "y_m": y[order],
                    "twt_ns": picks.twt_ns[order],
                    "depth_m": picks.depth_m[order],
                    "amplitude": picks.amplitude[order],
                    "polarity": picks.polarity[order],
                    "zkey": zkey[order],
                }
            )
        )

    # -- commit thread ------------------------------------------------------------------
    def _drain(self) -> None:
        """Wait until every prepared batch is sealed and committed (or failed)."""
        self._seals.join()
        self._commits.join()

    def _seal_loop(self) -> None:
        """Write the raw segments of each batch, in order, ahead of its DuckDB commit."""
        while True:
            item = self._seals.get()
            try:
                if item is _STOP:
                    self._commits.put(_STOP)
                    return
                try:
                    item.segment_rows = seal_segments(self.store.raw_dir, item.write)
                except Exception as exc:  # the commit thread reports it with the batch
                    item.error = exc
                self._commits.put(item)
            finally:
                self._seals.task_done()

    def _commit_loop(self) -> None:
        while True:
            item = self._commits.get()
            try:
                if item is _STOP:
                    return
                self._commit(item)
            finally:
                self._commits.task_done()

    def _commit(self, prepared: _Prepared) -> None:
        write = prepared.write
        started = time.perf_counter()
        try:
            if prepared.error is not None:
                raise prepared.error
            if write.n_traces:
                commit_rows(self._commit_cur, write, prepared.segment_rows or [])
                if write.segments and not self._sample_view:
                    self.store.ensure_sample_view()
                    self._sample_view = True
        except Exception as exc:
            log.exception("batch commit failed; %d traces not stored", write.n_traces)
            self.metrics.batches_failed.inc()
            self._invalidate.set()
            for p in prepared.pending:
                if p.future is not None:
                    p.future.set_exception(exc)
            return
        self.metrics.observe_commit(
            write.n_traces,
            write.n_points,
            time.perf_counter() - started,
            time.monotonic() - prepared.received_at,
        )
        for p in prepared.pending:
            self.metrics.traces_duplicate.inc(p.duplicates)
            f = p.frame
            accepted = FrameAccepted(
                survey=f.survey,
                cart=f.cart,
                traces=f.n_traces,
                stored=p.stored,
                duplicates=p.duplicates,
                points=p.points,
            )
            if p.future is not None:
                p.future.set_result(accepted)
            if self.on_commit is not None:
                self.on_commit(f, accepted)
