"""The ScanCloud points of a survey, filtered, paged by cursor, in four formats."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response

from schemas.api import PointFormat, PointPage
from service.api.deps import CursorDep, SurveyDep
from service.api.errors import error_responses
from service.api.formats import table_response
from service.store import queries

router = APIRouter(prefix="/v1/surveys/{survey_id}", tags=["points"])
OptFloat = Annotated[float | None, Query()]


@router.get(
    "/points",
    response_model=PointPage,
    responses={
        200: {
            "content": {
                m: {}
                for m in (
                    "application/vnd.apache.arrow.stream",
                    "application/vnd.apache.parquet",
                    "text/csv",
                )
            },
            "description": "points in id order; X-Next-Cursor header for the next page",
        },
        **error_responses(404, 422),
    },
)
def get_points(
    survey: SurveyDep,
    cur: CursorDep,
    x_min_m: OptFloat = None,
    x_max_m: OptFloat = None,
    y_min_m: OptFloat = None,
    y_max_m: OptFloat = None,
    depth_min_m: OptFloat = None,
    depth_max_m: OptFloat = None,
    min_amplitude: OptFloat = None,
    cart: Annotated[str | None, Query(max_length=64)] = None,
    after: Annotated[int | None, Query(ge=0, description="return points with id > after")] = None,
    limit: Annotated[int, Query(ge=1, le=5_000_000)] = 1000,
    format: PointFormat = PointFormat.JSON,
) -> Response:
    flt = queries.PointFilter(
        x_min_m, x_max_m, y_min_m, y_max_m, depth_min_m, depth_max_m, min_amplitude, cart, after
    )
    table, next_cursor = queries.points(cur, survey["id"], flt, limit)
    headers = {"X-Next-Cursor": "" if next_cursor is None else str(next_cursor)}
    return table_response(table, format, {"next_cursor": next_cursor}, headers)
