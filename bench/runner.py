"""Dispatch of ``scancloud bench``, and its Markdown report (``--report``)."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape

from bench.report import BenchRecord, PrintedTail, recording, render_markdown, write_markdown

Bench = Callable[..., Any]
"""A benchmark's ``main(console, quick=...)``."""


def benchmarks() -> dict[str, Bench]:
    """The benchmarks by name, in the order ``all`` runs them.

    Returns
    -------
    dict of str to callable
        Each benchmark's ``main(console, quick=...)``.
    """
    from bench import (
        analysis,
        clouds,
        ddpg_pendulum,
        ingest,
        policy,
        query,
        raw_layout,
        sim,
        soak,
        train,
    )

    return {
        "ingest": ingest.main,
        "query": query.main,
        "raw-layout": raw_layout.main,
        "sim": sim.main,
        "analysis": analysis.main,
        "clouds": clouds.main,
        "ddpg-pendulum": ddpg_pendulum.main,
        "train": train.main,
        "policy": policy.main,
        "soak": soak.main,
    }


def run(
    console: Console, which: str, quick: bool = False, report: Path | None = None
) -> list[BenchRecord]:
    """Run one benchmark or ``all``; with ``report``, also write the Markdown report there.

    Without a report a failing benchmark stops the run (its ``SystemExit`` propagates). With
    one, each benchmark's tables, wall time and outcome are recorded, a failure does not stop
    the others, and the report is written once all have run.

    Parameters
    ----------
    console : Console
        Where the benchmarks print.
    which : str
        A benchmark's name, or ``"all"``.
    quick : bool
        Smaller sizes (for CI).
    report : Path, optional
        The Markdown file to write.

    Returns
    -------
    list of BenchRecord
        One per benchmark run when ``report`` is given (empty otherwise).

    Raises
    ------
    SystemExit
        For an unknown benchmark, or (without a report) when a benchmark fails.
    """
    benches = benchmarks()
    names = list(benches) if which == "all" else [which]
    for name in names:
        if name not in benches:
            raise SystemExit(f"unknown benchmark {name!r}; choose from {', '.join(benches)} or all")
    if report is None:
        for name in names:
            benches[name](console, quick=quick)
        return []

    from bench._procs import load_avg, machine_info

    info = {**machine_info(), "os": platform.platform()}
    records = [_run_recorded(console, name, benches[name], quick) for name in names]
    command = (
        f"scancloud bench {which}" + (" --quick" if quick else "") + f" --report {_shown(report)}"
    )
    text = render_markdown(records, info, command, quick, load_at_end=load_avg())
    path = write_markdown(report, text)
    failed = [r.name for r in records if not r.ok]
    summary = f"failed: {', '.join(failed)}" if failed else "all ok"
    console.print(f"report written to {escape(str(path))} ({summary})", soft_wrap=True)
    return records


def _run_recorded(console: Console, name: str, bench: Bench, quick: bool) -> BenchRecord:
    """Run one benchmark inside :func:`recording`; a failure is recorded, not raised."""
    printed = PrintedTail()
    console.push_render_hook(printed)
    try:
        with recording(name) as record:
            started = time.perf_counter()
            try:
                bench(console, quick=quick)
            except SystemExit as exc:
                if exc.code not in {None, 0}:
                    record.status = "failed"
                    record.message = (
                        exc.code
                        if isinstance(exc.code, str)
                        else printed.failure() or f"exited with code {exc.code}"
                    )
            except Exception as exc:
                record.status, record.message = "failed", f"{type(exc).__name__}: {exc}"
                console.print_exception()
                console.print(f"[red]bench {name} failed:[/red] {escape(record.message)}")
            finally:
                record.seconds = time.perf_counter() - started
    finally:
        console.pop_render_hook()
    return record


def _shown(path: Path) -> str:
    """A path as typed: relative to the current folder when it lies under it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
