"""Shared fixtures: free loopback ports, real service processes, synthetic frames."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from clients.rest import ScanCloudClient
from scancloud.wavelet import ricker
from schemas.frames import AscanFrame

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class ServiceProcess:
    """A real ``scancloud serve`` child process on loopback."""

    data_dir: Path
    port: int
    zenoh_port: int
    log_path: Path
    proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def zenoh_endpoint(self) -> str:
        return f"tcp/127.0.0.1:{self.zenoh_port}"

    def start(self, timeout_s: float = 60.0) -> ServiceProcess:
        log = self.log_path.open("ab")
        env = {**os.environ, "SCANCLOUD_INGEST_MAX_LATENCY_MS": "20"}
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "cli.main",
                "serve",
                "--port",
                str(self.port),
                "--data-dir",
                str(self.data_dir),
                "--zenoh-listen",
                self.zenoh_endpoint,
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=REPO,
            env=env,
        )
        deadline = time.monotonic() + timeout_s
        with ScanCloudClient(self.url) as api:
            while not api.ready():
                if self.proc.poll() is not None:
                    raise RuntimeError(f"service exited: {self.log_path.read_text()[-3000:]}")
                if time.monotonic() > deadline:
                    raise RuntimeError(f"service not ready: {self.log_path.read_text()[-3000:]}")
                time.sleep(0.05)
        return self

    def stop(self, kill: bool = False) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL if kill else signal.SIGINT)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")


@pytest.fixture
def service_factory(tmp_path: Path) -> Iterator:
    started: list[ServiceProcess] = []

    def make(data_dir: Path | None = None) -> ServiceProcess:
        svc = ServiceProcess(
            data_dir or tmp_path / "data",
            free_port(),
            free_port(),
            tmp_path / f"service-{len(started)}.log",
        )
        started.append(svc)
        return svc.start()

    yield make
    for svc in started:
        svc.stop()


def make_frame(
    survey: str = "s1",
    cart: str = "c1",
    seq0: int = 0,
    n: int = 20,
    ns: int = 256,
    seed: int = 0,
    **overrides: object,
) -> AscanFrame:
    """A valid synthetic frame: a direct wave, a reflector at 8 ns, and noise."""
    rng = np.random.default_rng(seed + seq0)
    seq = np.arange(seq0, seq0 + n, dtype=np.int64)
    dt_ns, t0 = 0.1, 16
    t = (np.arange(ns) - t0) * dt_ns
    x = seq * 0.02
    direct = ricker(t - 0.33, 5e8)[None, :]
    reflector = 0.3 * np.exp(-((x - 1.0) ** 2) / 0.05)[:, None] * ricker(t - 8.0, 5e8)[None, :]
    noise = 0.002 * rng.standard_normal((n, ns))
    samples = (direct + reflector + noise).astype(np.float32)
    fields = dict(
        survey=survey,
        cart=cart,
        dt_ns=dt_ns,
        time_zero_sample=float(t0),
        antenna_freq_hz=5e8,
        antenna_offset_m=0.1,
        seq=seq,
        t_s=1.8e9 + seq * 0.001,
        x_m=x,
        y_m=np.zeros(n),
        heading_rad=np.zeros(n, np.float32),
        stacks=np.ones(n, np.uint16),
        samples=samples,
    )
    fields.update(overrides)
    return AscanFrame(**fields)


@pytest.fixture
def frame_factory():
    return make_frame
