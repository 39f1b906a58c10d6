"""Small cursor helpers: DuckDB wants every result consumed before the next statement."""

from __future__ import annotations

from collections.abc import Sequence

import duckdb


def fetch_one(
    cur: duckdb.DuckDBPyConnection, sql: str, params: Sequence | None = None
) -> tuple | None:
    """The first row of a query (or None), with the whole result consumed."""
    rows = cur.execute(sql, params or []).fetchall()
    return rows[0] if rows else None


def fetch_value(cur: duckdb.DuckDBPyConnection, sql: str, params: Sequence | None = None) -> object:
    """The first column of the first row of a query (None when there is no row)."""
    row = fetch_one(cur, sql, params)
    return None if row is None else row[0]
