"""Tests of migrations.runner on real DuckDB files: apply once, verify, refuse tampering."""

from __future__ import annotations

from pathlib import Path

import duckdb
import pytest

from migrations import runner
from migrations.runner import (
    Migration,
    MigrationError,
    applied_versions,
    available_migrations,
    current_version,
    migrate,
)

TABLES = {
    "surveys",
    "carts",
    "segments",
    "ascans",
    "points",
    "analyses",
    "rewards",
    "survey_totals",
}
VIEWS = {"v_points", "v_ascans", "v_surveys", "v_analyses", "v_rewards"}


def _shipped() -> tuple[list[int], dict[int, str]]:
    """Versions of the shipped migrations, and version -> checksum."""
    migrations = available_migrations()
    return [m.version for m in migrations], {m.version: m.checksum for m in migrations}


def _tables(con: duckdb.DuckDBPyConnection) -> set[str]:
    rows = con.execute("SELECT table_name FROM duckdb_tables() WHERE NOT internal").fetchall()
    return {r[0] for r in rows}


def _views(con: duckdb.DuckDBPyConnection) -> set[str]:
    rows = con.execute("SELECT view_name FROM duckdb_views() WHERE NOT internal").fetchall()
    return {r[0] for r in rows}


@pytest.fixture
def db_path(tmp_path: Path) -> Path:
    return tmp_path / "store.duckdb"


def test_shipped_migrations_are_numbered_from_one() -> None:
    migrations = available_migrations()
    assert [m.version for m in migrations] == list(range(1, len(migrations) + 1))
    assert migrations[0].name == "initial"
    assert len(migrations[0].checksum) == 64


def test_migrate_creates_the_schema_on_a_fresh_file(db_path: Path) -> None:
    with duckdb.connect(str(db_path)) as con:
        versions, _ = _shipped()
        assert current_version(con) == 0
        assert migrate(con) == versions
        assert _tables(con) == TABLES | {"schema_migrations"}
        assert _views(con) == VIEWS
        rows = con.execute(
            "SELECT version, name, checksum FROM schema_migrations ORDER BY version"
        ).fetchall()
        assert rows == [(m.version, m.name, m.checksum) for m in available_migrations()]
        assert current_version(con) == versions[-1]
        # the views bind: they can be queried on the empty store
        for view in VIEWS:
            assert con.execute(f"SELECT count(*) FROM {view}").fetchone() == (0,)


def test_migrate_again_applies_nothing(db_path: Path) -> None:
    with duckdb.connect(str(db_path)) as con:
        migrate(con)
        assert migrate(con) == []
        count = con.execute("SELECT count(*) FROM schema_migrations").fetchone()
        assert count == (len(available_migrations()),)


def test_reopened_file_keeps_its_version(db_path: Path) -> None:
    versions, checksums = _shipped()
    with duckdb.connect(str(db_path)) as con:
        migrate(con)
        con.execute(
            "INSERT INTO surveys (id, velocity_m_per_ns, x_min_m, x_max_m, y_min_m, y_max_m, "
            "max_depth_m) VALUES ('s1', 0.1, 0, 1, 0, 1, 2)"
        )
    with duckdb.connect(str(db_path)) as con:
        assert current_version(con) == versions[-1]
        assert applied_versions(con) == checksums
        assert migrate(con) == []
        assert con.execute("SELECT id FROM surveys").fetchall() == [("s1",)]


def test_tampered_checksum_is_refused(db_path: Path) -> None:
    with duckdb.connect(str(db_path)) as con:
        migrate(con)
        con.execute("UPDATE schema_migrations SET checksum = 'x'")
    with duckdb.connect(str(db_path)) as con, pytest.raises(MigrationError, match="changed"):
        migrate(con)


def test_changed_migration_file_is_refused(db_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with duckdb.connect(str(db_path)) as con:
        migrate(con)
        edited = Migration(1, "initial", available_migrations()[0].sql + "\n-- edited\n")
        monkeypatch.setattr(runner, "available_migrations", lambda: [edited])
        with pytest.raises(MigrationError, match="1_initial changed"):
            migrate(con)


def test_unknown_version_in_store_is_refused(db_path: Path) -> None:
    with duckdb.connect(str(db_path)) as con:
        migrate(con)
        con.execute("INSERT INTO schema_migrations (version, name, checksum) VALUES (7, 'x', 'y')")
        with pytest.raises(MigrationError, match=r"\[7\]"):
            migrate(con)


def test_failed_migration_leaves_no_partial_state(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shipped = available_migrations()
    broken = Migration(
        len(shipped) + 1,
        "broken",
        "CREATE TABLE half_done (id INTEGER);\n"
        "INSERT INTO half_done VALUES (1);\n"
        "CREATE TABLE oops (id NOT_A_TYPE);\n",
    )
    monkeypatch.setattr(runner, "available_migrations", lambda: [*shipped, broken])
    with duckdb.connect(str(db_path)) as con:
        with pytest.raises(duckdb.Error, match="NOT_A_TYPE"):
            migrate(con)
        assert "half_done" not in _tables(con)
        # the shipped versions stay committed
        assert applied_versions(con) == {m.version: m.checksum for m in shipped}
        assert _tables(con) >= TABLES
    with duckdb.connect(str(db_path)) as con:  # and so it is on disk
        assert "half_done" not in _tables(con)
        assert current_version(con) == shipped[-1].version


def test_failed_first_migration_leaves_an_empty_store(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    broken = Migration(1, "broken", "CREATE TABLE half_done (id INTEGER);\nSELECT * FROM nowhere;")
    monkeypatch.setattr(runner, "available_migrations", lambda: [broken])
    with duckdb.connect(str(db_path)) as con:
        with pytest.raises(duckdb.CatalogException):
            migrate(con)
        assert _tables(con) == {"schema_migrations"}
        assert current_version(con) == 0
    monkeypatch.undo()  # the shipped migrations again
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == _shipped()[0]  # a later good run starts from a clean slate


def test_gap_in_migration_files_is_refused(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    sql_dir = tmp_path / "migrations" / "sql"
    sql_dir.mkdir(parents=True)
    (sql_dir / "0001_a.sql").write_text("SELECT 1;")
    (sql_dir / "0003_c.sql").write_text("SELECT 1;")
    (sql_dir / "notes.txt").write_text("ignored")

    class _Files:
        @staticmethod
        def files(_package: str) -> Path:
            return tmp_path / "migrations"

    monkeypatch.setattr(runner, "resources", _Files)
    with pytest.raises(MigrationError, match=r"\[1, 3\]"):
        runner.available_migrations()


def test_version_one_store_upgrades_to_the_analysis_keys(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shipped = available_migrations()
    monkeypatch.setattr(runner, "available_migrations", lambda: shipped[:1])
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [1]
        con.execute(
            "INSERT INTO analyses (id, survey_id, last_point_id, n_points) VALUES (1, 's1', 10, 5)"
        )
    monkeypatch.undo()
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [m.version for m in shipped[1:]]
        assert con.execute("SELECT analysis_id, n_rewards FROM v_analyses").fetchall() == [(1, 0)]
        # one analysis per (survey, last_point_id): the idempotency key of POST /analyses
        with pytest.raises(duckdb.ConstraintException, match="unique"):
            con.execute(
                "INSERT INTO analyses (id, survey_id, last_point_id, n_points) "
                "VALUES (2, 's1', 10, 5)"
            )
        con.execute(
            "INSERT INTO analyses (id, survey_id, last_point_id, n_points) VALUES (2, 's2', 10, 5)"
        )


def test_version_two_store_upgrades_with_point_polarity_zero(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shipped = available_migrations()
    monkeypatch.setattr(runner, "available_migrations", lambda: shipped[:2])
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [1, 2]
        con.execute("INSERT INTO ascans VALUES ('s1', 'c1', 7, 1.5, 0.2, 0.3, 0, 1, 1, 0, 2, 0.4)")
        con.execute(
            "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
            "amplitude, zkey) VALUES (1, 's1', 'c1', 7, 0, 0.2, 0.3, 8, 0.4, 0.4, 11), "
            "(2, 's1', 'c1', 7, 1, 0.2, 0.3, 9, 0.45, 0.1, 12)"
        )
    monkeypatch.undo()
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [m.version for m in shipped[2:]]
        # the points stored before keep their values and get polarity 0 (unknown)
        assert con.execute("SELECT id, amplitude, polarity FROM points ORDER BY id").fetchall() == [
            (1, pytest.approx(0.4), 0),
            (2, pytest.approx(0.1), 0),
        ]
        view = con.execute("SELECT point_id, t_s, polarity FROM v_points ORDER BY point_id")
        assert view.fetchall() == [(1, 1.5, 0), (2, 1.5, 0)]
        columns = [d[0] for d in con.execute("SELECT * FROM v_points").description]
        assert columns == [
            "survey_id",
            "cart",
            "seq",
            "point_id",
            "rank",
            "x_m",
            "y_m",
            "depth_m",
            "twt_ns",
            "amplitude",
            "t_s",
            "polarity",
        ]
        # new points carry their sign; it cannot be null, and is 0 when an insert leaves it out
        con.execute(
            "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
            "amplitude, zkey, polarity) VALUES (3, 's1', 'c1', 7, 2, 0, 0, 10, 0.5, 0.05, 13, -1)"
        )
        con.execute(
            "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
            "amplitude, zkey) VALUES (4, 's1', 'c1', 7, 2, 0, 0, 11, 0.55, 0.05, 14)"
        )
        got = con.execute("SELECT point_id, polarity FROM v_points WHERE point_id > 2 ORDER BY 1")
        assert got.fetchall() == [(3, -1), (4, 0)]
        with pytest.raises(duckdb.ConstraintException, match="NOT NULL"):
            con.execute(
                "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
                "amplitude, zkey, polarity) VALUES (5, 's1', 'c1', 7, 2, 0, 0, 1, 0, 0, 0, NULL)"
            )
    with duckdb.connect(str(db_path)) as con:  # and so it is on disk
        assert con.execute("SELECT count(*) FROM v_points WHERE polarity = 0").fetchone() == (3,)


def test_version_three_store_upgrades_with_its_survey_totals_backfilled(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shipped = available_migrations()
    monkeypatch.setattr(runner, "available_migrations", lambda: shipped[:3])
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [1, 2, 3]
        for sid in ("s1", "s2"):
            con.execute(
                "INSERT INTO surveys (id, name, velocity_m_per_ns, x_min_m, x_max_m, y_min_m, "
                "y_max_m, max_depth_m) VALUES (?, 'n', 0.1, 0, 1, 0, 1, 1)",
                [sid],
            )
        con.execute("INSERT INTO ascans VALUES ('s1', 'c1', 7, 1.5, 0.2, 0.3, 0, 1, 1, 0, 2, 0.4)")
        con.execute("INSERT INTO ascans VALUES ('s1', 'c1', 8, 2.5, 0.3, 0.3, 0, 1, 1, 0, 2, 0.4)")
        con.execute(
            "INSERT INTO points (id, survey_id, cart, seq, rank, x_m, y_m, twt_ns, depth_m, "
            "amplitude, zkey) VALUES (1, 's1', 'c1', 7, 0, 0.2, 0.3, 8, 0.4, 0.4, 11), "
            "(2, 's1', 'c1', 8, 0, 0.3, 0.1, 9, 0.45, 0.1, 12)"
        )
    monkeypatch.undo()
    with duckdb.connect(str(db_path)) as con:
        assert migrate(con) == [m.version for m in shipped[3:]]
        rows = con.execute(
            "SELECT survey_id, points, x_min_m, x_max_m, y_min_m, y_max_m, depth_min_m, "
            "depth_max_m, amplitude_max, amplitude_sum, last_point_id, traces, first_t_s, "
            "last_t_s, segments FROM survey_totals ORDER BY survey_id"
        ).fetchall()
        s1, s2 = rows
        assert s1[:6] == ("s1", 2, 0.2, 0.3, 0.1, 0.3)
        assert s1[6:10] == pytest.approx((0.4, 0.45, 0.4, 0.5))  # points hold float32
        assert s1[10:] == (2, 2, 1.5, 2.5, 0)
        assert s2 == (
            "s2",
            0,
            None,
            None,
            None,
            None,
            None,
            None,
            None,
            0.0,
            None,
            0,
            None,
            None,
            0,
        )
