"""Apply the numbered SQL migrations in ``migrations/sql`` to a DuckDB database.

Each migration and its row in ``schema_migrations`` are committed in one transaction, so a
crash leaves the store at a version it recorded. A migration already applied whose file has
changed since is an error: migrations are append-only.
"""

from __future__ import annotations

import hashlib
import logging
import re
from dataclasses import dataclass
from importlib import resources
from typing import Protocol

import duckdb

log = logging.getLogger(__name__)
_NAME = re.compile(r"^(\d{4})_([a-z0-9_]+)\.sql$")


class MigrationError(RuntimeError):
    """The store's recorded migrations disagree with the migration files."""


class _Connection(Protocol):
    def execute(self, query: str, parameters: object = ...) -> duckdb.DuckDBPyConnection: ...


@dataclass(frozen=True)
class Migration:
    version: int
    name: str
    sql: str

    @property
    def checksum(self) -> str:
        return hashlib.sha256(self.sql.encode()).hexdigest()


def available_migrations() -> list[Migration]:
    """The migration files shipped with the package, in version order."""
    found = []
    for entry in resources.files("migrations").joinpath("sql").iterdir():
        m = _NAME.match(entry.name)
        if m:
            found.append(Migration(int(m.group(1)), m.group(2), entry.read_text("utf-8")))
    found.sort(key=lambda mig: mig.version)
    versions = [mig.version for mig in found]
    if versions != list(range(1, len(found) + 1)):
        raise MigrationError(f"migration versions must run 1..n without gaps, found {versions}")
    return found


def applied_versions(con: _Connection) -> dict[int, str]:
    """Version -> checksum of the migrations recorded in the store."""
    con.execute(
        "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, "
        "name VARCHAR NOT NULL, checksum VARCHAR NOT NULL, "
        "applied_at TIMESTAMPTZ NOT NULL DEFAULT now())"
    )
    rows = con.execute("SELECT version, checksum FROM schema_migrations").fetchall()
    return {int(v): c for v, c in rows}


def migrate(con: _Connection) -> list[int]:
    """Bring the store to the newest version; returns the versions applied now."""
    done = applied_versions(con)
    applied = []
    for mig in available_migrations():
        if mig.version in done:
            if done[mig.version] != mig.checksum:
                raise MigrationError(
                    f"migration {mig.version}_{mig.name} changed after it was applied"
                )
            continue
        con.execute("BEGIN TRANSACTION")
        try:
            for statement in duckdb.extract_statements(mig.sql):
                con.execute(statement)
            con.execute(
                "INSERT INTO schema_migrations (version, name, checksum) VALUES (?, ?, ?)",
                [mig.version, mig.name, mig.checksum],
            )
            con.execute("COMMIT")
        except Exception:
            con.execute("ROLLBACK")
            raise
        log.info("applied migration %04d_%s", mig.version, mig.name)
        applied.append(mig.version)
    unknown = sorted(set(done) - {m.version for m in available_migrations()})
    if unknown:
        raise MigrationError(f"store has migrations {unknown} that this code does not know")
    return applied


def current_version(con: _Connection) -> int:
    """Highest applied migration version (0 for an empty store)."""
    return max(applied_versions(con), default=0)
