"""Operations on the running service (admin scope): its settings, a store checkpoint."""

from __future__ import annotations

from typing import Any

import duckdb
from fastapi import APIRouter

from schemas.api import ErrorPublic
from service.api.deps import RuntimeDep
from service.errors import ConflictError

router = APIRouter(prefix="/v1/admin", tags=["admin"])
_SECRET = "**********"
_REFUSED = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


@router.get("/settings", responses=_REFUSED)
def settings(runtime: RuntimeDep) -> dict[str, Any]:
    """The service's effective settings, tokens masked (which ones are set shows)."""
    out = runtime.settings.model_dump(mode="json")
    for name in ("read_token", "write_token", "sql_token", "admin_token"):
        out[name] = None if out.get(name) is None else _SECRET
    return out


@router.post(
    "/checkpoint",
    responses={
        401: {"model": ErrorPublic},
        403: {"model": ErrorPublic},
        409: {"model": ErrorPublic},
    },
)
def checkpoint(runtime: RuntimeDep) -> dict[str, str]:
    """Write DuckDB's WAL into the database file now (before copying the file, say)."""
    try:
        runtime.store.checkpoint()
    except duckdb.Error as exc:
        raise ConflictError(f"the store cannot checkpoint now, try again: {exc}") from None
    return {"status": "checkpointed", "database": str(runtime.settings.db_path)}
