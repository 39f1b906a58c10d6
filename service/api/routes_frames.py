"""HTTP upload of A-scan frames: the same ingest path as Zenoh, answered when committed."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request, status
from starlette.concurrency import run_in_threadpool

from schemas.api import FrameAccepted
from service.api.deps import RuntimeDep
from service.api.errors import error_responses
from service.errors import UnavailableError

router = APIRouter(prefix="/v1", tags=["ingest"])
COMMIT_WAIT_S = 30.0
_ARROW = "application/vnd.apache.arrow.stream"


@router.post(
    "/frames",
    status_code=status.HTTP_201_CREATED,
    response_model=FrameAccepted,
    responses=error_responses(422, 503),
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {_ARROW: {"schema": {"type": "string", "format": "binary"}}},
        }
    },
)
async def post_frame(request: Request, runtime: RuntimeDep) -> FrameAccepted:
    """One A-scan frame (docs/frames.md) as the request body; 201 once it is committed."""
    body = await request.body()
    future = await run_in_threadpool(runtime.pipeline.submit, body, None, True)
    try:
        return await asyncio.wait_for(asyncio.wrap_future(future), COMMIT_WAIT_S)
    except TimeoutError:
        raise UnavailableError(f"frame not committed within {COMMIT_WAIT_S:g} s") from None
