"""``scancloud import``: a GPR recording replayed into a survey as a cart stream."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from workers.replay import ImportReport, ReplaySettings, main


def import_recording(console: Console, path: Path, settings: ReplaySettings) -> ImportReport:
    """Replay ``path`` with a progress bar, then print what the service stored."""
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task(f"{path.name} -> survey {settings.survey}", total=None)
        report = main(
            path, settings, lambda sent, n: progress.update(task, completed=sent, total=n)
        )
    table = Table(title=f"import of {path.name}", show_header=False)
    for name, value in (
        ("format", report.format),
        ("survey / cart", f"{report.survey} / {report.cart}"),
        ("traces in the file", f"{report.traces:,}"),
        ("samples per trace", f"{report.samples_per_trace:,} at {report.dt_ns:.4g} ns"),
        ("frames sent", f"{report.frames_sent:,}"),
        ("traces stored", f"{report.traces_stored:,}"),
        ("frames rejected", f"{report.rejected:,}"),
        ("time", f"{report.elapsed_s:.1f} s"),
    ):
        table.add_row(name, value)
    console.print(table)
    return report
