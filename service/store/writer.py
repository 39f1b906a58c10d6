"""The commit protocol of an ingest batch.

Guarantee (see docs/store.md): when :func:`commit_batch` returns, every A-scan of the batch
has its raw samples in a sealed, fsynced Parquet segment and its index row, its ScanCloud
points and its segment row in DuckDB, committed in one transaction (DuckDB fsyncs its WAL at
commit). If it raises, none of the batch's rows are visible; segment files it may have sealed
are unreferenced and are removed when the store next opens.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import duckdb
import pyarrow as pa

from service.store import raw_segments


@dataclass
class SegmentWrite:
    """One raw segment and the rows that describe it."""

    relative_path: str
    table: pa.Table  # raw_segments.segment_table
    row: dict  # the segments row, without bytes


@dataclass
class BatchWrite:
    """Everything one ingest batch adds to the store."""

    segments: list[SegmentWrite] = field(default_factory=list)
    ascans: list[pa.Table] = field(default_factory=list)
    points: list[pa.Table] = field(default_factory=list)
    new_carts: list[tuple[str, str, float]] = field(default_factory=list)

    @property
    def n_traces(self) -> int:
        return sum(t.num_rows for t in self.ascans)

    @property
    def n_points(self) -> int:
        return sum(t.num_rows for t in self.points)


_SEGMENT_COLUMNS = (
    "id",
    "survey_id",
    "cart",
    "path",
    "n_traces",
    "first_seq",
    "last_seq",
    "n_samples",
    "sample_type",
    "dt_ns",
    "time_zero_sample",
    "antenna_freq_hz",
    "antenna_offset_m",
    "bytes",
)


def seal_segments(raw_dir: Path, batch: BatchWrite) -> list[dict]:
    """Write every segment of the batch to disk; returns the segments rows with their sizes."""
    rows = []
    for seg in batch.segments:
        written = raw_segments.write_segment(raw_dir, seg.relative_path, seg.table)
        rows.append({**seg.row, "path": written.relative_path, "bytes": written.bytes})
    return rows


def commit_rows(
    cur: duckdb.DuckDBPyConnection, batch: BatchWrite, segment_rows: list[dict]
) -> None:
    """Insert the batch's rows in one transaction (segments must already be sealed)."""
    seg_table = (
        pa.Table.from_pylist(
            [{c: r[c] for c in _SEGMENT_COLUMNS} for r in segment_rows],
        )
        if segment_rows
        else None
    )
    cur.execute("BEGIN TRANSACTION")
    try:
        for survey, cart, reference in batch.new_carts:
            cur.execute(
                "INSERT INTO carts (survey_id, id, reference_amplitude) VALUES (?, ?, ?) "
                "ON CONFLICT DO NOTHING",
                [survey, cart, reference],
            )
        if seg_table is not None:
            _insert(cur, "segments", seg_table)
        for table in batch.ascans:
            _insert(cur, "ascans", table)
        for table in batch.points:
            _insert(cur, "points", table)
        cur.execute("COMMIT")
    except BaseException:
        cur.execute("ROLLBACK")
        raise


def _insert(cur: duckdb.DuckDBPyConnection, name: str, table: pa.Table) -> None:
    cur.register("_batch", table)
    try:
        cols = ", ".join(table.column_names)
        cur.execute(f"INSERT INTO {name} ({cols}) SELECT {cols} FROM _batch")
    finally:
        cur.unregister("_batch")


def commit_batch(cur: duckdb.DuckDBPyConnection, raw_dir: Path, batch: BatchWrite) -> None:
    """Seal the segments, then commit the rows: the whole protocol for one batch."""
    commit_rows(cur, batch, seal_segments(raw_dir, batch))
