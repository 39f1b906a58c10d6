"""The access check of every route, as one app-level dependency (rules in :mod:`service.auth`).

:func:`scope_of` names the scope a request needs from its method and route; :func:`dependency`
is the check, given to the app as ``FastAPI(dependencies=[...])`` so that every route has it
(and the OpenAPI schema declares the bearer scheme). Probes (``/healthz``, ``/readyz``) and
the API docs are always open.
"""

from __future__ import annotations

from typing import Any

from fastapi import Depends, Request, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from service.auth import DEV_MODE_HEADER, Scope, Tokens
from service.errors import ForbiddenError, UnauthorizedError

OPEN_PATHS = frozenset(
    {
        "/healthz",
        "/readyz",
        "/docs",
        "/docs/oauth2-redirect",
        "/redoc",
        "/openapi.json",
        "/viewer",  # the page and its scripts hold no data; the page's requests carry a token
        "/viewer/static/{name}",
    }
)
COMPUTE_ONLY = frozenset({"/v1/policy/act"})
"""POST routes that store nothing (an answer computed from the body): the read scope."""
_bearer = HTTPBearer(auto_error=False, description="the token of the scope the route needs")


def scope_of(method: str, path: str) -> Scope | None:
    """The scope a request needs (None: open). ``path`` is the route's template."""
    if path in OPEN_PATHS:
        return None
    if path.startswith("/v1/admin/") or path == "/v1/policy/reload":
        return Scope.ADMIN
    if path == "/v1/query":
        return Scope.SQL
    if method in ("GET", "HEAD", "OPTIONS") or path in COMPUTE_ONLY:
        return Scope.READ
    return Scope.WRITE


def dependency(tokens: Tokens) -> Any:
    """The check of every request against ``tokens``, as a FastAPI dependency.

    Raises (per request)
    --------------------
    UnauthorizedError
        A closed scope and no token, or a token the service does not know (401).
    ForbiddenError
        A known token without the scope (403).
    """

    def authorize(
        request: Request,
        response: Response,
        credentials: HTTPAuthorizationCredentials | None = Depends(_bearer),  # noqa: B008
    ) -> None:
        config = tokens
        if config.dev_mode:
            response.headers[DEV_MODE_HEADER] = "open"
        route = request.scope.get("route")
        scope = scope_of(request.method, getattr(route, "path", request.url.path))
        if scope is None or config.is_open(scope):
            return
        token = credentials.credentials if credentials is not None else None
        if token is None:
            raise UnauthorizedError(
                f"{request.method} {request.url.path} needs a {scope.value} token: "
                "send 'Authorization: Bearer <token>'"
            )
        granted = config.scopes_of(token)
        if not granted:
            raise UnauthorizedError("the bearer token is not one of this service's tokens")
        if scope not in granted:
            raise ForbiddenError(
                f"{request.method} {request.url.path} needs the {scope.value} scope; this "
                f"token grants {', '.join(sorted(s.value for s in granted))}"
            )

    return Depends(authorize)
