"""Export of a survey's ScanCloud to hive-partitioned Parquet."""

from __future__ import annotations

from pathlib import Path

import duckdb
import pyarrow as pa
import pyarrow.parquet as pq

from cli.offline import open_read_only
from clients.rest import ScanCloudClient
from service.store.queries import POINT_COLUMNS

PAGE_POINTS = 1_000_000
# columns a store file last opened by an older service lacks, and the value its migration gives
_ADDED_LATER = {"polarity": "0::TINYINT"}  # migration 0003


def _pages_online(api: ScanCloudClient, survey: str):
    after = None
    while True:
        table, after = api.points_table(survey, limit=PAGE_POINTS, after=after)
        yield table
        if after is None:
            return


def _offline_columns(con: duckdb.DuckDBPyConnection) -> str:
    """POINT_COLUMNS as the file has them (read-only: it is not migrated here)."""
    have = {
        r[0]
        for r in con.execute(
            "SELECT column_name FROM information_schema.columns WHERE table_name = 'points'"
        ).fetchall()
    }
    return ", ".join(
        f"{_ADDED_LATER[c]} AS {c}" if c not in have and c in _ADDED_LATER else c
        for c in POINT_COLUMNS
    )


def _pages_offline(data_dir: Path, survey: str):
    con = open_read_only(data_dir)
    try:
        reader = con.sql(
            f"SELECT {_offline_columns(con)} FROM points WHERE survey_id = ? ORDER BY id",
            params=[survey],
        ).to_arrow_reader(batch_size=PAGE_POINTS)
        for batch in reader:
            yield pa.Table.from_batches([batch])
    finally:
        con.close()


def export_parquet(survey: str, out: Path, url: str, data_dir: Path) -> tuple[Path, int]:
    """Write ``out/points/survey=<survey>/part-NNNNN.parquet``; through the service if it runs.

    Returns the partition folder and the number of points written.
    """
    folder = Path(out) / "points" / f"survey={survey}"
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("part-*.parquet"):
        old.unlink()
    with ScanCloudClient(url) as api:
        pages = _pages_online(api, survey) if api.ready() else _pages_offline(data_dir, survey)
        rows = 0
        for i, table in enumerate(pages):
            if table.num_rows:
                pq.write_table(table, folder / f"part-{i:05d}.parquet")
                rows += table.num_rows
    return folder, rows
