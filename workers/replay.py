"""A recorded survey replayed as a cart: a GPR file streamed through the same Zenoh ingest.

``main(settings)`` reads the file (:func:`scancloud.formats.read_recording`: GSSI DZT,
Sensors & Software DT1/HD, MALA RD3/RAD, SEG-Y, gprMax output), places its traces
(:func:`trace_positions`: the file's own positions or GPS where it has them, else its trace
spacing along a straight line), creates the survey through the REST API and publishes the
traces as A-scan frames with the file's own time sampling (``dt_ns``, time zero, antenna
frequency and offset). It then follows the survey's events until the service announced every
trace committed, and reports what was stored.

Sequence numbers are the file's trace indices from ``first_seq``: importing the same file
into the same survey and cart again stores nothing twice (the ingest counts duplicates).
"""

from __future__ import annotations

import logging
import math
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from clients.rest import ScanCloudClient
from clients.stream import CartPublisher, SurveyEvents, open_session
from scancloud.formats import Recording, read_recording
from schemas.api import SurveyCreate
from schemas.frames import MAX_SAMPLES, MIN_SAMPLES, AscanFrame

log = logging.getLogger(__name__)

C_M_PER_NS = 0.299792458
AREA_MARGIN_M = 0.5


class ReplaySettings(BaseSettings):
    """Settings of one file replay (environment prefix ``SCANCLOUD_``)."""

    model_config = SettingsConfigDict(env_prefix="SCANCLOUD_", env_file=".env", extra="ignore")

    service_url: str = Field(default="http://127.0.0.1:8000", description="REST base URL")
    zenoh_connect: list[str] = Field(default=["tcp/127.0.0.1:7447"], description="endpoints")
    zenoh_mode: str = Field(default="peer")
    survey: str = Field(default="import", description="survey id (created if missing)")
    cart: str | None = Field(default=None, description="cart id (default: from the file name)")
    file_format: str | None = Field(default=None, description="format (default: from the file)")
    frame_traces: int = Field(default=256, ge=1, le=65536, description="A-scans per frame")
    rate_traces_per_s: float = Field(
        default=0.0, ge=0, description="A-scans per second (0: as fast as the ingest takes)"
    )
    trace_spacing_m: float | None = Field(
        default=None, gt=0, description="distance between traces (default: the file's)"
    )
    velocity_m_per_ns: float | None = Field(
        default=None,
        gt=0,
        le=0.3,
        description="wave velocity (default: from the file's permittivity, else 0.1 m/ns)",
    )
    start_x_m: float = Field(default=0.0, description="position of the first trace, x")
    start_y_m: float = Field(default=0.0, description="position of the first trace, y")
    heading_deg: float = Field(default=0.0, description="direction of the line, deg from +x")
    first_seq: int = Field(default=0, ge=0, description="sequence number of the first trace")
    wait_stored_s: float = Field(
        default=120.0, ge=0, description="wait (at most) until every trace is announced stored"
    )


@dataclass(frozen=True)
class ImportReport:
    """What a replay sent and what the service announced."""

    file: str
    format: str
    survey: str
    cart: str
    traces: int
    samples_per_trace: int
    dt_ns: float
    frames_sent: int
    traces_stored: int
    rejected: int
    elapsed_s: float


def cart_id_for(path: Path) -> str:
    """A cart id from a file name (the id pattern's characters only)."""
    stem = re.sub(r"[^A-Za-z0-9_-]+", "-", path.stem).strip("-_") or "file"
    return f"import-{stem}"[:64]


def trace_positions(
    rec: Recording, settings: ReplaySettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plan positions and headings of every trace of ``rec``.

    The file's own positions (trace headers or GPS) when it has them; otherwise a straight
    line from ``(start_x_m, start_y_m)`` at ``heading_deg`` with the trace spacing of the
    settings or, failing that, of the file.

    Returns
    -------
    x_m, y_m : numpy.ndarray
        float64 (n_traces,), m.
    heading_rad : numpy.ndarray
        float32 (n_traces,), direction of travel (of the next trace; the last repeats).

    Raises
    ------
    ValueError
        If neither the file nor the settings give positions or a trace spacing.
    """
    n = rec.traces.shape[0]
    if rec.x_m is not None and rec.y_m is not None and settings.trace_spacing_m is None:
        x = np.asarray(rec.x_m, np.float64) + settings.start_x_m
        y = np.asarray(rec.y_m, np.float64) + settings.start_y_m
    else:
        spacing = settings.trace_spacing_m or rec.trace_spacing_m
        if not spacing or not math.isfinite(spacing) or spacing <= 0:
            raise ValueError(
                f"the {rec.format.value} file gives no positions and no trace spacing: "
                "pass --trace-spacing-m"
            )
        d = spacing * np.arange(n, dtype=np.float64)
        h = math.radians(settings.heading_deg)
        x = settings.start_x_m + d * math.cos(h)
        y = settings.start_y_m + d * math.sin(h)
    dx, dy = np.diff(x), np.diff(y)
    heading = np.arctan2(dy, dx) if n > 1 else np.zeros(0)
    if n > 1 and not np.any(np.hypot(dx, dy) > 0):
        heading[:] = math.radians(settings.heading_deg)
    heading = np.append(heading, heading[-1] if n > 1 else math.radians(settings.heading_deg))
    return x, y, heading.astype(np.float32)


def velocity_of(rec: Recording, settings: ReplaySettings) -> float:
    """The settings' velocity, else ``c / sqrt(epsr)`` of the file's header, else 0.1 m/ns."""
    if settings.velocity_m_per_ns is not None:
        return settings.velocity_m_per_ns
    epsr = rec.header.get("epsr")
    if isinstance(epsr, int | float) and math.isfinite(epsr) and epsr >= 1.0:
        return min(0.3, C_M_PER_NS / math.sqrt(float(epsr)))
    return 0.1


def survey_body(
    rec: Recording, settings: ReplaySettings, path: Path, x: np.ndarray, y: np.ndarray
) -> SurveyCreate:
    """The survey an import creates: the traces' extent with a margin, the file's depth."""
    v = velocity_of(rec, settings)
    window_ns = rec.range_ns or rec.dt_ns * rec.traces.shape[1]
    return SurveyCreate(
        id=settings.survey,
        name=f"import of {path.name}",
        medium=f"{rec.format.value} recording {path.name}",
        velocity_m_per_ns=v,
        x_min_m=float(x.min()) - AREA_MARGIN_M,
        x_max_m=float(x.max()) + AREA_MARGIN_M,
        y_min_m=float(y.min()) - AREA_MARGIN_M,
        y_max_m=float(y.max()) + AREA_MARGIN_M,
        max_depth_m=max(0.01, v * window_ns / 2.0),
    )


def frames(
    rec: Recording,
    settings: ReplaySettings,
    cart: str,
    positions: tuple[np.ndarray, np.ndarray, np.ndarray],
    start_s: float,
) -> Iterator[AscanFrame]:
    """The recording as frames of ``frame_traces`` traces, with the file's time sampling."""
    x, y, heading = positions
    n = rec.traces.shape[0]
    rate = settings.rate_traces_per_s or float(rec.header.get("traces_per_s") or 0) or 100.0
    seq = settings.first_seq + np.arange(n, dtype=np.int64)
    t = start_s + np.arange(n) / rate
    stacks = np.full(n, max(1, int(rec.header.get("stacks") or 1)), np.uint16)
    for lo in range(0, n, settings.frame_traces):
        hi = min(n, lo + settings.frame_traces)
        yield AscanFrame(
            survey=settings.survey,
            cart=cart,
            dt_ns=float(rec.dt_ns),
            time_zero_sample=float(rec.time_zero_sample),
            antenna_freq_hz=float(rec.antenna_freq_hz),
            antenna_offset_m=float(rec.antenna_offset_m),
            seq=seq[lo:hi],
            t_s=t[lo:hi],
            x_m=x[lo:hi],
            y_m=y[lo:hi],
            heading_rad=heading[lo:hi],
            stacks=stacks[lo:hi],
            samples=np.ascontiguousarray(rec.traces[lo:hi], np.float32),
        )


def check_streamable(rec: Recording, path: Path) -> None:
    """Raise ``ValueError`` when the recording cannot travel as frames (says why)."""
    ns = rec.traces.shape[1]
    if not MIN_SAMPLES <= ns <= MAX_SAMPLES:
        raise ValueError(
            f"{path.name}: {ns} samples per trace; frames carry {MIN_SAMPLES}..{MAX_SAMPLES}"
        )
    if rec.traces.shape[0] == 0:
        raise ValueError(f"{path.name}: the recording holds no traces")
    if not np.isfinite(rec.traces).all():
        raise ValueError(f"{path.name}: the recording holds NaN or infinite samples")


def main(
    path: Path,
    settings: ReplaySettings | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> ImportReport:
    """Replay one recording into the service; ``on_progress(sent, total)`` after every frame.

    Raises
    ------
    scancloud.formats.RecordingFormatError
        The file is not a readable recording of its format (the message says what is wrong).
    ValueError
        The recording has no positions or trace spacing, or cannot travel as frames.
    RuntimeError
        No ingest subscribed to the cart's key.
    """
    settings = settings or ReplaySettings()
    path = Path(path)
    rec = read_recording(path, settings.file_format)
    check_streamable(rec, path)
    cart = settings.cart or cart_id_for(path)
    positions = trace_positions(rec, settings)
    n = rec.traces.shape[0]
    last_seq = settings.first_seq + n - 1
    with ScanCloudClient(settings.service_url) as api:
        api.ensure_survey(survey_body(rec, settings, path, positions[0], positions[1]))
        session = open_session(connect=settings.zenoh_connect, mode=settings.zenoh_mode)
        try:
            with SurveyEvents(session, settings.survey) as events:
                pub = CartPublisher(session, settings.survey, cart)
                if not pub.wait_for_subscriber(timeout_s=30.0):
                    raise RuntimeError(
                        f"no ingest subscribed within 30 s at {settings.zenoh_connect}"
                    )
                t0 = time.monotonic()
                for frame in frames(rec, settings, cart, positions, time.time()):
                    pub.publish(frame)
                    if on_progress is not None:
                        on_progress(pub.traces_sent, n)
                    if settings.rate_traces_per_s > 0:
                        elapsed = time.monotonic() - t0
                        ahead = pub.traces_sent / settings.rate_traces_per_s - elapsed
                        if ahead > 0:
                            time.sleep(ahead)
                if settings.wait_stored_s > 0:
                    events.wait_stored(
                        cart,
                        n,
                        settings.wait_stored_s,
                        check=lambda: (
                            api.count_ascans(settings.survey, cart, settings.first_seq, last_seq)
                            >= n
                        ),
                    )
                pub.close()
                elapsed = time.monotonic() - t0
                rejected = len(events.rejections)
        finally:
            session.close()
        stored = api.count_ascans(settings.survey, cart, settings.first_seq, last_seq)
    report = ImportReport(
        file=str(path),
        format=rec.format.value,
        survey=settings.survey,
        cart=cart,
        traces=n,
        samples_per_trace=int(rec.traces.shape[1]),
        dt_ns=float(rec.dt_ns),
        frames_sent=pub.frames_sent,
        traces_stored=stored,
        rejected=rejected,
        elapsed_s=elapsed,
    )
    log.info("replayed %d traces of %s in %.1f s", n, path, report.elapsed_s)
    return report
