"""Analyses and rewards of the RoI worker, and the A-scan index it reads.

Write guarantee (see docs/store.md): :func:`store_analysis` stores an analysis and its rewards
in one transaction, at most once per ``(survey_id, last_point_id)``; posting it again returns
the stored one and adds nothing. Rewards are stored at most once per ``(survey_id, cart,
step)``; a reward posted again is counted as a duplicate and left as it was. Analysis ids grow
with every stored analysis. Writes of this module are serialised by one lock (the service is
the only process that opens the store), and the unique index of migration 0002 backs it up.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass

import duckdb
import pyarrow as pa

from schemas.api import AnalysisCreate, RewardIn
from schemas.ids import InvalidIdError, check_id
from service.errors import BadRequestError
from service.store.rows import fetch_one, fetch_value

_WRITE_LOCK = threading.Lock()

ANALYSIS_COLUMNS = (
    "id",
    "survey_id",
    "created_at",
    "last_point_id",
    "n_points",
    "roi_n_points",
    "roi_box",
    "thresholds",
    "entropies",
    "volume_m3",
    "class_probs",
    "label",
    "class_entropy",
    "r_roi",
    "r_sc",
    "properties",
)
_JSON_COLUMNS = frozenset({"roi_box", "thresholds", "entropies", "class_probs", "properties"})
_INSERT_COLUMNS = tuple(c for c in ANALYSIS_COLUMNS if c != "created_at")
REWARD_COLUMNS = (
    "survey_id",
    "cart",
    "step",
    "seq",
    "r_amp",
    "r_roi",
    "r_sc",
    "reward",
    "analysis_id",
    "created_at",
)
_REWARD_SCHEMA = pa.schema(
    [
        ("survey_id", pa.string()),
        ("cart", pa.string()),
        ("step", pa.int64()),
        ("seq", pa.int64()),
        ("r_amp", pa.float64()),
        ("r_roi", pa.float64()),
        ("r_sc", pa.float64()),
        ("reward", pa.float64()),
        ("analysis_id", pa.int64()),
    ]
)
ASCAN_META_COLUMNS = (
    "cart",
    "seq",
    "t_s",
    "x_m",
    "y_m",
    "heading_rad",
    "stacks",
    "n_points",
    "r_amp",
)


@dataclass(frozen=True)
class Stored:
    """What a write did: the analysis (as stored) and whether this call created it."""

    analysis: dict
    created: bool


# --- analyses ------------------------------------------------------------------------------


def _analysis_dict(row: tuple) -> dict:
    d = dict(zip(ANALYSIS_COLUMNS, row, strict=True))
    for col in _JSON_COLUMNS:
        d[col] = json.loads(d[col]) if d[col] is not None else None
    return d


_SELECT_ANALYSES = f"SELECT {', '.join(ANALYSIS_COLUMNS)} FROM analyses"


def _find(cur: duckdb.DuckDBPyConnection, survey_id: str, last_point_id: int) -> dict | None:
    row = fetch_one(
        cur,
        f"{_SELECT_ANALYSES} WHERE survey_id = ? AND last_point_id = ?",
        [survey_id, last_point_id],
    )
    return None if row is None else _analysis_dict(row)


def store_analysis(cur: duckdb.DuckDBPyConnection, survey_id: str, body: AnalysisCreate) -> Stored:
    """Insert the analysis and its rewards in one transaction, once per last_point_id."""
    values = body.model_dump(mode="json", exclude={"rewards"})
    for col in _JSON_COLUMNS:
        values[col] = json.dumps(values[col]) if values[col] is not None else None
    with _WRITE_LOCK:
        existing = _find(cur, survey_id, body.last_point_id)
        if existing is not None:
            return Stored(existing, created=False)
        cur.execute("BEGIN TRANSACTION")
        try:
            new_id = int(fetch_value(cur, "SELECT coalesce(max(id), 0) + 1 FROM analyses"))
            values.update(id=new_id, survey_id=survey_id)
            cur.execute(
                f"INSERT INTO analyses ({', '.join(_INSERT_COLUMNS)}) "
                f"VALUES ({', '.join('?' * len(_INSERT_COLUMNS))})",
                [values[c] for c in _INSERT_COLUMNS],
            )
            _insert_rewards(cur, survey_id, body.rewards, analysis_id=new_id)
            cur.execute("COMMIT")
        except duckdb.ConstraintException:
            # the unique index saw the same (survey, last_point_id): a writer outside this lock
            cur.execute("ROLLBACK")
            existing = _find(cur, survey_id, body.last_point_id)
            if existing is None:
                raise
            return Stored(existing, created=False)
        except BaseException:
            cur.execute("ROLLBACK")
            raise
        stored = _find(cur, survey_id, body.last_point_id)
    if stored is None:  # committed just above, under the lock
        raise RuntimeError(f"analysis {new_id} of survey {survey_id!r} vanished after commit")
    return Stored(stored, created=True)


def list_analyses(
    cur: duckdb.DuckDBPyConnection, survey_id: str, after_id: int, limit: int
) -> tuple[list[dict], int | None]:
    """Analyses with id > after_id in id order, at most ``limit``; and the next cursor."""
    rows = cur.execute(
        f"{_SELECT_ANALYSES} WHERE survey_id = ? AND id > ? ORDER BY id LIMIT ?",
        [survey_id, after_id, limit + 1],
    ).fetchall()
    items = [_analysis_dict(r) for r in rows[:limit]]
    return items, items[-1]["id"] if len(rows) > limit else None


def latest_analysis(cur: duckdb.DuckDBPyConnection, survey_id: str) -> dict | None:
    row = fetch_one(
        cur, f"{_SELECT_ANALYSES} WHERE survey_id = ? ORDER BY id DESC LIMIT 1", [survey_id]
    )
    return None if row is None else _analysis_dict(row)


# --- rewards -------------------------------------------------------------------------------


def _insert_rewards(
    cur: duckdb.DuckDBPyConnection,
    survey_id: str,
    rewards: list[RewardIn],
    analysis_id: int | None,
) -> int:
    """Insert inside the caller's transaction; returns how many were new."""
    unique: dict[tuple[str, int], RewardIn] = {}
    for r in rewards:
        unique.setdefault((r.cart, r.step), r)  # the first of repeated (cart, step) wins
    if not unique:
        return 0
    table = pa.Table.from_pylist(
        [
            {"survey_id": survey_id, "analysis_id": analysis_id, **r.model_dump()}
            for r in unique.values()
        ],
        schema=_REWARD_SCHEMA,
    )
    cols = ", ".join(table.column_names)
    cur.register("_rewards_batch", table)
    try:
        n = fetch_value(
            cur,
            f"INSERT INTO rewards ({cols}) SELECT {cols} FROM _rewards_batch "
            "ON CONFLICT DO NOTHING",
        )
    finally:
        cur.unregister("_rewards_batch")
    return int(n or 0)


def store_rewards(
    cur: duckdb.DuckDBPyConnection, survey_id: str, rewards: list[RewardIn]
) -> tuple[int, int]:
    """Insert a batch of rewards in one transaction; returns (stored, duplicates)."""
    if not rewards:
        return 0, 0
    with _WRITE_LOCK:
        cur.execute("BEGIN TRANSACTION")
        try:
            stored = _insert_rewards(cur, survey_id, rewards, analysis_id=None)
            cur.execute("COMMIT")
        except BaseException:
            cur.execute("ROLLBACK")
            raise
    return stored, len(rewards) - stored


def parse_cursor(cursor: str | None, what: str) -> tuple[str, int] | None:
    """``"<cart>:<n>"`` -> (cart, n); BadRequestError when it is not one."""
    if cursor is None:
        return None
    cart, sep, n = cursor.rpartition(":")
    try:
        if not sep:
            raise ValueError
        check_id(cart, "cart")
        value = int(n)
        if value < 0:
            raise ValueError
    except (ValueError, InvalidIdError):
        raise BadRequestError(
            f"cursor {cursor!r} must be '<cart>:<{what}>' as returned in next_cursor"
        ) from None
    return cart, value


def _keyset_where(
    survey_id: str,
    cart: str | None,
    after: tuple[str, int] | None,
    after_n: int | None,
    column: str,
) -> tuple[str, list]:
    """WHERE of a (cart, <column>) listing: filters, then the keyset cursor."""
    clauses, params = ["survey_id = ?"], [survey_id]
    if cart is not None:
        clauses.append("cart = ?")
        params.append(cart)
    if after_n is not None:
        clauses.append(f"{column} > ?")
        params.append(after_n)
    if after is not None:
        clauses.append(f"(cart > ? OR (cart = ? AND {column} > ?))")
        params.extend([after[0], after[0], after[1]])
    return " AND ".join(clauses), params


def _keyset_page(
    cur: duckdb.DuckDBPyConnection,
    table: str,
    columns: tuple[str, ...],
    key: str,
    survey_id: str,
    cart: str | None,
    after_n: int | None,
    cursor: str | None,
    limit: int,
) -> tuple[list[dict], str | None]:
    """Rows of ``table`` in (cart, ``key``) order, at most ``limit``; and the next cursor.

    ``cart`` and ``after_n`` (``key > after_n``) filter; ``cursor`` is the ``"<cart>:<key>"``
    a previous page returned as its next cursor.
    """
    where, params = _keyset_where(survey_id, cart, parse_cursor(cursor, key), after_n, key)
    rows = cur.execute(
        f"SELECT {', '.join(columns)} FROM {table} WHERE {where} ORDER BY cart, {key} LIMIT ?",
        [*params, limit + 1],
    ).fetchall()
    items = [dict(zip(columns, r, strict=True)) for r in rows[:limit]]
    nxt = f"{items[-1]['cart']}:{items[-1][key]}" if len(rows) > limit else None
    return items, nxt


def list_rewards(
    cur: duckdb.DuckDBPyConnection,
    survey_id: str,
    cart: str | None,
    after_step: int | None,
    cursor: str | None,
    limit: int,
) -> tuple[list[dict], str | None]:
    """Rewards in (cart, step) order, at most ``limit``; and the next cursor."""
    return _keyset_page(
        cur, "rewards", REWARD_COLUMNS, "step", survey_id, cart, after_step, cursor, limit
    )


# --- A-scan index --------------------------------------------------------------------------


def list_ascans(
    cur: duckdb.DuckDBPyConnection,
    survey_id: str,
    cart: str | None,
    after_seq: int | None,
    cursor: str | None,
    limit: int,
) -> tuple[list[dict], str | None]:
    """A-scan index rows (no samples) in (cart, seq) order, at most ``limit``; next cursor."""
    return _keyset_page(
        cur, "ascans", ASCAN_META_COLUMNS, "seq", survey_id, cart, after_seq, cursor, limit
    )
