"""Surveys: create, list, get, statistics."""

from __future__ import annotations

from fastapi import APIRouter, status

from schemas.api import SurveyCreate, SurveyPage, SurveyPublic, SurveyStats
from service.api.deps import CursorDep, SurveyDep
from service.api.errors import error_responses
from service.store import queries

router = APIRouter(prefix="/v1/surveys", tags=["surveys"])


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=SurveyPublic,
    responses=error_responses(400, 409, 422),
)
def create_survey(body: SurveyCreate, cur: CursorDep) -> dict:
    return queries.create_survey(cur, body)


@router.get("", response_model=SurveyPage)
def list_surveys(cur: CursorDep) -> dict:
    return {"items": queries.list_surveys(cur)}


@router.get("/{survey_id}", response_model=SurveyPublic, responses=error_responses(404, 422))
def get_survey(survey: SurveyDep) -> dict:
    return survey


@router.get("/{survey_id}/stats", response_model=SurveyStats, responses=error_responses(404, 422))
def survey_stats(survey: SurveyDep, cur: CursorDep) -> SurveyStats:
    return queries.survey_stats(cur, survey["id"])
