"""Raw A-scans and B-scans of a cart, read from the sealed segments; the A-scan index of a survey.

``router`` serves one cart's traces under ``/v1/surveys/{survey_id}/carts/{cart}``;
``survey_router`` lists the A-scan index rows (no samples) of a survey under
``/v1/surveys/{survey_id}/ascans``.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, Query, Response

from schemas.api import AscanCountPublic, AscanMetaPage, AscanPublic, BscanPublic
from schemas.ids import ID_PATTERN
from service.api.deps import CartId, CursorDep, RuntimeDep, SurveyDep
from service.api.errors import error_responses
from service.api.images import bscan_png
from service.errors import BadRequestError, NotFoundError
from service.store import analyses, queries

router = APIRouter(prefix="/v1/surveys/{survey_id}/carts/{cart}", tags=["ascans"])
survey_router = APIRouter(prefix="/v1/surveys/{survey_id}", tags=["ascans"])
MAX_ASCAN_INDEX_PAGE = 100_000


@survey_router.get(
    "/ascans", response_model=AscanMetaPage, responses=error_responses(400, 404, 422)
)
def list_ascans(
    survey: SurveyDep,
    cur: CursorDep,
    cart: Annotated[str | None, Query(pattern=ID_PATTERN, description="only this cart")] = None,
    after_seq: Annotated[int | None, Query(ge=-1, description="only seq > after_seq")] = None,
    cursor: Annotated[
        str | None, Query(max_length=100, description="next_cursor of the previous page")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=MAX_ASCAN_INDEX_PAGE)] = 1000,
) -> dict:
    """Index rows of the stored A-scans (position, stacks, points, r_amp) in (cart, seq) order."""
    items, next_cursor = analyses.list_ascans(cur, survey["id"], cart, after_seq, cursor, limit)
    return {"items": items, "next_cursor": next_cursor}


@router.get("/ascans/{seq}", response_model=AscanPublic, responses=error_responses(404, 422))
def get_ascan(
    survey: SurveyDep, cart: CartId, seq: int, cur: CursorDep, runtime: RuntimeDep
) -> AscanPublic:
    loc = queries.ascan_locations(cur, survey["id"], cart, seq, seq)
    if loc.num_rows == 0:
        raise NotFoundError(f"no A-scan {seq} of cart {cart!r} in survey {survey['id']!r}")
    samples = queries.read_samples(runtime.store.raw_dir, loc)[0]
    row = loc.to_pylist()[0]
    return AscanPublic(
        survey=survey["id"],
        cart=cart,
        samples=samples.tolist(),
        **{k: row[k] for k in AscanPublic.model_fields if k in row},
    )


@router.get(
    "/stored",
    response_model=AscanCountPublic,
    responses=error_responses(400, 404, 422),
)
def count_stored(
    survey: SurveyDep,
    cart: CartId,
    cur: CursorDep,
    seq_from: Annotated[int, Query(ge=0)],
    seq_to: Annotated[int, Query(ge=0, description="inclusive")],
) -> AscanCountPublic:
    """How many of the cart's A-scans ``seq_from..seq_to`` are committed (a cart's check that
    what it sent is stored; a read, so it needs no SQL token)."""
    if seq_to < seq_from:
        raise BadRequestError(f"seq_to ({seq_to}) is below seq_from ({seq_from})")
    stored = queries.count_ascans(cur, survey["id"], cart, seq_from, seq_to)
    return AscanCountPublic(cart=cart, seq_from=seq_from, seq_to=seq_to, stored=stored)


@router.get(
    "/bscan",
    response_model=BscanPublic,
    responses={200: {"content": {"image/png": {}}}, **error_responses(400, 404, 422)},
)
def get_bscan(
    survey: SurveyDep,
    cart: CartId,
    cur: CursorDep,
    runtime: RuntimeDep,
    seq_from: Annotated[int, Query(ge=0)] = 0,
    seq_to: Annotated[
        int | None, Query(ge=0, description="inclusive; default seq_from + 1023")
    ] = None,
    remove_background: bool = False,
    format: Literal["json", "png"] = "json",
) -> Response | BscanPublic:
    last = seq_from + 1023 if seq_to is None else seq_to
    if last < seq_from or last - seq_from >= queries.MAX_BSCAN_TRACES:
        raise BadRequestError(
            f"seq_to must be in [seq_from, seq_from + {queries.MAX_BSCAN_TRACES - 1}]"
        )
    loc = queries.ascan_locations(cur, survey["id"], cart, seq_from, last)
    if loc.num_rows == 0:
        raise NotFoundError(
            f"no A-scans {seq_from}..{last} of cart {cart!r} in survey {survey['id']!r}"
        )
    traces = queries.read_samples(runtime.store.raw_dir, loc)
    if remove_background:
        traces = traces - traces.mean(axis=0, keepdims=True)
    if format == "png":
        return Response(bscan_png(traces), media_type="image/png")
    row = loc.slice(0, 1).to_pylist()[0]
    return BscanPublic(
        survey=survey["id"],
        cart=cart,
        seq=loc.column("seq").to_pylist(),
        x_m=loc.column("x_m").to_pylist(),
        y_m=loc.column("y_m").to_pylist(),
        dt_ns=row["dt_ns"],
        time_zero_sample=row["time_zero_sample"],
        traces=np.round(traces, 7).tolist(),
    )
