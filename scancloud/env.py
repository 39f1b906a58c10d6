"""The adaptive survey as a Gymnasium environment (registered as :data:`ENV_ID`).

One episode is one scene of :func:`scancloud.shapes.random_scene` (medium and object drawn
from a seeded distribution) surveyed by one cart. Each step the policy chooses the action of
``PAPER_NOTES.md`` (MDP and DDPG), three numbers in ``[-1, 1]``:

* heading ``xi = pi a_0`` (radians from +x),
* speed ``v``, linear from ``a_1`` onto :attr:`EnvConfig.speed_m_per_s`,
* stacks ``beta``, linear from ``a_2`` onto ``1 .. max_stacks`` (rounded).

The cart moves ``X_t = X_{t-1} + v dT exp(j xi)`` (clipped into the area). On a survey line
(a move along x, within :attr:`EnvConfig.line_tolerance_deg`; :func:`on_survey_line`) it
records A-scans every :attr:`EnvConfig.trace_spacing_m` along the move, simulated by
:func:`scancloud.forward.simulate_ascans` and picked by :func:`scancloud.amplitude.analyse`
exactly as the ingest picks a real cart's frames; a move across the lines is transit, and
the radar records nothing on it (as a field crew records profiles along the survey lines, and
as every cloud the classifier learnt from was recorded: lines along x, turns unrecorded),
unless :attr:`EnvConfig.record_transit`. Every ``I`` steps
(:attr:`~scancloud.rewards.RewardWeights.interval`) the RoI/classification
(:func:`scancloud.analysis.analyse_cloud` with the shipped classifier) runs on the cloud so far;
the reward is Algorithm 1's (:func:`scancloud.rewards.combine_rewards`). The battery pays for
distance and shots. The episode ends (``terminated``) when the battery is empty or the
classification settled (:func:`classification_settled`: consecutive analyses of a growing
cloud named the same object, each with confidence ``r_sc`` at least
:attr:`EnvConfig.confidence_stop`), and is truncated after :attr:`EnvConfig.max_steps` steps.

The observation is :func:`scancloud.observation.build_observation`'s, the function the live
cart uses too. ``info`` carries the ground truth: the scene's label, whether the last analysis
classified it correctly, the RoI's plan IoU with the object, A-scans, shots (A-scans times
their stacks) and distance used.

Scenes are split by seed: scene seeds that are multiples of :data:`TEST_SEED_STRIDE` are
held out (``EnvConfig.split="test"``), never drawn for training.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from scancloud.amplitude import AmplitudeConfig, CartState, analyse
from scancloud.analysis import AnalysisConfig, ClassifierLike, analyse_cloud, analysis_config
from scancloud.clouds import acquisition
from scancloud.forward import simulate_ascans
from scancloud.labels import SHAPES
from scancloud.observation import (
    ObservationConfig,
    build_observation,
    observation_bounds,
)
from scancloud.rewards import RewardWeights, combine_rewards
from scancloud.scene import Area, Scene, ShapeClass, object_plan_box
from scancloud.shape_data import DEPTH_BY_MEDIUM
from scancloud.shapes import SceneDistribution, random_scene

ENV_ID = "ScanCloud/Survey-v0"
"""The id :func:`gymnasium.make` knows this environment by."""
TEST_SEED_STRIDE = 5
"""Scene seeds divisible by this are the held-out (test) scenes."""
MAX_SCENE_SEED = 2**31 - 1


@dataclass(frozen=True)
class Battery:
    """What the cart's battery holds and what moving and shooting cost (shares of a charge).

    Attributes
    ----------
    per_m : float
        Charge per metre driven.
    per_shot : float
        Charge per shot (an A-scan of ``beta`` stacks costs ``beta`` shots).
    """

    per_m: float = 0.004
    per_shot: float = 0.0004

    def cost(self, distance_m: float, ascans: int, stacks: int) -> float:
        """Charge of driving ``distance_m`` and recording ``ascans`` A-scans of ``stacks``."""
        return self.per_m * distance_m + self.per_shot * ascans * stacks


@dataclass(frozen=True)
class EnvConfig:
    """Parameters of :class:`SurveyEnv`.

    Attributes
    ----------
    max_steps : int
        ``T``: steps before the episode is truncated.
    step_s : float
        ``dT``: duration of one step, s.
    speed_m_per_s : tuple of 2 floats
        Speed range the action maps onto, m/s.
    trace_spacing_m : float
        Distance between A-scans along a move (a move shorter than it records one A-scan).
    max_stacks : int
        Largest stack count ``beta``.
    weights : RewardWeights
        Algorithm 1's weights and the analysis period ``I`` in steps.
    confidence_stop : float
        The episode ends once ``confirmations`` consecutive analyses of a growing cloud named
        the same object class, each with ``r_sc`` at least this (:func:`classification_settled`).
        An analysis of a cloud that gained no point since the last one counted is no new
        evidence and does not count (as the live cart counts only the RoI worker's analyses,
        which run on new points).
    confirmations : int
        How many: one analysis of a small partial cloud can be confidently wrong.
    finish_bonus : float
        Reward added on that early end (see :class:`SurveyEnv` on the reward).
    truth_reward : bool
        Training with the simulator's ground truth: an analysis that names a wrong class
        contributes ``-r_sc`` instead of ``r_sc``, and an early end on a wrong class costs the
        finish bonus instead of paying it (see :class:`SurveyEnv`). Off: Algorithm 1's
        confidence reward, which is all a live survey can compute.
    edge_penalty : float
        Reward taken per share of a commanded move that the area's edge cut off.
    battery : Battery
        Costs against a full charge of 1.
    observation : ObservationConfig
        Resolution of the observation.
    scenes : SceneDistribution
        What scenes are drawn (depths per medium from
        :data:`scancloud.shape_data.DEPTH_BY_MEDIUM`).
    split : {"train", "test"}
        Which scene seeds are drawn (see :data:`TEST_SEED_STRIDE`).
    amplitude : AmplitudeConfig
        The ingest's picking parameters.
    line_tolerance_deg : float
        A move whose heading lies within this of the x axis (either way) is on a survey line
        and records; any other is transit (:func:`on_survey_line`). In ``[0, 90)``.
    record_transit : bool
        Record on every move, transit included (the environment before 2026-12-20, kept for
        the reproduction's figures and for comparison): a cloud then holds lines across the
        survey lines, which the classifier misreads (``docs/adaptive.md``).
    """

    max_steps: int = 200
    step_s: float = 1.0
    speed_m_per_s: tuple[float, float] = (0.1, 0.5)
    trace_spacing_m: float = 0.05
    max_stacks: int = 8
    weights: RewardWeights = field(default_factory=lambda: RewardWeights(interval=10))
    confidence_stop: float = 0.7
    confirmations: int = 2
    finish_bonus: float = 10.0
    truth_reward: bool = False
    edge_penalty: float = 0.5
    battery: Battery = field(default_factory=Battery)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    scenes: SceneDistribution = field(default_factory=SceneDistribution)
    split: str = "train"
    amplitude: AmplitudeConfig = field(default_factory=AmplitudeConfig)
    line_tolerance_deg: float = 10.0
    record_transit: bool = False

    def __post_init__(self) -> None:
        if self.split not in ("train", "test"):
            raise ValueError(f"split must be 'train' or 'test', not {self.split!r}")
        lo, hi = self.speed_m_per_s
        if not 0 < lo <= hi:
            raise ValueError(f"speed_m_per_s must satisfy 0 < low <= high, got {lo, hi}")
        if self.max_steps < 1 or self.max_stacks < 1 or self.trace_spacing_m <= 0:
            raise ValueError("max_steps, max_stacks and trace_spacing_m must be positive")
        if not 0.0 <= self.line_tolerance_deg < 90.0:
            raise ValueError(
                f"line_tolerance_deg must be in [0, 90), got {self.line_tolerance_deg}"
            )


def is_test_seed(scene_seed: int) -> bool:
    """Whether a scene seed belongs to the held-out split."""
    return scene_seed % TEST_SEED_STRIDE == 0


def draw_scene_seed(rng: np.random.Generator, split: str) -> int:
    """A scene seed of ``split`` (``train``: not divisible by the stride; ``test``: divisible)."""
    if split == "test":
        return int(rng.integers(0, MAX_SCENE_SEED // TEST_SEED_STRIDE)) * TEST_SEED_STRIDE
    seed = int(rng.integers(0, MAX_SCENE_SEED))
    return seed + 1 if is_test_seed(seed) else seed


def scene_for_seed(scene_seed: int, dist: SceneDistribution) -> Scene:
    """The scene of one seed: medium, object and clutter from ``default_rng(scene_seed)``."""
    rng = np.random.default_rng(scene_seed)
    medium = dist.media[int(rng.integers(len(dist.media)))]
    d = replace(dist, depth_m=DEPTH_BY_MEDIUM.get(medium, dist.depth_m))
    return random_scene(rng, d, medium=medium)


def plan_iou(a: tuple[float, ...] | None, b: tuple[float, ...] | None) -> float:
    """Intersection over union of two plan boxes ``(x0, y0, x1, y1)``; 0 when either is None.

    Examples
    --------
    >>> plan_iou((0, 0, 2, 2), (1, 0, 3, 2))
    0.3333333333333333
    """
    if a is None or b is None:
        return 0.0
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def move(
    area: Area, xy: tuple[float, float], heading_rad: float, distance_m: float
) -> tuple[float, float]:
    """End of a move of ``distance_m`` along ``heading_rad``, clipped into the area.

    A move that would leave the area ends at its edge, each coordinate clipped on its own:
    the cart slides along the edge rather than stopping where it meets it, so a cart heading
    obliquely into an edge still moves (a deterministic policy pointed into an edge would
    otherwise stay there for good). The cart drives straight from ``xy`` to the end (the area
    is convex).

    Examples
    --------
    >>> move(Area(0, 4, 0, 4), (3.0, 1.0), 0.0, 2.0)
    (4.0, 1.0)
    >>> [round(v, 9) for v in move(Area(0, 4, 0, 4), (1.0, 0.0), -0.25 * math.pi, 2.0**0.5)]
    [2.0, 0.0]
    """
    x = min(max(xy[0] + distance_m * math.cos(heading_rad), area.x_min_m), area.x_max_m)
    y = min(max(xy[1] + distance_m * math.sin(heading_rad), area.y_min_m), area.y_max_m)
    return float(x), float(y)


def ascan_positions(
    start: tuple[float, float], end: tuple[float, float], spacing_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where a move from ``start`` to ``end`` records: ``n = max(1, round(L / spacing))``
    A-scans at ``start + (k / n) (end - start)``, ``k = 1 .. n`` (one at ``end`` when the cart
    does not move).

    Examples
    --------
    >>> [v.tolist() for v in ascan_positions((0.0, 0.0), (0.1, 0.0), 0.05)]
    [[0.05, 0.1], [0.0, 0.0]]
    """
    n = max(1, round(math.dist(start, end) / spacing_m))
    f = np.arange(1, n + 1) / n
    return start[0] + f * (end[0] - start[0]), start[1] + f * (end[1] - start[1])


def on_survey_line(heading_rad: float, cfg: EnvConfig) -> bool:
    """Whether the radar records on a move of this heading (the environment's and the live
    cart's rule): along x within ``cfg.line_tolerance_deg``, or any move with
    ``cfg.record_transit``.

    Examples
    --------
    >>> cfg = EnvConfig()
    >>> [on_survey_line(h, cfg) for h in (0.0, math.pi, 0.1, 0.5 * math.pi, -0.75 * math.pi)]
    [True, True, True, False, False]
    """
    if cfg.record_transit:
        return True
    return abs(math.cos(heading_rad)) >= math.cos(math.radians(cfg.line_tolerance_deg))


def recording_rule(cfg: EnvConfig) -> str:
    """The recording rule of ``cfg`` in words, for reports."""
    if cfg.record_transit:
        return "the radar records on every move, transit included"
    return (
        f"the radar records on the survey lines (moves within {cfg.line_tolerance_deg:g} degrees "
        "of the x axis) only, and nothing in transit across them"
    )


def early_end_rule(cfg: EnvConfig) -> str:
    """The early end of ``cfg`` in words, for reports.

    Examples
    --------
    >>> early_end_rule(EnvConfig()).endswith("named one object class, each with r_sc >= 0.7")
    True
    """
    return (
        f"an episode ends once {cfg.confirmations} consecutive analyses of a growing cloud "
        f"named one object class, each with r_sc >= {cfg.confidence_stop:g}"
    )


def classification_settled(
    analyses: list[tuple[str | None, float]], confidence: float, confirmations: int
) -> bool:
    """Whether the last ``confirmations`` analyses named one object class, each confidently.

    Parameters
    ----------
    analyses : list of (label, r_sc)
        The analyses so far, oldest first.
    confidence : float
        Least ``r_sc`` of each.
    confirmations : int
        How many consecutive analyses must agree.

    Examples
    --------
    >>> classification_settled([("pipe", 0.9), ("T", 0.8), ("T", 0.75)], 0.7, 2)
    True
    >>> classification_settled([("none", 0.99), ("none", 0.99)], 0.7, 2)
    False
    """
    if confirmations < 1 or len(analyses) < confirmations:
        return False
    last = analyses[-confirmations:]
    label = last[0][0]
    return label not in (None, ShapeClass.NONE.value) and all(
        name == label and r >= confidence for name, r in last
    )


def start_pose(area: Area, rng: np.random.Generator) -> tuple[float, float, float]:
    """A cart's start: a uniform point on a uniformly drawn edge, heading into the area."""
    side = int(rng.integers(4))
    u = float(rng.uniform(0.0, 1.0))
    a = area
    return (
        (a.x_min_m + u * (a.x_max_m - a.x_min_m), a.y_min_m, 0.5 * math.pi),
        (a.x_max_m, a.y_min_m + u * (a.y_max_m - a.y_min_m), math.pi),
        (a.x_min_m + u * (a.x_max_m - a.x_min_m), a.y_max_m, -0.5 * math.pi),
        (a.x_min_m, a.y_min_m + u * (a.y_max_m - a.y_min_m), 0.0),
    )[side]


def decode_action(action: npt.ArrayLike, cfg: EnvConfig) -> tuple[float, float, int]:
    """Heading (rad), speed (m/s) and stacks of an action in ``[-1, 1]^3`` (clipped first)."""
    a = np.clip(np.asarray(action, np.float64).reshape(3), -1.0, 1.0)
    lo, hi = cfg.speed_m_per_s
    speed = lo + 0.5 * (a[1] + 1.0) * (hi - lo)
    stacks = 1 + round(float(0.5 * (a[2] + 1.0) * (cfg.max_stacks - 1)))
    return float(math.pi * a[0]), float(speed), stacks


def encode_action(
    heading_rad: float, speed_m_per_s: float, stacks: int, cfg: EnvConfig
) -> np.ndarray:
    """The action in ``[-1, 1]^3`` that :func:`decode_action` reads as these (the inverse)."""
    lo, hi = cfg.speed_m_per_s
    h = math.remainder(heading_rad, 2.0 * math.pi) / math.pi
    v = 0.0 if hi == lo else 2.0 * (speed_m_per_s - lo) / (hi - lo) - 1.0
    b = 0.0 if cfg.max_stacks == 1 else 2.0 * (stacks - 1) / (cfg.max_stacks - 1) - 1.0
    return np.clip(np.array([h, v, b], np.float32), -1.0, 1.0)


def default_classifier() -> tuple[ClassifierLike, AnalysisConfig]:
    """The shipped classifier (``scancloud/data/classifier.pt``) and its analysis config."""
    from scancloud.classifier import load_checkpoint

    path = Path(__file__).parent / "data" / "classifier.pt"
    clf, extra = load_checkpoint(path)
    return clf, analysis_config(extra, clf.config.m)


class GrowingColumns:
    """Float64 columns appended to in chunks, stored with amortised doubling.

    Parameters
    ----------
    width : int
        Number of columns.
    """

    def __init__(self, width: int) -> None:
        self._data = np.zeros((1024, width))
        self.size = 0

    def append(self, rows: np.ndarray) -> None:
        """Add ``rows``, shape (k, width)."""
        need = self.size + rows.shape[0]
        if need > self._data.shape[0]:
            grown = np.zeros((max(need, 2 * self._data.shape[0]), self._data.shape[1]))
            grown[: self.size] = self._data[: self.size]
            self._data = grown
        self._data[self.size : need] = rows
        self.size = need

    @property
    def rows(self) -> np.ndarray:
        """The rows so far (a view), shape (size, width)."""
        return self._data[: self.size]


class SurveyEnv(gym.Env):
    """One cart surveying one drawn scene; see the module docstring.

    The reward is Algorithm 1's with two changes, without which a learner is paid for the
    opposite of the survey's aim. An analysis that names no object contributes ``r_sc = 0``
    (to its step and to the carried ``C``): the classifier is as confident that an empty
    patch of ground is empty as that an object is a pipe, and paying for that confidence
    pays the cart to stay away from echoes. And the early end on a confident classification
    adds :attr:`EnvConfig.finish_bonus`: without it, ending early forfeits the carried ``C``
    of every remaining step, so finishing the job would be penalised. A move cut short by the
    area's edge costs :attr:`EnvConfig.edge_penalty` times the share cut off (a first actor
    trained without it settled on driving into an edge, where nothing is found).

    With :attr:`EnvConfig.truth_reward` (for training in simulation only) the confidence is
    signed by the ground truth: a confidently wrong analysis costs what a confidently right
    one pays, and so does an early end on a wrong class. Algorithm 1 pays for confidence
    alone, and a learner maximising it learns to settle on a class quickly, right or wrong
    (``docs/adaptive.md``).

    Parameters
    ----------
    config : EnvConfig, optional
        Parameters (defaults when None).
    classifier : ClassifierLike, optional
        What the periodic analysis classifies with, with ``analysis``; the shipped classifier
        when None.
    analysis : AnalysisConfig, optional
        The analysis the classifier was trained with (needed with ``classifier``).
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        config: EnvConfig | None = None,
        classifier: ClassifierLike | None = None,
        analysis: AnalysisConfig | None = None,
    ) -> None:
        self.cfg = config or EnvConfig()
        if classifier is None:
            classifier, analysis = default_classifier()
        self.classifier = classifier
        self.analysis = analysis or AnalysisConfig()
        low, high = observation_bounds(self.cfg.observation)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.scene: Scene | None = None

    # --- episode state --------------------------------------------------------------------

    def _start(self, scene: Scene, scene_seed: int) -> None:
        self.scene, self.scene_seed = scene, scene_seed
        self.acq = acquisition(scene)
        self.cart = CartState()
        self.scene_config = self.analysis.for_medium(scene.medium)
        self.truth_box = object_plan_box(scene.objects)
        x, y, self.heading = start_pose(scene.area, self.np_random)
        self.xy = (x, y)
        self.steps = 0
        self.since_analysis = 0
        self.carried = 0.0
        self.battery = 1.0
        self.distance_m = 0.0
        self.shots = 0
        self.traces = GrowingColumns(2)
        self.points = GrowingColumns(5)  # x, y, depth, amplitude, polarity
        self.latest = np.zeros((0, 2))
        self.probabilities: np.ndarray | None = None
        self.r_sc = 0.0
        self.r_roi = 0.0
        self.predicted: str | None = None
        self.analyses: list[tuple[str | None, float]] = []  # those the early end counts
        self.roi_iou = 0.0
        self.analysed_points = -1  # the cloud's size at the last analysis computed
        self.counted_points = -1  # the cloud's size at the last analysis in self.analyses

    def cloud(self) -> tuple[np.ndarray, ...]:
        """The ScanCloud so far: ``x, y, depth, amplitude, polarity`` (one array each)."""
        return tuple(self.points.rows.T)

    def trace_positions(self) -> np.ndarray:
        """Every A-scan position so far, float64 (k, 2)."""
        return self.traces.rows

    def _observation(self) -> np.ndarray:
        assert self.scene is not None
        pts = self.points.rows
        return build_observation(
            self.cfg.observation,
            self.scene.area,
            self.xy,
            self.heading,
            self.battery,
            self.steps / self.cfg.max_steps,
            self.since_analysis / self.cfg.weights.interval,
            self.trace_positions(),
            pts[:, [0, 1, 3]],
            self.latest,
            self.probabilities,
            self.r_sc,
            self.r_roi,
        )

    def _info(self) -> dict[str, Any]:
        assert self.scene is not None
        label = self.scene.label.value
        return {
            "scene_seed": self.scene_seed,
            "medium": self.scene.medium.name,
            "label": label,
            "predicted": self.predicted,
            "class_correct": self.predicted == label,
            "confidence": self.r_sc,
            "roi_iou": self.roi_iou if self.truth_box is not None else math.nan,
            "ascans": self.traces.size,
            "shots": self.shots,
            "distance_m": self.distance_m,
            "battery": self.battery,
            "steps": self.steps,
        }

    # --- gymnasium API --------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a scene (or take ``options["scene_seed"]``, or a :class:`Scene` of one's own
        as ``options["scene"]``, whose seed in ``info`` is -1) and place the cart on its edge."""
        super().reset(seed=seed)
        options = options or {}
        if "scene" in options:
            scene = options["scene"]
            if not isinstance(scene, Scene):
                raise TypeError(f"options['scene'] must be a Scene, not {type(scene).__name__}")
            self._start(scene, -1)
            return self._observation(), self._info()
        if "scene_seed" in options:
            scene_seed = int(options["scene_seed"])
        else:
            scene_seed = draw_scene_seed(self.np_random, self.cfg.split)
        self._start(scene_for_seed(scene_seed, self.cfg.scenes), scene_seed)
        return self._observation(), self._info()

    def _record(self, start: tuple[float, float], end: tuple[float, float], stacks: int) -> float:
        """Drive the move and pick its A-scans into the cloud; returns the strongest pick
        (r_amp). A transit move (:func:`on_survey_line`) records nothing and costs its
        distance alone."""
        assert self.scene is not None
        length = math.dist(start, end)
        self.distance_m += length
        ascans, r_amp = 0, 0.0
        self.latest = np.zeros((0, 2))
        if on_survey_line(self.heading, self.cfg):
            xs, ys = ascan_positions(start, end, self.cfg.trace_spacing_m)
            traces = simulate_ascans(
                self.scene, xs, ys, self.np_random, stacks, heading_rad=self.heading
            )
            picks = analyse(traces, self.acq, self.cfg.amplitude, self.cart, stacks)
            self.traces.append(np.stack([xs, ys], axis=1))
            t = picks.trace
            depth = picks.depth_m.astype(np.float64)
            amp = picks.amplitude.astype(np.float64)
            self.points.append(np.stack([xs[t], ys[t], depth, amp, picks.polarity], axis=1))
            self.latest = np.stack([depth, amp], axis=1)
            ascans = xs.size
            r_amp = float(min(amp.max(), 1.0)) if amp.size else 0.0
        self.battery -= self.cfg.battery.cost(length, ascans, stacks)
        self.shots += ascans * stacks
        return r_amp

    def _analyse(self) -> tuple[float, float]:
        """The periodic RoI/classification of the cloud so far: ``(r_sc, r_roi)``.

        The analysis is a function of the cloud alone, and the cloud only grows: when no point
        was added since the last analysis, that analysis's result stands and is not recomputed.
        Only an analysis of a cloud that grew since the last one counted joins
        :attr:`analyses`, the early end's confirmations: the same cloud analysed again (after
        a transit, which records nothing) is no new evidence.
        """
        counted = self.points.size != self.counted_points
        self.counted_points = self.points.size
        if self.points.size == self.analysed_points:
            return self.r_sc, self.r_roi
        self.analysed_points = self.points.size
        x, y, depth, amp, polarity = self.cloud()
        result = analyse_cloud(
            x, y, depth, amp, self.scene_config, self.classifier, polarity=polarity
        )
        pred = result.prediction
        self.probabilities = np.array([pred.shape_probs[str(s)] for s in SHAPES], np.float64)
        self.r_sc = float(pred.confidence)
        self.r_roi = float(result.roi.r_roi)
        self.predicted = str(pred.label)
        if counted:
            self.analyses.append((self.predicted, self.r_sc))
        box = result.roi.box
        self.roi_iou = plan_iou(
            None if box is None else (box[0][0], box[0][1], box[1][0], box[1][1]),
            self.truth_box,
        )
        return self.r_sc, self.r_roi

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move, record, pick; analyse every ``I`` steps; Algorithm 1's reward."""
        if self.scene is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 3 finite numbers, got {action!r}")
        self.heading, speed, stacks = decode_action(a, self.cfg)
        start = self.xy
        commanded = speed * self.cfg.step_s
        self.xy = move(self.scene.area, start, self.heading, commanded)
        edge_share = 1.0 - math.dist(start, self.xy) / commanded
        r_amp = self._record(start, self.xy, stacks)
        self.steps += 1
        self.since_analysis += 1
        analysed = self.since_analysis >= self.cfg.weights.interval
        r_sc = r_roi = math.nan
        if analysed:
            r_sc, r_roi = self._analyse()
            self.since_analysis = 0
            if self.predicted == ShapeClass.NONE.value:
                r_sc = 0.0  # confidence that nothing is there earns nothing
            elif self.cfg.truth_reward and self.predicted != self.scene.label.value:
                r_sc = -r_sc
        reward, self.carried = combine_rewards(
            [r_amp], [analysed], [r_sc], [r_roi], self.cfg.weights, self.carried
        )
        confident = analysed and classification_settled(
            self.analyses, self.cfg.confidence_stop, self.cfg.confirmations
        )
        if confident:
            right = not self.cfg.truth_reward or self.predicted == self.scene.label.value
            reward = reward + (self.cfg.finish_bonus if right else -self.cfg.finish_bonus)
        reward = reward - self.cfg.edge_penalty * edge_share
        terminated = bool(confident or self.battery <= 0.0)
        truncated = bool(not terminated and self.steps >= self.cfg.max_steps)
        info = self._info() | {"analysed": analysed, "r_amp": r_amp, "edge_share": edge_share}
        return self._observation(), float(reward[0]), terminated, truncated, info


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent; done on importing this module)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="scancloud.env:SurveyEnv")


register()
