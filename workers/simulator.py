"""The simulated GPR cart: a lawnmower survey over a scene, streamed as A-scan frames.

``main(settings)`` creates the survey through the REST API (with the scene as its ground
truth), then publishes frames of ``frame_traces`` traces over Zenoh at ``rate_traces_per_s``.

Two engines make the traces (``engine``): the fast ray model
(:func:`scancloud.forward.simulate_ascans`) or, for a slow true-physics cart, gprMax's 2-D FDTD
slice along each cart line (:func:`scancloud.gprmax_scene2d.run_scene_2d`, seconds per trace; it
needs the ``scancloud[gprmax]`` extra). Both add the antenna's receiver noise for the stacks.
"""

from __future__ import annotations

import itertools
import logging
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from clients.journal import ReliableCart
from clients.rest import ScanCloudClient
from clients.stream import CartPublisher, open_session
from scancloud.forward import simulate_ascans
from scancloud.gprmax_scene2d import run_scene_2d
from scancloud.scene import Scene, default_scene
from scancloud.trajectory import Trajectory, lawnmower
from schemas.api import SurveyCreate
from schemas.frames import AscanFrame

log = logging.getLogger(__name__)


class SimulatorSettings(BaseSettings):
    """Settings of one simulated cart (environment prefix ``SCANCLOUD_``)."""

    model_config = SettingsConfigDict(env_prefix="SCANCLOUD_", env_file=".env", extra="ignore")

    service_url: str = Field(default="http://127.0.0.1:8000", description="REST base URL")
    zenoh_connect: list[str] = Field(default=["tcp/127.0.0.1:7447"], description="endpoints")
    zenoh_mode: str = Field(default="peer")
    survey: str = Field(default="demo", description="survey id (created if missing)")
    cart: str = Field(default="cart-1", description="cart id")
    medium: str = Field(default="dry_sand", description="medium of the default scene")
    rate_traces_per_s: float = Field(default=2000.0, gt=0, description="A-scans per second")
    frame_traces: int = Field(default=100, ge=1, le=65536, description="A-scans per frame")
    line_spacing_m: float = Field(default=0.1, gt=0, description="lawnmower line spacing")
    trace_spacing_m: float = Field(default=0.02, gt=0, description="distance between A-scans")
    stacks: int = Field(default=4, ge=1, le=65535, description="shots stacked per A-scan")
    first_seq: int = Field(default=0, ge=0, description="sequence number of the first A-scan")
    seed: int = Field(default=0, description="seed of the receiver noise")
    wait_stored_s: float = Field(
        default=60.0, ge=0, description="wait (at most) until the service stored every A-scan sent"
    )
    engine: Literal["fast", "gprmax"] = Field(
        default="fast",
        description="forward engine: fast (ray model) or gprmax (2-D FDTD slice per line, slow)",
    )
    gprmax_cell_m: float = Field(
        default=0.005,
        gt=0,
        description="FDTD cell of the gprmax engine, m (divides trace spacing and antenna offset)",
    )
    journal_dir: Path | None = Field(
        default=None,
        description="journal every frame here and send it again until stored (exactly once "
        "across service restarts, clients.journal); None: publish once",
    )
    gprmax_threads: int | None = Field(
        default=None, ge=1, description="OpenMP threads of gprMax (default: gprMax's own)"
    )


@dataclass(frozen=True)
class SimulationReport:
    survey: str
    cart: str
    traces_sent: int
    frames_sent: int
    elapsed_s: float
    frames_resent: int = 0  # with a journal: frames sent again until acknowledged
    traces_unacknowledged: int = 0  # with a journal: still waiting when the cart stopped


def survey_body(settings: SimulatorSettings, scene: Scene) -> SurveyCreate:
    """The survey a simulated cart creates: its area, velocity and ground-truth scene."""
    a = scene.area
    return SurveyCreate(
        id=settings.survey,
        name=f"simulated {scene.medium.name}",
        medium=scene.medium.name,
        velocity_m_per_ns=scene.medium.velocity_m_per_ns,
        x_min_m=a.x_min_m,
        x_max_m=a.x_max_m,
        y_min_m=a.y_min_m,
        y_max_m=a.y_max_m,
        max_depth_m=2.0,
        scene=scene.to_dict(),
    )


def plan(settings: SimulatorSettings, scene: Scene) -> Trajectory:
    return lawnmower(scene.area, settings.line_spacing_m, settings.trace_spacing_m)


def line_runs(path: Trajectory, lo: int, hi: int) -> Iterator[tuple[int, int]]:
    """``[a, b)`` pieces of the traces ``[lo, hi)`` that lie on one line (same y and heading)."""
    y, heading = path.y_m[lo:hi], path.heading_rad[lo:hi]
    changes = np.flatnonzero((np.diff(y) != 0) | (np.diff(heading) != 0)) + 1
    edges = [0, *changes.tolist(), hi - lo]
    for a, b in itertools.pairwise(edges):
        yield lo + a, lo + b


def gprmax_samples(
    settings: SimulatorSettings,
    scene: Scene,
    path: Trajectory,
    lo: int,
    hi: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Traces ``[lo, hi)`` of the path through gprMax, float32 (hi - lo, n_samples), noisy.

    Each piece on one line is one :func:`scancloud.gprmax_scene2d.run_scene_2d` call (a frame
    that spans two lines runs twice) in a temporary folder; receiver noise of std
    ``noise_std / sqrt(stacks)`` from ``rng`` is added as in the fast engine.
    """
    pieces = []
    with tempfile.TemporaryDirectory(prefix="scancloud-gprmax-") as tmp:
        for a, b in line_runs(path, lo, hi):
            pieces.append(
                run_scene_2d(
                    scene,
                    float(path.y_m[a]),
                    path.x_m[a:b],
                    Path(tmp) / f"traces{a}",
                    cell_m=settings.gprmax_cell_m,
                    heading_rad=float(path.heading_rad[a]),
                    omp_threads=settings.gprmax_threads,
                )
            )
    samples = np.concatenate(pieces)
    noise_std = np.float32(scene.antenna.noise_std / np.sqrt(settings.stacks))
    samples += rng.standard_normal(samples.shape, dtype=np.float32) * noise_std
    return samples


def frames(settings: SimulatorSettings, scene: Scene, path: Trajectory, start_s: float):
    """The survey's frames in order (generated lazily, one frame at a time).

    ``settings.engine`` picks the traces' engine: ``"fast"`` (:func:`simulate_ascans`) or
    ``"gprmax"`` (:func:`gprmax_samples`, on the same time axis and amplitude unit).
    """
    rng = np.random.default_rng(settings.seed)
    n = len(path)
    for lo in range(0, n, settings.frame_traces):
        hi = min(lo + settings.frame_traces, n)
        k = hi - lo
        heading = path.heading_rad[lo:hi]
        if settings.engine == "gprmax":
            samples = gprmax_samples(settings, scene, path, lo, hi, rng)
        else:
            samples = simulate_ascans(
                scene, path.x_m[lo:hi], path.y_m[lo:hi], rng, settings.stacks, heading_rad=heading
            )
        yield scene_frame(
            settings,
            scene,
            settings.first_seq + lo,
            start_s + np.arange(lo, hi) / settings.rate_traces_per_s,
            path.x_m[lo:hi],
            path.y_m[lo:hi],
            heading,
            np.full(k, settings.stacks),
            samples,
        )


def scene_frame(
    settings: SimulatorSettings,
    scene: Scene,
    first_seq: int,
    t_s: np.ndarray,
    x_m: np.ndarray,
    y_m: np.ndarray,
    heading_rad: np.ndarray,
    stacks: np.ndarray,
    samples: np.ndarray,
) -> AscanFrame:
    """The frame of A-scans recorded in ``scene`` by the settings' cart (the scene's antenna),
    numbered from ``first_seq``; one value per A-scan in each array."""
    ant = scene.antenna
    return AscanFrame(
        survey=settings.survey,
        cart=settings.cart,
        dt_ns=ant.dt_ns,
        time_zero_sample=float(ant.time_zero_sample),
        antenna_freq_hz=ant.freq_hz,
        antenna_offset_m=ant.offset_m,
        seq=first_seq + np.arange(len(x_m), dtype=np.int64),
        t_s=t_s,
        x_m=x_m,
        y_m=y_m,
        heading_rad=np.asarray(heading_rad, np.float32),
        stacks=np.asarray(stacks, np.uint16),
        samples=samples,
    )


def wait_until_stored(settings: SimulatorSettings, n_traces: int, timeout_s: float) -> int:
    """Poll the service until all ``n_traces`` sent are stored; returns the count stored."""
    first, last = settings.first_seq, settings.first_seq + n_traces - 1
    deadline = time.monotonic() + timeout_s
    with ScanCloudClient(settings.service_url) as api:
        while True:
            stored = api.count_ascans(settings.survey, settings.cart, first, last)
            if stored >= n_traces or time.monotonic() > deadline:
                return stored
            time.sleep(0.1)


def main(
    settings: SimulatorSettings | None = None, on_progress: Callable[[int, int], None] | None = None
) -> SimulationReport:
    """Run one simulated survey; ``on_progress(sent, total)`` after every frame."""
    settings = settings or SimulatorSettings()
    scene = default_scene(settings.medium)
    path = plan(settings, scene)
    with ScanCloudClient(settings.service_url) as api:
        api.ensure_survey(survey_body(settings, scene))
    session = open_session(connect=settings.zenoh_connect, mode=settings.zenoh_mode)
    try:
        pub = CartPublisher(session, settings.survey, settings.cart)
        if not pub.wait_for_subscriber(timeout_s=30.0):
            raise RuntimeError(f"no ingest subscribed within 30 s at {settings.zenoh_connect}")
        reliable = None
        if settings.journal_dir is not None:  # the journaled cart publishes in its place
            pub.close()
            reliable = ReliableCart(
                session, settings.survey, settings.cart, settings.journal_dir / settings.cart
            )
            pub = reliable.publisher
        start = time.time()
        t0 = time.monotonic()
        sent = 0
        for frame in frames(settings, scene, path, start):
            if reliable is not None:
                reliable.publish(frame)
            else:
                pub.publish(frame)
            sent += frame.n_traces
            if on_progress is not None:
                on_progress(sent, len(path))
            ahead = sent / settings.rate_traces_per_s - (time.monotonic() - t0)
            if ahead > 0:
                time.sleep(ahead)  # pacing to the configured rate
        unacknowledged = 0
        if reliable is not None:
            if settings.wait_stored_s > 0:
                reliable.flush(settings.wait_stored_s)
            unacknowledged = reliable.journal.pending_traces
        elif settings.wait_stored_s > 0:
            wait_until_stored(settings, len(path), settings.wait_stored_s)
        report = SimulationReport(
            settings.survey,
            settings.cart,
            sent,
            pub.frames_sent,
            time.monotonic() - t0,
            reliable.resent_frames if reliable else 0,
            unacknowledged,
        )
        if reliable is not None:
            reliable.close()
        else:
            pub.close()
    finally:
        session.close()
    log.info(
        "sent %d A-scans in %d frames in %.1f s",
        report.traces_sent,
        report.frames_sent,
        report.elapsed_s,
    )
    return report
