"""Opening the DuckDB store: migrations, locked-down configuration, crash recovery."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import duckdb

from migrations.runner import current_version, migrate
from service.store import raw_segments
from service.store.rows import fetch_value

log = logging.getLogger(__name__)


class Store:
    """The one read-write handle of a ScanCloud DuckDB file and its raw-trace folder.

    Opening it applies pending migrations, deletes raw segment files that no committed row
    references (left by a crash between writing a segment and committing its batch), and
    then locks the instance: no file outside ``raw/`` and no network can be read by any SQL,
    and the configuration cannot be changed back by a query.

    Use one :meth:`cursor` per thread; DuckDB connections are not shared between threads.
    """

    def __init__(
        self,
        db_path: Path,
        raw_dir: Path,
        memory_limit: str = "4GB",
        checkpoint_threshold: str = "256MB",
    ) -> None:
        self.db_path = Path(db_path)
        self.raw_dir = Path(raw_dir)
        self.db_path.parent.mkdir(parents=True, exist_ok=True)
        self.raw_dir.mkdir(parents=True, exist_ok=True)
        self._con = duckdb.connect(str(self.db_path))
        self._lock = threading.Lock()
        self._con.execute(f"SET memory_limit = '{memory_limit}'")
        # fewer, larger checkpoints: a WAL checkpoint inside an ingest commit costs 10x a commit
        self._con.execute(f"SET checkpoint_threshold = '{checkpoint_threshold}'")
        self.applied = migrate(self._con)
        self.version = current_version(self._con)
        removed = raw_segments.remove_orphans(self.raw_dir, self.committed_segment_paths())
        if removed:
            log.warning("removed %d uncommitted raw segment file(s) left by a crash", removed)
        self._create_sample_view()
        self._lock_down()

    def committed_segment_paths(self) -> set[str]:
        rows = self._con.execute("SELECT path FROM segments").fetchall()
        return {r[0] for r in rows}

    def _create_sample_view(self) -> None:
        """(Re)create ``v_ascan_samples``, the raw samples joined to the committed A-scans."""
        self._con.execute("DROP VIEW IF EXISTS v_ascan_samples")
        if not raw_segments.any_segment(self.raw_dir):
            return
        glob = raw_segments.glob_pattern(self.raw_dir).replace("'", "''")
        self._con.execute(
            "CREATE VIEW v_ascan_samples AS "
            "SELECT a.survey_id, a.cart, a.seq, a.x_m, a.y_m, r.samples "
            f"FROM read_parquet('{glob}', hive_partitioning = false) r "
            "JOIN ascans a ON a.segment_id = r.segment_id AND a.seq = r.seq"
        )

    def ensure_sample_view(self) -> None:
        """Create the samples view once the first segment exists (it cannot bind before)."""
        with self._lock:
            exists = fetch_value(
                self._con, "SELECT count(*) FROM duckdb_views() WHERE view_name = 'v_ascan_samples'"
            )
            if not exists:
                self._create_sample_view()

    def _lock_down(self) -> None:
        raw = str(self.raw_dir.resolve()).replace("'", "''") + "/"
        self._con.execute(f"SET allowed_directories = ['{raw}']")
        self._con.execute("SET enable_external_access = false")
        self._con.execute("SET autoload_known_extensions = false")
        self._con.execute("SET lock_configuration = true")

    def cursor(self) -> duckdb.DuckDBPyConnection:
        """A new cursor on the store (its own transaction context)."""
        return self._con.cursor()

    @contextmanager
    def reading(self) -> Iterator[duckdb.DuckDBPyConnection]:
        """A cursor for one request, closed afterwards."""
        cur = self._con.cursor()
        try:
            yield cur
        finally:
            cur.close()

    def checkpoint(self) -> None:
        """Write the WAL into the database file now (an admin's step before copying the file).

        Raises
        ------
        duckdb.Error
            When DuckDB cannot checkpoint now (a transaction of the ingest is open, say).
        """
        cur = self._con.cursor()
        try:
            cur.execute("CHECKPOINT")
        finally:
            cur.close()

    def close(self) -> None:
        self._con.close()
