"""Run a ScanCloud service as a child process on loopback (for `up`, benchmarks and tests)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import IO

import httpx

LOOPBACK = "127.0.0.1"


class ServiceExitedError(RuntimeError):
    """The child service died or never became ready; the message quotes its log."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


class LocalService:
    """``scancloud serve`` as a child process, HTTP and Zenoh on loopback ports.

    Parameters
    ----------
    data_dir : Path
        The store folder (DuckDB file and ``raw/``).
    port, zenoh_port : int, optional
        Free ports are picked when omitted.
    log_path : Path, optional
        File for the child's output; None lets it write to this process's terminal.
    env : mapping, optional
        Extra environment (``SCANCLOUD_*`` settings).
    """

    def __init__(
        self,
        data_dir: Path,
        port: int | None = None,
        zenoh_port: int | None = None,
        log_path: Path | None = None,
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.data_dir = Path(data_dir)
        self.port = port or free_port()
        self.zenoh_port = zenoh_port or free_port()
        self.log_path = log_path
        self.env = dict(env or {})
        self.proc: subprocess.Popen | None = None
        self._log: IO[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://{LOOPBACK}:{self.port}"

    @property
    def zenoh_endpoint(self) -> str:
        return f"tcp/{LOOPBACK}:{self.zenoh_port}"

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def start(self) -> LocalService:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        out = None
        if self.log_path is not None:
            self._log = self.log_path.open("ab")
            out = self._log
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "cli.main",
                "serve",
                "--host",
                LOOPBACK,
                "--port",
                str(self.port),
                "--data-dir",
                str(self.data_dir),
                "--zenoh-listen",
                self.zenoh_endpoint,
            ],
            env={**os.environ, "PYTHONUNBUFFERED": "1", **self.env},
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT if out else None,
        )
        return self

    def wait_ready(self, timeout_s: float = 60.0) -> float:
        """Poll ``/readyz`` until it answers 200; returns the seconds it took."""
        started = time.monotonic()
        with httpx.Client(timeout=2.0) as http:
            while True:
                if not self.alive:
                    code = None if self.proc is None else self.proc.returncode
                    raise ServiceExitedError(f"the service exited (code {code}){self._tail()}")
                try:
                    if http.get(f"{self.url}/readyz").status_code == 200:
                        return time.monotonic() - started
                except httpx.TransportError:
                    pass
                if time.monotonic() - started > timeout_s:
                    raise ServiceExitedError(
                        f"the service was not ready in {timeout_s:g} s{self._tail()}"
                    )
                time.sleep(0.05)

    def stop(self, kill: bool = False, timeout_s: float = 30.0) -> int | None:
        """SIGINT (graceful: the ingest flushes) or SIGKILL; SIGKILL after the timeout."""
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGKILL if kill else signal.SIGINT)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)
        if self._log is not None:
            self._log.close()
            self._log = None
        return None if proc is None else proc.returncode

    def log_tail(self, lines: int = 40) -> str:
        if self.log_path is None:
            return ""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def _tail(self) -> str:
        tail = self.log_tail()
        return f"; log {self.log_path}:\n{tail}" if tail else ""
