"""Read-only SQL from users, run on the live store.

Three walls, each necessary (docs/store.md): DuckDB's own parser must see exactly one
SELECT statement; the instance runs with external access disabled (no file outside raw/, no
URL, no extension loading, no Python objects by name) and a locked configuration, set when
the store opens; and a time and row limit bound what one query may cost.
"""

from __future__ import annotations

import threading

import duckdb
import pyarrow as pa

from service.errors import BadQueryError, QueryTimeoutError


def check_select(sql: str) -> str:
    """The single SELECT statement in ``sql``; BadQueryError for anything else."""
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as exc:
        raise BadQueryError(f"SQL does not parse: {exc}") from None
    if len(statements) != 1:
        raise BadQueryError(f"exactly one statement is allowed, got {len(statements)}")
    statement = statements[0]
    if statement.type != duckdb.StatementType.SELECT:
        kind = statement.type.name
        raise BadQueryError(f"only SELECT statements are allowed, got {kind}")
    return statement.query


def run_select(
    cur: duckdb.DuckDBPyConnection, sql: str, limit: int, timeout_s: float
) -> tuple[pa.Table, bool]:
    """Run one checked SELECT; returns at most ``limit`` rows and whether more existed."""
    query = check_select(sql)
    timer = threading.Timer(timeout_s, cur.interrupt)
    timer.start()
    try:
        reader = cur.sql(query).to_arrow_reader(batch_size=min(limit + 1, 100_000))
        batches, rows = [], 0
        for batch in reader:
            batches.append(batch)
            rows += batch.num_rows
            if rows > limit:
                break
        table = pa.Table.from_batches(batches, schema=reader.schema)
    except duckdb.InterruptException:
        raise QueryTimeoutError(f"query stopped after the {timeout_s:g} s time limit") from None
    except duckdb.Error as exc:
        raise BadQueryError(str(exc)) from None
    finally:
        timer.cancel()
    truncated = table.num_rows > limit
    return (table.slice(0, limit) if truncated else table), truncated
