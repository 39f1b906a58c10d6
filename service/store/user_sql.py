"""Read-only SQL from users, run on the live store.

Three walls, each necessary (docs/store.md, "User SQL"):

1. **The parse check** (:func:`check_select`), all its rules in this module. DuckDB's own
   parser (``duckdb.extract_statements``) must find exactly one statement, of type SELECT;
   any other type is refused with the reason :data:`REFUSED_STATEMENTS` gives. The
   statement's parse tree, as DuckDB's ``json_serialize_sql`` writes it, is then walked as
   plain JSON, every node of it, whatever its kind:

   - every query node must read (:data:`READING_NODES`), so a ``DELETE ... RETURNING`` in a
     WITH clause is refused;
   - every function called (scalar, aggregate, window or table) is looked up in
     :data:`REFUSED_FUNCTIONS`, and names of the :data:`FILE_READER` form are refused too;
   - every table function must be in :data:`ALLOWED_TABLE_FUNCTIONS`, a list of what is
     allowed, so a table function that a newer DuckDB or an extension brings is refused
     until someone lists it here;
   - every table name must be a name, not a path or URL (:data:`PATH_LIKE`): DuckDB's
     replacement scan reads ``FROM 'x.parquet'`` as a file.

   The same parser that runs the query makes the tree, so no comment, quoting, case or
   method-call syntax (``'HOME'.getenv()``) hides a call from the walk, and the walk needs
   no list of expression kinds. A tree that cannot be made or read is refused (fail closed).
2. **The locked instance** (``Store._lock_down``): external access off (no file outside
   ``raw/``, no URL, no Python object by name), no extension installed or loaded, and a
   locked configuration. What the parse check misses, DuckDB refuses; :func:`_refusal`
   rewords those errors to name the rule.
3. **Limits**: a time limit interrupts the query; at most ``limit`` rows come back.

Catalog functions (``duckdb_tables()``, ``duckdb_settings()``, ``current_setting``,
``duckdb_databases()``, the ``pragma_*`` catalog functions) are allowed: they read nothing
outside the store and DuckDB's settings hold no secret here (secrets would live in DuckDB's
secret manager, refused; the service's tokens live in its environment, refused), though they
do show the store's own directories.
"""

from __future__ import annotations

import base64
import json
import re
import threading
from collections.abc import Iterator
from typing import Any

import duckdb
import pyarrow as pa

from service.errors import BadQueryError, QueryTimeoutError

_ROWS = "it changes rows of the store"
_SCHEMA = "it changes the store's schema (tables, views, macros, types, secrets, sequences)"
_PREPARED = "prepared statements are not kept between requests"

REFUSED_STATEMENTS: dict[str, str] = {
    "INSERT": _ROWS,
    "UPDATE": _ROWS,
    "DELETE": _ROWS,
    "MERGE_INTO": _ROWS,
    "CREATE": _SCHEMA,
    "CREATE_FUNC": _SCHEMA,
    "DROP": _SCHEMA,
    "ALTER": _SCHEMA,
    "ATTACH": "it opens another database file",
    "DETACH": "it closes a database of the service",
    "COPY": "it copies data to or from files",
    "COPY_DATABASE": "it copies a database",
    "EXPORT": "it writes the database to files",
    "PRAGMA": "it runs a pragma (settings, IMPORT DATABASE, checkpoints)",
    "SET": "it changes a setting or the default database (SET, RESET, USE); "
    "the configuration is locked",
    "VARIABLE_SET": "it sets a variable",
    "LOAD": "it installs or loads an extension, which this service never does",
    "EXTENSION": "it is an extension's own statement",
    "CALL": "it calls a procedure (CALL, CHECKPOINT)",
    "VACUUM": "it rewrites storage or statistics (VACUUM, ANALYZE)",
    "ANALYZE": "it rewrites statistics",
    "TRANSACTION": "it controls transactions (BEGIN, COMMIT, ROLLBACK); each query runs alone",
    "PREPARE": _PREPARED,
    "EXECUTE": _PREPARED,
    "EXPLAIN": "EXPLAIN ANALYZE runs its statement, and plans are not served",
    "MULTI": "it expands into several statements (e.g. PIVOT without an IN list)",
}
"""Why each statement type other than SELECT is refused, by ``duckdb.StatementType`` name."""

READING_NODES = frozenset({"SELECT_NODE", "SET_OPERATION_NODE", "CTE_NODE", "RECURSIVE_CTE_NODE"})
"""Query nodes that only read; any other ``*_NODE`` (``DELETE_QUERY_NODE``...) is refused."""

_FILES = (
    "it reads files or URLs, and file and network access are disabled: only the store's "
    "tables and views can be read (raw samples through v_ascan_samples)"
)
_ENV = "it reads the service's environment, where its tokens live"
_NESTED = "it runs SQL, or reads a table or file, named in a string, out of reach of these checks"
_STATE = "it changes the database or the session"
_SECRETS = "it reads DuckDB secrets"
_EXTENSIONS = "it concerns extensions, which this service never installs or loads"
_MEMORY = "it scans objects in the service's memory"

REFUSED_FUNCTIONS: dict[str, str] = {
    "getenv": _ENV,
    **dict.fromkeys(
        ("query", "query_table", "json_execute_serialized_sql", "histogram", "histogram_values"),
        _NESTED,
    ),
    **dict.fromkeys(("glob", "sniff_csv"), _FILES),
    **dict.fromkeys(("duckdb_secrets", "which_secret"), _SECRETS),
    **dict.fromkeys(("duckdb_extensions", "duckdb_extension_repositories"), _EXTENSIONS),
    **dict.fromkeys(
        (
            "arrow_scan",
            "arrow_scan_dumb",
            "pandas_scan",
            "python_arrow_scan",
            "python_map_function",
        ),
        _MEMORY,
    ),
    **dict.fromkeys(
        (
            "checkpoint",
            "force_checkpoint",
            "nextval",
            "set_variable",
            "write_log",
            "enable_logging",
            "disable_logging",
            "truncate_duckdb_logs",
            "enable_profiling",
            "disable_profiling",
            "add_grammar_extension",
            "remove_grammar_extension",
            "create_external_resource",
            "destroy_external_resource",
            "register_external_resource",
            "deregister_external_resource",
            "register_external_resource_type",
        ),
        _STATE,
    ),
}
"""Functions refused wherever they are called, with the reason."""

FILE_READER = re.compile(r"read_\w*|\w*_scan|parquet_\w*|sniff_\w*|glob\w*")
"""Names of file and URL readers, DuckDB's and its extensions' (read_xlsx, iceberg_scan...)."""

ALLOWED_TABLE_FUNCTIONS = frozenset(
    {
        # generators and JSON
        "range",
        "generate_series",
        "unnest",
        "repeat",
        "repeat_row",
        "json_each",
        "json_tree",
        "pg_timezone_names",
        "icu_calendar_names",
        # the catalog: read-only, nothing outside the store
        "duckdb_columns",
        "duckdb_constraints",
        "duckdb_databases",
        "duckdb_dependencies",
        "duckdb_functions",
        "duckdb_indexes",
        "duckdb_keywords",
        "duckdb_memory",
        "duckdb_optimizers",
        "duckdb_schemas",
        "duckdb_sequences",
        "duckdb_settings",
        "duckdb_tables",
        "duckdb_types",
        "duckdb_views",
        "pragma_collations",
        "pragma_database_size",
        "pragma_metadata_info",
        "pragma_platform",
        "pragma_show",
        "pragma_storage_info",
        "pragma_table_info",
        "pragma_user_agent",
        "pragma_version",
    }
)
"""The table functions a query may call; every other one is refused."""

PATH_LIKE = re.compile(r"[./\\:*?~]")
"""A table name with one of these is a file, glob or URL to DuckDB's replacement scan."""

_EXTENSION_MISSING = re.compile(
    r'with name "?(?P<name>\w+)"? is not in the catalog, but it exists in the (?P<ext>\w+) '
    r"extension"
)


def check_select(sql: str, cur: duckdb.DuckDBPyConnection | None = None) -> str:
    """The single reading SELECT statement in ``sql``; BadQueryError naming the rule otherwise.

    ``cur`` serialises the parse tree (a cursor of it is used); an in-memory DuckDB when None.
    """
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as exc:
        raise BadQueryError(f"SQL does not parse: {exc}") from None
    if len(statements) != 1:
        raise BadQueryError(f"exactly one statement is allowed, got {len(statements)}")
    statement = statements[0]
    try:
        kind = statement.type.name
    except ValueError:  # a type this duckdb client has no name for (UPDATE EXTENSIONS)
        raise BadQueryError(
            "only SELECT statements are allowed, got a statement this DuckDB client cannot name"
        ) from None
    if kind != "SELECT":
        reason = REFUSED_STATEMENTS.get(kind, "it is not a SELECT")
        raise BadQueryError(f"only SELECT statements are allowed, got {kind}: {reason}")
    _check_tree(_parse_tree(statement.query, cur), statement.query)
    return statement.query


def _parse_tree(query: str, cur: duckdb.DuckDBPyConnection | None) -> dict:
    """DuckDB's parse tree of one SELECT, as ``json_serialize_sql`` writes it."""
    con = duckdb.connect() if cur is None else cur.cursor()
    try:
        text = con.execute("SELECT json_serialize_sql($1::VARCHAR)", [query]).fetchall()[0][0]
    except duckdb.Error as exc:
        raise BadQueryError(f"SQL could not be checked: {exc}") from None
    finally:
        con.close()
    try:
        tree = json.loads(text)
    except RecursionError:
        raise BadQueryError("SQL is nested too deeply to be checked; simplify it") from None
    if tree.get("error"):
        raise BadQueryError(f"SQL could not be checked: {tree.get('error_message')}")
    return tree


def _nodes(tree: Any) -> Iterator[dict]:
    """Every JSON object in ``tree``, parents before children (iterative: trees are deep)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            yield node
            stack.extend(reversed(node.values()))
        elif isinstance(node, list):
            stack.extend(reversed(node))


def _function_reason(name: str) -> str | None:
    reason = REFUSED_FUNCTIONS.get(name)
    if reason is None and FILE_READER.fullmatch(name):
        reason = _FILES
    return reason


def _where(node: dict, query: bytes) -> str:
    """`` (the SQL text)`` of a parse-tree node, when DuckDB recorded where it is."""
    start, length = node.get("query_location"), node.get("query_location_length")
    if not isinstance(start, int) or not isinstance(length, int) or not 0 < length < 10_000:
        return ""
    text = query[start : start + length].decode(errors="replace")
    return f" ({text[:77] + '...' if len(text) > 80 else text})" if text else ""


def _check_tree(tree: dict, query: str) -> None:
    sql = query.encode()  # DuckDB's query locations count bytes
    for node in _nodes(tree):
        kind = node.get("type")
        if isinstance(kind, str) and kind.endswith("_NODE") and kind not in READING_NODES:
            what = kind.removesuffix("_NODE").removesuffix("_QUERY")
            raise BadQueryError(
                f"only reading is allowed: {what} inside the query (in a WITH clause?) "
                "changes rows of the store"
            )
        if kind == "TABLE_FUNCTION":
            name = str(node.get("function", {}).get("function_name", "")).lower()
            reason = _function_reason(name)
            if reason is None and name not in ALLOWED_TABLE_FUNCTIONS:
                reason = "it is not one of the table functions /v1/query allows (docs/store.md)"
            if reason is not None:
                raise BadQueryError(
                    f"table function {name}() is refused{_where(node, sql)}: {reason}"
                )
        elif isinstance(node.get("function_name"), str):
            name = node["function_name"].lower()
            reason = _function_reason(name)
            if reason is not None:
                raise BadQueryError(f"function {name}() is refused{_where(node, sql)}: {reason}")
        if kind in ("BASE_TABLE", "SHOW_REF"):
            table = str(node.get("table_name") or "")
            if PATH_LIKE.search(table):
                raise BadQueryError(
                    f"reading {table!r} is refused: it names a file or URL, and only the "
                    "store's tables and views can be read"
                )


def _refusal(exc: duckdb.Error) -> BadQueryError:
    """A DuckDB error as a BadQueryError that says which wall refused the query."""
    message = str(exc)
    if isinstance(exc, duckdb.PermissionException):
        return BadQueryError(
            "refused by the store's lock-down (file, URL and extension access are disabled): "
            + message
        )
    missing = _EXTENSION_MISSING.search(message)
    if missing:
        return BadQueryError(
            f"{missing['name']} is refused: it belongs to the DuckDB extension "
            f"{missing['ext']!r}, and this service never installs or loads extensions"
        )
    if "configuration has been locked" in message:
        return BadQueryError(f"refused: the store's configuration is locked ({message})")
    return BadQueryError(message)


def run_select(
    cur: duckdb.DuckDBPyConnection, sql: str, limit: int, timeout_s: float
) -> tuple[pa.Table, bool]:
    """Run one checked SELECT; returns at most ``limit`` rows and whether more existed."""
    query = check_select(sql, cur)
    timer = threading.Timer(timeout_s, cur.interrupt)
    timer.start()
    try:
        reader = cur.sql(query).to_arrow_reader(batch_size=min(limit + 1, 100_000))
        batches, rows = [], 0
        for batch in reader:
            batches.append(batch)
            rows += batch.num_rows
            if rows > limit:
                break
        table = pa.Table.from_batches(batches, schema=reader.schema)
    except duckdb.InterruptException:
        raise QueryTimeoutError(f"query stopped after the {timeout_s:g} s time limit") from None
    except duckdb.Error as exc:
        raise _refusal(exc) from None
    finally:
        timer.cancel()
    truncated = table.num_rows > limit
    return (table.slice(0, limit) if truncated else table), truncated


def json_rows(table: pa.Table) -> list[list[Any]]:
    """The rows of a result as JSON-ready values, column by column (names may repeat).

    BLOB and other byte values become base64 text; a value no Python type holds (a date or
    timestamp ``infinity`` or past year 9999) becomes None. Floats stay floats: NaN and
    infinities are written as JSON null by the API.
    """
    columns = [_json_values(column) for column in table.columns]
    return [list(row) for row in zip(*columns, strict=True)] if columns else []


def _json_values(column: pa.ChunkedArray) -> list[Any]:
    try:
        values = column.to_pylist()
    except (OverflowError, ValueError):
        values = [_as_py(scalar) for scalar in column]
    return [_unbytes(v) for v in values] if _holds_bytes(column.type) else values


def _as_py(scalar: pa.Scalar) -> Any:
    try:
        return scalar.as_py()
    except (OverflowError, ValueError):
        return None


def _holds_bytes(t: pa.DataType) -> bool:
    if isinstance(t, pa.BaseExtensionType):
        t = t.storage_type
    if pa.types.is_binary(t) or pa.types.is_large_binary(t) or pa.types.is_fixed_size_binary(t):
        return True
    return any(_holds_bytes(t.field(i).type) for i in range(t.num_fields))


def _unbytes(value: Any) -> Any:
    if isinstance(value, bytes):
        return base64.b64encode(value).decode()
    if isinstance(value, dict):
        return {k: _unbytes(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_unbytes(v) for v in value]
    return value
