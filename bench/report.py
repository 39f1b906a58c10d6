"""The Markdown report of ``scancloud bench --report``: what each benchmark printed, recorded.

While :func:`recording` is active, every table made by :func:`bench._procs.figures_table` is
kept (title, columns, rows) in the :class:`BenchRecord` of the benchmark that is running; the
runner adds the wall time and the outcome, and :func:`render_markdown` turns the records, the
machine and the date into one Markdown page. Outside :func:`recording` nothing is kept.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import RenderableType, RenderHook
from rich.errors import MarkupError
from rich.text import Text

FAILURE_LINES = 15
_FAILED = re.compile(r"\bfailed\b", re.IGNORECASE)
_NUMERIC = re.compile(r"^[-+]?[\d,.]+(e[-+]?\d+)?\s*(x|%|s|ms)?$", re.IGNORECASE)


@dataclass
class RecordedTable:
    """One figures table as printed: its title, column headers and rows (cells as given)."""

    title: str
    columns: list[str]
    rows: list[list[str]]


@dataclass
class BenchRecord:
    """One benchmark's part of the report.

    Attributes
    ----------
    name : str
        The benchmark (``ingest``, ``query``, ...).
    tables : list of RecordedTable
        The figures tables it made, in order.
    seconds : float
        Its wall time.
    status : str
        ``"ok"`` or ``"failed"``.
    message : str
        Why it failed (empty when it did not).
    """

    name: str
    tables: list[RecordedTable] = field(default_factory=list)
    seconds: float = 0.0
    status: str = "ok"
    message: str = ""

    @property
    def ok(self) -> bool:
        """Whether the benchmark finished without failing."""
        return self.status == "ok"


_active: BenchRecord | None = None


@contextmanager
def recording(name: str) -> Iterator[BenchRecord]:
    """Record the figures tables made while the block runs into a new :class:`BenchRecord`.

    Parameters
    ----------
    name : str
        The benchmark that runs in the block.

    Yields
    ------
    BenchRecord
        The record the tables go to (the caller sets its time and outcome).
    """
    global _active  # noqa: PLW0603 - one recorder at a time, restored on exit
    previous, record = _active, BenchRecord(name)
    _active = record
    try:
        yield record
    finally:
        _active = previous


def record_table(title: str, columns: Sequence[Any], rows: Sequence[Sequence[Any]]) -> None:
    """Keep a copy of a figures table in the active record; does nothing when none is active.

    Parameters
    ----------
    title : str
        The table's title (rich markup allowed).
    columns : sequence
        Column headers.
    rows : sequence of sequences
        The cells, row by row.
    """
    if _active is not None:
        _active.tables.append(
            RecordedTable(
                str(title), [str(c) for c in columns], [[str(c) for c in r] for r in rows]
            )
        )


class PrintedTail(RenderHook):
    """A console render hook that keeps the text of the last few prints (output unchanged).

    Pushed with ``console.push_render_hook`` while a benchmark runs, it lets the report quote
    what the benchmark printed about its failure before it raised ``SystemExit(1)``.

    Parameters
    ----------
    keep : int
        How many printed texts to keep.
    """

    def __init__(self, keep: int = 20) -> None:
        self.texts: deque[str] = deque(maxlen=keep)

    def process_renderables(self, renderables: list[RenderableType]) -> list[RenderableType]:
        """Keep the plain text of the printed strings; hand the renderables on as they are."""
        text = "".join(r.plain for r in renderables if isinstance(r, Text)).strip()
        if text:
            self.texts.append(text)
        return renderables

    def failure(self) -> str:
        """The first kept print that says "failed" (else the last print), a few lines of it."""
        said = next(
            (t for t in self.texts if _FAILED.search(t)), self.texts[-1] if self.texts else ""
        )
        return "\n".join(said.splitlines()[:FAILURE_LINES])


def plain(cell: Any) -> str:
    """A cell's text without rich markup (the text as given if it is not valid markup)."""
    text = str(cell)
    try:
        return Text.from_markup(text).plain
    except MarkupError:
        return text


def md_cell(cell: Any) -> str:
    """A cell for a Markdown pipe table: markup stripped, pipes escaped, one line."""
    text = plain(cell).replace("|", "\\|")
    return " ".join(text.split())


def md_table(table: RecordedTable) -> str:
    """A recorded table as a Markdown pipe table (numeric columns aligned right)."""
    width = max([len(table.columns), *(len(r) for r in table.rows)])
    columns = [*table.columns, *[""] * (width - len(table.columns))]
    rows = [[*r, *[""] * (width - len(r))] for r in table.rows]
    align = []
    for i in range(width):
        cells = [plain(r[i]).strip() for r in rows if plain(r[i]).strip()]
        numeric = bool(cells) and all(_NUMERIC.match(c) for c in cells)
        align.append("---:" if numeric else "---")
    lines = [
        "| " + " | ".join(md_cell(c) for c in columns) + " |",
        "| " + " | ".join(align) + " |",
        *("| " + " | ".join(md_cell(c) for c in r) + " |" for r in rows),
    ]
    return "\n".join(lines)


def render_markdown(
    records: Sequence[BenchRecord],
    info: Mapping[str, Any],
    command: str,
    quick: bool,
    load_at_end: float | None = None,
) -> str:
    """The whole report: title, command, machine and date, summary, one section per benchmark.

    Parameters
    ----------
    records : sequence of BenchRecord
        The benchmarks, in the order they ran.
    info : mapping
        :func:`bench._procs.machine_info` taken at the start (``os`` is shown when present).
    command : str
        The command line that produced the report.
    quick : bool
        Whether the smaller (CI) sizes were used.
    load_at_end : float, optional
        The 1-minute load average when the last benchmark finished.

    Returns
    -------
    str
        The Markdown text, ending with a newline.
    """
    mode = "quick (smaller sizes, for CI)" if quick else "full"
    load = f"{info.get('load_avg_1m')} at start"
    if load_at_end is not None:
        load += f", {load_at_end} at end"
    out = [
        "# Benchmarks",
        "",
        "Each figure is printed next to a baseline measured in the same run, on the same machine.",
        "",
        f"- Command: `{command}`",
        f"- Date: {info.get('date', 'unknown')}",
        f"- Mode: {mode}",
        f"- Machine: {info.get('nproc', '?')} cores ({info.get('cpu', 'unknown')})",
    ]
    if info.get("os"):
        out.append(f"- OS: {info['os']}")
    out += [
        f"- Python: {info.get('python', 'unknown')}",
        f"- Load average (1 min): {load}",
        "",
        "## Summary",
        "",
        "| benchmark | status | seconds |",
        "| --- | --- | ---: |",
        *(f"| {md_cell(r.name)} | {r.status} | {r.seconds:.1f} |" for r in records),
    ]
    for record in records:
        out += ["", f"## {md_cell(record.name)}", ""]
        out.append(f"Status: **{record.status}**; run time {record.seconds:.1f} s.")
        if record.message:
            out += ["", "```text", plain(record.message).rstrip(), "```"]
        for table in record.tables:
            out += ["", f"### {md_cell(table.title)}", "", md_table(table)]
        if not record.tables:
            out += ["", "_No figures table was recorded._"]
    return "\n".join(out) + "\n"


def write_markdown(path: Path, text: str) -> Path:
    """Write the report (creating its folder); returns the resolved path."""
    path = path.resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
