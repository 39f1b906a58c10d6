"""Read-only SQL over the store."""

from __future__ import annotations

import time

from fastapi import APIRouter

from schemas.api import QueryRequest, QueryResult
from service.api.deps import CursorDep, RuntimeDep
from service.api.errors import error_responses
from service.store.user_sql import json_rows, run_select

router = APIRouter(prefix="/v1", tags=["sql"])


@router.post(
    "/query",
    response_model=QueryResult,
    responses=error_responses(400, 408, 422),
)
def query(body: QueryRequest, cur: CursorDep, runtime: RuntimeDep) -> QueryResult:
    """Run one SELECT (DuckDB SQL); tables and views are listed in docs/store.md."""
    started = time.perf_counter()
    limit = min(body.limit, runtime.settings.query_row_limit)
    table, truncated = run_select(cur, body.sql, limit, runtime.settings.query_timeout_s)
    return QueryResult(
        columns=table.column_names,
        types=[str(t) for t in table.schema.types],
        rows=json_rows(table),
        truncated=truncated,
        elapsed_ms=(time.perf_counter() - started) * 1e3,
    )
