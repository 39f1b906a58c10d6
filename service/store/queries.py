"""Read queries of the REST API; each takes a cursor and returns plain data or Arrow."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa

from schemas.api import SurveyCreate, SurveyStats
from service.errors import BadRequestError, ConflictError, NotFoundError
from service.store import raw_segments
from service.store.rows import fetch_one, fetch_value

_SURVEY_COLUMNS = (
    "id",
    "name",
    "velocity_m_per_ns",
    "x_min_m",
    "x_max_m",
    "y_min_m",
    "y_max_m",
    "max_depth_m",
    "medium",
    "scene",
    "created_at",
)
POINT_COLUMNS = (
    "id",
    "cart",
    "seq",
    "rank",
    "x_m",
    "y_m",
    "twt_ns",
    "depth_m",
    "amplitude",
    "polarity",
)
MAX_BSCAN_TRACES = 8192


def _survey_dict(row: tuple) -> dict:
    d = dict(zip(_SURVEY_COLUMNS, row, strict=True))
    d["scene"] = json.loads(d["scene"]) if d["scene"] else None
    return d


def create_survey(cur: duckdb.DuckDBPyConnection, body: SurveyCreate) -> dict:
    """Insert a survey; ConflictError if the id is taken."""
    if body.x_max_m <= body.x_min_m or body.y_max_m <= body.y_min_m:
        raise BadRequestError("survey area must have x_max_m > x_min_m and y_max_m > y_min_m")
    values = body.model_dump()
    values["scene"] = json.dumps(values["scene"]) if values["scene"] is not None else None
    cols = [c for c in _SURVEY_COLUMNS if c != "created_at"]
    try:
        cur.execute(
            f"INSERT INTO surveys ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
            [values[c] for c in cols],
        )
    except duckdb.ConstraintException:
        raise ConflictError(f"survey {body.id!r} exists already") from None
    return get_survey(cur, body.id)


def get_survey(cur: duckdb.DuckDBPyConnection, survey_id: str) -> dict:
    row = fetch_one(
        cur, f"SELECT {', '.join(_SURVEY_COLUMNS)} FROM surveys WHERE id = ?", [survey_id]
    )
    if row is None:
        raise NotFoundError(f"survey {survey_id!r} does not exist")
    return _survey_dict(row)


def list_surveys(cur: duckdb.DuckDBPyConnection) -> list[dict]:
    rows = cur.execute(
        f"SELECT {', '.join(_SURVEY_COLUMNS)} FROM surveys ORDER BY created_at"
    ).fetchall()
    return [_survey_dict(r) for r in rows]


@dataclass(frozen=True)
class PointFilter:
    """A box and thresholds over a survey's points; None means unbounded."""

    x_min_m: float | None = None
    x_max_m: float | None = None
    y_min_m: float | None = None
    y_max_m: float | None = None
    depth_min_m: float | None = None
    depth_max_m: float | None = None
    min_amplitude: float | None = None
    cart: str | None = None
    after: int | None = None

    def where(self, survey_id: str) -> tuple[str, list]:
        clauses, params = ["survey_id = ?"], [survey_id]
        bounds = (
            ("x_m >= ?", self.x_min_m),
            ("x_m <= ?", self.x_max_m),
            ("y_m >= ?", self.y_min_m),
            ("y_m <= ?", self.y_max_m),
            ("depth_m >= ?", self.depth_min_m),
            ("depth_m <= ?", self.depth_max_m),
            ("amplitude >= ?", self.min_amplitude),
            ("cart = ?", self.cart),
            ("id > ?", self.after),
        )
        for clause, value in bounds:
            if value is not None:
                clauses.append(clause)
                params.append(value)
        return " AND ".join(clauses), params


def points(
    cur: duckdb.DuckDBPyConnection, survey_id: str, flt: PointFilter, limit: int
) -> tuple[pa.Table, int | None]:
    """Points matching the filter in id order, at most ``limit``; and the next cursor."""
    where, params = flt.where(survey_id)
    table = cur.sql(
        f"SELECT {', '.join(POINT_COLUMNS)} FROM points WHERE {where} ORDER BY id LIMIT ?",
        params=[*params, limit + 1],
    ).to_arrow_table()
    if table.num_rows > limit:
        table = table.slice(0, limit)
        return table, int(table.column("id")[-1].as_py())
    return table, None


def ascan_locations(
    cur: duckdb.DuckDBPyConnection, survey_id: str, cart: str, seq_from: int, seq_to: int
) -> pa.Table:
    """Index rows (with their segment) of a cart's A-scans with seq in [seq_from, seq_to]."""
    return cur.sql(
        "SELECT seq, t_s, x_m, y_m, heading_rad, stacks, segment_path, segment_row, n_samples, "
        "dt_ns, time_zero_sample, antenna_freq_hz, antenna_offset_m FROM v_ascans "
        "WHERE survey_id = ? AND cart = ? AND seq BETWEEN ? AND ? ORDER BY seq",
        params=[survey_id, cart, seq_from, seq_to],
    ).to_arrow_table()


def count_ascans(
    cur: duckdb.DuckDBPyConnection, survey_id: str, cart: str, seq_from: int, seq_to: int
) -> int:
    """Committed A-scans of one cart with ``seq_from <= seq <= seq_to``."""
    return int(
        fetch_value(
            cur,
            "SELECT count(*) FROM ascans WHERE survey_id = ? AND cart = ? AND seq BETWEEN ? AND ?",
            [survey_id, cart, seq_from, seq_to],
        )
    )


def read_samples(raw_dir: Path, locations: pa.Table) -> np.ndarray:
    """Raw samples of the located A-scans, (n, n_samples) in the table's order."""
    paths = locations.column("segment_path").to_numpy(zero_copy_only=False)
    rows = locations.column("segment_row").to_numpy()
    ns = set(locations.column("n_samples").to_pylist())
    if len(ns) != 1:
        raise BadRequestError("the A-scans asked for have different trace lengths; ask for fewer")
    out = np.empty((len(rows), ns.pop()), np.float32)
    for path in np.unique(paths):
        sel = np.flatnonzero(paths == path)
        out[sel] = raw_segments.read_rows(raw_dir, str(path), rows[sel])
    return out


def survey_stats(cur: duckdb.DuckDBPyConnection, survey_id: str) -> SurveyStats:
    """A survey's statistics from its running totals (``survey_totals``, migration 0004)."""
    get_survey(cur, survey_id)
    row = fetch_one(
        cur,
        "SELECT points, x_min_m, x_max_m, y_min_m, y_max_m, depth_min_m, depth_max_m, "
        "amplitude_max, amplitude_sum, last_point_id, traces, first_t_s, last_t_s, segments "
        "FROM survey_totals WHERE survey_id = ?",
        [survey_id],
    )
    if row is None:  # nothing committed yet
        row = (0, None, None, None, None, None, None, None, 0.0, None, 0, None, None, 0)
    n_points, x0, x1, y0, y1, d0, d1, amp_max, amp_sum, last_id, traces, t0, t1, segs = row
    carts = fetch_value(cur, "SELECT count(*) FROM carts WHERE survey_id = ?", [survey_id])

    def rng(lo: float | None, hi: float | None) -> tuple[float, float] | None:
        return None if lo is None else (float(lo), float(hi))

    return SurveyStats(
        survey=survey_id,
        carts=int(carts),
        traces=int(traces),
        points=int(n_points),
        segments=int(segs),
        x_range_m=rng(x0, x1),
        y_range_m=rng(y0, y1),
        depth_range_m=rng(d0, d1),
        amplitude_max=amp_max,
        amplitude_mean=amp_sum / n_points if n_points else None,
        first_t_s=t0,
        last_t_s=t1,
        last_point_id=last_id,
    )
