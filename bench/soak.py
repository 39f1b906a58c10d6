"""Soak: the real service ingesting at 80 % of its measured capacity while it answers queries.

One run, one service (``scancloud serve`` as a child, default settings), one survey, one cart:

1. *Capacity*: a burst of pre-encoded frames (100 A-scans x 512 int16 each) put as fast as
   Zenoh's blocking congestion control lets them, timed from the first put until the service
   reports every A-scan committed: :mod:`bench.ingest`'s publisher and measurement, unchanged.
2. *Idle baseline*: the query mix below at the same rate on the idle service, same survey.
3. *Soak*: a publisher in another process encodes and puts frames (seq continuing after the
   burst) paced by a token bucket at ``LOAD_FRACTION`` of the capacity for ``duration_s``,
   while this process runs the query mix and a monitor thread samples, every second, the
   service's RSS (``VmRSS`` of ``/proc/<pid>/status``), its committed count (``/metrics``)
   and DuckDB's own memory (``duckdb_memory()`` through ``POST /v1/query``).
4. *Drain and count*: once the last put returned, wait until ``/metrics`` counts every A-scan
   committed, then count the stream's rows (``count(*)`` and ``count(DISTINCT seq)`` through
   ``POST /v1/query``) against what the publisher sent.

Definitions of the figures:

* memory growth = median RSS over the last third of the stream / median RSS over its middle
  third, minus one (the first third is the warm-up: DuckDB's buffers and the allocators fill
  up). Windows of a third span several cycles of DuckDB's checkpoint saw-tooth (the WAL's
  data is held in memory until a checkpoint writes it out: about 200 MB up and down every
  ~20 s at this rate), so a steady service reads about 0 % and a leak reads as growth; shorter
  windows would read the saw-tooth's phase. The troughs (minimum of each window) are reported
  too;
* nothing lost = the stream's rows number what the publisher put, once each, seq
  contiguous from the first one after the burst;
* stream rate = A-scans put / (last put - first put); it "kept" the target when >=
  ``RATE_TOLERANCE`` of it. The publisher blocks when the ingest pushes back, so a service
  that cannot keep up shows here (and as the backlog: sent - committed, per sample), not as
  loss. Unlike the burst's, the stream's frames are encoded as they go (about 0.5 ms each),
  on the same cores as the service;
* query latency = the wall time of one HTTP request, response read, on one keep-alive client;
  the loop starts one query every ``1 / QUERY_RATE_PER_S`` s, never catching up in a burst
  when one ran long (so a slow service gets fewer queries); kinds in turn: points in a
  1 m x 1 m x 0.5 m box (limit 1000), the survey's stats, a depth profile aggregate through
  ``POST /v1/query``, and a page of the A-scan index after the newest sent seq minus
  ``LATEST_BEHIND``.

The JSON of the result is written under ``<tmp>/scancloud-bench-results/`` and its path
printed. The data directory is a temporary folder removed at the end; the run refuses to
start the stream when its projected size (bytes per A-scan of the burst times the stream's
A-scans) exceeds ``DISK_FRACTION`` of the free space.
"""

from __future__ import annotations

import itertools
import json
import multiprocessing as mp
import os
import shutil
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from enum import StrEnum
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from rich.console import Console
from rich.markup import escape

from bench import ingest, query
from bench._procs import (
    BenchError,
    Service,
    figures_table,
    load_avg,
    machine_info,
    percentiles_ms,
    print_machine,
    recv,
    stop_process,
)
from bench.ingest import FRAME_TRACES, N_SAMPLES
from clients.rest import ScanCloudClient
from schemas.zenoh_config import LEASE_S

FULL_DURATION_S = 600.0
QUICK_DURATION_S = 60.0
FULL_BURST_TRACES = 500_000
QUICK_BURST_TRACES = 200_000
FULL_BASELINE_S = 30.0
QUICK_BASELINE_S = 6.0
LOAD_FRACTION = 0.8
BUCKET_S = 0.1  # the token bucket holds 0.1 s of frames: a short stall is caught up, no more
SAMPLE_DTYPE = "int16"
"""16-bit samples, as field radars record them (GSSI, MALA, pulseEKKO): half the disk of
float32, so that ten minutes at 80 % of this machine's capacity fit its disk."""
MEM_WINDOW = 1.0 / 3.0  # warm-up, then the middle and the last third are compared
TARGET_GROWTH_PCT = 10.0
RATE_TOLERANCE = 0.97  # the stream "kept the rate" when it put >= 97 % of the target
QUERY_RATE_PER_S = 10.0
SAMPLE_S = 1.0
PROGRESS_S = 10.0
DRAIN_POLL_S = 0.1
DRAIN_QUIET_S = 20.0  # the drain gives up on A-scans that never come after this long
# The stream is refused when projected over this share of the free disk; the projection
# assumes the target rate throughout (600 s runs wrote 38 GB of the 52-57 GB projected).
DISK_FRACTION = 0.85
# DuckDB keeps the blocks that queries read (its BASE_TABLE memory) until its memory_limit:
# with the service's default 4 GB that cache grew with the store for the whole 10 minutes
# (measured: 680 -> 1,144 MB between the thirds, while the RSS outside DuckDB grew 3.4 %),
# when the stats query still scanned every point. The soak bounds it at 1 GB (512 MB was too
# little for a distinct count over the 20 M A-scans: out of memory).
DUCKDB_MEMORY_LIMIT = "1GB"
DUCKDB_TAGS_SQL = (
    "SELECT tag, memory_usage_bytes FROM duckdb_memory() WHERE memory_usage_bytes > 0 "
    "ORDER BY memory_usage_bytes DESC"
)
CART = ingest.CART

BOX_XY_M = 1.0
BOX_DEPTH_M = 0.5
BOX_Y_MAX_M = 0.9  # boxes in the first lines, which the quick burst covers already
BOX_DEPTH_MAX_M = 2.5
POINTS_LIMIT = 1000
STRIP_M = 10.0
LATEST_BEHIND = 20_000  # A-scans: the index page starts this far behind the newest sent
LATEST_LIMIT = 100


class QueryKind(StrEnum):
    """The reads of the query mix, issued in this order, round robin."""

    POINTS = "points box"
    STATS = "stats"
    AGGREGATE = "sql aggregate"
    LATEST = "latest A-scans"


# -- pacing and the stream publisher (child process) -------------------------------------
class TokenBucket:
    """One token per frame, earned at ``rate_per_s``, at most ``capacity`` kept.

    :meth:`take` returns at once while a token is there and otherwise sleeps until one is:
    puts run at ``rate_per_s`` on average, and after a stall (a blocking put) at most
    ``capacity`` frames go out back to back.

    Examples
    --------
    >>> clock = [0.0]
    >>> bucket = TokenBucket(10.0, 1.0, clock=lambda: clock[0],
    ...                      sleep=lambda s: clock.__setitem__(0, clock[0] + s))
    >>> for _ in range(3):
    ...     bucket.take()
    >>> round(clock[0], 6)
    0.2
    """

    def __init__(
        self,
        rate_per_s: float,
        capacity: float,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if rate_per_s <= 0 or capacity < 1:
            raise ValueError("rate_per_s must be > 0 and capacity >= 1")
        self.rate_per_s, self.capacity = rate_per_s, capacity
        self._clock, self._sleep = clock, sleep
        self._tokens = 1.0
        self._stamp = clock()

    def _refill(self) -> None:
        now = self._clock()
        self._tokens = min(self.capacity, self._tokens + (now - self._stamp) * self.rate_per_s)
        self._stamp = now

    def take(self) -> None:
        self._refill()
        if self._tokens < 1.0:
            self._sleep((1.0 - self._tokens) / self.rate_per_s)
            self._refill()
        self._tokens -= 1.0


def _stream_publisher_main(
    conn: Any,
    endpoint: str,
    survey: str,
    cart: str,
    first_frame: int,
    sent: Any,
    seed: int,
    log_path: str,
) -> None:
    """Child: connect, then on ("go", ascans_per_s, duration_s) encode and put paced frames.

    Frames are ``first_frame``, ``first_frame + 1``, ... of :func:`bench.ingest.encode_frame_at`
    (seq continues after the burst). ``sent`` (a shared int64) holds the A-scans put so far.
    Messages: ("ready",) once the ingest subscribes; ("sent", frames, ascans, t0, t1,
    encode_s, put_s) after the last put (``time.monotonic()``); ("error", text). The session
    stays open until ("close",), so nothing still queued is dropped. Zenoh's own warnings
    and errors (a link closed under back-pressure, a reconnection) go to ``log_path``.
    """
    import zenoh

    from clients.stream import CartPublisher, open_session

    try:
        log_fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log_fd, 2)  # Zenoh's Rust logger writes to stderr
        zenoh.init_log_from_env_or("warn")
        pool = ingest.sample_pool(seed, SAMPLE_DTYPE)
        session = open_session(connect=[endpoint])
        try:
            pub = CartPublisher(session, survey, cart)
            if not pub.wait_for_subscriber(timeout_s=30.0):
                conn.send(("error", f"no subscriber matched within 30 s at {endpoint}"))
                return
            conn.send(("ready",))
            msg = conn.recv()
            if msg[0] != "go":
                return
            _, ascans_per_s, duration_s = msg
            rate = ascans_per_s / FRAME_TRACES
            bucket = TokenBucket(rate, max(1.0, rate * BUCKET_S))
            start_s = time.time()
            encode_s = put_s = 0.0
            i = first_frame
            t0 = time.monotonic()
            t_end = t0 + duration_s
            while True:
                bucket.take()
                t = time.monotonic()
                if t >= t_end:
                    break
                payload = ingest.encode_frame_at(survey, cart, pool, i, start_s)
                t_put = time.monotonic()
                pub.publish_payload(payload, FRAME_TRACES)
                encode_s += t_put - t
                put_s += time.monotonic() - t_put
                i += 1
                sent.value = (i - first_frame) * FRAME_TRACES
            t1 = time.monotonic()
            frames = i - first_frame
            conn.send(("sent", frames, frames * FRAME_TRACES, t0, t1, encode_s, put_s))
            while conn.recv()[0] != "close":
                pass
            pub.close()
        finally:
            session.close()
    except (EOFError, KeyboardInterrupt):
        return
    except Exception as exc:
        conn.send(("error", f"stream publisher: {exc!r}"))


def _zenoh_log_summary(path: Path) -> dict[str, Any]:
    """Zenoh's warnings and errors in the publisher's log: counts and the first few lines."""
    lines = path.read_text(errors="replace").splitlines() if path.exists() else []
    flagged = [ln for ln in lines if "WARN" in ln or "ERROR" in ln]  # ANSI-coloured levels
    closed = [ln for ln in flagged if "Closing transport" in ln]
    return {
        "path": str(path),
        "warnings_and_errors": len(flagged),
        "links_closed": len(closed),
        "first": flagged[:5],
    }


# -- the service's memory and progress (a thread of this process) ------------------------
def rss_bytes(pid: int) -> int:
    """Resident set size of process ``pid``, bytes (``VmRSS`` of ``/proc/<pid>/status``)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise BenchError(f"no VmRSS in /proc/{pid}/status")


@dataclass(frozen=True)
class Sample:
    t: float  # time.monotonic()
    rss_bytes: int
    stored: float | None  # scancloud_traces_stored_total; None when /metrics did not answer
    duckdb_bytes: int | None  # sum of duckdb_memory(); None when the query did not answer
    sent: int  # A-scans the stream publisher had put


DUCKDB_MEMORY_SQL = "SELECT sum(memory_usage_bytes)::BIGINT FROM duckdb_memory()"


class Monitor(threading.Thread):
    """Samples every ``SAMPLE_S`` until stopped: the service's RSS, its committed A-scans
    (``/metrics``), DuckDB's memory (``duckdb_memory()`` through ``/v1/query``), ``sent()``."""

    def __init__(self, pid: int, url: str, sent: Callable[[], int]) -> None:
        super().__init__(name="bench-soak-monitor", daemon=True)
        self.pid, self.url, self.sent = pid, url, sent
        self.samples: list[Sample] = []
        self._stop_event = threading.Event()

    def _sample(self, http: httpx.Client) -> Sample:
        t = time.monotonic()
        rss = rss_bytes(self.pid)
        stored = duck = None
        try:
            text = http.get("/metrics").text
            stored = ingest.metric_counters(text).get("scancloud_traces_stored_total", 0.0)
            r = http.post("/v1/query", json={"sql": DUCKDB_MEMORY_SQL})
            if r.status_code == 200:
                duck = r.json()["rows"][0][0]
        except httpx.HTTPError:
            pass  # a missed sample; the main loop notices a dead service
        return Sample(t, rss, stored, duck, self.sent())

    def run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=5.0) as http:
            while True:
                t = time.monotonic()
                try:
                    self.samples.append(self._sample(http))
                except (OSError, BenchError):
                    return  # the service exited; the main loop reports it
                if self._stop_event.wait(max(0.0, SAMPLE_S - (time.monotonic() - t))):
                    return

    def stop(self) -> None:
        self._stop_event.set()
        self.join(10.0)

    def between(self, t0: float, t1: float) -> list[Sample]:
        return [s for s in self.samples if t0 <= s.t <= t1]


def _median_mb(values: list[int | None]) -> float | None:
    known = [v for v in values if v is not None]
    return statistics.median(known) / 1e6 if known else None


def longest_commit_gap_s(samples: list[Sample]) -> float:
    """Longest time between two samples whose committed count rose (the ingest's stalls, at
    the monitor's one-second resolution)."""
    times = [s.t for s in samples if s.stored is not None]
    stored = [s.stored for s in samples if s.stored is not None]
    rises = [times[0]] if times else []
    rises += [t for t, a, b in zip(times[1:], stored, stored[1:], strict=False) if b > a]
    return max((b - a for a, b in itertools.pairwise(rises)), default=0.0)


def _outside_duckdb(samples: list[Sample]) -> list[int | None]:
    """RSS less DuckDB's own accounted memory, per sample (None where DuckDB did not answer)."""
    return [None if s.duckdb_bytes is None else s.rss_bytes - s.duckdb_bytes for s in samples]


def _growth(first: float | None, last: float | None) -> float | None:
    return None if first is None or last is None else (last / first - 1.0) * 100.0


def memory_figures(samples: list[Sample], t0: float, t1: float) -> dict[str, Any]:
    """RSS growth over the stream ``[t0, t1]`` (see the module docstring) and MB figures."""
    span = t1 - t0
    stream = [s for s in samples if t0 <= s.t <= t1]
    first = [s for s in stream if t0 + MEM_WINDOW * span <= s.t < t0 + 2 * MEM_WINDOW * span]
    last = [s for s in stream if s.t >= t0 + 2 * MEM_WINDOW * span]
    if not first or not last:
        raise BenchError(f"too few RSS samples ({len(stream)}) over the {span:.0f} s stream")
    first_mb = _median_mb([s.rss_bytes for s in first])
    last_mb = _median_mb([s.rss_bytes for s in last])
    return {
        "window_first_mb": first_mb,
        "window_last_mb": last_mb,
        "growth_pct": (last_mb / first_mb - 1.0) * 100.0,
        "trough_first_mb": min(s.rss_bytes for s in first) / 1e6,
        "trough_last_mb": min(s.rss_bytes for s in last) / 1e6,
        "duckdb_window_first_mb": _median_mb([s.duckdb_bytes for s in first]),
        "duckdb_window_last_mb": _median_mb([s.duckdb_bytes for s in last]),
        "outside_duckdb_growth_pct": _growth(
            _median_mb(_outside_duckdb(first)), _median_mb(_outside_duckdb(last))
        ),
        "stream_start_mb": stream[0].rss_bytes / 1e6,
        "stream_end_mb": stream[-1].rss_bytes / 1e6,
        "stream_peak_mb": max(s.rss_bytes for s in stream) / 1e6,
        "samples": len(stream),
        "window_samples": [len(first), len(last)],
    }


# -- the query mix (this process) --------------------------------------------------------
def _boxes(n: int, seed: int) -> list[dict[str, float]]:
    boxes = query.random_boxes(
        n,
        seed,
        x_span_m=ingest.TRACES_PER_LINE * ingest.TRACE_SPACING_M,
        y_span_m=BOX_Y_MAX_M + BOX_XY_M,
        depth_span_m=BOX_DEPTH_MAX_M,
        box_xy_m=BOX_XY_M,
        box_depth_m=BOX_DEPTH_M,
    )
    return [{**box, "limit": POINTS_LIMIT} for box in boxes]


@dataclass
class QueryLoop:
    """The query mix on one survey and cart; ``latest_seq()`` gives the newest seq sent."""

    http: httpx.Client
    survey: str
    cart: str
    latest_seq: Callable[[], int]
    seed: int = 1
    times: dict[QueryKind, list[float]] = field(default_factory=dict, init=False)
    """Seconds of each answered query, by kind."""
    errors: dict[QueryKind, int] = field(default_factory=dict, init=False)
    """Queries answered with an error status, by kind."""
    _n: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self._boxes = _boxes(64, self.seed)
        self._strips = np.random.default_rng(self.seed + 1).uniform(0.0, 90.0, 64).round(2)

    def _request(self, kind: QueryKind) -> httpx.Request:
        i = self._n // len(QueryKind)
        base = f"/v1/surveys/{self.survey}"
        if kind is QueryKind.POINTS:
            params = self._boxes[i % len(self._boxes)]
            return self.http.build_request("GET", f"{base}/points", params=params)
        if kind is QueryKind.STATS:
            return self.http.build_request("GET", f"{base}/stats")
        if kind is QueryKind.AGGREGATE:
            x = float(self._strips[i % len(self._strips)])
            sql = (
                "SELECT floor(depth_m * 4) / 4 AS depth_m, count(*) AS points, "
                f"avg(amplitude) AS amplitude FROM points WHERE survey_id = '{self.survey}' "
                f"AND x_m BETWEEN {x} AND {x + STRIP_M} AND y_m < 1 GROUP BY 1 ORDER BY 1"
            )  # the survey id is ours and pattern-safe
            return self.http.build_request("POST", "/v1/query", json={"sql": sql})
        after = max(-1, self.latest_seq() - LATEST_BEHIND)
        params = {"cart": self.cart, "after_seq": after, "limit": LATEST_LIMIT}
        return self.http.build_request("GET", f"{base}/ascans", params=params)

    def run(self, until: Callable[[], bool], every: Callable[[], None] | None = None) -> None:
        """Issue queries at ``QUERY_RATE_PER_S`` until ``until()``.

        ``every()`` is called between queries (it raises to abort).
        """
        kinds = list(QueryKind)
        period = 1.0 / QUERY_RATE_PER_S
        next_t = time.monotonic()
        while not until():
            if every is not None:
                every()
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
                continue  # check until() again before the query
            kind = kinds[self._n % len(kinds)]
            request = self._request(kind)
            t = time.perf_counter()
            response = self.http.send(request)
            elapsed = time.perf_counter() - t
            if response.status_code == 200:
                self.times.setdefault(kind, []).append(elapsed)
            else:
                self.errors[kind] = self.errors.get(kind, 0) + 1
            self._n += 1
            next_t = max(next_t + period, time.monotonic())

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for kind in QueryKind:
            times = self.times.get(kind, [])
            out[kind.value] = {
                "n": len(times),
                "errors": self.errors.get(kind, 0),
                **(percentiles_ms(times) if times else {}),
            }
        every = [t for times in self.times.values() for t in times]
        out["all"] = {
            "n": len(every),
            "errors": sum(self.errors.values()),
            **(percentiles_ms(every) if every else {}),
        }
        return out


# -- the run -----------------------------------------------------------------------------
@dataclass(frozen=True)
class SoakConfig:
    """The sizes of one run."""

    duration_s: float
    """Length of the paced stream, s."""
    burst_ascans: int
    """A-scans of the capacity burst."""
    baseline_s: float
    """Length of the idle query baseline, s."""

    @classmethod
    def for_mode(cls, quick: bool, duration_s: float | None = None) -> SoakConfig:
        return cls(
            duration_s=duration_s or (QUICK_DURATION_S if quick else FULL_DURATION_S),
            burst_ascans=QUICK_BURST_TRACES if quick else FULL_BURST_TRACES,
            baseline_s=QUICK_BASELINE_S if quick else FULL_BASELINE_S,
        )


def _dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def _drain(service: Service, api: Any, expected: float) -> tuple[float, bool]:
    """Wait until ``/metrics`` counts ``expected`` A-scans committed, or until the count has
    not moved for ``DRAIN_QUIET_S`` (frames rejected or lost: the count says how many);
    (seconds waited, whether every A-scan was committed)."""
    started = last_change = time.monotonic()
    last = -1.0
    while True:
        service.check_alive()
        counters = ingest.metric_counters(api.metrics())
        stored = counters.get("scancloud_traces_stored_total", 0.0)
        now = time.monotonic()
        if stored >= expected:
            return now - started, True
        if stored > last:
            last, last_change = stored, now
        elif now - last_change > DRAIN_QUIET_S:
            return last_change - started, False
        time.sleep(DRAIN_POLL_S)


COUNT_CHUNK_SEQ = 2_000_000
"""Seq span of one counting query: a distinct count over 20 M rows at once needs more memory
than the soak's DuckDB limit leaves (measured: an out-of-memory error at 512 MB)."""


def _count_stream(api: Any, survey: str, first_seq: int) -> dict[str, int]:
    """Rows of the stream in ``ascans``: count, distinct seq, seq range (-1 when none).

    Counted in seq ranges of :data:`COUNT_CHUNK_SEQ`, which add up to the whole stream.
    """
    where = f"survey_id = '{survey}' AND cart = '{CART}'"  # the ids are ours and pattern-safe
    lo, hi = api.query(
        f"SELECT min(seq), max(seq) FROM ascans WHERE {where} AND seq >= {first_seq}"
    ).rows[0]
    count = distinct = 0
    if lo is not None:
        for start in range(int(lo), int(hi) + 1, COUNT_CHUNK_SEQ):
            n, d = api.query(
                f"SELECT count(*), count(DISTINCT seq) FROM ascans WHERE {where} "
                f"AND seq >= {start} AND seq < {start + COUNT_CHUNK_SEQ}"
            ).rows[0]
            count, distinct = count + int(n), distinct + int(d)
    return {
        "count": count,
        "distinct_seq": distinct,
        "min_seq": -1 if lo is None else int(lo),
        "max_seq": -1 if hi is None else int(hi),
    }


class _Run:
    """The children of one soak (service, two publishers, the monitor) and its phases.

    :meth:`measure` runs the phases and returns the raw measurements; :meth:`close` stops
    every child whatever happened (call it in ``finally``).
    """

    def __init__(self, console: Console, data_dir: Path, survey: str, cfg: SoakConfig) -> None:
        self.console, self.data_dir, self.survey, self.cfg = console, data_dir, survey, cfg
        self.ctx = mp.get_context("spawn")
        self.service = Service(
            data_dir, "bench-soak", env={"SCANCLOUD_DUCKDB_MEMORY_LIMIT": DUCKDB_MEMORY_LIMIT}
        )
        self.sent = self.ctx.Value("q", 0, lock=False)  # A-scans the stream has put
        self.procs: list = []
        self.monitor: Monitor | None = None
        self.publisher_log = self.service.log_path.with_name(
            self.service.log_path.name.replace("-service-", "-publisher-")
        )

    def _spawn(self, name: str, target: Callable, *args: Any) -> tuple[Any, Any]:
        conn, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=target, args=(child, *args), name=name, daemon=True)
        proc.start()
        self.procs.append(proc)
        child.close()
        return proc, conn

    def _alive(self, proc: Any) -> Callable[[], None]:
        def check() -> None:
            self.service.check_alive()
            if not proc.is_alive():
                raise BenchError(f"{proc.name} exited (code {proc.exitcode})")

        return check

    def measure(self) -> dict[str, Any]:
        cfg, survey, console = self.cfg, self.survey, self.console
        self.service.start()
        burst_proc, burst_conn = self._spawn(
            "bench-soak-burst",
            ingest.publisher_main,
            survey,
            CART,
            cfg.burst_ascans,
            0,
            SAMPLE_DTYPE,
        )
        console.print(
            f"capacity: a burst of {cfg.burst_ascans:,} A-scans ({FRAME_TRACES} x {N_SAMPLES} "
            f"{SAMPLE_DTYPE} per frame) at full speed ..."
        )
        recv(burst_conn, 600, "the burst publisher to encode its frames", self._alive(burst_proc))
        self.service.wait_ready()
        # started and connected before the burst, so its start-up takes no CPU from it
        stream_proc, stream_conn = self._spawn(
            "bench-soak-stream",
            _stream_publisher_main,
            self.service.zenoh_endpoint,
            survey,
            CART,
            cfg.burst_ascans // FRAME_TRACES,
            self.sent,
            1,
            str(self.publisher_log),
        )
        recv(stream_conn, 120, "the stream publisher to connect", self._alive(stream_proc))
        self.monitor = Monitor(self.service.proc.pid, self.service.url, lambda: self.sent.value)
        self.monitor.start()
        burst = ingest.end_to_end(
            self.service, burst_conn, self._alive(burst_proc), survey, cfg.burst_ascans
        )
        burst_conn.send(("exit",))
        if burst["stored_count"] != cfg.burst_ascans or burst["distinct_seq"] != cfg.burst_ascans:
            raise self.service.failure(
                f"the burst stored {burst['stored_count']} of {cfg.burst_ascans}"
            )
        capacity = cfg.burst_ascans / burst["seconds"]
        rate = LOAD_FRACTION * capacity
        disk = self._check_disk(capacity, rate)
        with (
            httpx.Client(base_url=self.service.url, timeout=60.0) as http,
            self.service.guard("soak queries"),
        ):
            console.print(f"idle baseline: the query mix at {QUERY_RATE_PER_S:g}/s ...")
            idle = QueryLoop(http, survey, CART, lambda: cfg.burst_ascans - 1)
            t_idle = time.monotonic()
            idle.run(lambda: time.monotonic() - t_idle >= cfg.baseline_s, self._alive(stream_proc))
            idle_samples = self.monitor.between(t_idle, time.monotonic())
            console.print(f"soak: streaming for {cfg.duration_s:g} s with the query mix ...")
            stream_conn.send(("go", rate, cfg.duration_s))
            load = QueryLoop(http, survey, CART, lambda: cfg.burst_ascans + self.sent.value - 1)
            load.run(stream_conn.poll, self._progress(load, stream_proc))
        _, frames, ascans, t0, t1, encode_s, put_s = recv(
            stream_conn, 30, "the stream publisher to finish", self._alive(stream_proc)
        )
        with ScanCloudClient(self.service.url) as api, self.service.guard("soak drain"):
            drain_s, drained = _drain(self.service, api, cfg.burst_ascans + ascans)
            stream_conn.send(("close",))
            counted = _count_stream(api, survey, cfg.burst_ascans)
            counters = ingest.metric_counters(api.metrics())
            duckdb_tags = {str(t): int(b) for t, b in api.query(DUCKDB_TAGS_SQL).rows}
        self.monitor.stop()
        return {
            "burst": burst,
            "capacity": capacity,
            "rate": rate,
            "disk": disk,
            "idle": idle,
            "idle_samples": idle_samples,
            "load": load,
            "samples": list(self.monitor.samples),
            "stream": (frames, ascans, t0, t1, encode_s, put_s),
            "drain_s": drain_s,
            "drained": drained,
            "publisher_log": _zenoh_log_summary(self.publisher_log),
            "counted": counted,
            "counters": counters,
            "duckdb_tags": duckdb_tags,
        }

    def _check_disk(self, capacity: float, rate: float) -> dict[str, float]:
        """Refuse a stream whose projected size exceeds ``DISK_FRACTION`` of the free space.

        The burst's store is checkpointed first (``POST /v1/admin/checkpoint``), so that the
        bytes per A-scan are the compressed tables', not the write-ahead log's.
        """
        try:
            httpx.post(f"{self.service.url}/v1/admin/checkpoint", timeout=120).raise_for_status()
        except httpx.HTTPError as exc:  # the estimate then counts the WAL: larger, still safe
            self.console.print(f"  (no checkpoint before the disk estimate: {exc})")
        per_ascan = _dir_bytes(self.data_dir) / self.cfg.burst_ascans
        need = per_ascan * rate * self.cfg.duration_s
        free = shutil.disk_usage(self.data_dir).free
        self.console.print(
            f"  {capacity:,.0f} A-scans/s; stream at {LOAD_FRACTION:.0%}: {rate:,.0f} A-scans/s "
            f"for {self.cfg.duration_s:g} s, ~{need / 1e9:.1f} GB on disk "
            f"({per_ascan / 1e3:.2f} kB per A-scan, {free / 1e9:.0f} GB free)"
        )
        if need > DISK_FRACTION * free:
            raise BenchError(
                f"the stream would write ~{need / 1e9:.1f} GB; only {free / 1e9:.1f} GB free "
                f"(at most {DISK_FRACTION:.0%} of it is used)"
            )
        return {"bytes_per_ascan": per_ascan, "projected_bytes": need, "free_bytes": free}

    def _progress(self, load: QueryLoop, stream_proc: Any) -> Callable[[], None]:
        """Between queries: check the children, print a line every ``PROGRESS_S``."""
        alive = self._alive(stream_proc)
        t_start = time.monotonic()
        next_at = [t_start + PROGRESS_S]

        def between_queries() -> None:
            alive()
            samples = self.monitor.samples if self.monitor else []
            if time.monotonic() < next_at[0] or not samples:
                return
            s = samples[-1]
            duck = None if s.duckdb_bytes is None else s.duckdb_bytes / 1e6
            committed = "?" if s.stored is None else f"{s.stored - self.cfg.burst_ascans:,.0f}"
            self.console.print(
                f"  {next_at[0] - t_start:4.0f} s: sent {s.sent:,}, committed {committed}, "
                f"service RSS {s.rss_bytes / 1e6:,.0f} MB (DuckDB {_mb(duck)} MB), "
                f"{sum(map(len, load.times.values())):,} queries"
            )
            next_at[0] += PROGRESS_S

        return between_queries

    def close(self, ok: bool) -> None:
        if self.monitor is not None:
            self.monitor.stop()
        self.service.stop()
        for p in self.procs:
            stop_process(p, timeout_s=5.0 if ok else 0.5)
        if ok:
            self.service.discard_log()
        else:
            self.console.print(
                f"[red]service log kept at {self.service.log_path}[/red]", soft_wrap=True
            )


def summarise(m: dict[str, Any], cfg: SoakConfig) -> dict[str, Any]:
    """The result (JSON-ready) of :meth:`_Run.measure`'s raw measurements."""
    frames, ascans, t0, t1, encode_s, put_s = m["stream"]
    samples, counted, n_burst = m["samples"], m["counted"], cfg.burst_ascans
    stream_samples = [s for s in samples if t0 <= s.t <= t1]
    mem = memory_figures(samples, t0, t1)
    achieved = ascans / (t1 - t0)
    nothing_lost = (
        counted["count"] == counted["distinct_seq"] == ascans
        and counted["min_seq"] == n_burst
        and counted["max_seq"] == n_burst + ascans - 1
    )
    backlog = max(
        (s.sent - (s.stored - n_burst) for s in stream_samples if s.stored is not None),
        default=0.0,
    )
    return {
        "frame": {"traces": FRAME_TRACES, "samples": N_SAMPLES, "dtype": SAMPLE_DTYPE},
        "duration_s": cfg.duration_s,
        "capacity": {
            "ascans": n_burst,
            "seconds": m["burst"]["seconds"],
            "ascans_per_s": m["capacity"],
            "stored_count": m["burst"]["stored_count"],
        },
        "stream": {
            "load_fraction": LOAD_FRACTION,
            "target_ascans_per_s": m["rate"],
            "achieved_ascans_per_s": achieved,
            "rate_met": achieved >= RATE_TOLERANCE * m["rate"],
            "seconds": t1 - t0,
            "frames_sent": frames,
            "ascans_sent": ascans,
            "publisher_encode_seconds": encode_s,
            "publisher_put_seconds": put_s,
            "drain_seconds": m["drain_s"],
            "publisher_zenoh_log": m["publisher_log"],
            "max_backlog_ascans": backlog,
            "longest_commit_gap_s": longest_commit_gap_s(stream_samples),
            **m["disk"],
        },
        "stored": {
            **counted,
            "sent": ascans,
            "lost": ascans - counted["distinct_seq"],
            "duplicates_dropped": m["counters"].get("scancloud_traces_duplicate_total", 0.0),
            "frames_rejected": m["counters"].get("scancloud_frames_rejected_total", 0.0),
            "batches_failed": m["counters"].get("scancloud_batches_failed_total", 0.0),
            "drained": m["drained"],
            "nothing_lost": nothing_lost,
        },
        "memory": {
            **mem,
            "ready_mb": samples[0].rss_bytes / 1e6,
            "idle_mb": _median_mb([s.rss_bytes for s in m["idle_samples"]]),
            "duckdb_idle_mb": _median_mb([s.duckdb_bytes for s in m["idle_samples"]]),
            "duckdb_memory_limit": DUCKDB_MEMORY_LIMIT,
            "duckdb_by_tag_at_end_mb": {k: v / 1e6 for k, v in m["duckdb_tags"].items()},
            "run_peak_mb": max(s.rss_bytes for s in samples) / 1e6,
            "definition": (
                "median VmRSS of the service over the last third of the stream / median over "
                "its middle third (after a warm-up of the first third) - 1; sampled every "
                f"{SAMPLE_S:g} s"
            ),
            "target_growth_pct": TARGET_GROWTH_PCT,
            "met": mem["growth_pct"] <= TARGET_GROWTH_PCT,
            "series_columns": ["t_s", "rss_mb", "duckdb_mb", "sent", "committed"],
            "series": [
                [
                    round(s.t - t0, 2),
                    round(s.rss_bytes / 1e6, 1),
                    None if s.duckdb_bytes is None else round(s.duckdb_bytes / 1e6, 1),
                    s.sent,
                    None if s.stored is None else int(s.stored) - n_burst,
                ]
                for s in stream_samples
            ],
        },
        "queries": {
            "rate_per_s": QUERY_RATE_PER_S,
            "idle": m["idle"].summary(),
            "load": m["load"].summary(),
        },
    }


def _mb(value: float | None) -> str:
    return "?" if value is None else f"{value:,.0f}"


def _pct(value: float | None) -> str:
    return "?" if value is None else f"{value:+.1f} %"


def print_result(console: Console, r: dict[str, Any]) -> None:
    st, stored, mem, cap = r["stream"], r["stored"], r["memory"], r["capacity"]
    idle_q, load_q = r["queries"]["idle"], r["queries"]["load"]
    yes, no = "[green]yes[/green]", "[red]NO[/red]"
    rows = [
        ["A-scans/s put, paced", f"{st['achieved_ascans_per_s']:,.0f}",
         f"capacity {cap['ascans_per_s']:,.0f}",
         f"{st['load_fraction']:.0%}: {st['target_ascans_per_s']:,.0f}",
         yes if st["rate_met"] else no],
        ["A-scans stored / sent", f"{stored['distinct_seq']:,} / {stored['sent']:,}",
         f"burst {cap['stored_count']:,} / {cap['ascans']:,}", "all, once",
         yes if stored["nothing_lost"] else no],
        ["RSS growth", f"{mem['growth_pct']:+.1f} % ({_mb(mem['window_first_mb'])} -> "
         f"{_mb(mem['window_last_mb'])} MB)", f"idle {_mb(mem['idle_mb'])} MB",
         f"<= {mem['target_growth_pct']:g} %", yes if mem["met"] else no],
        ["RSS troughs (window minima)", f"{_mb(mem['trough_first_mb'])} -> "
         f"{_mb(mem['trough_last_mb'])} MB", "", "", ""],
        ["RSS MB start/end/peak", f"{_mb(mem['stream_start_mb'])} / "
         f"{_mb(mem['stream_end_mb'])} / {_mb(mem['stream_peak_mb'])}", "", "", ""],
        ["DuckDB memory MB", f"{_mb(mem['duckdb_window_first_mb'])} -> "
         f"{_mb(mem['duckdb_window_last_mb'])}", f"idle {_mb(mem['duckdb_idle_mb'])}",
         f"memory_limit {mem['duckdb_memory_limit']}", ""],
        ["DuckDB MB by tag, at the end", ", ".join(
            f"{k} {v:,.0f}" for k, v in mem["duckdb_by_tag_at_end_mb"].items() if v >= 1
        ), "", "", ""],
        ["RSS outside DuckDB, growth", _pct(mem["outside_duckdb_growth_pct"]), "", "", ""],
        ["frames rejected / batches failed", f"{stored['frames_rejected']:g} / "
         f"{stored['batches_failed']:g}", "", "0 / 0",
         yes if not (stored["frames_rejected"] or stored["batches_failed"]) else no],
        ["publisher: Zenoh links closed / warnings",
         f"{st['publisher_zenoh_log']['links_closed']} / "
         f"{st['publisher_zenoh_log']['warnings_and_errors']}", "", "0", ""],
        ["query p50 / p99 ms", f"{load_q['all']['p50_ms']:.1f} / {load_q['all']['p99_ms']:.1f}",
         f"idle {idle_q['all']['p50_ms']:.1f} / {idle_q['all']['p99_ms']:.1f}", "printed", ""],
        ["queries / errors", f"{load_q['all']['n']:,} / {load_q['all']['errors']}",
         f"{idle_q['all']['n']:,} / {idle_q['all']['errors']}", "", ""],
        ["max backlog, A-scans", f"{st['max_backlog_ascans']:,.0f}", "", "", ""],
        ["longest stall of commits, s", f"{st['longest_commit_gap_s']:.0f}",
         "", f"< Zenoh lease {LEASE_S:g}", ""],
        ["s: last put -> stored", f"{st['drain_seconds']:.2f}", "", "", ""],
    ]  # fmt: skip
    console.print(
        figures_table(
            f"Soak: {stored['sent']:,} A-scans in {st['seconds']:.0f} s ({r['frame']['traces']} "
            f"x {r['frame']['samples']} {r['frame']['dtype']} per frame), "
            f"{r['queries']['rate_per_s']:g} "
            "queries/s",
            ["figure", "soak", "baseline (same run)", "target", "met?"],
            rows,
        )
    )

    def ms(q: dict, key: str) -> str:
        return f"{q[key]:.1f}" if key in q else "-"  # no such query answered

    console.print(
        figures_table(
            "Query latency, ms: idle service vs under the stream",
            ["query", "n idle/load", "idle p50", "idle p99", "load p50", "load p99", "load max"],
            [
                [
                    k,
                    f"{idle_q[k]['n']}/{load_q[k]['n']}",
                    ms(idle_q[k], "p50_ms"),
                    ms(idle_q[k], "p99_ms"),
                    ms(load_q[k], "p50_ms"),
                    ms(load_q[k], "p99_ms"),
                    ms(load_q[k], "max_ms"),
                ]
                for k in [*(q.value for q in QueryKind), "all"]
            ],
        )
    )
    console.print(
        f"nothing lost: {'yes' if stored['nothing_lost'] else '[red]NO[/red]'} (sent "
        f"{stored['sent']:,}, count {stored['count']:,}, distinct seq {stored['distinct_seq']:,},"
        f" seq {stored['min_seq']}..{stored['max_seq']}); memory growth "
        f"{mem['growth_pct']:+.1f} % (target <= {mem['target_growth_pct']:g} %: "
        + ("[green]met[/green]" if mem["met"] else "[red]not met[/red]")
        + f"); query p99 under load {load_q['all']['p99_ms']:.1f} ms (idle "
        f"{idle_q['all']['p99_ms']:.1f} ms); run {r['run_seconds']:.0f} s; load avg (1 min) "
        f"now {load_avg()}",
        soft_wrap=True,
    )


def _result_path(stamp: str) -> Path:
    folder = Path(tempfile.gettempdir()) / "scancloud-bench-results"
    folder.mkdir(parents=True, exist_ok=True)
    return folder / f"soak-{stamp}-{os.getpid()}.json"


def main(console: Console, quick: bool = False, duration_s: float | None = None) -> dict:
    """Run the soak (``duration_s`` overrides the mode's 600 s / 60 s stream); the result."""
    cfg = SoakConfig.for_mode(quick, duration_s)
    info = machine_info()
    mode = "quick" if quick else "full"
    print_machine(console, info, f"bench soak ({mode}, {cfg.duration_s:g} s stream)")
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    started = time.monotonic()
    tmp = tempfile.TemporaryDirectory(prefix="scancloud-bench-soak-", ignore_cleanup_errors=True)
    run = _Run(console, Path(tmp.name) / "data", f"bench-soak-{stamp}", cfg)
    ok = False
    try:
        measured = run.measure()
        ok = True
    except BenchError as exc:
        console.print(f"[red]bench soak failed:[/red] {escape(str(exc))}", soft_wrap=True)
        raise SystemExit(1) from None
    finally:
        run.close(ok)
        tmp.cleanup()
    result = {
        "machine": info,
        "mode": mode,
        **summarise(measured, cfg),
        "run_seconds": time.monotonic() - started,
    }
    print_result(console, result)
    path = _result_path(stamp)
    path.write_text(json.dumps(result, indent=1, default=float))
    console.print(f"result written to {escape(str(path))}", soft_wrap=True, highlight=False)
    return result
