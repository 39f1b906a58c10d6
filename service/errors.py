"""Domain errors of the service; ``service.api.errors`` maps each to one HTTP status."""

from __future__ import annotations


class ServiceError(Exception):
    """Base of the errors a client can cause; ``code`` names it in the JSON error body."""

    code = "error"

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class UnauthorizedError(ServiceError):
    """No token, or not a token of this service (401: say who you are)."""

    code = "unauthorized"


class ForbiddenError(ServiceError):
    """A valid token without the scope the operation needs (403)."""

    code = "forbidden"


class NotFoundError(ServiceError):
    code = "not_found"


class ConflictError(ServiceError):
    code = "conflict"


class BadRequestError(ServiceError):
    code = "bad_request"


class BadQueryError(ServiceError):
    code = "bad_query"


class QueryTimeoutError(ServiceError):
    code = "query_timeout"


class UnavailableError(ServiceError):
    code = "unavailable"
