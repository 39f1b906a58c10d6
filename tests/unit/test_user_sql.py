"""Tests of service.store.user_sql: one SELECT only, on a locked-down store, within limits."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import duckdb
import pyarrow as pa
import pytest

from service.errors import BadQueryError, QueryTimeoutError
from service.store.database import Store
from service.store.user_sql import check_select, run_select


@pytest.fixture
def store(tmp_path: Path) -> Iterator[Store]:
    store = Store(tmp_path / "store.duckdb", tmp_path / "raw", memory_limit="512MB")
    with store.reading() as cur:
        cur.execute(
            "INSERT INTO surveys (id, name, velocity_m_per_ns, x_min_m, x_max_m, y_min_m, "
            "y_max_m, max_depth_m) VALUES ('s1', 'first', 0.1, 0, 10, 0, 5, 2), "
            "('s2', 'second', 0.12, 0, 1, 0, 1, 1)"
        )
    yield store
    store.close()


# -- check_select ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT 1",
        "select * from surveys where id = 's1'",
        "SELECT 1;",
        "  SELECT 1 -- trailing comment",
        "WITH t AS (SELECT 1 AS a) SELECT a FROM t",
        "WITH RECURSIVE r(n) AS (SELECT 1 UNION ALL SELECT n + 1 FROM r WHERE n < 3) "
        "SELECT * FROM r",
        "FROM surveys",
        "SELECT 1 UNION ALL SELECT 2",
        "SELECT ';DROP TABLE surveys'",
        "SELECT 1 /* ; DROP TABLE surveys */",
    ],
)
def test_check_select_accepts_one_select(store: Store, sql: str) -> None:
    query = check_select(sql)
    assert query.strip().rstrip(";").strip() in sql
    with store.reading() as cur:
        table, _ = run_select(cur, sql, 10, 5.0)
        assert table.num_rows >= 1
        assert cur.execute("SELECT count(*) FROM surveys").fetchone() == (2,)


@pytest.mark.parametrize(
    ("sql", "kind"),
    [
        ("INSERT INTO surveys (id) VALUES ('x')", "INSERT"),
        ("WITH t AS (SELECT 1) INSERT INTO surveys SELECT * FROM t", "INSERT"),
        ("UPDATE surveys SET name = 'x'", "UPDATE"),
        ("DELETE FROM surveys", "DELETE"),
        ("CREATE TABLE t (a INTEGER)", "CREATE"),
        ("CREATE VIEW v AS SELECT 1", "CREATE"),
        ("DROP TABLE surveys", "DROP"),
        ("ATTACH ':memory:' AS other", "ATTACH"),
        ("DETACH other", "DETACH"),
        ("COPY surveys TO '/tmp/out.csv'", "COPY"),
        ("COPY (SELECT 1) TO '/tmp/out.csv'", "COPY"),
        ("PRAGMA enable_profiling", "PRAGMA"),
        ("SET enable_external_access = true", "SET"),
        ("RESET lock_configuration", "SET"),
        ("INSTALL httpfs", "LOAD"),
        ("LOAD httpfs", "LOAD"),
        ("EXPLAIN ANALYZE SELECT 1", "EXPLAIN"),
        ("CALL pragma_version()", "CALL"),
        ("EXPORT DATABASE '/tmp/dump'", "EXPORT"),
    ],
)
def test_check_select_refuses_other_statements(sql: str, kind: str) -> None:
    with pytest.raises(BadQueryError, match=f"only SELECT statements are allowed, got {kind}"):
        check_select(sql)


@pytest.mark.parametrize(
    ("sql", "count"),
    [
        ("SELECT 1; DROP TABLE surveys", 2),
        ("SELECT 1; SELECT 2", 2),
        ("SELECT 1; -- c\nDELETE FROM surveys", 2),
        ("SELECT 1; SELECT 2; SELECT 3", 3),
        ("", 0),
        ("   ", 0),
        ("-- only a comment", 0),
    ],
)
def test_check_select_refuses_anything_but_one_statement(sql: str, count: int) -> None:
    with pytest.raises(BadQueryError, match=f"exactly one statement is allowed, got {count}"):
        check_select(sql)


@pytest.mark.parametrize("sql", ["SELEC 1", "SELECT (1", "SELECT * FROM", "DROP"])
def test_check_select_refuses_unparsable_sql(sql: str) -> None:
    with pytest.raises(BadQueryError, match="does not parse") as info:
        check_select(sql)
    assert info.value.code == "bad_query"


# -- run_select on a real, locked-down store -------------------------------------------------


def test_run_select_returns_rows(store: Store) -> None:
    with store.reading() as cur:
        table, truncated = run_select(
            cur, "SELECT id, velocity_m_per_ns FROM surveys ORDER BY id", 10, 5.0
        )
    assert isinstance(table, pa.Table)
    assert table.column_names == ["id", "velocity_m_per_ns"]
    assert table.to_pylist() == [
        {"id": "s1", "velocity_m_per_ns": 0.1},
        {"id": "s2", "velocity_m_per_ns": 0.12},
    ]
    assert truncated is False


def test_run_select_reads_the_views(store: Store) -> None:
    with store.reading() as cur:
        table, _ = run_select(
            cur, "SELECT survey_id, carts, traces, points FROM v_surveys ORDER BY 1", 10, 5.0
        )
    assert table.to_pylist()[0] == {"survey_id": "s1", "carts": 0, "traces": 0, "points": 0}


@pytest.mark.parametrize(
    ("n", "limit", "rows", "truncated"),
    [(10, 5, 5, True), (5, 5, 5, False), (6, 5, 5, True), (0, 5, 0, False), (3, 0, 0, True)],
)
def test_run_select_applies_the_limit(
    store: Store, n: int, limit: int, rows: int, truncated: bool
) -> None:
    with store.reading() as cur:
        table, more = run_select(cur, f"SELECT range AS i FROM range({n})", limit, 5.0)
    assert table.num_rows == rows
    assert more is truncated
    assert table.column("i").to_pylist() == list(range(rows))
    assert table.schema.names == ["i"]


def test_run_select_limit_over_many_batches(store: Store) -> None:
    with store.reading() as cur:
        table, more = run_select(cur, "SELECT * FROM range(300000)", 250_000, 10.0)
    assert table.num_rows == 250_000
    assert more is True
    assert table.column(0)[-1].as_py() == 249_999


def test_run_select_refuses_writes_before_running(store: Store) -> None:
    with store.reading() as cur:
        with pytest.raises(BadQueryError, match="only SELECT"):
            run_select(cur, "DELETE FROM surveys", 10, 5.0)
        with pytest.raises(BadQueryError, match="exactly one"):
            run_select(cur, "SELECT 1; DROP TABLE surveys", 10, 5.0)
        assert cur.execute("SELECT count(*) FROM surveys").fetchone() == (2,)


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT * FROM read_csv('/etc/passwd')",
        "SELECT * FROM read_text('/etc/hostname')",
        "SELECT * FROM read_blob('/etc/hostname')",
        "SELECT * FROM glob('/etc/*')",
        "SELECT * FROM read_text('{raw}/../../../../etc/hostname')",
        "SELECT * FROM read_parquet('https://example.invalid/x.parquet')",
    ],
)
def test_run_select_cannot_read_outside_the_store(store: Store, sql: str) -> None:
    with store.reading() as cur, pytest.raises(BadQueryError) as info:
        run_select(cur, sql.format(raw=store.raw_dir), 10, 5.0)
    assert "disabled" in info.value.message or "Permission" in info.value.message


def test_run_select_cannot_unlock_the_store(store: Store) -> None:
    with store.reading() as cur:
        table, _ = run_select(cur, "SELECT current_setting('enable_external_access') AS x", 1, 5.0)
        assert table.to_pylist() == [{"x": False}]
        with pytest.raises(duckdb.Error, match="lock"):
            cur.execute("SET enable_external_access = true")  # even outside run_select


def test_run_select_reports_sql_errors_as_bad_query(store: Store) -> None:
    with store.reading() as cur, pytest.raises(BadQueryError, match="no_such_table"):
        run_select(cur, "SELECT * FROM no_such_table", 10, 5.0)


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT count(*) FROM range(10000000000)",
        "SELECT count(*) FROM range(1000000) a, range(1000000) b",
    ],
)
def test_run_select_stops_a_long_query(store: Store, sql: str) -> None:
    start = time.monotonic()
    with store.reading() as cur:
        with pytest.raises(QueryTimeoutError, match=r"0\.5 s") as info:
            run_select(cur, sql, 10, 0.5)
        assert info.value.code == "query_timeout"
        # the cursor works again at once: the timer does not outlive its query
        table, _ = run_select(cur, "SELECT 42 AS x", 1, 5.0)
        assert table.to_pylist() == [{"x": 42}]
    assert time.monotonic() - start < 5.0


def test_a_quick_query_is_not_interrupted_later(store: Store) -> None:
    with store.reading() as cur:
        run_select(cur, "SELECT 1", 1, 0.05)
        time.sleep(0.1)  # past the first query's limit: its timer must have been cancelled
        table, _ = run_select(cur, "SELECT count(*) AS n FROM range(1000)", 1, 5.0)
    assert table.to_pylist() == [{"n": 1000}]
