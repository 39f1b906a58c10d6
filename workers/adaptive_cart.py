"""The adaptive simulated cart: each move chosen by the policy server, A-scans over Zenoh.

The closed loop of the paper. Each step the cart builds its observation with
:func:`scancloud.observation.build_observation` (the function the learning environment uses)
from what it knows itself (position, heading, battery, its A-scan positions) and what the
service holds (the survey's ScanCloud points, read incrementally as Arrow, and the RoI
worker's latest analysis), asks the policy server (``POST /v1/policy/act``) for the action,
moves as :mod:`scancloud.env` moves (:func:`~scancloud.env.decode_action`,
:func:`~scancloud.env.move`, :func:`~scancloud.env.ascan_positions`), and on a survey line
(:func:`~scancloud.env.on_survey_line`; a transit move records nothing) simulates the A-scans
of the move and publishes them as one frame, then waits until the service stored them, so the
next observation sees their points. It stops when the battery is empty, after ``max_steps``,
or when the classification settled (:func:`scancloud.env.classification_settled` over the RoI
worker's analyses, the environment's rule).
The RoI worker posts the analyses and the rewards, per A-scan, as for any cart.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from clients.policy import PolicyClient
from clients.rest import ScanCloudClient
from clients.stream import CartPublisher, SurveyEvents, open_session
from scancloud.env import (
    EnvConfig,
    ascan_positions,
    classification_settled,
    decode_action,
    move,
    on_survey_line,
    scene_for_seed,
    start_pose,
)
from scancloud.forward import simulate_ascans
from scancloud.labels import SHAPES
from scancloud.observation import build_observation
from scancloud.scene import Scene, default_scene
from schemas.api import AnalysisPublic
from schemas.frames import AscanFrame
from workers.simulator import SimulatorSettings, scene_frame, survey_body

log = logging.getLogger(__name__)


class AdaptiveCartSettings(SimulatorSettings):
    """A simulated cart steered by the policy server (environment prefix ``SCANCLOUD_``)."""

    policy_url: str = Field(default="http://127.0.0.1:8100", description="policy server")
    max_steps: int = Field(default=200, ge=1, description="moves before the cart stops")
    scene_seed: int | None = Field(
        default=None, description="survey the scene of this seed (default: the medium's default)"
    )
    confidence_stop: float = Field(
        default=0.7, ge=0, description="stop once analyses name one object this confidently"
    )
    step_timeout_s: float = Field(
        default=30.0, gt=0, description="wait (at most) for a move's A-scans to be stored"
    )


@dataclass
class Move:
    """One step of the adaptive cart."""

    step: int
    action: list[float]
    model_version: str
    first_seq: int
    ascans: int
    end_m: tuple[float, float]
    stacks: int


@dataclass
class AdaptiveReport:
    """What the adaptive cart did."""

    survey: str
    cart: str
    moves: list[Move] = field(default_factory=list)
    ascans: int = 0
    distance_m: float = 0.0
    battery: float = 1.0
    stop_reason: str = ""
    label: str | None = None
    confidence: float = 0.0
    elapsed_s: float = 0.0


class ServiceCloud:
    """The survey's points as the service holds them, read incrementally (Arrow)."""

    def __init__(self, api: ScanCloudClient, survey: str) -> None:
        self.api, self.survey = api, survey
        self.after = 0
        self.rows = np.zeros((0, 4))  # x, y, depth, amplitude
        self.seq = np.zeros(0, np.int64)

    def update(self) -> None:
        """Read the points stored since the last call."""
        while True:
            table, cursor = self.api.points_table(self.survey, after=self.after)
            if table.num_rows:
                cols = [table.column(c).to_numpy() for c in ("x_m", "y_m", "depth_m", "amplitude")]
                self.rows = np.concatenate([self.rows, np.stack(cols, axis=1).astype(np.float64)])
                self.seq = np.concatenate([self.seq, table.column("seq").to_numpy()])
                self.after = int(table.column("id").to_numpy().max())
            if cursor is None:
                return

    def latest(self, first_seq: int) -> np.ndarray:
        """``(depth, amplitude)`` of the points of A-scans from ``first_seq`` on."""
        return self.rows[self.seq >= first_seq][:, 2:4]


def scene_of(settings: AdaptiveCartSettings) -> Scene:
    """The surveyed scene: the seed's (:func:`scancloud.env.scene_for_seed`) or the default."""
    if settings.scene_seed is None:
        return default_scene(settings.medium)
    return scene_for_seed(settings.scene_seed, EnvConfig().scenes)


def analysis_view(analysis: AnalysisPublic | None) -> tuple[np.ndarray | None, float, float]:
    """Class probabilities (in :data:`SHAPES` order), ``r_sc`` and ``r_roi`` of an analysis."""
    if analysis is None or analysis.class_probs is None:
        return None, 0.0, 0.0
    probs = np.array([float(analysis.class_probs.get(str(s), 0.0)) for s in SHAPES])
    return probs, float(analysis.r_sc or 0.0), float(analysis.r_roi or 0.0)


def run(
    settings: AdaptiveCartSettings | None = None,
    on_move: Callable[[Move], None] | None = None,
) -> AdaptiveReport:
    """Run one adaptive survey to its end; ``on_move`` after every stored move."""
    settings = settings or AdaptiveCartSettings()
    cfg = EnvConfig()
    scene = scene_of(settings)
    area = scene.area
    rng = np.random.default_rng(settings.seed)
    x, y, heading = start_pose(area, rng)
    report = AdaptiveReport(settings.survey, settings.cart)
    traces: list[tuple[float, float]] = []
    seq = settings.first_seq
    started = time.monotonic()
    with (
        ScanCloudClient(settings.service_url) as api,
        PolicyClient(settings.policy_url) as policy,
    ):
        api.ensure_survey(survey_body(settings, scene))
        cloud = ServiceCloud(api, settings.survey)
        session = open_session(connect=settings.zenoh_connect, mode=settings.zenoh_mode)
        try:
            events = SurveyEvents(session, settings.survey)
            pub = CartPublisher(session, settings.survey, settings.cart)
            if not pub.wait_for_subscriber(timeout_s=30.0):
                raise RuntimeError(f"no ingest subscribed within 30 s at {settings.zenoh_connect}")
            last_first_seq, analysis_id, since = seq, None, 0
            seen: list[tuple[str | None, float]] = []
            for step in range(settings.max_steps):
                cloud.update()
                analysis = api.latest_analysis(settings.survey)
                if analysis is not None and analysis.id != analysis_id:
                    analysis_id, since = analysis.id, 0
                    report.label, report.confidence = analysis.label, float(analysis.r_sc or 0)
                    seen.append((report.label, report.confidence))
                    if classification_settled(seen, settings.confidence_stop, cfg.confirmations):
                        report.stop_reason = "confident classification"
                        break
                probs, r_sc, r_roi = analysis_view(analysis)
                obs = build_observation(
                    cfg.observation,
                    area,
                    (x, y),
                    heading,
                    report.battery,
                    step / settings.max_steps,
                    since / cfg.weights.interval,
                    np.asarray(traces).reshape(-1, 2),
                    cloud.rows[:, [0, 1, 3]],
                    cloud.latest(last_first_seq),
                    probs,
                    r_sc,
                    r_roi,
                )
                action, version = policy.act(obs)
                heading, speed, stacks = decode_action(action, cfg)
                end = move(area, (x, y), heading, speed * cfg.step_s)
                xs, ys = ascan_positions((x, y), end, cfg.trace_spacing_m)
                if not on_survey_line(heading, cfg):
                    xs, ys = xs[:0], ys[:0]  # transit: the radar records nothing
                n = xs.size
                if n:
                    pub.publish(_frame(settings, scene, seq, xs, ys, heading, stacks, rng))
                    _wait_stored(api, events, settings, seq, seq + n - 1, pub.traces_sent)
                distance = math.dist((x, y), end)
                report.distance_m += distance
                report.battery -= cfg.battery.cost(distance, n, stacks)
                report.ascans += n
                traces.extend(zip(xs.tolist(), ys.tolist(), strict=True))
                mv = Move(step, action.tolist(), version, seq, n, end, stacks)
                report.moves.append(mv)
                if on_move is not None:
                    on_move(mv)
                last_first_seq, seq = seq, seq + n
                x, y = end
                since += 1
                if report.battery <= 0:
                    report.stop_reason = "battery empty"
                    break
            else:
                report.stop_reason = "max steps"
            pub.close()
            events.close()
        finally:
            session.close()
    report.elapsed_s = time.monotonic() - started
    log.info(
        "adaptive cart: %d moves, %d A-scans, %.1f m, stopped on %s",
        len(report.moves),
        report.ascans,
        report.distance_m,
        report.stop_reason,
    )
    return report


def _frame(
    settings: AdaptiveCartSettings,
    scene: Scene,
    seq: int,
    xs: np.ndarray,
    ys: np.ndarray,
    heading: float,
    stacks: int,
    rng: np.random.Generator,
) -> AscanFrame:
    """The frame of one move's A-scans, numbered from ``seq``, simulated now."""
    n = xs.size
    samples = simulate_ascans(scene, xs, ys, rng, stacks, heading_rad=heading)
    t_s, headings, stacks_each = np.full(n, time.time()), np.full(n, heading), np.full(n, stacks)
    return scene_frame(settings, scene, seq, t_s, xs, ys, headings, stacks_each, samples)


def _wait_stored(
    api: ScanCloudClient,
    events: SurveyEvents,
    settings: AdaptiveCartSettings,
    first: int,
    last: int,
    sent: int,
) -> None:
    """Wait until the service committed the move's A-scans (raises after the timeout).

    ``sent``: A-scans this cart sent since ``events`` began following (the announcements);
    a REST count of the move's sequence numbers backs them up.
    """
    want = last - first + 1
    if not events.wait_stored(
        settings.cart,
        sent,
        settings.step_timeout_s,
        check=lambda: api.count_ascans(settings.survey, settings.cart, first, last) >= want,
        check_every_s=0.25,
    ):
        raise TimeoutError(f"A-scans {first}-{last} not stored within {settings.step_timeout_s} s")
