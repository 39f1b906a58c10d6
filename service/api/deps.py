"""Typed dependencies shared by the routers."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

import duckdb
from fastapi import Depends, Path, Request

from schemas.ids import ID_PATTERN
from service.runtime import Runtime
from service.store import queries


def get_runtime(request: Request) -> Runtime:
    return request.app.state.runtime


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]


def get_cursor(runtime: RuntimeDep) -> Iterator[duckdb.DuckDBPyConnection]:
    with runtime.store.reading() as cur:
        yield cur


CursorDep = Annotated[duckdb.DuckDBPyConnection, Depends(get_cursor)]
SurveyId = Annotated[str, Path(pattern=ID_PATTERN, description="survey id")]
CartId = Annotated[str, Path(pattern=ID_PATTERN, description="cart id")]


def get_survey(survey_id: SurveyId, cur: CursorDep) -> dict:
    """The survey named in the path, or a 404 (the one lookup every survey route uses)."""
    return queries.get_survey(cur, survey_id)


SurveyDep = Annotated[dict, Depends(get_survey)]
