"""Domain errors -> HTTP status and a JSON body that says what was wrong, in one place."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from schemas.api import ErrorPublic
from schemas.frames import FrameError
from service import errors

log = logging.getLogger(__name__)

STATUS = {
    errors.UnauthorizedError: 401,
    errors.ForbiddenError: 403,
    errors.NotFoundError: 404,
    errors.ConflictError: 409,
    errors.BadRequestError: 400,
    errors.BadQueryError: 400,
    errors.QueryTimeoutError: 408,
    errors.UnavailableError: 503,
}


MEANING = {
    400: "the request is malformed (its JSON body, a cursor, a range) or the SQL is refused",
    401: "no token, or not a token of this service",
    403: "the token lacks the scope the route needs",
    404: "no such survey, cart, A-scan or route",
    405: "the route does not take this method",
    408: "the query ran past the time limit",
    409: "it exists already",
    422: "a parameter or the body does not validate",
    503: "the service is not ready",
}
HTTP_CODES = {400: "bad_request", 404: "not_found", 405: "method_not_allowed"}
"""``error`` codes of the errors Starlette and FastAPI raise themselves."""


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` of a route: these error statuses, each with an ErrorPublic body."""
    return {s: {"model": ErrorPublic, "description": MEANING.get(s, "error")} for s in statuses}


def _body(
    code: str, message: str, status: int, headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse({"error": code, "message": message}, status_code=status, headers=headers)


def install(app: FastAPI) -> None:
    @app.exception_handler(errors.ServiceError)
    async def service_error(_: Request, exc: errors.ServiceError) -> JSONResponse:
        status = STATUS.get(type(exc), 400)
        headers = {"WWW-Authenticate": 'Bearer realm="scancloud"'} if status == 401 else None
        return _body(exc.code, exc.message, status, headers)

    @app.exception_handler(HTTPException)
    async def http_error(_: Request, exc: HTTPException) -> JSONResponse:
        """FastAPI's and Starlette's own errors (unparsable body, no such route) in our shape."""
        code = HTTP_CODES.get(exc.status_code, f"http_{exc.status_code}")
        return _body(code, str(exc.detail), exc.status_code, exc.headers)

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
