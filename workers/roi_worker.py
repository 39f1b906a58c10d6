"""The periodic RoI / classification worker: ``scancloud roi-worker``.

For every survey the worker keeps the ScanCloud it has read so far in memory (numpy columns,
appended from the points after its cursor, read as Arrow pages through the REST API) and runs
:func:`scancloud.analysis.analyse_cloud` over the whole cloud when ``every_points`` (``I``) new
points arrived since the last analysis, or ``every_s`` (``T``) seconds passed with at least one
new point. Each analysis is posted with the rewards of the cart steps it covers
(Algorithm 1, :func:`scancloud.rewards.combine_rewards`):

- a step is one A-scan of a cart (``step = seq``); the steps covered by an analysis are the
  A-scans listed (``GET /ascans?after_seq=``) after the cart's last rewarded step, *before*
  the cloud is topped up: the ingest commits an A-scan and its points in one transaction, so
  every listed step has its points in the analysed cloud;
- ``r_amp`` of a step is the A-scan index's ``r_amp``;
- the last covered step of each cart is the analysed step (``w_amp r_amp + w_sc r_sc +
  w_roi r_roi``); the others get ``w_amp r_amp + C``, ``C`` the ``r_sc`` of the cart's
  previous analysed step, carried per cart;
- A-scans that bring no point (clean ground) cannot trigger an analysis (one per
  ``last_point_id``): after ``T`` seconds without new points they are rewarded as ordinary
  steps on their own (``POST /rewards``), so every step is rewarded exactly once.

Restarts. The worker holds no state of its own: on start, and after any connection error, it
rebuilds each survey from the service: the latest analysis gives the resume point
(``last_point_id``; the cloud is refetched from the first point, and points after it count as
new), the rewards listing gives each cart's last rewarded step and its ``C``. An analysis and
its rewards are stored in one transaction, at most once per ``last_point_id``, and rewards at
most once per (cart, step), so a crash between a POST and the bookkeeping stores nothing twice.
A survey's cloud is read only once points came after its latest analysis, and leaves memory
after ``evict_idle_s`` without new points (read again when some arrive), so a worker over a
store of many finished surveys holds and reads none of their points.

The analysis runs as the classifier was trained: a checkpoint whose ``extra["analysis"]``
holds the training :class:`~scancloud.analysis.AnalysisConfig` fixes it
(:func:`analysis_config`); the medium's attenuation comes from the survey's ``medium`` name.

The worker never opens the database: everything goes through :class:`clients.rest.ScanCloudClient`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

import scancloud
from clients.rest import ApiError, ScanCloudClient
from scancloud.analysis import CloudAnalysis, analyse_cloud, analysis_config
from scancloud.medium import Medium, medium_by_name
from scancloud.rewards import RewardWeights, combine_rewards
from schemas.api import MAX_LIST_ITEMS, AnalysisCreate, RewardIn, RewardPublic, RoiBox

log = logging.getLogger(__name__)

TRAIN_COMMAND = "scancloud train-classifier"
"""The command that makes the shipped classifier checkpoint."""
_AXES = ("x", "y", "depth")
_LAST_SEQ = 2**62  # a cursor beyond every seq: ``<cart>:<this>`` lists the next cart's first row
_ASCAN_PAGE = 100_000
_REWARD_SEARCH_SPAN = 1024


def default_classifier_path() -> Path:
    """The trained checkpoint the package ships: ``scancloud/data/classifier.pt``."""
    return Path(scancloud.__file__).resolve().parent / "data" / "classifier.pt"


class ClassifierMissingError(FileNotFoundError):
    """The classifier checkpoint is not there; the message names it and how to make it."""


class RoiWorkerSettings(BaseSettings):
    """Settings of the RoI worker (environment prefix ``SCANCLOUD_``, see .env.example)."""

    model_config = SettingsConfigDict(env_prefix="SCANCLOUD_", env_file=".env", extra="ignore")

    service_url: str = Field(default="http://127.0.0.1:8000", description="REST base URL")
    every_points: int = Field(
        default=2000, ge=1, description="I: new points of a survey that trigger an analysis"
    )
    every_s: float = Field(
        default=5.0, ge=0, description="T: seconds after which any new point triggers one"
    )
    poll_s: float = Field(default=0.5, gt=0, description="pause between two passes")
    classifier_path: Path | None = Field(
        default=None, description="classifier checkpoint (default: the shipped one)"
    )
    m: int | None = Field(
        default=None, ge=3, le=11, description="signature grid side (default: the checkpoint's)"
    )
    max_points: int | None = Field(
        default=None, ge=1, description="signature subsample (default: the checkpoint's, or 4096)"
    )
    w_amp: float = Field(default=1.0, description="weight of r_amp")
    w_sc: float = Field(default=1.0, description="weight of r_sc")
    w_roi: float = Field(default=1.0, description="weight of r_roi")
    surveys: list[str] = Field(default=[], description="only these surveys (empty: all)")
    page_points: int = Field(
        default=500_000, ge=1, le=5_000_000, description="points per Arrow page"
    )
    device: str = Field(default="cpu", description="torch device of the classifier")
    torch_threads: int = Field(
        default=1,
        ge=1,
        description="intra-op threads of the classifier (more only slow a small net down "
        "on a machine shared with the service)",
    )
    evict_idle_s: float = Field(
        default=600.0,
        gt=0,
        description="a survey's cloud leaves memory after this long without new points "
        "(it is read again when points arrive)",
    )
    backoff_s: float = Field(default=0.5, gt=0, description="first wait after a failed pass")
    backoff_max_s: float = Field(default=15.0, gt=0, description="longest wait between retries")
    timeout_s: float = Field(default=30.0, gt=0, description="HTTP timeout")
    log_level: str = Field(default="INFO")

    @property
    def checkpoint(self) -> Path:
        return self.classifier_path or default_classifier_path()

    @property
    def weights(self) -> RewardWeights:
        return RewardWeights(w_amp=self.w_amp, w_sc=self.w_sc, w_roi=self.w_roi)


def load_classifier(
    path: Path, device: str = "cpu", threads: int | None = 1
) -> tuple[Any, dict[str, Any]]:
    """A checkpoint's classifier and ``extra`` (:func:`scancloud.classifier.load_checkpoint`).

    Raises
    ------
    ClassifierMissingError
        When ``path`` is not a file: the message names it and the command that makes it.
    ValueError
        When it is not a classifier checkpoint of this version.
    """
    if not path.is_file():
        raise ClassifierMissingError(
            f"classifier checkpoint {path} not found: make it with `{TRAIN_COMMAND}` "
            "(or point --checkpoint / SCANCLOUD_CLASSIFIER_PATH at one)"
        )
    import torch  # only for the thread count; the model itself lives in scancloud.classifier

    from scancloud.classifier import load_checkpoint

    if threads is not None:
        torch.set_num_threads(threads)
    return load_checkpoint(path, device)


# --- per-survey state ----------------------------------------------------------------------


class Cloud:
    """The points of one survey read so far: numpy columns, appended page by page."""

    def __init__(self) -> None:
        self._parts: list[tuple[np.ndarray, ...]] = []
        self._cols: tuple[np.ndarray, ...] | None = None
        self.n = 0
        self.max_id = 0

    def append(self, table: Any) -> int:
        """Add an Arrow table of points (``id, x_m, y_m, depth_m, amplitude, polarity``).

        Returns its rows; a table without ``polarity`` (an older service) gives 0 there.
        """
        if table.num_rows == 0:
            return 0
        cols = tuple(
            table.column(c).to_numpy().astype(dtype, copy=False)
            for c, dtype in (
                ("id", np.int64),
                ("x_m", np.float64),
                ("y_m", np.float64),
                ("depth_m", np.float64),
                ("amplitude", np.float64),
            )
        )
        if "polarity" in table.column_names:
            cols += (table.column("polarity").to_numpy().astype(np.float64, copy=False),)
        else:
            cols += (np.zeros(table.num_rows),)
        self._parts.append(cols)
        self._cols = None
        self.n += table.num_rows
        self.max_id = max(self.max_id, int(cols[0].max()))
        return table.num_rows

    def columns(self) -> tuple[np.ndarray, ...]:
        """``(id, x, y, depth, amplitude, polarity)`` of every point so far."""
        if self._cols is None:
            if not self._parts:
                empty = np.empty(0)
                self._cols = (np.empty(0, np.int64), empty, empty, empty, empty, empty)
            else:
                self._cols = tuple(np.concatenate(c) for c in zip(*self._parts, strict=True))
                self._parts = [self._cols]
        return self._cols

    def count_after(self, point_id: int) -> int:
        return int(np.count_nonzero(self.columns()[0] > point_id))


@dataclass
class CartSteps:
    """Reward bookkeeping of one cart: its last rewarded step and the carried ``C``."""

    last_step: int = -1
    carried: float = 0.0


@dataclass
class SurveyState:
    """What the worker knows of one survey (all of it rebuilt from the service on start)."""

    survey_id: str
    medium: Medium | None
    velocity_m_per_ns: float | None = None
    cloud: Cloud | None = None  # None: not in memory (nothing new since the last analysis)
    cursor: int | None = None  # the highest point id read
    last_point_id: int = 0  # of the latest analysis
    new_points: int = 0  # points with id > last_point_id
    last_analysis_t: float = field(default_factory=time.monotonic)
    last_idle_check_t: float = field(default_factory=time.monotonic)
    last_new_point_t: float = field(default_factory=time.monotonic)
    carts: dict[str, CartSteps] = field(default_factory=dict)
    failed_at: int | None = None  # max point id of an analysis that raised (not retried)

    @property
    def max_id(self) -> int:
        return self.last_point_id if self.cloud is None else self.cloud.max_id

    @property
    def attenuation_np_per_m(self) -> float:
        """The medium's attenuation, undone in the amplitude features; 0 without a medium."""
        return 0.0 if self.medium is None else float(self.medium.attenuation_np_per_m)


@dataclass(frozen=True)
class Step:
    """One cart step: an A-scan of the index."""

    cart: str
    seq: int
    r_amp: float


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _json_ready(value: Any) -> Any:
    """A JSON value with NaN / inf floats replaced by None (the API refuses them)."""
    if isinstance(value, float):
        return _finite(value)
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    return value


def _is_transient(exc: BaseException) -> bool:
    """A connection problem or a 5xx: the service is (re)starting; retry after a rebuild."""
    return isinstance(exc, httpx.TransportError) or (
        isinstance(exc, ApiError) and exc.status >= 500
    )


# --- the worker ----------------------------------------------------------------------------


class RoiWorker:
    """Polls the service, analyses every survey periodically, posts analyses and rewards.

    Parameters
    ----------
    settings : RoiWorkerSettings, optional
        Defaults from the environment.
    classifier : object, optional
        A loaded classifier (``predict(signature, scalars)``); default: the checkpoint of
        ``settings.checkpoint``, loaded now (so a missing one fails at start,
        :class:`ClassifierMissingError`).
    """

    def __init__(self, settings: RoiWorkerSettings | None = None, classifier: Any = None) -> None:
        self.settings = settings or RoiWorkerSettings()
        s = self.settings
        extra: dict[str, Any] = {}
        if classifier is None:
            classifier, extra = load_classifier(s.checkpoint, s.device, s.torch_threads)
        self.classifier = classifier
        m = int(getattr(getattr(classifier, "config", None), "m", s.m or 8))
        if s.m is not None and s.m != m:
            raise ValueError(f"m = {s.m} but the classifier was built for signatures of m = {m}")
        self.m = m
        self.config = analysis_config(extra, m, s.max_points)
        self.weights = s.weights
        self.api = ScanCloudClient(s.service_url, timeout_s=s.timeout_s)
        self.states: dict[str, SurveyState] = {}
        self.analyses_posted = 0
        self.rewards_posted = 0

    def close(self) -> None:
        self.api.close()

    def __enter__(self) -> RoiWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # loop -------------------------------------------------------------------------------------

    def run(self, stop_event: threading.Event) -> None:
        """Pass after pass until ``stop_event`` is set; errors are logged, never raised."""
        backoff = self.settings.backoff_s
        log.info(
            "roi worker on %s: every %d points or %g s, m = %d, max_points = %d",
            self.settings.service_url,
            self.settings.every_points,
            self.settings.every_s,
            self.m,
            self.config.max_points,
        )
        while not stop_event.is_set():
            try:
                self.run_once()
                backoff = self.settings.backoff_s
                wait = self.settings.poll_s
            except Exception as exc:
                if _is_transient(exc):
                    log.warning("service unreachable (%s); retrying in %.1f s", exc, backoff)
                else:
                    log.exception("pass failed; retrying in %.1f s", backoff)
                self.states.clear()  # rebuild everything from the service
                wait = backoff
                backoff = min(2 * backoff, self.settings.backoff_max_s)
            stop_event.wait(wait)
        log.info(
            "roi worker stopped: %d analyses and %d rewards posted",
            self.analyses_posted,
            self.rewards_posted,
        )

    def run_once(self, force: bool = False) -> int:
        """One pass over the surveys; returns the analyses posted.

        ``force`` analyses every survey with new points whatever ``I`` and ``T`` say (a single
        pass from the command line). A connection error clears the state (the next pass
        rebuilds it from the service) and is raised.
        """
        try:
            surveys = self.api.surveys()
            wanted = set(self.settings.surveys)
            posted = 0
            for survey in surveys:
                if wanted and survey.id not in wanted:
                    continue
                try:
                    posted += self._survey_pass(survey, force)
                except Exception as exc:
                    if _is_transient(exc):
                        raise
                    self.states.pop(survey.id, None)  # rebuilt on the next pass
                    log.exception("survey %s: pass failed", survey.id)
            return posted
        except Exception as exc:
            if _is_transient(exc):
                self.states.clear()
            raise

    def _survey_pass(self, survey: Any, force: bool) -> int:
        state = self.states.get(survey.id)
        if state is None:
            state = self.states[survey.id] = self._rebuild(survey)
        self._fetch_points(state)
        if not self._due(state, force):
            now = time.monotonic()
            if state.new_points == 0 and (
                force
                or min(now - state.last_analysis_t, now - state.last_idle_check_t)
                >= self.settings.every_s
            ):
                self._reward_idle_steps(state)
            if (
                state.cloud is not None
                and state.new_points == 0
                and now - state.last_new_point_t >= self.settings.evict_idle_s
            ):
                log.info("survey %s: idle, its %d points leave memory", survey.id, state.cloud.n)
                state.cloud, state.cursor = None, None
            return 0
        try:
            return self._analyse(state)
        except Exception as exc:
            if _is_transient(exc):
                raise
            # a bad cloud or a refused body: log it, retry only once newer points arrive
            state.failed_at = state.max_id
            log.exception("survey %s: analysis failed", state.survey_id)
            return 0

    def _due(self, state: SurveyState, force: bool) -> bool:
        if state.new_points == 0 or state.failed_at == state.max_id:
            return False
        if force or state.new_points >= self.settings.every_points:
            return True
        return time.monotonic() - state.last_analysis_t >= self.settings.every_s

    # state from the service ---------------------------------------------------------------

    def _medium(self, survey: Any) -> Medium | None:
        if not survey.medium:
            return None
        try:
            return medium_by_name(survey.medium)
        except ValueError:
            log.warning(
                "survey %s: medium %r is not a known one; no attenuation or layer correction",
                survey.id,
                survey.medium,
            )
            return None

    def _rebuild(self, survey: Any) -> SurveyState:
        """The survey's state as the service has it: resume point, rewards, the cloud.

        The cloud is read only when points came after the latest analysis (else it is read
        when they come), so a start over many finished surveys reads none of their points.
        """
        state = SurveyState(survey.id, self._medium(survey), survey.velocity_m_per_ns)
        latest = self.api.latest_analysis(survey.id)
        state.last_point_id = 0 if latest is None else latest.last_point_id
        for cart in self._carts(survey.id):
            last = self._last_reward(survey.id, cart)
            if last is not None:
                state.carts[cart] = CartSteps(last.step, self._carried_after(last))
        self._fetch_points(state)
        log.info(
            "survey %s: resumed after analysis point %d with %d points in memory (%d new), "
            "%d carts rewarded",
            survey.id,
            state.last_point_id,
            0 if state.cloud is None else state.cloud.n,
            state.new_points,
            len(state.carts),
        )
        return state

    def _carried_after(self, reward: RewardPublic) -> float:
        """``C`` after a stored reward: its r_sc when analysed, else what it carried."""
        if reward.r_sc is not None:
            return float(reward.r_sc)
        return float(reward.reward - self.weights.w_amp * (reward.r_amp or 0.0))

    def _carts(self, survey_id: str) -> list[str]:
        """The carts with A-scans, in order: one index row per cart (keyset cursor past it)."""
        carts: list[str] = []
        page = self.api.ascans(survey_id, limit=1)
        while page.items:
            carts.append(page.items[0].cart)
            page = self.api.ascans(survey_id, cursor=f"{carts[-1]}:{_LAST_SEQ}", limit=1)
        return carts

    def _last_reward(self, survey_id: str, cart: str) -> RewardPublic | None:
        """The cart's reward of the highest step: a search with one-row pages (no full scan)."""

        def first_after(step: int | None) -> RewardPublic | None:
            items = self.api.rewards(survey_id, cart=cart, after_step=step, limit=1).items
            return items[0] if items else None

        best = first_after(None)
        if best is None:
            return None
        span = _REWARD_SEARCH_SPAN
        while (nxt := first_after(best.step + span)) is not None:  # grow an upper bound
            best, span = nxt, 2 * span
        lo, hi = best.step, best.step + span  # a reward at lo, none after hi
        while lo < hi:
            mid = (lo + hi) // 2
            nxt = first_after(mid)
            if nxt is None:
                hi = mid
            else:
                best, lo = nxt, nxt.step
        return best

    def _fetch_points(self, state: SurveyState) -> int:
        """Append the points after the cursor; returns how many.

        Without a cloud in memory, one point after the latest analysis is looked for first;
        when there is one, the whole cloud is read again from the first point.
        """
        if state.cloud is None:
            probe, _ = self.api.points_table(state.survey_id, limit=1, after=state.last_point_id)
            if probe.num_rows == 0:
                return 0
            state.cloud, state.cursor, state.new_points = Cloud(), None, 0
        added = 0
        while True:
            table, nxt = self.api.points_table(
                state.survey_id, limit=self.settings.page_points, after=state.cursor
            )
            if table.num_rows:
                state.last_new_point_t = time.monotonic()
                state.cloud.append(table)
                ids = table.column("id").to_numpy()
                state.new_points += int(np.count_nonzero(ids > state.last_point_id))
                state.cursor = state.cloud.max_id
                added += table.num_rows
            if nxt is None or table.num_rows == 0:
                return added

    def _new_steps(self, state: SurveyState) -> dict[str, list[Step]]:
        """Per cart, the A-scans after its last rewarded step, in seq order."""
        steps: dict[str, list[Step]] = {}
        for cart in self._carts(state.survey_id):
            after = state.carts.get(cart, CartSteps()).last_step
            cursor = None
            while True:
                page = self.api.ascans(
                    state.survey_id, cart=cart, after_seq=after, cursor=cursor, limit=_ASCAN_PAGE
                )
                steps.setdefault(cart, []).extend(
                    Step(cart, a.seq, float(a.r_amp)) for a in page.items
                )
                cursor = page.next_cursor
                if cursor is None:
                    break
        return {c: s for c, s in steps.items() if s}

    # one analysis ---------------------------------------------------------------------------

    def _analyse(self, state: SurveyState) -> int:
        started = time.perf_counter()
        steps = self._new_steps(state)  # listed first: their points are committed already
        self._fetch_points(state)
        if state.cloud is None:  # not reached: new points are read into memory
            return 0
        ids, x, y, depth, amp, polarity = state.cloud.columns()
        config = dataclasses.replace(
            self.config,
            attenuation_np_per_m=state.attenuation_np_per_m,
            velocity_m_per_ns=state.velocity_m_per_ns,
            medium=state.medium,
        )
        result = analyse_cloud(x, y, depth, amp, config, self.classifier, polarity=polarity)
        analysed_s = time.perf_counter() - started
        rewards, carried = self._rewards(state, steps, result)
        body = self._body(state, ids, result, rewards)
        if len(rewards) > MAX_LIST_ITEMS:  # a long outage: the ordinary steps first
            body.rewards = rewards[-MAX_LIST_ITEMS:]
            self._post_rewards(state, rewards[:-MAX_LIST_ITEMS])
        stored = self.api.post_analysis(state.survey_id, body)
        # bookkeeping (a crash before this line is repaired by the rebuild)
        self._advance(state, steps, carried)
        state.last_point_id = body.last_point_id
        state.new_points = state.cloud.count_after(body.last_point_id)
        state.last_analysis_t = time.monotonic()
        state.failed_at = None
        self.analyses_posted += 1
        self.rewards_posted += len(rewards)
        self._log(state, stored.id, body, len(rewards), analysed_s, time.perf_counter() - started)
        return 1

    def _reward_idle_steps(self, state: SurveyState) -> None:
        """Steps that came without new points (``T`` s idle): rewarded as ordinary steps.

        An analysis needs a new point (one per ``last_point_id``), so A-scans that picked no
        point (the end of a line over clean ground, a cart stopped over nothing) would wait
        for one; after ``T`` seconds they get ``w_amp r_amp + C`` without an analysis.
        """
        state.last_idle_check_t = time.monotonic()  # checked again in T s
        steps = self._new_steps(state)
        if not steps:
            return
        rewards, carried = self._rewards(state, steps, None)
        self._post_rewards(state, rewards)
        self._advance(state, steps, carried)
        self.rewards_posted += len(rewards)
        log.info(
            "survey %s: %d steps without new points rewarded as ordinary steps (%s)",
            state.survey_id,
            len(rewards),
            ", ".join(f"{c} to {s[-1].seq}" for c, s in steps.items()),
        )

    def _post_rewards(self, state: SurveyState, rewards: list[RewardIn]) -> None:
        for lo in range(0, len(rewards), MAX_LIST_ITEMS):
            self.api.post_rewards(state.survey_id, rewards[lo : lo + MAX_LIST_ITEMS])

    @staticmethod
    def _advance(
        state: SurveyState, steps: dict[str, list[Step]], carried: dict[str, float]
    ) -> None:
        for cart, cart_steps in steps.items():
            state.carts[cart] = CartSteps(cart_steps[-1].seq, carried[cart])

    def _rewards(
        self, state: SurveyState, steps: dict[str, list[Step]], result: CloudAnalysis | None
    ) -> tuple[list[RewardIn], dict[str, float]]:
        """Rewards of the steps and ``C`` after them, per cart.

        With an analysis, the last step of each cart is the analysed one; without (None),
        every step is ordinary.
        """
        r_sc = 0.0 if result is None else float(result.r_sc)
        r_roi = 0.0 if result is None else float(result.roi.r_roi)
        out: list[RewardIn] = []
        carried: dict[str, float] = {}
        for cart, cart_steps in steps.items():
            n = len(cart_steps)
            r_amp = np.array([s.r_amp for s in cart_steps])
            analysed = np.zeros(n, bool)
            analysed[-1] = result is not None
            reward, carried[cart] = combine_rewards(
                r_amp,
                analysed,
                np.full(n, r_sc),
                np.full(n, r_roi),
                self.weights,
                state.carts.get(cart, CartSteps()).carried,
            )
            for i, s in enumerate(cart_steps):
                mark = bool(analysed[i])
                out.append(
                    RewardIn(
                        cart=cart,
                        step=s.seq,
                        seq=s.seq,
                        r_amp=_finite(s.r_amp),
                        r_roi=_finite(r_roi) if mark else None,
                        r_sc=_finite(r_sc) if mark else None,
                        reward=float(reward[i]),
                    )
                )
        return out, carried

    def _body(
        self, state: SurveyState, ids: np.ndarray, result: CloudAnalysis, rewards: list[RewardIn]
    ) -> AnalysisCreate:
        roi = result.roi
        box = None
        if roi.box is not None:
            (x0, y0, d0), (x1, y1, d1) = roi.box
            box = RoiBox(x_min=x0, x_max=x1, y_min=y0, y_max=y1, depth_min=d0, depth_max=d1)
        thresholds = {
            a: [float(t[0]), float(t[1])]
            for a, t in zip(_AXES, roi.thresholds, strict=True)
            if math.isfinite(t[0]) and math.isfinite(t[1])
        }
        entropies = roi.to_dict()["entropies"]
        pred = result.prediction
        properties: dict[str, Any] = {}
        if result.properties is not None:
            properties.update(result.properties.to_dict())
        properties["attenuation_np_per_m"] = state.attenuation_np_per_m
        class_probs = None
        if pred is not None:
            properties["material_probs"] = dict(pred.material_probs)
            properties["material"] = pred.material
            class_probs = {k: min(max(float(v), 0.0), 1.0) for k, v in pred.shape_probs.items()}
        return AnalysisCreate(
            last_point_id=int(ids.max()) if ids.size else 0,
            n_points=int(ids.size),
            roi_n_points=roi.n_roi_points,
            roi_box=box,
            thresholds=thresholds or None,
            entropies=entropies,
            volume_m3=_finite(max(float(roi.volume_m3), 0.0)),
            class_probs=class_probs,
            label=None if pred is None else pred.label,
            class_entropy=None if pred is None else _finite(max(float(pred.entropy), 0.0)),
            r_roi=_finite(float(roi.r_roi)),
            r_sc=_finite(float(result.r_sc)) if pred is not None else None,
            properties=_json_ready(properties),
            rewards=rewards,
        )

    def _log(
        self,
        state: SurveyState,
        analysis_id: int,
        body: AnalysisCreate,
        n_rewards: int,
        analysed_s: float,
        total_s: float,
    ) -> None:
        props = body.properties or {}
        depth = props.get("depth_m")
        log.info(
            "survey %s: analysis %d over %d points (to id %d): %s (r_sc %.3f), material %s, "
            "RoI %d points, volume %.4f m3 (r_roi %.3f)%s; %d rewards; %.0f ms (analysis %.0f)",
            state.survey_id,
            analysis_id,
            body.n_points,
            body.last_point_id,
            body.label,
            body.r_sc or 0.0,
            props.get("material"),
            body.roi_n_points or 0,
            body.volume_m3 or 0.0,
            body.r_roi or 0.0,
            "" if depth is None else f", top at {depth:.2f} m",
            n_rewards,
            1e3 * total_s,
            1e3 * analysed_s,
        )


def main(settings: RoiWorkerSettings | None = None, once: bool = False) -> int:
    """Run the worker until SIGINT/SIGTERM (or one forced pass with ``once``); analyses posted."""
    import signal

    settings = settings or RoiWorkerSettings()
    with RoiWorker(settings) as worker:
        if once:
            return worker.run_once(force=True)
        stop = threading.Event()
        previous = {
            sig: signal.signal(sig, lambda *_: stop.set())
            for sig in (signal.SIGINT, signal.SIGTERM)
        }
        try:
            worker.run(stop)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return worker.analyses_posted
