"""End-to-end ingest throughput: a cart publishing over Zenoh -> the service -> committed.

Three processes besides this one: the real service (``scancloud serve``), a publisher that
pre-encodes every frame (100 A-scans x 512 float32 samples each) and then puts them as fast
as Zenoh's blocking congestion control lets it, and, for the baseline, a plain Zenoh
subscriber that only counts what it receives. The figure is the time from the publisher's
first put until the service reports every A-scan committed (``scancloud_traces_stored_total``
on ``/metrics``, polled every 50 ms); the baseline is the same payloads from the same
publisher to the plain subscriber, measured in the same run.
"""

from __future__ import annotations

import multiprocessing as mp
import re
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape

from bench._procs import (
    BenchError,
    Service,
    figures_table,
    load_avg,
    machine_info,
    print_machine,
    recv,
    stop_process,
)
from clients.local_service import LOOPBACK, free_port

FRAME_TRACES = 100
N_SAMPLES = 512
POOL_FRAMES = 50  # distinct sample blocks, cycled (generating 1 GB of noise is not the point)
FULL_TRACES = 500_000
QUICK_TRACES = 50_000
TARGET_ASCANS_PER_S = 50_000
RAW_RUNS = 3  # the baseline is short: its median of 3 runs
POLL_S = 0.05
STALL_S = 60.0
CART = "cart-1"

DT_NS = 0.1
TIME_ZERO_SAMPLE = 32.0
FREQ_HZ = 500e6
OFFSET_M = 0.1
C0_M_PER_NS = 0.299792458
TRACES_PER_LINE = 5000  # 100 m at 0.02 m
LINE_SPACING_M = 0.1
TRACE_SPACING_M = 0.02


# -- payloads (run in the publisher process) ---------------------------------------------
def _ricker(t_ns: np.ndarray, freq_ghz: float) -> np.ndarray:
    a = (np.pi * freq_ghz * t_ns) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


INT16_COUNTS = 8000.0
"""Counts of a direct wave of amplitude 1 in int16 frames (a 16-bit radar's scale)."""


def sample_pool(seed: int, dtype: str = "float32") -> np.ndarray:
    """(POOL_FRAMES, FRAME_TRACES, N_SAMPLES) of ``dtype``: noise, a direct wave, one reflection.

    ``dtype`` is float32 or int16 (the direct wave at :data:`INT16_COUNTS` counts, as a 16-bit
    radar records it; half the bytes per trace).
    """
    rng = np.random.default_rng(seed)
    n = POOL_FRAMES * FRAME_TRACES
    t = (np.arange(N_SAMPLES) - TIME_ZERO_SAMPLE) * DT_NS
    f_ghz = FREQ_HZ / 1e9
    direct = OFFSET_M / C0_M_PER_NS
    amp_direct = rng.normal(1.0, 0.01, n)[:, None]
    twt = rng.uniform(8.0, 45.0, n)[:, None]
    amp_refl = rng.uniform(0.05, 0.3, n)[:, None]
    samples = amp_direct * _ricker(t[None, :] - direct, f_ghz)
    samples += amp_refl * _ricker(t[None, :] - twt, f_ghz)
    samples += rng.normal(0.0, 0.005, (n, N_SAMPLES))
    if dtype == "int16":
        samples = np.round(samples * INT16_COUNTS).astype(np.int16)
    elif dtype != "float32":
        raise ValueError(f"frames hold float32 or int16 samples, not {dtype}")
    return samples.astype(dtype).reshape(POOL_FRAMES, FRAME_TRACES, N_SAMPLES)


def encode_frames(
    survey: str, cart: str, n_traces: int, seed: int = 0, dtype: str = "float32"
) -> list[bytes]:
    """The wire form of ``n_traces // FRAME_TRACES`` frames with consecutive seq from 0."""
    pool = sample_pool(seed, dtype)
    start_s = time.time()
    return [
        encode_frame_at(survey, cart, pool, i, start_s) for i in range(n_traces // FRAME_TRACES)
    ]


def encode_frame_at(survey: str, cart: str, pool: np.ndarray, i: int, start_s: float) -> bytes:
    """The wire form of frame ``i``: seq ``i * FRAME_TRACES`` onwards, on a lawnmower path.

    ``pool`` is :func:`sample_pool`'s (POOL_FRAMES, FRAME_TRACES, N_SAMPLES); frame
    ``i`` carries block ``i % POOL_FRAMES``. Lines run along x, ``TRACES_PER_LINE`` traces
    each, alternating direction; ``t_s`` is ``start_s + seq / 2000``.
    """
    from schemas.frames import AscanFrame, encode_frame

    seq = np.arange(i * FRAME_TRACES, (i + 1) * FRAME_TRACES, dtype=np.int64)
    line, k = np.divmod(seq, TRACES_PER_LINE)
    forward = line % 2 == 0
    x = np.where(forward, k, TRACES_PER_LINE - 1 - k) * TRACE_SPACING_M
    frame = AscanFrame(
        survey=survey,
        cart=cart,
        dt_ns=DT_NS,
        time_zero_sample=TIME_ZERO_SAMPLE,
        antenna_freq_hz=FREQ_HZ,
        antenna_offset_m=OFFSET_M,
        seq=seq,
        t_s=start_s + seq / 2000.0,
        x_m=x.astype(np.float64),
        y_m=(line * LINE_SPACING_M).astype(np.float64),
        heading_rad=np.where(forward, 0.0, np.pi).astype(np.float32),
        stacks=np.full(FRAME_TRACES, 4, np.uint16),
        samples=pool[i % POOL_FRAMES],
    )
    return encode_frame(frame)


def publisher_main(
    conn: Any, survey: str, cart: str, n_traces: int, seed: int, dtype: str = "float32"
) -> None:
    """Child: encode every frame, then on each ("run", endpoint) put them all, as fast as it can.

    Messages sent: ("encoded", frames, bytes, seconds), ("started", t0), ("sent", t0, t1),
    ("error", text). ``t0``/``t1`` are ``time.monotonic()`` (one clock for every process on
    Linux) just before the first put and just after the last.
    """
    from clients.stream import CartPublisher, open_session

    try:
        t = time.monotonic()
        payloads = encode_frames(survey, cart, n_traces, seed, dtype)
        conn.send(("encoded", len(payloads), sum(map(len, payloads)), time.monotonic() - t))
        while True:
            msg = conn.recv()
            if msg[0] == "exit":
                return
            session = open_session(connect=[msg[1]])
            try:
                pub = CartPublisher(session, survey, cart)
                if not pub.wait_for_subscriber(timeout_s=30.0):
                    conn.send(("error", f"no subscriber matched within 30 s at {msg[1]}"))
                    continue
                t0 = time.monotonic()
                conn.send(("started", t0))
                for payload in payloads:
                    pub.publish_payload(payload, FRAME_TRACES)
                conn.send(("sent", t0, time.monotonic()))
                # keep the session open until the parent saw everything arrive (a close could
                # drop what is still queued)
                while conn.recv()[0] != "close":
                    pass
                pub.close()
            finally:
                session.close()
    except (EOFError, KeyboardInterrupt):
        return
    except Exception as exc:
        conn.send(("error", f"publisher: {exc!r}"))


def _raw_subscriber_main(conn: Any, endpoint: str, n_frames: int, timeout_s: float) -> None:
    """Child: listen, count frames and bytes on the A-scan keys until all arrived.

    Sends ("ready",), then ("done", frames, bytes, t_first, t_last) (``time.monotonic()``).
    Each payload is copied into Python bytes, as the service's Zenoh source does.
    """
    import zenoh

    from schemas.keys import ASCAN_SUBSCRIPTION
    from schemas.zenoh_config import zenoh_config_json5

    try:
        session = zenoh.open(zenoh.Config.from_json5(zenoh_config_json5(listen=[endpoint])))
        # the same handler as service.ingest.zenoh_source (bounded FIFO, a thread drains it)
        sub = session.declare_subscriber(ASCAN_SUBSCRIPTION, zenoh.handlers.FifoChannel(64))
        counts = {"frames": 0, "bytes": 0, "first": None, "last": None}
        done = threading.Event()

        def drain() -> None:
            for sample in sub:  # ends when the subscriber is undeclared
                data = sample.payload.to_bytes()
                now = time.monotonic()
                if counts["first"] is None:
                    counts["first"] = now
                counts["frames"] += 1
                counts["bytes"] += len(data)
                counts["last"] = now
                if counts["frames"] >= n_frames:
                    done.set()

        thread = threading.Thread(target=drain, daemon=True)
        thread.start()
        conn.send(("ready",))
        done.wait(timeout_s)
        conn.send(("done", counts["frames"], counts["bytes"], counts["first"], counts["last"]))
        conn.recv()  # "exit"
        sub.undeclare()
        thread.join(5)
        session.close()
    except (EOFError, KeyboardInterrupt):
        return
    except Exception as exc:
        conn.send(("error", f"raw subscriber: {exc!r}"))


# -- parent --------------------------------------------------------------------------------
_METRIC_RE = re.compile(r"^(scancloud_[a-z_]+_total)(\{[^}]*\})?\s+([0-9.eE+-]+)$", re.M)


def metric_counters(text: str) -> dict[str, float]:
    """Sum of each ``*_total`` counter over its labels, from Prometheus text."""
    out: dict[str, float] = {}
    for name, _, value in _METRIC_RE.findall(text):
        out[name] = out.get(name, 0.0) + float(value)
    return out


def _raw_baseline(ctx: Any, pub_conn: Any, pub_alive: Any, n_frames: int, procs: list) -> dict:
    endpoint = f"tcp/{LOOPBACK}:{free_port()}"
    sub_conn, child = ctx.Pipe()
    timeout_s = max(120.0, n_frames / 100.0)
    sub = ctx.Process(
        target=_raw_subscriber_main,
        args=(child, endpoint, n_frames, timeout_s),
        name="bench-raw-subscriber",
        daemon=True,
    )
    sub.start()
    procs.append(sub)
    child.close()
    try:
        recv(sub_conn, 60, "the raw subscriber to listen")
        pub_conn.send(("run", endpoint))
        _, t0 = recv(pub_conn, 60, "the publisher to start (raw)", pub_alive)
        done = recv(sub_conn, timeout_s + 30, "the raw subscriber to get every frame", pub_alive)
        _, _, t_sent = recv(pub_conn, 60, "the publisher to finish (raw)", pub_alive)
        pub_conn.send(("close",))
        sub_conn.send(("exit",))
    finally:
        stop_process(sub)
    _, frames, nbytes, _first, last = done
    if frames < n_frames:
        raise BenchError(f"raw Zenoh baseline: received {frames} of {n_frames} frames")
    return {"seconds": last - t0, "frames": frames, "bytes": nbytes, "send_seconds": t_sent - t0}


class CommitWatch:
    """Fails a bench whose service rejects a frame, fails a batch or stops committing.

    Parameters
    ----------
    service : Service
        The service under test (its ``failure`` quotes its log).
    expected : float
        A-scans the bench waits for (for the message).
    """

    def __init__(self, service: Any, expected: float) -> None:
        self.service, self.expected = service, expected
        self.last, self.progress_at = -1.0, time.monotonic()

    def check(self, counters: dict[str, float], stored: float, now: float) -> None:
        """Raise the service's failure on a rejection, a failed batch or a stall."""
        rejected = counters.get("scancloud_frames_rejected_total", 0.0)
        failed = counters.get("scancloud_batches_failed_total", 0.0)
        if rejected or failed:
            raise self.service.failure(
                f"the ingest rejected {rejected:g} frame(s) / failed {failed:g} batch(es)"
            )
        if stored > self.last:
            self.last, self.progress_at = stored, now
        elif now - self.progress_at > STALL_S:
            raise self.service.failure(
                f"no commit progress for {STALL_S:g} s ({stored:g} of {self.expected:g} stored)"
            )


def end_to_end(service: Service, pub_conn: Any, pub_alive: Any, survey: str, n_traces: int) -> dict:
    from clients.rest import ScanCloudClient
    from schemas.api import SurveyCreate

    ready_s = service.wait_ready()
    with ScanCloudClient(service.url) as api, service.guard("end-to-end ingest"):
        api.create_survey(
            SurveyCreate(
                id=survey,
                name="bench ingest",
                velocity_m_per_ns=0.1,
                x_min_m=0.0,
                x_max_m=100.0,
                y_min_m=0.0,
                y_max_m=100.0,
                max_depth_m=3.0,
                medium="synthetic",
            )
        )
        pub_conn.send(("run", service.zenoh_endpoint))

        def alive() -> None:
            service.check_alive()
            pub_alive()

        _, t0 = recv(pub_conn, 60, "the publisher to start (service)", alive)
        sent = None
        stored = 0.0
        watch = CommitWatch(service, n_traces)
        deadline = time.monotonic() + max(300.0, n_traces / 1000.0)
        polls = 0
        while True:
            time.sleep(POLL_S)
            alive()
            if sent is None and pub_conn.poll():
                sent = recv(pub_conn, 1, "the publisher to finish (service)")
            counters = metric_counters(api.metrics())
            polls += 1
            now = time.monotonic()
            stored = counters.get("scancloud_traces_stored_total", 0.0)
            if stored >= n_traces:
                t_done = now
                break
            watch.check(counters, stored, now)
            if now > deadline:
                raise service.failure(f"not all stored in time ({stored:g} of {n_traces})")
        if sent is None:
            sent = recv(pub_conn, 60, "the publisher to finish (service)", alive)
        pub_conn.send(("close",))
        row = api.query(
            f"SELECT count(*), count(DISTINCT seq), min(seq), max(seq), sum(n_points) "
            f"FROM ascans WHERE survey_id = '{survey}'"  # the id is ours and pattern-safe
        ).rows[0]
        counters = metric_counters(api.metrics())
    return {
        "seconds": t_done - t0,
        "send_seconds": sent[2] - t0,
        "ready_seconds": ready_s,
        "polls": polls,
        "stored_count": int(row[0]),
        "distinct_seq": int(row[1]),
        "seq_range": (row[2], row[3]),
        "points": int(row[4] or 0),
        "batches": int(counters.get("scancloud_batches_committed_total", 0)),
    }


def main(console: Console, quick: bool = False) -> dict:
    n_traces = QUICK_TRACES if quick else FULL_TRACES
    n_frames = n_traces // FRAME_TRACES
    info = machine_info()
    print_machine(console, info, f"bench ingest ({'quick' if quick else 'full'})")
    survey = "bench-ingest-" + datetime.now().strftime("%Y%m%d-%H%M%S")
    ctx = mp.get_context("spawn")
    procs: list = []
    service: Service | None = None
    ok = False
    tmp = tempfile.TemporaryDirectory(prefix="scancloud-bench-ingest-", ignore_cleanup_errors=True)
    try:
        pub_conn, child = ctx.Pipe()
        pub = ctx.Process(
            target=publisher_main,
            args=(child, survey, CART, n_traces, 0),
            name="bench-publisher",
            daemon=True,
        )
        pub.start()
        procs.append(pub)
        child.close()

        def pub_alive() -> None:
            if not pub.is_alive():
                raise BenchError(f"the publisher process exited (code {pub.exitcode})")

        console.print(f"encoding {n_frames:,} frames of {FRAME_TRACES} x {N_SAMPLES} float32 ...")
        _, frames, payload_bytes, encode_s = recv(
            pub_conn, 600, "the publisher to encode its frames", pub_alive
        )
        console.print(
            f"  {frames:,} frames, {payload_bytes / 1e6:,.0f} MB in {encode_s:.1f} s; "
            "raw Zenoh baseline ..."
        )
        raws = [_raw_baseline(ctx, pub_conn, pub_alive, n_frames, procs) for _ in range(RAW_RUNS)]
        raws.sort(key=lambda r: r["seconds"])
        raw = raws[len(raws) // 2]  # the median run
        runs = ", ".join(f"{r['seconds']:.2f}" for r in raws)
        console.print(f"  {runs} s; end to end through the service ...")
        service = Service(Path(tmp.name) / "data", "bench-ingest")
        service.start()
        e2e = end_to_end(service, pub_conn, pub_alive, survey, n_traces)
        pub_conn.send(("exit",))
        ok = True
    except BenchError as exc:
        console.print(f"[red]bench ingest failed:[/red] {escape(str(exc))}", soft_wrap=True)
        raise SystemExit(1) from None
    finally:
        if service is not None:
            service.stop()
        for p in procs:
            stop_process(p, timeout_s=5.0 if ok else 0.5)
        if service is not None:
            if ok:
                service.discard_log()
            else:
                console.print(f"[red]service log kept at {service.log_path}[/red]", soft_wrap=True)
        tmp.cleanup()

    e2e_rate = n_traces / e2e["seconds"]
    raw_rate = n_traces / raw["seconds"]
    e2e_mbps = payload_bytes / e2e["seconds"] / 1e6
    raw_mbps = raw["bytes"] / raw["seconds"] / 1e6
    exact = e2e["stored_count"] == n_traces and e2e["distinct_seq"] == n_traces
    met = e2e_rate >= TARGET_ASCANS_PER_S
    rows = [
        ["A-scans/s", f"{e2e_rate:,.0f}", f"{raw_rate:,.0f}", f"{e2e_rate / raw_rate:.3f}"],
        ["MB/s (payloads)", f"{e2e_mbps:,.1f}", f"{raw_mbps:,.1f}", ""],
        ["s: first put -> all in", f"{e2e['seconds']:.2f}", f"{raw['seconds']:.2f}", ""],
        ["s: first -> last put", f"{e2e['send_seconds']:.2f}", f"{raw['send_seconds']:.2f}", ""],
        ["A-scans sent", f"{n_traces:,}", f"{n_traces:,}", ""],
        ["A-scans in (SQL count)", f"{e2e['stored_count']:,}",
         f"{raw['frames'] * FRAME_TRACES:,}", ""],
        ["points / commits", f"{e2e['points']:,} / {e2e['batches']}", "", ""],
    ]  # fmt: skip
    console.print(
        figures_table(
            f"Ingest: {n_traces:,} A-scans ({FRAME_TRACES} x {N_SAMPLES} float32 per frame, "
            f"{payload_bytes / 1e9:.2f} GB)",
            ["figure", "end to end", f"raw Zenoh (median of {RAW_RUNS})", "e2e/raw"],
            rows,
        )
    )
    console.print(
        f"stored exactly {n_traces:,}: {'yes' if exact else '[red]NO[/red]'} "
        f"(count {e2e['stored_count']:,}, distinct seq {e2e['distinct_seq']:,}, "
        f"seq {e2e['seq_range'][0]}..{e2e['seq_range'][1]})"
    )
    console.print(
        f"target >= {TARGET_ASCANS_PER_S:,} A-scans/s end to end: "
        + ("[green]met[/green]" if met else "[red]not met[/red]")
        + f" ({e2e_rate:,.0f}/s on {info['nproc']} cores); completion seen by polling "
        f"/metrics every {POLL_S * 1e3:.0f} ms; service ready in {e2e['ready_seconds']:.1f} s; "
        f"load avg (1 min) now {load_avg()}"
    )
    return {
        "machine": info,
        "n_traces": n_traces,
        "payload_bytes": payload_bytes,
        "e2e_seconds": e2e["seconds"],
        "e2e_ascans_per_s": e2e_rate,
        "e2e_mb_per_s": e2e_mbps,
        "raw_seconds": raw["seconds"],
        "raw_ascans_per_s": raw_rate,
        "raw_mb_per_s": raw_mbps,
        "raw_seconds_all": [r["seconds"] for r in raws],
        "ratio_e2e_raw": e2e_rate / raw_rate,
        "stored_count": e2e["stored_count"],
        "stored_exact": exact,
        "points_stored": e2e["points"],
        "batches": e2e["batches"],
        "target_ascans_per_s": TARGET_ASCANS_PER_S,
        "target_met": met,
    }
