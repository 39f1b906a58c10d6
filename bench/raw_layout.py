"""Raw-trace layout: sealed Parquet segments (what the store does) against DuckDB array rows.

Prints traces/s of each layout for the same 512-sample traces in the same run, so the choice
documented in docs/store.md can be re-checked on any machine.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
from rich.console import Console

from bench._procs import figures_table, machine_info, print_machine
from service.store import raw_segments

N_SAMPLES = 512


def _traces(n: int) -> np.ndarray:
    return np.random.default_rng(0).standard_normal((n, N_SAMPLES)).astype(np.float32)


def _duckdb_rows(folder: Path, samples: np.ndarray, sql_type: str, batch: int) -> float:
    con = duckdb.connect(str(folder / f"arrays-{sql_type.split('[')[0]}.duckdb"))
    con.execute(f"CREATE TABLE t (seq BIGINT, samples {sql_type})")
    values = samples if "FLOAT" in sql_type else np.round(samples * 3000).astype(np.int16)
    started = time.perf_counter()
    for lo in range(0, len(values), batch):
        part = values[lo : lo + batch]
        table = pa.table(
            {
                "seq": np.arange(lo, lo + len(part)),
                "samples": pa.FixedSizeListArray.from_arrays(pa.array(part.reshape(-1)), N_SAMPLES),
            }
        )
        con.register("b", table)
        con.execute("INSERT INTO t SELECT * FROM b")
        con.unregister("b")
    con.close()
    return len(values) / (time.perf_counter() - started)


def _parquet_segments(folder: Path, samples: np.ndarray, batch: int) -> float:
    started = time.perf_counter()
    for i, lo in enumerate(range(0, len(samples), batch)):
        part = samples[lo : lo + batch]
        seq = np.arange(lo, lo + len(part))
        table = raw_segments.segment_table(i, seq, seq * 1.0, seq * 0.01, seq * 0.0, part, {})
        raw_segments.write_segment(folder, f"survey=b/cart=c/seg-{i:012d}.parquet", table)
    return len(samples) / (time.perf_counter() - started)


def main(console: Console, quick: bool = False) -> dict:
    print_machine(console, machine_info(), f"bench raw-layout ({'quick' if quick else 'full'})")
    n = 50_000 if quick else 200_000
    batch = 8192
    samples = _traces(n)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        figures = {
            "parquet_segments_traces_per_s": _parquet_segments(folder, samples, batch),
            "duckdb_float_array_traces_per_s": _duckdb_rows(folder, samples, "FLOAT[512]", batch),
            "duckdb_smallint_array_traces_per_s": _duckdb_rows(
                folder, samples, "SMALLINT[512]", batch
            ),
        }
    base = figures["duckdb_float_array_traces_per_s"]
    rows = [
        [name.removesuffix("_traces_per_s"), f"{value:,.0f}", f"{value / base:.1f}x"]
        for name, value in figures.items()
    ]
    console.print(
        figures_table(
            f"raw-trace layout: {n:,} traces x {N_SAMPLES} samples, batches of {batch}",
            ["layout", "traces/s", "vs DuckDB FLOAT[512]"],
            rows,
        )
    )
    return figures
