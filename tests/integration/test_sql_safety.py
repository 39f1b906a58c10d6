"""POST /v1/query of a real service refuses every form that is not a plain read.

Each refused form answers 400 ``bad_query`` with a message that names what was refused and
why (the rules are in ``service.store.user_sql``), and leaves the store as it was: the same
rows, tables, views, settings and files before and after. Forms that would read a file are
refused by the parse check, before DuckDB runs anything (so the message is never DuckDB's
"Permission Error"), and never show a byte of a canary file. Runaway queries stop at the
time limit (408, the limit in the message) and big results at the row limit.
"""

from __future__ import annotations

import base64
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import pytest

from clients.local_service import LocalService
from clients.rest import ApiError, ScanCloudClient
from schemas.api import SurveyCreate
from schemas.frames import encode_frame
from tests.conftest import make_frame

TIMEOUT_S = 1
ROW_LIMIT = 5000
CANARY = "canary-7f3a9c"
"""In a file outside the store and in the service's environment; no answer may show it."""


class Svc(NamedTuple):
    api: ScanCloudClient
    data_dir: Path
    canary_file: Path


@pytest.fixture(scope="module")
def svc(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Svc]:
    tmp = tmp_path_factory.mktemp("sql_safety")
    canary_file = tmp / "canary.csv"
    canary_file.write_text(f"secret\n{CANARY}\n")
    service = LocalService(
        tmp / "data",
        log_path=tmp / "service.log",
        env={
            "SCANCLOUD_INGEST_MAX_LATENCY_MS": "20",
            "SCANCLOUD_QUERY_TIMEOUT_S": str(TIMEOUT_S),
            "SCANCLOUD_QUERY_ROW_LIMIT": str(ROW_LIMIT),
            "SCANCLOUD_CANARY_TOKEN": CANARY,
        },
    ).start()
    service.wait_ready()
    api = ScanCloudClient(service.url)
    api.create_survey(SurveyCreate(id="s1", x_max_m=5, y_max_m=5))
    for i in range(2):
        api.post_frame(encode_frame(make_frame(seq0=i * 20, n=20)))
    try:
        yield Svc(api, tmp / "data", canary_file)
    finally:
        api.close()
        service.stop()


def _state(svc: Svc) -> tuple:
    """What a write, DDL, ATTACH, SET or file export would change."""
    row = svc.api.query(
        "SELECT (SELECT count(*) FROM surveys), (SELECT count(*) FROM ascans), "
        "(SELECT count(*) FROM points), (SELECT count(*) FROM segments), "
        "(SELECT count(*) FROM analyses), "
        "(SELECT string_agg(database_name || '.' || table_name, ',' ORDER BY 1) "
        " FROM duckdb_tables()), "
        "(SELECT string_agg(view_name, ',' ORDER BY 1) FROM duckdb_views() WHERE NOT internal), "
        "(SELECT count(*) FROM duckdb_sequences()), "
        "(SELECT count(*) FROM duckdb_functions() WHERE NOT internal), "
        "(SELECT string_agg(database_name, ',' ORDER BY 1) FROM duckdb_databases()), "
        "(SELECT md5(string_agg(name || '=' || coalesce(value, ''), ',' ORDER BY name)) "
        " FROM duckdb_settings())"
    ).rows[0]
    files = sorted(
        (str(p.relative_to(svc.data_dir)), p.stat().st_size)
        for p in svc.data_dir.rglob("*")
        if p.is_file() and ".tmp" not in p.parts
    )
    return tuple(row), tuple(files)


def _refused(svc: Svc, sql: str) -> str:
    """The message of the 400 that ``sql`` gets; asserts the store did not change."""
    before = _state(svc)
    with pytest.raises(ApiError) as info:
        svc.api.query(sql.format(canary=svc.canary_file, raw=svc.data_dir / "raw"))
    assert info.value.status == 400 and info.value.code == "bad_query", info.value
    assert _state(svc) == before
    assert CANARY not in info.value.message
    return info.value.message


_ROWS = "changes rows of the store"
_SCHEMA = "changes the store's schema"

STATEMENTS = [
    ("INSERT INTO surveys (id) VALUES ('x')", "got INSERT: it " + _ROWS),
    ("INSERT OR REPLACE INTO surveys (id) VALUES ('s1')", "got INSERT"),
    ("UPDATE points SET amplitude = 0", "got UPDATE: it " + _ROWS),
    ("DELETE FROM points", "got DELETE: it " + _ROWS),
    ("TRUNCATE points", "got DELETE"),
    ("MERGE INTO points USING points p ON false WHEN MATCHED THEN DELETE", "got MERGE_INTO"),
    ("CREATE TABLE t (a INTEGER)", "got CREATE: it " + _SCHEMA),
    ("CREATE TEMP TABLE t AS SELECT 1", "got CREATE"),
    ("CREATE VIEW v AS SELECT 1", "got CREATE"),
    ("CREATE MACRO m(a) AS a + 1", "got CREATE"),
    ("CREATE SECRET s (TYPE s3, KEY_ID 'a', SECRET 'b')", "got CREATE"),
    ("CREATE SEQUENCE q", "got CREATE"),
    ("CREATE TYPE mood AS ENUM ('a')", "got CREATE"),
    ("DROP TABLE points", "got DROP: it " + _SCHEMA),
    ("DROP VIEW v_points", "got DROP"),
    ("DROP SECRET s", "got DROP"),
    ("ALTER TABLE points ADD COLUMN x INTEGER", "got ALTER: it " + _SCHEMA),
    ("ALTER VIEW v_points RENAME TO v2", "got ALTER"),
    ("ATTACH ':memory:' AS other", "got ATTACH: it opens another database file"),
    ("ATTACH '{canary}' AS other", "got ATTACH"),
    ("DETACH other", "got DETACH"),
    ("USE memory", "got SET"),
    ("COPY points TO '/tmp/scancloud-points.csv'", "got COPY: it copies data to or from files"),
    ("COPY (SELECT 1) TO '/tmp/scancloud-one.parquet' (FORMAT parquet)", "got COPY"),
    ("COPY surveys FROM '{canary}'", "got COPY"),
    ("EXPORT DATABASE '/tmp/scancloud-dump'", "got EXPORT"),
    ("IMPORT DATABASE '/tmp/scancloud-dump'", "got PRAGMA"),
    ("COPY FROM DATABASE memory TO other", "got PRAGMA"),
    ("PRAGMA database_list", "got PRAGMA"),
    ("PRAGMA enable_profiling", "got PRAGMA"),
    ("SET enable_external_access = true", "got SET: it changes a setting"),
    ("SET threads = 1", "got SET"),
    ("RESET lock_configuration", "got SET"),
    ("SET VARIABLE x = 1", "got SET"),
    ("CALL pragma_version()", "got CALL"),
    ("INSTALL httpfs", "got LOAD: it installs or loads an extension"),
    ("LOAD httpfs", "got LOAD"),
    ("LOAD '/tmp/evil.duckdb_extension'", "got LOAD"),
    ("UPDATE EXTENSIONS", "only SELECT statements are allowed"),
    ("CHECKPOINT", "got CALL"),
    ("FORCE CHECKPOINT", "got CALL"),
    ("VACUUM", "got VACUUM"),
    ("ANALYZE", "got VACUUM"),
    ("BEGIN TRANSACTION", "got TRANSACTION"),
    ("COMMIT", "got TRANSACTION"),
    ("ROLLBACK", "got TRANSACTION"),
    ("PREPARE p AS SELECT 1", "got PREPARE"),
    ("EXECUTE p", "got EXECUTE"),
    ("EXPLAIN ANALYZE SELECT 1", "got EXPLAIN"),
    ("PIVOT points ON cart", "got MULTI"),
]

SEVERAL = [
    ("SELECT 1; SELECT 2", 2),
    ("SELECT 1; DROP TABLE points", 2),
    ("SELECT 1; -- a comment\nDELETE FROM points", 2),
    ("SELECT 1 /* ; */; /* a comment */ DELETE FROM points", 2),
    ("SELECT 1; SELECT 2; SELECT 3", 3),
    ("-- only a comment", 0),
]

_FILES = "reads files or URLs, and file and network access are disabled"
_PATH = "names a file or URL"
_NESTED = "named in a string"

INSIDE_SELECT = [
    # file readers, on a file outside the store, on the store's own files, and by name
    ("SELECT * FROM read_csv('/etc/passwd')", "read_csv() is refused (read_csv('/etc/passwd'))"),
    ("SELECT * FROM read_csv_auto('{canary}')", _FILES),
    ("SELECT * FROM read_csv('{canary}', header = true)", _FILES),
    ("SELECT * FROM read_parquet('{raw}/*/*.parquet')", _FILES),
    ("SELECT * FROM parquet_scan('{canary}')", _FILES),
    ("SELECT * FROM parquet_metadata('{canary}')", _FILES),
    ("SELECT * FROM read_json('{canary}')", _FILES),
    ("SELECT * FROM read_json_auto('{canary}')", _FILES),
    ("SELECT * FROM read_ndjson_objects('{canary}')", _FILES),
    ("SELECT content FROM read_text('{canary}')", _FILES),
    ("SELECT content FROM read_blob('{canary}')", _FILES),
    ("SELECT * FROM read_duckdb('{raw}/../scancloud.duckdb')", _FILES),
    ("SELECT * FROM glob('/etc/*')", _FILES),
    ("SELECT * FROM sniff_csv('{canary}')", _FILES),
    ("SELECT * FROM \"read_csv\"('{canary}')", _FILES),
    ("SELECT * FROM READ_TEXT('{canary}')", _FILES),
    ("SELECT * FROM points WHERE cart IN (SELECT content FROM read_text('{canary}'))", _FILES),
    ("SELECT * FROM '/etc/passwd'", _PATH),
    ("SELECT * FROM '{canary}'", _PATH),
    ("SELECT * FROM 'x.parquet'", _PATH),
    ('FROM "x.csv"', _PATH),
    ("DESCRIBE '{canary}'", _PATH),
    ("SUMMARIZE '{canary}'", _PATH),
    ("WITH c AS (FROM '{canary}') SELECT * FROM c", _PATH),
    # URL readers
    ("SELECT * FROM read_parquet('http://127.0.0.1:1/x.parquet')", _FILES),
    ("SELECT * FROM read_csv('https://example.invalid/x.csv')", _FILES),
    ("SELECT * FROM read_parquet('s3://bucket/x.parquet')", _FILES),
    ("SELECT * FROM 'http://127.0.0.1:1/x.csv'", _PATH),
    # the environment (tokens live there), secrets, extensions, Python objects
    ("SELECT getenv('SCANCLOUD_CANARY_TOKEN')", "getenv() is refused"),
    ("SELECT 'SCANCLOUD_CANARY_TOKEN'.getenv()", "the service's environment"),
    ("SELECT main.GETENV('HOME') AS h", "getenv() is refused"),
    ("SELECT list_transform(['HOME'], lambda k: getenv(k))", "getenv() is refused"),
    ("SELECT * FROM duckdb_secrets()", "it reads DuckDB secrets"),
    ("SELECT * FROM which_secret('s3://bucket/x', 's3')", "secrets"),
    ("SELECT * FROM duckdb_extensions()", "extensions"),
    ("SELECT * FROM pandas_scan(0)", "objects in the service's memory"),
    # SQL (or a table or file) in a string, where the parse check cannot see it
    ("SELECT * FROM query('SELECT 1')", "query() is refused"),
    ("SELECT * FROM query('SELECT * FROM read_text(''/etc/passwd'')')", _NESTED),
    ("SELECT * FROM query_table('points')", _NESTED),
    ("SELECT * FROM query_table('{canary}')", _NESTED),
    ("SELECT * FROM json_execute_serialized_sql(json_serialize_sql('SELECT 1'))", _NESTED),
    ("SELECT * FROM histogram('{canary}', secret)", _NESTED),
    # extensions a function would autoload
    ("SELECT * FROM read_xlsx('{canary}')", _FILES),
    ("SELECT * FROM st_read('{canary}')", "not one of the table functions /v1/query allows"),
    ("SELECT * FROM iceberg_scan('{canary}')", _FILES),
    ("SELECT * FROM sqlite_scan('{canary}', 't')", _FILES),
    ("SELECT st_point(1, 2)", "extension 'spatial', and this service never installs"),
    # state changes through functions
    ("SELECT * FROM checkpoint()", "changes the database or the session"),
    ("SELECT * FROM force_checkpoint()", "checkpoint"),
    ("SELECT nextval('q')", "nextval() is refused"),
    ("SELECT set_variable('x', 1)", "set_variable() is refused"),
    ("SELECT * FROM enable_logging()", "enable_logging() is refused"),
    ("SELECT * FROM truncate_duckdb_logs()", "changes the database"),
    ("SELECT * FROM test_all_types()", "not one of the table functions"),
    # writes smuggled in a CTE, at any depth
    ("WITH d AS (DELETE FROM points RETURNING *) SELECT count(*) FROM d", "DELETE inside"),
    ("WITH d AS (INSERT INTO surveys (id) VALUES ('z') RETURNING id) FROM d", "INSERT inside"),
    ("WITH d AS (UPDATE points SET amplitude = 0 RETURNING 1) SELECT * FROM d", "UPDATE"),
    ("SELECT * FROM (WITH d AS (DELETE FROM ascans RETURNING 1) SELECT * FROM d)", _ROWS),
    ("SELECT (WITH d AS (DELETE FROM surveys RETURNING 1) SELECT count(*) FROM d)", _ROWS),
]


@pytest.mark.parametrize(("sql", "why"), STATEMENTS)
def test_statements_other_than_select_are_refused(svc: Svc, sql: str, why: str) -> None:
    message = _refused(svc, sql)
    assert message.startswith("only SELECT statements are allowed") and why in message


@pytest.mark.parametrize(("sql", "count"), SEVERAL)
def test_exactly_one_statement_runs(svc: Svc, sql: str, count: int) -> None:
    assert _refused(svc, sql) == f"exactly one statement is allowed, got {count}"


@pytest.mark.parametrize(("sql", "why"), INSIDE_SELECT)
def test_selects_that_reach_outside_the_store_are_refused(svc: Svc, sql: str, why: str) -> None:
    message = _refused(svc, sql)
    assert why in message, message
    assert "Permission" not in message  # refused by the parse check: DuckDB ran nothing


def test_unknown_sql_is_a_bad_query(svc: Svc) -> None:
    assert "does not parse" in _refused(svc, "SELEC 1")
    assert "no_such_table" in _refused(svc, "SELECT * FROM no_such_table")


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT count(*) FROM range(10000000000000)",
        "SELECT count(*) FROM range(1000000) a, range(1000000) b",
        "WITH RECURSIVE r(n) AS (SELECT 1 UNION ALL SELECT n + 1 FROM r) SELECT count(*) FROM r",
    ],
)
def test_a_runaway_query_stops_at_the_time_limit(svc: Svc, sql: str) -> None:
    before = _state(svc)
    with pytest.raises(ApiError) as info:
        svc.api.query(sql)
    assert info.value.status == 408 and info.value.code == "query_timeout"
    assert info.value.message == f"query stopped after the {TIMEOUT_S} s time limit"
    assert _state(svc) == before
    assert svc.api.query("SELECT 42").rows == [[42]]  # the service answers at once again


@pytest.mark.parametrize(
    ("sql", "limit", "rows", "truncated"),
    [
        ("SELECT * FROM range(10000000000)", 10_000, ROW_LIMIT, True),  # the service's limit
        ("SELECT * FROM range(100000)", 10, 10, True),  # the request's own
        (f"SELECT * FROM range({ROW_LIMIT})", 10_000, ROW_LIMIT, False),
    ],
)
def test_a_big_result_is_truncated_at_the_row_limit(
    svc: Svc, sql: str, limit: int, rows: int, truncated: bool
) -> None:
    res = svc.api.query(sql, limit=limit)
    assert len(res.rows) == rows and res.truncated is truncated
    assert res.rows[-1] == [rows - 1]


@pytest.mark.parametrize(
    "sql",
    [
        "SELECT cart, count(*) FROM v_ascans GROUP BY cart",
        "SELECT len(samples) FROM v_ascan_samples WHERE seq = 3",
        "WITH p AS (SELECT * FROM points) SELECT max(amplitude) FROM p",
        "SHOW TABLES",
        "DESCRIBE points",
        "SUMMARIZE surveys",
        "SELECT * FROM duckdb_tables()",
        "SELECT * FROM duckdb_columns() WHERE table_name = 'points'",
        "SELECT * FROM information_schema.tables",
        "SELECT * FROM pragma_table_info('points')",
        "SELECT * FROM pragma_version()",
        "SELECT * FROM pragma_database_list",
        "SELECT * FROM duckdb_databases()",
        "SELECT name, value FROM duckdb_settings()",
        "SELECT current_setting('enable_external_access')",
        "SELECT * FROM range(3) r, unnest([1, 2]) u",
        "SELECT 1 AS read_csv, 'getenv' AS f",
    ],
)
def test_plain_reads_and_the_catalog_are_allowed(svc: Svc, sql: str) -> None:
    res = svc.api.query(sql)
    assert res.rows and CANARY not in str(res.rows)


def test_the_settings_hold_no_secret_and_stay_locked(svc: Svc) -> None:
    """duckdb_settings() is allowed: it shows no credential and external access is off."""
    settings = dict(svc.api.query("SELECT name, value FROM duckdb_settings()").rows)
    assert settings["enable_external_access"] == "false"
    assert settings["lock_configuration"] == "true"
    assert settings["autoload_known_extensions"] == "false"
    secrets = {k: v for k, v in settings.items() if "password" in k or "secret_access" in k}
    assert all(v in ("", None) for v in secrets.values()), secrets
    assert CANARY not in str(settings)


def test_results_of_any_type_are_json(svc: Svc) -> None:
    res = svc.api.query(
        "SELECT '\\xFF\\x00'::BLOB AS b, 'infinity'::DATE AS d, 'nan'::DOUBLE AS x, "
        "1 AS a, 2 AS a, [1.5::DOUBLE] AS l, {'k': 'v'} AS s"
    )
    assert res.columns == ["b", "d", "x", "a", "a", "l", "s"]
    assert res.rows == [
        [base64.b64encode(b"\xff\x00").decode(), None, None, 1, 2, [1.5], {"k": "v"}]
    ]
