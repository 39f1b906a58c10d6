"""Process helpers shared by the benchmarks: free ports, the service as a child, the machine.

Everything runs on 127.0.0.1. A benchmark starts its children inside ``try``/``finally`` and
stops them with :meth:`Service.stop` and :func:`stop_process`, so none outlives it, even on
error. The service's output goes to a log file that is kept (and named in the error) only
when something fails.
"""

from __future__ import annotations

import os
import platform
import subprocess
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from rich.console import Console
from rich.table import Table

from bench.report import record_table
from clients.local_service import LocalService, ServiceExitedError
from clients.rest import ApiError
from scancloud.machine import cpu_model, usable_cores

READY_TIMEOUT_S = 60.0
LOG_TAIL_LINES = 30


class BenchError(RuntimeError):
    """A benchmark could not measure what it set out to (a child died, a count is short)."""


def machine_info() -> dict[str, Any]:
    """What the figures were measured on: cores, CPU model, date, versions."""
    model, nproc = cpu_model(), usable_cores()
    return {
        "nproc": nproc,
        "cpu": model,
        "date": datetime.now().astimezone().isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "load_avg_1m": load_avg(),
    }


def load_avg() -> float | None:
    """The 1-minute load average (other work on the machine skews every figure)."""
    return round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None


def cpu_ticks() -> tuple[int, int] | None:
    """``(steal, total)`` CPU ticks of the machine so far (Linux ``/proc/stat``; else None)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def steal_share(start: tuple[int, int] | None) -> float | None:
    """Share of the CPU time since ``start`` (:func:`cpu_ticks`) that the hypervisor gave to
    other machines: on a shared virtual machine it swings every timing figure."""
    end = cpu_ticks()
    if start is None or end is None or end[1] <= start[1]:
        return None
    return (end[0] - start[0]) / (end[1] - start[1])


def print_machine(console: Console, info: Mapping[str, Any], title: str) -> None:
    console.print(
        f"[bold]{title}[/bold]  {info['date']}  |  {info['nproc']} cores ({info['cpu']})  |  "
        f"Python {info['python']}  |  load avg (1 min) at start {info['load_avg_1m']}"
    )


def percentiles_ms(seconds: list[float] | np.ndarray) -> dict[str, float]:
    """p50, p90, p99, mean and max of durations given in seconds, in milliseconds."""
    ms = np.asarray(seconds, dtype=np.float64) * 1e3
    p50, p90, p99 = np.percentile(ms, [50, 90, 99])
    return {
        "p50_ms": float(p50),
        "p90_ms": float(p90),
        "p99_ms": float(p99),
        "mean_ms": float(ms.mean()),
        "max_ms": float(ms.max()),
    }


def figures_table(title: str, columns: list[str], rows: list[list[str]]) -> Table:
    """A benchmark's table of figures (and their baselines) to print.

    Inside :func:`bench.report.recording` the table is also recorded for the Markdown report.

    Parameters
    ----------
    title : str
        The title, left-justified above the table (rich markup allowed).
    columns : list of str
        Column headers.
    rows : list of list of str
        The cells, row by row (rich markup allowed).

    Returns
    -------
    rich.table.Table
        The table, ready for ``console.print``.
    """
    record_table(title, columns, rows)
    table = Table(*columns, title=title, title_justify="left")
    for row in rows:
        table.add_row(*row)
    return table


def _log_dir() -> Path:
    path = Path(tempfile.gettempdir()) / "scancloud-bench-logs"
    path.mkdir(parents=True, exist_ok=True)
    return path


class Service(LocalService):
    """``scancloud serve`` as a child on free loopback ports, its log on file (kept on failure).

    Parameters
    ----------
    data_dir : Path
        The store folder (DuckDB file and ``raw/``).
    name : str
        Names the log file.
    env : mapping, optional
        Extra environment (``SCANCLOUD_*`` settings).
    """

    def __init__(self, data_dir: Path, name: str, env: Mapping[str, str] | None = None) -> None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        log = _log_dir() / f"{name}-service-{stamp}-{os.getpid()}.log"
        super().__init__(data_dir, log_path=log, env=env)

    def failure(self, what: str) -> BenchError:
        """An error that names the log (kept) and quotes its last lines."""
        return BenchError(
            f"{what}\nservice log: {self.log_path}\n--- last lines ---\n"
            f"{self.log_tail(LOG_TAIL_LINES) or '(no log)'}"
        )

    def check_alive(self) -> None:
        if not self.alive:
            code = None if self.proc is None else self.proc.returncode
            raise self.failure(f"the service process exited (code {code})")

    @contextmanager
    def guard(self, what: str) -> Iterator[None]:
        """Turn a failed HTTP exchange with the service into a BenchError naming its log."""
        try:
            yield
        except httpx.TransportError as exc:
            if self.proc is not None:
                # a dying service resets its connections just before it exits
                with suppress(subprocess.TimeoutExpired):
                    self.proc.wait(2.0)
            self.check_alive()
            raise self.failure(f"{what}: the service did not answer ({exc!r})") from None
        except (ApiError, httpx.HTTPStatusError) as exc:  # an error response
            raise self.failure(f"{what}: {exc}") from None

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> float:
        """Poll ``/readyz`` until it answers 200; returns the seconds it took."""
        try:
            return super().wait_ready(timeout_s)
        except ServiceExitedError as exc:
            raise self.failure(str(exc).split(";")[0]) from None

    def discard_log(self) -> None:
        """Remove the log after a successful run (it is kept when anything failed)."""
        if self.log_path is not None:
            self.log_path.unlink(missing_ok=True)


def stop_process(proc: Any, timeout_s: float = 5.0) -> None:
    """Stop a ``multiprocessing`` child: wait a little, then terminate, then kill."""
    if proc is None or proc.pid is None:
        return
    proc.join(timeout_s)
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout_s)
    if proc.is_alive():
        proc.kill()
        proc.join(timeout_s)


def recv(conn: Any, timeout_s: float, what: str, alive: Any = None) -> Any:
    """The next message on a pipe; BenchError after ``timeout_s`` or when ``alive()`` fails.

    ``alive`` is called about every 0.25 s while waiting (it raises to abort).
    """
    deadline = time.monotonic() + timeout_s
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise BenchError(f"timed out after {timeout_s:g} s waiting for {what}")
        try:
            if conn.poll(min(0.25, remaining)):
                msg = conn.recv()
                if isinstance(msg, tuple) and msg and msg[0] == "error":
                    raise BenchError(f"{what}: child reported an error: {msg[1]}")
                return msg
        except (EOFError, OSError):
            raise BenchError(f"{what}: the child process closed its pipe (it died)") from None
        if alive is not None:
            alive()
