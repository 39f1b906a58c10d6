"""Points-in-box latency of ``GET /v1/surveys/{id}/points`` on a 10-million-point survey.

The survey's store is built directly (no streaming): points of a lawnmower survey, three per
trace, inserted in ingest-sized batches, each sorted by the Z-order key, through the same
Arrow commit path the ingest uses (:func:`service.store.writer.commit_rows`). Then the real
service serves it as a child process and one keep-alive httpx client times random
1 m x 1 m x 0.5 m box queries. Baselines measured in the same run: the same queries through
the same query function in DuckDB in-process on the same file (read-only), and a trivial
endpoint of the same server (``/healthz``).
"""

from __future__ import annotations

import math
import tempfile
import time
from datetime import datetime
from pathlib import Path

import httpx
import numpy as np
import pyarrow as pa
from rich.console import Console
from rich.markup import escape

from bench._procs import (
    BenchError,
    Service,
    figures_table,
    load_avg,
    machine_info,
    percentiles_ms,
    print_machine,
)

FULL_POINTS = 10_000_000
QUICK_POINTS = 1_000_000
FULL_QUERIES = 200
QUICK_QUERIES = 50
WARMUP_QUERIES = 5
POINTS_PER_TRACE = 3
BATCH_TRACES = 8192  # the ingest's default batch: 24,576 points
N_LINES = 1000  # lines along x, every 0.1 m in y
AREA_M = 100.0
MAX_DEPTH_M = 3.0
VELOCITY_M_PER_NS = 0.1
BOX_XY_M = 1.0
BOX_DEPTH_M = 0.5
LIMIT = 1000
TARGET_P50_MS = 20.0
CART = "cart-1"


def _batch_points(
    survey: str, first_trace: int, n: int, traces_per_line: int, first_id: int, rng
) -> pa.Table:
    """The points of traces ``first_trace .. first_trace + n - 1``, as the ingest lays them out."""
    from scancloud.spatial import morton_key
    from service.ingest.pipeline import ZKEY_CELL_M

    seq = np.arange(first_trace, first_trace + n, dtype=np.int64)
    line, k = np.divmod(seq, traces_per_line)
    dx = AREA_M / traces_per_line
    x_trace = np.where(line % 2 == 0, k + 0.5, traces_per_line - k - 0.5) * dx
    y_trace = (line + 0.5) * (AREA_M / N_LINES)
    m = n * POINTS_PER_TRACE
    trace = np.repeat(np.arange(n), POINTS_PER_TRACE)
    amplitude = rng.uniform(0.02, 1.0, (n, POINTS_PER_TRACE)).astype(np.float32)
    rank = np.argsort(np.argsort(-amplitude, axis=1), axis=1).astype(np.uint8).reshape(-1)
    depth = rng.uniform(0.0, MAX_DEPTH_M, m).astype(np.float32)
    twt = (2.0 * depth / VELOCITY_M_PER_NS).astype(np.float32)
    x, y = x_trace[trace], y_trace[trace]
    zkey = morton_key(np.column_stack([x, y, depth]), (0.0, 0.0, 0.0), ZKEY_CELL_M)
    order = np.argsort(zkey, kind="stable")
    return pa.table(
        {
            "id": np.arange(first_id, first_id + m, dtype=np.int64),
            "survey_id": pa.repeat(survey, m),
            "cart": pa.repeat(CART, m),
            "seq": seq[trace][order],
            "rank": rank[order],
            "x_m": x[order],
            "y_m": y[order],
            "twt_ns": twt[order],
            "depth_m": depth[order],
            "amplitude": amplitude.reshape(-1)[order],
            "zkey": zkey[order],
        }
    )


def build_store(data_dir: Path, survey: str, n_points: int, seed: int = 0) -> dict:
    """Create the survey and its points in a fresh store; returns timings and counts."""
    from schemas.api import SurveyCreate
    from service.settings import ServiceSettings
    from service.store import queries
    from service.store.database import Store
    from service.store.writer import BatchWrite, commit_rows

    settings = ServiceSettings(data_dir=data_dir)
    store = Store(settings.db_path, settings.raw_dir, settings.duckdb_memory_limit)
    rng = np.random.default_rng(seed)
    traces_per_line = math.ceil(n_points / POINTS_PER_TRACE / N_LINES)
    n_traces = math.ceil(n_points / POINTS_PER_TRACE)
    insert_s = 0.0
    batches = 0
    next_id = 1
    started = time.perf_counter()
    try:
        cur = store.cursor()
        queries.create_survey(
            cur,
            SurveyCreate(
                id=survey,
                name="bench query",
                velocity_m_per_ns=VELOCITY_M_PER_NS,
                x_min_m=0.0,
                x_max_m=AREA_M,
                y_min_m=0.0,
                y_max_m=AREA_M,
                max_depth_m=MAX_DEPTH_M,
                medium="synthetic",
            ),
        )
        for lo in range(0, n_traces, BATCH_TRACES):
            n = min(BATCH_TRACES, n_traces - lo)
            table = _batch_points(survey, lo, n, traces_per_line, next_id, rng)
            next_id += table.num_rows
            t = time.perf_counter()
            commit_rows(cur, BatchWrite(points=[table]), [])
            insert_s += time.perf_counter() - t
            batches += 1
        cur.close()
        build_s = time.perf_counter() - started
    finally:
        t = time.perf_counter()
        store.close()
        close_s = time.perf_counter() - t
    return {
        "points": next_id - 1,
        "traces": n_traces,
        "batches": batches,
        "insert_seconds": insert_s,
        "build_seconds": build_s,
        "close_seconds": close_s,
        "db_bytes": settings.db_path.stat().st_size,
        "db_path": settings.db_path,
    }


def random_boxes(
    n: int,
    seed: int = 1,
    x_span_m: float = AREA_M,
    y_span_m: float = AREA_M,
    depth_span_m: float = MAX_DEPTH_M,
    box_xy_m: float = BOX_XY_M,
    box_depth_m: float = BOX_DEPTH_M,
) -> list[dict[str, float]]:
    """``n`` seeded query boxes (``box_xy_m`` square, ``box_depth_m`` deep) inside the spans."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, x_span_m - box_xy_m, n)
    y = rng.uniform(0.0, y_span_m - box_xy_m, n)
    d = rng.uniform(0.0, depth_span_m - box_depth_m, n)
    return [
        {
            "x_min_m": round(float(x[i]), 3),
            "x_max_m": round(float(x[i]) + box_xy_m, 3),
            "y_min_m": round(float(y[i]), 3),
            "y_max_m": round(float(y[i]) + box_xy_m, 3),
            "depth_min_m": round(float(d[i]), 3),
            "depth_max_m": round(float(d[i]) + box_depth_m, 3),
        }
        for i in range(n)
    ]


def raw_duckdb(db_path: Path, survey: str, boxes: list[dict], warmup: list[dict]) -> dict:
    """The same box queries through ``queries.points`` on the file opened read-only."""
    import duckdb

    from service.store import queries

    con = duckdb.connect(str(db_path), read_only=True)
    try:
        cur = con.cursor()
        for box in warmup:
            queries.points(cur, survey, queries.PointFilter(**box), LIMIT)
        times, counts = [], []
        for box in boxes:
            t = time.perf_counter()
            table, _ = queries.points(cur, survey, queries.PointFilter(**box), LIMIT)
            times.append(time.perf_counter() - t)
            counts.append(table.num_rows)
        cur.close()
    finally:
        con.close()
    return {**percentiles_ms(times), "counts": counts}


def rest(service: Service, survey: str, boxes: list[dict], warmup: list[dict]) -> dict:
    """REST latencies of the box queries and of ``/healthz`` with one keep-alive client."""
    url = f"/v1/surveys/{survey}/points"
    with (
        httpx.Client(base_url=service.url, timeout=30.0) as http,
        service.guard("REST queries"),
    ):
        ready_s = service.wait_ready()
        for box in warmup:
            http.get(url, params={**box, "limit": LIMIT}).raise_for_status()
            http.get("/healthz").raise_for_status()
        health = []
        for _ in boxes:
            t = time.perf_counter()
            r = http.get("/healthz")
            health.append(time.perf_counter() - t)
            r.raise_for_status()
        times, counts = [], []
        for box in boxes:
            t = time.perf_counter()
            r = http.get(url, params={**box, "limit": LIMIT})
            times.append(time.perf_counter() - t)
            if r.status_code != 200:
                raise service.failure(f"GET {url} answered {r.status_code}: {r.text[:300]}")
            counts.append(len(r.json()["items"]))
    return {
        **percentiles_ms(times),
        "counts": counts,
        "healthz": percentiles_ms(health),
        "ready_seconds": ready_s,
    }


def main(console: Console, quick: bool = False) -> dict:
    n_points = QUICK_POINTS if quick else FULL_POINTS
    n_queries = QUICK_QUERIES if quick else FULL_QUERIES
    info = machine_info()
    print_machine(console, info, f"bench query ({'quick' if quick else 'full'})")
    survey = "bench-query-" + datetime.now().strftime("%Y%m%d-%H%M%S")
    boxes = random_boxes(n_queries, seed=1)
    warmup = random_boxes(WARMUP_QUERIES, seed=2)
    service: Service | None = None
    ok = False
    tmp = tempfile.TemporaryDirectory(prefix="scancloud-bench-query-", ignore_cleanup_errors=True)
    try:
        data_dir = Path(tmp.name) / "data"
        console.print(f"building a store of {n_points:,} points ...")
        built = build_store(data_dir, survey, n_points)
        console.print(
            f"  {built['points']:,} points in {built['build_seconds']:.1f} s; "
            "raw DuckDB baseline ..."
        )
        raw = raw_duckdb(built["db_path"], survey, boxes, warmup)
        console.print("  REST through the service ...")
        service = Service(data_dir, "bench-query")
        service.start()
        api = rest(service, survey, boxes, warmup)
        ok = True
    except BenchError as exc:
        console.print(f"[red]bench query failed:[/red] {escape(str(exc))}", soft_wrap=True)
        raise SystemExit(1) from None
    finally:
        if service is not None:
            service.stop()
            if ok:
                service.discard_log()
            else:
                console.print(f"[red]service log kept at {service.log_path}[/red]", soft_wrap=True)
        tmp.cleanup()

    if api["counts"] != raw["counts"]:
        diff = sum(a != b for a, b in zip(api["counts"], raw["counts"], strict=True))
        console.print(
            f"[red]REST and DuckDB returned different point counts for {diff} boxes[/red]"
        )
        raise SystemExit(1)
    counts = np.asarray(api["counts"])
    met = api["p50_ms"] < TARGET_P50_MS
    h = api["healthz"]
    rows = [
        ["REST /points (service)", *(f"{api[k]:.2f}" for k in ("p50_ms", "p90_ms", "p99_ms"))],
        ["DuckDB in-process, same query (baseline)",
         *(f"{raw[k]:.2f}" for k in ("p50_ms", "p90_ms", "p99_ms"))],
        ["REST /healthz, same server (baseline)",
         *(f"{h[k]:.2f}" for k in ("p50_ms", "p90_ms", "p99_ms"))],
    ]  # fmt: skip
    console.print(
        figures_table(
            f"Points in a {BOX_XY_M:g} m x {BOX_XY_M:g} m x {BOX_DEPTH_M:g} m box, "
            f"{built['points']:,} points, {n_queries} queries (+{WARMUP_QUERIES} warm-up), "
            f"limit {LIMIT}",
            ["latency, ms", "p50", "p90", "p99"],
            rows,
        )
    )
    console.print(
        f"points per query: median {np.median(counts):.0f}, min {counts.min()}, "
        f"max {counts.max()} (REST and DuckDB agree on every box); "
        f"REST p50 / DuckDB p50 = {api['p50_ms'] / raw['p50_ms']:.1f}x, "
        f"REST p50 - /healthz p50 = {api['p50_ms'] - h['p50_ms']:.2f} ms"
    )
    insert_rate = built["points"] / built["insert_seconds"]
    console.print(
        f"store build: {built['points']:,} points in {built['batches']} batches of "
        f"{BATCH_TRACES * POINTS_PER_TRACE:,}: {insert_rate:,.0f} points/s inserted "
        f"(insert {built['insert_seconds']:.1f} s, with generation {built['build_seconds']:.1f} "
        f"s, close {built['close_seconds']:.1f} s), file {built['db_bytes'] / 1e6:,.0f} MB"
    )
    console.print(
        f"target REST p50 < {TARGET_P50_MS:g} ms: "
        + ("[green]met[/green]" if met else "[red]not met[/red]")
        + f" ({api['p50_ms']:.2f} ms on {info['nproc']} cores); "
        f"service ready in {api['ready_seconds']:.1f} s; load avg (1 min) now {load_avg()}"
    )
    return {
        "machine": info,
        "points": built["points"],
        "queries": n_queries,
        "insert_points_per_s": insert_rate,
        "build_seconds": built["build_seconds"],
        "rest": {k: v for k, v in api.items() if k not in ("counts", "healthz")},
        "duckdb": {k: v for k, v in raw.items() if k != "counts"},
        "healthz": h,
        "points_per_query_median": float(np.median(counts)),
        "target_p50_ms": TARGET_P50_MS,
        "target_met": met,
    }
