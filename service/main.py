"""Entry point of the service process: ``scancloud serve``."""

from __future__ import annotations

import logging

import uvicorn

from service.api.app import create_app
from service.settings import ServiceSettings


def main(settings: ServiceSettings | None = None) -> None:
    settings = settings or ServiceSettings()
    logging.basicConfig(
        level=settings.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level.lower(),
        access_log=False,
    )
