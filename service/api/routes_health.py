"""Liveness, readiness and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.responses import PlainTextResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from service.api.deps import RuntimeDep
from service.api.errors import error_responses
from service.errors import UnavailableError

router = APIRouter(tags=["health"])


@router.get("/healthz")
def healthz() -> dict:
    return {"status": "ok"}


@router.get("/readyz", responses=error_responses(503))
def readyz(runtime: RuntimeDep) -> dict:
    if not runtime.ready:
        raise UnavailableError("ingest is not running")
    return {
        "status": "ready",
        "schema_version": runtime.store.version,
        "dev_mode": runtime.settings.dev_mode,  # True: every route is open (see service.auth)
    }


@router.get("/metrics", response_class=PlainTextResponse)  # Prometheus text format
def metrics(runtime: RuntimeDep) -> Response:
    return Response(generate_latest(runtime.metrics.registry), media_type=CONTENT_TYPE_LATEST)
