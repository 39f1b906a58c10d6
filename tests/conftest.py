"""Shared fixtures: free loopback ports, real service processes, synthetic frames."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from clients.local_service import LocalService
from scancloud.amplitude import Acquisition, CartState, Picks, analyse
from scancloud.wavelet import ricker
from schemas.frames import AscanFrame
from service.settings import ServiceSettings

REPO = Path(__file__).resolve().parents[1]


def run_cli(
    *args: str, timeout_s: float = 600, expect: int | None = 0
) -> subprocess.CompletedProcess:
    """``scancloud <args>`` as a user runs it (from the repository); asserts the exit code
    ``expect`` (None: any)."""
    out = subprocess.run(
        [sys.executable, "-m", "cli.main", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    if expect is not None:
        assert out.returncode == expect, out.stdout + out.stderr
    return out


@pytest.fixture
def service_factory(tmp_path: Path) -> Iterator:
    """Start real ``scancloud serve`` processes (stopped at the end of the test)."""
    started: list[LocalService] = []

    def make(data_dir: Path | None = None) -> LocalService:
        svc = LocalService(
            data_dir or tmp_path / "data",
            log_path=tmp_path / f"service-{len(started)}.log",
            env={"SCANCLOUD_INGEST_MAX_LATENCY_MS": "20"},
        )
        started.append(svc)
        svc.start().wait_ready()
        return svc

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
    noise = 0.0002 * rng.standard_normal((n, ns))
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


def service_picks(frame: AscanFrame, velocity_m_per_ns: float) -> Picks:
    """What the service's ingest picks from ``frame`` sent alone (one batch of a new cart)."""
    acq = Acquisition(
        frame.dt_ns,
        frame.time_zero_sample,
        frame.antenna_freq_hz,
        frame.antenna_offset_m,
        velocity_m_per_ns,
    )
    cfg = ServiceSettings().amplitude_config()
    return analyse(frame.samples, acq, cfg, CartState(), frame.stacks)


@pytest.fixture
def frame_factory():
    return make_frame
