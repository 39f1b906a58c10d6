"""Bodies of the REST API, named by role (``XCreate``, ``XPublic``, ``XPage``)."""

from __future__ import annotations

import math
from datetime import datetime
from enum import StrEnum
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from schemas.ids import ID_PATTERN, check_id


class ErrorPublic(BaseModel):
    """Every error response: what was wrong, in words, and a machine-readable code."""

    error: str = Field(description="machine-readable error code, e.g. not_found, bad_query")
    message: str = Field(description="what was wrong")


class SurveyCreate(BaseModel):
    """A new survey: an area with a medium of known wave velocity."""

    # no Infinity / NaN (Python's JSON reads them): a stored one could not be sent back
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    id: str = Field(pattern=ID_PATTERN, description="survey identifier (used in Zenoh keys)")
    name: str = Field(default="", max_length=200)
    velocity_m_per_ns: float = Field(
        default=0.1, gt=0, le=0.3, description="wave velocity of the medium, m/ns (depth = v t / 2)"
    )
    x_min_m: float = 0.0
    x_max_m: float = 10.0
    y_min_m: float = 0.0
    y_max_m: float = 10.0
    max_depth_m: float = Field(default=5.0, gt=0)
    medium: str = Field(default="", max_length=200, description="free-text medium description")
    scene: dict[str, Any] | None = Field(
        default=None, description="ground truth of a simulated survey (the simulator's scene)"
    )


class SurveyPublic(SurveyCreate):
    """A stored survey."""

    model_config = ConfigDict(extra="ignore")

    created_at: datetime


class SurveyPage(BaseModel):
    items: list[SurveyPublic]


class PointFormat(StrEnum):
    JSON = "json"
    ARROW = "arrow"
    PARQUET = "parquet"
    CSV = "csv"


class PointPublic(BaseModel):
    """One ScanCloud point: a picked envelope peak of one A-scan."""

    id: int = Field(description="monotonic point id; the cursor of /points?after=")
    cart: str
    seq: int = Field(description="sequence number of the A-scan it came from")
    rank: int = Field(description="0 for the strongest peak of its A-scan")
    x_m: float
    y_m: float
    twt_ns: float = Field(description="two-way travel time from time zero, ns")
    depth_m: float
    amplitude: float = Field(description="envelope over the cart's direct-wave reference (r_amp)")
    polarity: int = Field(
        ge=-1,
        le=1,
        description="sign of the reflection: the cleaned trace's sign at the peak (-1, 0 or +1; "
        "0 for points stored before store version 3)",
    )


class PointPage(BaseModel):
    items: list[PointPublic]
    next_cursor: int | None = Field(
        description="pass as ?after= for the next page; null at the end"
    )


class AscanPublic(BaseModel):
    """One raw A-scan as the cart sent it."""

    survey: str
    cart: str
    seq: int
    t_s: float
    x_m: float
    y_m: float
    heading_rad: float
    stacks: int
    dt_ns: float
    time_zero_sample: float
    antenna_freq_hz: float
    antenna_offset_m: float
    samples: list[float]


class BscanPublic(BaseModel):
    """Consecutive raw A-scans of one cart: a radargram, (traces, samples)."""

    survey: str
    cart: str
    seq: list[int]
    x_m: list[float]
    y_m: list[float]
    dt_ns: float
    time_zero_sample: float
    traces: list[list[float]]


MinMax = Annotated[list[float], Field(min_length=2, max_length=2, description="[min, max]")]
"""A closed range; a list, not a tuple, as OpenAPI 3.0 tools cannot read ``prefixItems``."""


class SurveyStats(BaseModel):
    survey: str
    carts: int
    traces: int
    points: int
    segments: int
    x_range_m: MinMax | None
    y_range_m: MinMax | None
    depth_range_m: MinMax | None
    amplitude_max: float | None
    amplitude_mean: float | None
    first_t_s: float | None
    last_t_s: float | None
    last_point_id: int | None


class QueryRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    sql: str = Field(min_length=1, max_length=20_000, description="one read-only SELECT statement")
    limit: int = Field(default=10_000, ge=1, le=1_000_000, description="rows returned at most")


class QueryResult(BaseModel):
    columns: list[str]
    types: list[str] = Field(description="Arrow type of each column")
    rows: list[list[Any]] = Field(
        description="one list per row, in column order; BLOBs as base64 text; NaN, infinities "
        "and dates no JSON client can hold (infinity, past year 9999) as null"
    )
    truncated: bool = Field(description="true when the result had more rows than the limit")
    elapsed_ms: float


class FrameAccepted(BaseModel):
    """What the ingest did with one frame."""

    survey: str
    cart: str
    traces: int = Field(description="traces in the frame")
    stored: int = Field(description="traces newly stored")
    duplicates: int = Field(description="traces already stored before (same survey, cart, seq)")
    points: int = Field(description="ScanCloud points added")


class FrameRejectedMsg(BaseModel):
    """Published on the error key of the cart when a frame is refused."""

    survey: str | None
    cart: str | None
    reason: str
    message: str
    t_s: float


class FramesStoredMsg(BaseModel):
    """Published on the stored key of the cart when the ingest committed one of its frames."""

    survey: str
    cart: str
    first_seq: int = Field(description="first sequence number of the frame")
    last_seq: int = Field(description="last sequence number of the frame")
    traces: int = Field(description="traces in the frame")
    stored: int = Field(description="traces newly stored")
    duplicates: int = Field(description="traces already stored before")
    points: int = Field(description="ScanCloud points added")
    t_s: float = Field(description="commit time, seconds since the Unix epoch")


class AnalysisStoredMsg(BaseModel):
    """Published on the survey's analyses key when the service stored an analysis."""

    survey: str
    id: int
    last_point_id: int
    n_points: int
    label: str | None
    r_sc: float | None
    t_s: float


# --- analyses and rewards (written by the RoI worker) -------------------------------------

_FINITE = ConfigDict(extra="forbid", allow_inf_nan=False)
Probability = Annotated[float, Field(ge=0.0, le=1.0)]
ThresholdPair = Annotated[list[float], Field(min_length=2, max_length=2)]
MAX_LIST_ITEMS = 100_000
INT64_MAX = 2**63 - 1
"""Largest id, step or count the store holds (BIGINT); larger ones are a 422, not a 500."""


def _check_finite_json(value: Any, where: str) -> None:
    """Reject NaN / Inf anywhere inside a free-form JSON value (it cannot be sent back)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number, got {value}")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite_json(v, f"{where}.{k}")
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_finite_json(v, f"{where}[{i}]")


class RoiBox(BaseModel):
    """Axis-aligned bounds of a region of interest, metres (depth positive down)."""

    model_config = _FINITE

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    depth_min: float
    depth_max: float

    @model_validator(mode="after")
    def _ordered(self) -> RoiBox:
        for axis in ("x", "y", "depth"):
            if getattr(self, f"{axis}_min") > getattr(self, f"{axis}_max"):
                raise ValueError(f"roi_box needs {axis}_min <= {axis}_max")
        return self


class RewardIn(BaseModel):
    """The reward of one cart step; stored once per (survey, cart, step)."""

    model_config = _FINITE

    cart: str = Field(pattern=ID_PATTERN, description="cart id")
    step: int = Field(ge=0, le=INT64_MAX, description="the cart's step index (the idempotency key)")
    seq: int | None = Field(
        default=None, ge=0, le=INT64_MAX, description="A-scan seq the step ended at"
    )
    r_amp: float | None = None
    r_roi: float | None = None
    r_sc: float | None = None
    reward: float

    @field_validator("cart")
    @classmethod
    def _cart_id(cls, value: str) -> str:
        return check_id(value, "cart")


class RewardPublic(RewardIn):
    """A stored reward."""

    model_config = ConfigDict(extra="ignore")

    survey_id: str
    analysis_id: int | None = Field(description="the analysis it was posted with, if any")
    created_at: datetime


class RewardsCreate(BaseModel):
    """A batch of rewards (each stored once; re-posted ones are counted as duplicates)."""

    model_config = ConfigDict(extra="forbid")

    rewards: list[RewardIn] = Field(max_length=MAX_LIST_ITEMS)


class RewardsStored(BaseModel):
    stored: int = Field(description="rewards newly stored")
    duplicates: int = Field(description="rewards whose (cart, step) was stored before")


class RewardPage(BaseModel):
    items: list[RewardPublic]
    next_cursor: str | None = Field(
        description="pass as ?cursor= for the next page (``<cart>:<step>``); null at the end"
    )


class AnalysisFields(BaseModel):
    """What one RoI / classification pass found, up to a point id of the survey."""

    model_config = _FINITE

    last_point_id: int = Field(
        ge=0,
        le=INT64_MAX,
        description="newest point id the analysis saw; one analysis per (survey, this)",
    )
    n_points: int = Field(ge=0, le=INT64_MAX, description="points the analysis read")
    roi_n_points: int | None = Field(
        default=None, ge=0, le=INT64_MAX, description="points inside the RoI"
    )
    roi_box: RoiBox | None = None
    thresholds: dict[str, ThresholdPair] | None = Field(
        default=None, description="axis -> [t_low, t_high] (Otsu thresholds)"
    )
    entropies: dict[str, list[float | None]] | None = Field(
        default=None, description="axis -> entropy per bin or per step"
    )
    volume_m3: float | None = Field(default=None, ge=0, description="alpha-shape RoI volume")
    class_probs: dict[str, Probability] | None = Field(
        default=None, description="class -> probability, each in [0, 1]"
    )
    label: str | None = Field(default=None, max_length=200)
    class_entropy: float | None = Field(default=None, ge=0)
    r_roi: float | None = None
    r_sc: float | None = None
    properties: dict[str, Any] | None = Field(
        default=None,
        description="free-form estimates: material probabilities, depth_m, size_m, "
        "orientation_deg, ...",
    )

    @field_validator("properties")
    @classmethod
    def _finite_properties(cls, value: dict[str, Any] | None) -> dict[str, Any] | None:
        if value is not None:
            _check_finite_json(value, "properties")
        return value


class AnalysisCreate(AnalysisFields):
    """An analysis and the rewards it produced, stored in one transaction."""

    rewards: list[RewardIn] = Field(default_factory=list, max_length=MAX_LIST_ITEMS)


class AnalysisPublic(AnalysisFields):
    """A stored analysis."""

    model_config = ConfigDict(extra="ignore")

    id: int = Field(description="monotonic analysis id; the cursor of ?after_id=")
    survey_id: str
    created_at: datetime


class AnalysisPage(BaseModel):
    items: list[AnalysisPublic]
    next_cursor: int | None = Field(
        description="pass as ?after_id= for the next page; null at the end"
    )


class AscanMetaPublic(BaseModel):
    """The index row of one stored A-scan (no samples)."""

    cart: str
    seq: int
    t_s: float
    x_m: float
    y_m: float
    heading_rad: float
    stacks: int
    n_points: int = Field(description="ScanCloud points picked from it")
    r_amp: float = Field(description="strongest normalised envelope peak (0 when none)")


class AscanCountPublic(BaseModel):
    """How many A-scans of a cart's sequence range the service has committed."""

    cart: str
    seq_from: int
    seq_to: int
    stored: int = Field(description="committed A-scans with seq_from <= seq <= seq_to")


class AscanMetaPage(BaseModel):
    items: list[AscanMetaPublic]
    next_cursor: str | None = Field(
        description="pass as ?cursor= for the next page (``<cart>:<seq>``); null at the end"
    )
