"""Analyses (RoI, class, volume) and rewards of a survey: written by the RoI worker, once each."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from schemas.api import (
    AnalysisCreate,
    AnalysisPage,
    AnalysisPublic,
    RewardPage,
    RewardsCreate,
    RewardsStored,
)
from schemas.ids import ID_PATTERN
from service.api.deps import CursorDep, RuntimeDep, SurveyDep
from service.api.errors import error_responses
from service.errors import NotFoundError
from service.store import analyses

router = APIRouter(prefix="/v1/surveys/{survey_id}", tags=["analyses"])

MAX_ANALYSES_PAGE = 1000
MAX_REWARDS_PAGE = 100_000
CartFilter = Annotated[str | None, Query(pattern=ID_PATTERN, description="only this cart")]
Cursor = Annotated[
    str | None, Query(max_length=100, description="next_cursor of the previous page")
]


@router.post(
    "/analyses",
    status_code=status.HTTP_201_CREATED,
    response_model=AnalysisPublic,
    responses={
        200: {"model": AnalysisPublic, "description": "stored before (same last_point_id)"},
        **error_responses(400, 404, 422),
    },
)
def post_analysis(
    body: AnalysisCreate,
    survey: SurveyDep,
    cur: CursorDep,
    runtime: RuntimeDep,
    response: Response,
) -> dict:
    """Store an analysis and its rewards in one transaction.

    Idempotent by ``last_point_id``: posting an analysis of the same survey and
    ``last_point_id`` again answers 200 with the stored one and stores nothing.
    """
    result = analyses.store_analysis(cur, survey["id"], body)
    if not result.created:
        response.status_code = status.HTTP_200_OK
    elif runtime.zenoh is not None:  # announced once, after its transaction
        runtime.zenoh.publish_analysis(result.analysis)
    return result.analysis


@router.get("/analyses", response_model=AnalysisPage, responses=error_responses(404, 422))
def list_analyses(
    survey: SurveyDep,
    cur: CursorDep,
    after_id: Annotated[int, Query(ge=0, description="return analyses with id > after_id")] = 0,
    limit: Annotated[int, Query(ge=1, le=MAX_ANALYSES_PAGE)] = 100,
) -> dict:
    items, next_cursor = analyses.list_analyses(cur, survey["id"], after_id, limit)
    return {"items": items, "next_cursor": next_cursor}


@router.get("/analyses/latest", response_model=AnalysisPublic, responses=error_responses(404, 422))
def latest_analysis(survey: SurveyDep, cur: CursorDep) -> dict:
    found = analyses.latest_analysis(cur, survey["id"])
    if found is None:
        raise NotFoundError(f"survey {survey['id']!r} has no analysis yet")
    return found


@router.post("/rewards", response_model=RewardsStored, responses=error_responses(400, 404, 422))
def post_rewards(body: RewardsCreate, survey: SurveyDep, cur: CursorDep) -> RewardsStored:
    """Store rewards once per (cart, step); ones stored before are counted as duplicates."""
    stored, duplicates = analyses.store_rewards(cur, survey["id"], body.rewards)
    return RewardsStored(stored=stored, duplicates=duplicates)


@router.get("/rewards", response_model=RewardPage, responses=error_responses(400, 404, 422))
def list_rewards(
    survey: SurveyDep,
    cur: CursorDep,
    cart: CartFilter = None,
    after_step: Annotated[int | None, Query(ge=-1, description="only steps > after_step")] = None,
    cursor: Cursor = None,
    limit: Annotated[int, Query(ge=1, le=MAX_REWARDS_PAGE)] = 1000,
) -> dict:
    """Rewards in (cart, step) order."""
    items, next_cursor = analyses.list_rewards(cur, survey["id"], cart, after_step, cursor, limit)
    return {"items": items, "next_cursor": next_cursor}
