"""Sealed Parquet segments of raw traces: ``raw/survey=<s>/cart=<c>/seg-<id>.parquet``.

A segment is written to a temporary name, flushed to disk (fsync) and renamed before the
DuckDB transaction that references it commits, so a committed A-scan always has its samples
on disk. A segment that no committed row references is garbage from a crash and is removed
when the store opens. Segments are never modified after they are sealed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

ROW_GROUP_TRACES = 1024
_TMP_SUFFIX = ".tmp"


@dataclass(frozen=True)
class SegmentFile:
    """Where a segment lies and how big it is."""

    relative_path: str
    bytes: int


def segment_relative_path(survey: str, cart: str, segment_id: int) -> str:
    """Path of a segment relative to the raw folder (ids are path-safe by construction)."""
    return f"survey={survey}/cart={cart}/seg-{segment_id:012d}.parquet"


def glob_pattern(raw_dir: Path) -> str:
    """Glob that matches every sealed segment under ``raw_dir``."""
    return str(Path(raw_dir).resolve() / "survey=*" / "cart=*" / "seg-*.parquet")


def any_segment(raw_dir: Path) -> bool:
    return next(Path(raw_dir).glob("survey=*/cart=*/seg-*.parquet"), None) is not None


def segment_table(
    segment_id: int,
    seq: np.ndarray,
    t_s: np.ndarray,
    x_m: np.ndarray,
    y_m: np.ndarray,
    samples: np.ndarray | list[np.ndarray],
    metadata: dict[str, str],
) -> pa.Table:
    """The Arrow table of one segment: one row per trace, samples as a fixed-size list.

    ``samples`` is (n, n_samples) or a list of consecutive (n_i, n_samples) parts, which
    become chunks of the column without being copied.
    """
    parts = samples if isinstance(samples, list) else [samples]
    n, ns = sum(p.shape[0] for p in parts), parts[0].shape[1]
    item = pa.from_numpy_dtype(parts[0].dtype)
    schema = pa.schema(
        [
            pa.field("segment_id", pa.int64(), nullable=False),
            pa.field("seq", pa.int64(), nullable=False),
            pa.field("t_s", pa.float64(), nullable=False),
            pa.field("x_m", pa.float64(), nullable=False),
            pa.field("y_m", pa.float64(), nullable=False),
            pa.field("samples", pa.list_(pa.field("item", item, nullable=False), ns), False),
        ],
        metadata=metadata,
    )
    columns = [
        pa.array(np.full(n, segment_id, np.int64)),
        pa.array(seq, pa.int64()),
        pa.array(t_s, pa.float64()),
        pa.array(x_m, pa.float64()),
        pa.array(y_m, pa.float64()),
        pa.chunked_array(
            [
                pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(p).reshape(-1)), ns)
                for p in parts
            ]
        ),
    ]
    return pa.Table.from_arrays(columns, schema=schema)  # required fields: no definition levels


def write_segment(raw_dir: Path, relative_path: str, table: pa.Table) -> SegmentFile:
    """Write, fsync and atomically rename a segment; returns its size.

    The samples are stored uncompressed and without dictionaries (noisy float traces do not
    compress, and this keeps the write at the speed of the disk).
    """
    final = Path(raw_dir) / relative_path
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(final.name + _TMP_SUFFIX)
    pq.write_table(
        table,
        tmp,
        compression="none",
        use_dictionary=False,
        write_statistics=["seq"],
        row_group_size=ROW_GROUP_TRACES,
    )
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, final)
    dir_fd = os.open(final.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return SegmentFile(relative_path, final.stat().st_size)


def read_rows(raw_dir: Path, relative_path: str, rows: np.ndarray) -> np.ndarray:
    """Samples of the given rows of a segment, (len(rows), n_samples), in the order given."""
    rows = np.asarray(rows, dtype=np.int64)
    pf = pq.ParquetFile(Path(raw_dir) / relative_path)
    groups = np.unique(rows // ROW_GROUP_TRACES)
    table = pf.read_row_groups([int(g) for g in groups], columns=["samples"])
    col = table.column("samples").combine_chunks()
    ns = col.type.list_size
    values = col.values.to_numpy(zero_copy_only=False).reshape(len(col), ns)
    # map each requested row to its position in the concatenated row groups
    base = np.searchsorted(groups, rows // ROW_GROUP_TRACES)
    return values[base * ROW_GROUP_TRACES + rows % ROW_GROUP_TRACES]


def remove_orphans(raw_dir: Path, committed: set[str]) -> int:
    """Delete temporary files and segments that no committed row references."""
    removed = 0
    root = Path(raw_dir)
    for path in list(root.glob("survey=*/cart=*/seg-*")):
        rel = path.relative_to(root).as_posix()
        if path.name.endswith(_TMP_SUFFIX) or rel not in committed:
            path.unlink(missing_ok=True)
            removed += 1
    return removed
