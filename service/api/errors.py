"""Domain errors -> HTTP status and a JSON body that says what was wrong, in one place."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from schemas.frames import FrameError
from service import errors

log = logging.getLogger(__name__)

STATUS = {
    errors.NotFoundError: 404,
    errors.ConflictError: 409,
    errors.BadRequestError: 400,
    errors.BadQueryError: 400,
    errors.QueryTimeoutError: 408,
    errors.UnavailableError: 503,
}


def _body(code: str, message: str, status: int) -> JSONResponse:
    return JSONResponse({"error": code, "message": message}, status_code=status)


def install(app: FastAPI) -> None:
    @app.exception_handler(errors.ServiceError)
    async def service_error(_: Request, exc: errors.ServiceError) -> JSONResponse:
        return _body(exc.code, exc.message, STATUS.get(type(exc), 400))

    @app.exception_handler(FrameError)
    async def frame_error(_: Request, exc: FrameError) -> JSONResponse:
        return _body(f"frame_{exc.reason.value}", exc.message, 422)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
        return _body("internal", f"internal error ({type(exc).__name__}); see the service log", 500)

    @app.exception_handler(RequestValidationError)
    async def validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for e in exc.errors():
            loc = ".".join(str(x) for x in e.get("loc", ()))
            parts.append(f"{loc}: {e.get('msg')}")
        return _body("invalid_request", "; ".join(parts) or "invalid request", 422)
