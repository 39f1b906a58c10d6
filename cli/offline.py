"""Reading the store file directly when no service runs (read-only)."""

from __future__ import annotations

import time
from pathlib import Path

import duckdb

from schemas.api import QueryResult
from service.settings import ServiceSettings
from service.store.user_sql import json_rows, run_select


def open_read_only(data_dir: Path) -> duckdb.DuckDBPyConnection:
    path = ServiceSettings(data_dir=data_dir).db_path
    if not path.exists():
        raise FileNotFoundError(f"no ScanCloud store at {path}")
    return duckdb.connect(str(path), read_only=True)


def query_file(data_dir: Path, sql: str, limit: int) -> QueryResult:
    """Run one checked SELECT on the store file opened read-only."""
    started = time.perf_counter()
    con = open_read_only(data_dir)
    try:
        table, truncated = run_select(con.cursor(), sql, limit, timeout_s=600)
    finally:
        con.close()
    return QueryResult(
        columns=table.column_names,
        types=[str(t) for t in table.schema.types],
        rows=json_rows(table),
        truncated=truncated,
        elapsed_ms=(time.perf_counter() - started) * 1e3,
    )
