"""The service's FastAPI app: routers, error mapping, and the runtime in the lifespan."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from service.api import (
    auth,
    errors,
    routes_admin,
    routes_analyses,
    routes_ascans,
    routes_frames,
    routes_health,
    routes_points,
    routes_query,
    routes_surveys,
    routes_viewer,
)
from service.runtime import Runtime
from service.settings import ServiceSettings


def create_app(settings: ServiceSettings | None = None) -> FastAPI:
    settings = settings or ServiceSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.runtime = Runtime.open(settings)
        try:
            yield
        finally:
            app.state.runtime.close()

    app = FastAPI(
        title="ScanCloud",
        version="0.1.0",
        lifespan=lifespan,
        dependencies=[auth.dependency(settings.tokens())],
        responses=errors.error_responses(401, 403),
        description="ScanCloud points, raw A-scans and analyses of GPR surveys",
    )
    errors.install(app)
    for router in (
        routes_health.router,
        routes_surveys.router,
        routes_points.router,
        routes_ascans.router,
        routes_ascans.survey_router,
        routes_analyses.router,
        routes_query.router,
        routes_frames.router,
        routes_viewer.router,
        routes_admin.router,
    ):
        app.include_router(router)
    return app
