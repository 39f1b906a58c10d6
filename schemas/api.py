"""Bodies of the REST API, named by role (``XCreate``, ``XPublic``, ``XPage``)."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.ids import ID_PATTERN


class ErrorPublic(BaseModel):
    """Every error response: what was wrong, in words, and a machine-readable code."""

    error: str = Field(description="machine-readable error code, e.g. not_found, bad_query")
    message: str = Field(description="what was wrong")


class SurveyCreate(BaseModel):
    """A new survey: an area with a medium of known wave velocity."""

    model_config = ConfigDict(extra="forbid")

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


class SurveyStats(BaseModel):
    survey: str
    carts: int
    traces: int
    points: int
    segments: int
    x_range_m: tuple[float, float] | None
    y_range_m: tuple[float, float] | None
    depth_range_m: tuple[float, float] | None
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
    types: list[str]
    rows: list[list[Any]]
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
