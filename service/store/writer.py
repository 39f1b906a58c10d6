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
            _insert(cur, "segments", seg_table, _SEGMENT_TOTALS)
        for table in batch.ascans:
            _insert(cur, "ascans", table, _ASCAN_TOTALS)
        for table in batch.points:
            _insert(cur, "points", table, _POINT_TOTALS)
        cur.execute("COMMIT")
    except BaseException:
        cur.execute("ROLLBACK")
        raise


# The running totals of migration 0004, brought up to date in the transaction that inserts
# the rows they count (``_batch`` is the inserted table). Columns other than a statement's own
# are left as they were; a survey's first batch makes its row.
_TOTALS_UPSERT = (
    "INSERT INTO survey_totals (survey_id, {cols}) SELECT survey_id, {aggs} FROM _batch "
    "GROUP BY survey_id ON CONFLICT (survey_id) DO UPDATE SET {sets}"
)


def _totals_sql(columns: dict[str, tuple[str, str]]) -> str:
    """The upsert for ``{total column: (aggregate of the batch, how it combines)}``."""
    return _TOTALS_UPSERT.format(
        cols=", ".join(columns),
        aggs=", ".join(agg for agg, _ in columns.values()),
        sets=", ".join(
            f"{c} = {how.format(old=f'survey_totals.{c}', new=f'excluded.{c}')}"
            for c, (_, how) in columns.items()
        ),
    )


_SUM, _MIN, _MAX = "{old} + {new}", "least({old}, {new})", "greatest({old}, {new})"
_POINT_TOTALS = _totals_sql(
    {
        "points": ("count(*)", _SUM),
        "x_min_m": ("min(x_m)", _MIN),
        "x_max_m": ("max(x_m)", _MAX),
        "y_min_m": ("min(y_m)", _MIN),
        "y_max_m": ("max(y_m)", _MAX),
        "depth_min_m": ("min(depth_m)", _MIN),
        "depth_max_m": ("max(depth_m)", _MAX),
        "amplitude_max": ("max(amplitude)", _MAX),
        "amplitude_sum": ("sum(amplitude)", _SUM),
        "last_point_id": ("max(id)", _MAX),
    }
)
_ASCAN_TOTALS = _totals_sql(
    {
        "traces": ("count(*)", _SUM),
        "first_t_s": ("min(t_s)", _MIN),
        "last_t_s": ("max(t_s)", _MAX),
    }
)
_SEGMENT_TOTALS = _totals_sql({"segments": ("count(*)", _SUM)})


def _insert(
    cur: duckdb.DuckDBPyConnection, name: str, table: pa.Table, totals: str | None = None
) -> None:
    """Insert ``table`` into ``name``; then, with ``totals``, update the survey totals."""
    cur.register("_batch", table)
    try:
        cols = ", ".join(table.column_names)
        cur.execute(f"INSERT INTO {name} ({cols}) SELECT {cols} FROM _batch")
        if totals is not None and table.num_rows:
            cur.execute(totals)
    finally:
        cur.unregister("_batch")


def commit_batch(cur: duckdb.DuckDBPyConnection, raw_dir: Path, batch: BatchWrite) -> None:
    """Seal the segments, then commit the rows: the whole protocol for one batch."""
    commit_rows(cur, batch, seal_segments(raw_dir, batch))
