"""The Markdown report of ``scancloud bench --report``: recorder, writer, runner (no real bench)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console

from bench import report, runner
from bench._procs import figures_table
from bench.report import BenchRecord, RecordedTable, recording, render_markdown

INFO = {
    "nproc": 2,
    "cpu": "Test CPU @ 1.00GHz",
    "date": "2024-05-01T12:00:00+00:00",
    "python": "3.11.9",
    "load_avg_1m": 0.5,
}


def _console() -> Console:
    return Console(file=io.StringIO(), width=120, color_system=None)


def test_recorder_captures_tables_only_while_active() -> None:
    figures_table("before", ["a"], [["1"]])
    with recording("one") as record:
        table = figures_table("inside", ["figure", "value"], [["x", "[green]yes[/green]"]])
    figures_table("after", ["a"], [["2"]])
    assert table.row_count == 1  # still a printable rich table
    assert [t.title for t in record.tables] == ["inside"]
    assert record.tables[0].columns == ["figure", "value"]
    assert record.tables[0].rows == [["x", "[green]yes[/green]"]]
    assert report._active is None


def test_recordings_nest_and_restore() -> None:
    with recording("outer") as outer:
        with recording("inner") as inner:
            figures_table("t-inner", ["a"], [])
        figures_table("t-outer", ["a"], [])
    assert [t.title for t in inner.tables] == ["t-inner"]
    assert [t.title for t in outer.tables] == ["t-outer"]


def test_markdown_header_sections_and_tables() -> None:
    records = [
        BenchRecord(
            "ingest",
            [
                RecordedTable(
                    "Ingest: [bold]1,000[/bold] A-scans",
                    ["figure", "end to end", "met"],
                    [["A-scans/s", "12,345", "[green]yes[/green]"], ["a | b", "1.5x", "[red]NO"]],
                )
            ],
            seconds=3.21,
        ),
        BenchRecord("query", seconds=1.0, status="failed", message="bench query failed: boom"),
    ]
    text = render_markdown(records, INFO, "scancloud bench all --quick", quick=True)
    assert text.startswith("# Benchmarks\n")
    assert "`scancloud bench all --quick`" in text
    assert "2024-05-01T12:00:00+00:00" in text
    assert "2 cores (Test CPU @ 1.00GHz)" in text
    assert "Python: 3.11.9" in text
    assert "0.5 at start" in text
    assert "quick" in text
    assert "| ingest | ok | 3.2 |" in text
    assert "| query | failed | 1.0 |" in text
    assert text.count("\n## ingest\n") == 1
    assert text.count("\n## query\n") == 1
    assert "### Ingest: 1,000 A-scans" in text
    assert "| figure | end to end | met |" in text
    assert "| --- | ---: | --- |" in text
    assert "| A-scans/s | 12,345 | yes |" in text
    assert "| a \\| b | 1.5x | NO |" in text
    assert "[green]" not in text
    assert "[red]" not in text
    assert "bench query failed: boom" in text
    assert "_No figures table was recorded._" in text


def test_markdown_full_mode_and_ragged_rows() -> None:
    table = RecordedTable("t", ["a", "b"], [["only"], ["x", "y", "extra"]])
    text = render_markdown([BenchRecord("b", [table])], INFO, "scancloud bench b", quick=False)
    assert "Mode: full" in text
    assert "| a | b |  |" in text
    assert "| only |  |  |" in text
    assert "| x | y | extra |" in text


def test_invalid_markup_is_kept_as_text() -> None:
    assert report.plain("[/nope] 3") == "[/nope] 3"
    assert report.md_cell("[red]a|b[/red]") == "a\\|b"


def _good(console: Console, quick: bool = False) -> dict:
    console.print(
        figures_table("Good bench", ["figure", "value", "baseline"], [["rate", "10", "5"]])
    )
    return {}


def _bad(console: Console, quick: bool = False) -> dict:
    console.print("[red]bench bad failed:[/red] the child died")
    console.print("service log kept at /tmp/x.log")
    raise SystemExit(1)


def _crash(console: Console, quick: bool = False) -> dict:
    raise RuntimeError("no numbers")


@pytest.fixture
def fake_benches(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runner, "benchmarks", lambda: {"bad": _bad, "good": _good})


@pytest.mark.usefixtures("fake_benches")
def test_run_with_report_records_failure_and_goes_on(tmp_path: Path) -> None:
    out = tmp_path / "results" / "bench.md"
    console = _console()
    records = runner.run(console, "all", quick=True, report=out)
    assert [(r.name, r.status) for r in records] == [("bad", "failed"), ("good", "ok")]
    assert "bench bad failed: the child died" in records[0].message
    text = out.read_text()
    assert "| bad | failed |" in text
    assert "| good | ok |" in text
    assert "## bad" in text
    assert "## good" in text
    assert "bench bad failed: the child died" in text
    assert "### Good bench" in text
    assert "| rate | 10 | 5 |" in text
    assert "--quick" in text
    assert "report written to" in console.file.getvalue()
    assert console._render_hooks == []


@pytest.mark.usefixtures("fake_benches")
def test_run_without_report_stops_at_failure() -> None:
    with pytest.raises(SystemExit) as exc:
        runner.run(_console(), "all", quick=True)
    assert exc.value.code == 1


@pytest.mark.usefixtures("fake_benches")
def test_run_unknown_bench(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="unknown benchmark"):
        runner.run(_console(), "nope", report=tmp_path / "r.md")
    assert not (tmp_path / "r.md").exists()


def test_run_with_report_records_an_exception(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(runner, "benchmarks", lambda: {"crash": _crash, "good": _good})
    records = runner.run(_console(), "all", report=tmp_path / "r.md")
    assert records[0].status == "failed"
    assert records[0].message == "RuntimeError: no numbers"
    assert records[1].ok
    assert "Mode: full" in (tmp_path / "r.md").read_text()
