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
from typing import IO, Self

import httpx

LOOPBACK = "127.0.0.1"


class ServiceExitedError(RuntimeError):
    """The child service died or never became ready; the message quotes its log."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


class LocalProcess:
    """A server as a child process on a loopback port, ready when ``ready_path`` answers 200.

    Parameters
    ----------
    port : int, optional
        A free port is picked when omitted.
    log_path : Path, optional
        File for the child's output; None lets it write to this process's terminal.
    env : mapping, optional
        Extra environment (``SCANCLOUD_*`` settings).
    """

    name = "the process"
    ready_path = "/readyz"

    def __init__(
        self,
        port: int | None = None,
        log_path: Path | None = None,
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.port = port or free_port()
        self.log_path = log_path
        self.env = dict(env or {})
        self.proc: subprocess.Popen | None = None
        self._log: IO[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://{LOOPBACK}:{self.port}"

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _spawn(self, argv: list[str], env: Mapping[str, str] | None = None) -> None:
        """Start ``python <argv>`` with this environment plus ``env`` and ``self.env``."""
        out = None
        if self.log_path is not None:
            self._log = self.log_path.open("ab")
            out = self._log
        self.proc = subprocess.Popen(
            [sys.executable, *argv],
            env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {}), **self.env},
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=subprocess.STDOUT if out else None,
        )

    def wait_ready(self, timeout_s: float = 60.0) -> float:
        """Poll ``ready_path`` until it answers 200; returns the seconds it took.

        Raises
        ------
        ServiceExitedError
            The child exited, or was not ready in time (the message quotes its log).
        """
        started = time.monotonic()
        with httpx.Client(timeout=2.0) as http:
            while True:
                if not self.alive:
                    code = None if self.proc is None else self.proc.returncode
                    raise ServiceExitedError(f"{self.name} exited (code {code}){self._tail()}")
                try:
                    if http.get(f"{self.url}{self.ready_path}").status_code == 200:
                        return time.monotonic() - started
                except httpx.TransportError:
                    pass
                if time.monotonic() - started > timeout_s:
                    raise ServiceExitedError(
                        f"{self.name} was not ready in {timeout_s:g} s{self._tail()}"
                    )
                time.sleep(0.05)

    def start(self) -> Self:
        """Spawn the child (each kind of server names its command)."""
        raise NotImplementedError

    def __enter__(self) -> Self:
        self.start().wait_ready()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self, kill: bool = False, timeout_s: float = 30.0) -> int | None:
        """SIGINT (graceful) or SIGKILL; SIGKILL after the timeout. The exit code."""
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


class LocalService(LocalProcess):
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
    dev_mode : bool
        Run it in dev mode (no token asked; it warns). False: ``env`` must hold the tokens
        (``SCANCLOUD_WRITE_TOKEN``, ``SCANCLOUD_SQL_TOKEN``, ``SCANCLOUD_ADMIN_TOKEN``).
    zenoh_connect : list of str, optional
        Router endpoints to connect to instead of listening on ``zenoh_port``.
    """

    name = "the service"

    def __init__(
        self,
        data_dir: Path,
        port: int | None = None,
        zenoh_port: int | None = None,
        log_path: Path | None = None,
        env: Mapping[str, str] | None = None,
        dev_mode: bool = True,
        zenoh_connect: list[str] | None = None,
    ) -> None:
        super().__init__(
            port, log_path, {"SCANCLOUD_DEV_MODE": str(dev_mode).lower(), **(env or {})}
        )
        self.data_dir = Path(data_dir)
        self.zenoh_port = zenoh_port or free_port()
        self.zenoh_connect = list(zenoh_connect or [])

    @property
    def zenoh_endpoint(self) -> str:
        return f"tcp/{LOOPBACK}:{self.zenoh_port}"

    def start(self) -> LocalService:
        self.data_dir.mkdir(parents=True, exist_ok=True)
        self._spawn(
            [
                "-m",
                "cli.main",
                "serve",
                "--host",
                LOOPBACK,
                "--port",
                str(self.port),
                "--data-dir",
                str(self.data_dir),
                *self._zenoh_args(),
            ]
        )
        return self

    def _zenoh_args(self) -> list[str]:
        """Listen on its own loopback port, or (given ``zenoh_connect``) only connect."""
        if self.zenoh_connect:
            return ["--zenoh-listen", "", "--zenoh-connect", ",".join(self.zenoh_connect)]
        return ["--zenoh-listen", self.zenoh_endpoint]


class LocalPolicyServer(LocalProcess):
    """The policy server (``python -m service.policy.main``) as a child on a loopback port.

    Parameters
    ----------
    checkpoint : Path
        The DDPG actor it serves.
    log_path : Path, optional
        File for the child's output.
    env : mapping, optional
        Extra environment (``SCANCLOUD_POLICY_*`` settings).
    port : int, optional
        A free port is picked when omitted.
    dev_mode : bool
        Reload without the admin token (False: ``env`` holds ``SCANCLOUD_POLICY_ADMIN_TOKEN``).
    """

    name = "the policy server"
    ready_path = "/readyz"

    def __init__(
        self,
        checkpoint: Path,
        log_path: Path | None = None,
        env: Mapping[str, str] | None = None,
        port: int | None = None,
        dev_mode: bool = True,
    ) -> None:
        dev = {"SCANCLOUD_POLICY_DEV_MODE": str(dev_mode).lower()}
        super().__init__(port, log_path, {**dev, **(env or {})})
        self.checkpoint = Path(checkpoint)

    def start(self) -> LocalPolicyServer:
        self._spawn(
            ["-m", "service.policy.main"],
            {
                "SCANCLOUD_POLICY_CHECKPOINT": str(self.checkpoint),
                "SCANCLOUD_POLICY_HOST": LOOPBACK,
                "SCANCLOUD_POLICY_PORT": str(self.port),
            },
        )
        return self
