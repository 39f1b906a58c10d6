"""Entry point of the service process: ``scancloud serve``."""

from __future__ import annotations

import logging

import uvicorn

from service.api.app import create_app
from service.auth import Scope, check_tokens
from service.settings import ServiceSettings

REQUIRED_SCOPES = (Scope.WRITE, Scope.SQL, Scope.ADMIN)


def main(settings: ServiceSettings | None = None) -> None:
    """Serve until stopped.

    Raises
    ------
    service.auth.InsecureConfigError
        Outside dev mode, when a token is unset, the default or too short (nothing started).
    """
    settings = settings or ServiceSettings()
    logging.basicConfig(
        level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    check_tokens(settings.tokens(), REQUIRED_SCOPES)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level.lower(),
        access_log=False,
    )
