"""Table III: DDPG training steps until the evaluation return settles, per grid side and medium.

For each grid side ``m`` one DDPG run (:func:`scancloud.survey_training.train_survey_policy`,
the shipped configuration with the protocol's sizes) trains on scenes of every medium, its
periodic analysis classifying with the Fig. 6 classifier of that ``m``. After every
``eval_every`` learning steps the actor is evaluated, without exploration noise, on the same
``eval_episodes`` training scenes of each medium. The steps to convergence of a medium are the
settling step of its evaluation curve (:func:`settling_step`). Steps count learning steps
after the demonstrations and behaviour-cloning pre-training, which every run shares.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from scancloud.analysis import AnalysisConfig, ClassifierLike
from scancloud.ddpg import History, evaluate_policy
from scancloud.env import EnvConfig, SurveyEnv
from scancloud.survey_training import PAPER_ACTOR, train_survey_policy

SMOOTH_EVALS = 3
"""Evaluations in the trailing mean that smooths a curve before its settling step."""
BAND_SHARE = 0.1
"""A curve has settled once it stays within this share of its range from its final value."""


def settling_step(
    steps: list[int] | np.ndarray,
    returns: list[float] | np.ndarray,
    band_share: float = BAND_SHARE,
    window: int = SMOOTH_EVALS,
) -> tuple[int, bool]:
    """First step after which the smoothed curve stays near its final value.

    The curve is smoothed by a trailing mean over ``window`` evaluations (fewer at its start);
    its final value ``F`` is the last smoothed value and its band ``band_share`` times the
    smoothed curve's range. The settling step is the first ``steps[k]`` with every smoothed
    value from ``k`` on within the band of ``F``.

    Parameters
    ----------
    steps : array_like of int, shape (k,)
        Training steps of the evaluations, increasing.
    returns : array_like of float, shape (k,)
        Mean evaluation return at each.
    band_share : float
        Width of the band as a share of the smoothed range.
    window : int
        Evaluations in the trailing mean.

    Returns
    -------
    step : int
        The settling step.
    settled : bool
        Whether the curve settled before its last two evaluations (else the run was too
        short to say and ``step`` is a lower bound).

    Examples
    --------
    >>> settling_step([1, 2, 3, 4, 5, 6], [0, 0, 10, 10, 10, 10], window=1)
    (3, True)
    """
    s = np.asarray(steps, np.int64)
    r = np.asarray(returns, np.float64)
    if s.ndim != 1 or s.shape != r.shape or s.size == 0:
        raise ValueError("steps and returns must be 1-D, of the same non-zero length")
    if window < 1 or band_share < 0:
        raise ValueError("window must be >= 1 and band_share >= 0")
    csum = np.concatenate([[0.0], np.cumsum(r)])
    lo = np.maximum(np.arange(r.size) + 1 - window, 0)
    smooth = (csum[1:] - csum[lo]) / (np.arange(r.size) + 1 - lo)
    band = band_share * float(smooth.max() - smooth.min())
    outside = np.abs(smooth - smooth[-1]) > band + 1e-12
    k = int(np.flatnonzero(outside)[-1]) + 1 if outside.any() else 0
    return int(s[k]), k < s.size - 2


@dataclass
class ConvergenceRun:
    """One grid side's run: per-medium evaluation curves and settling steps."""

    m: int
    steps: list[int] = field(default_factory=list)
    returns: dict[str, list[float]] = field(default_factory=dict)
    settling: dict[str, int] = field(default_factory=dict)
    settled: dict[str, bool] = field(default_factory=dict)
    demo_steps: int = 0
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return {
            "m": self.m,
            "steps": self.steps,
            "returns": self.returns,
            "settling": self.settling,
            "settled": self.settled,
            "demo_steps": self.demo_steps,
            "wall_s": self.wall_s,
        }


def medium_env(config: EnvConfig, medium: str, **kwargs: object) -> SurveyEnv:
    """``config``'s environment with scenes of ``medium`` only."""
    return SurveyEnv(replace(config, scenes=replace(config.scenes, media=(medium,))), **kwargs)


def convergence_run(
    m: int,
    classifier: ClassifierLike,
    analysis: AnalysisConfig,
    media: tuple[str, ...],
    env_config: EnvConfig,
    steps: int,
    eval_every: int,
    eval_episodes: int,
    seed: int,
    demo_steps: int,
    pretrain_updates: int,
    progress: Callable[[str], None] | None = None,
) -> ConvergenceRun:
    """Train one DDPG cart with the ``m`` classifier; evaluate it per medium as it learns.

    Parameters
    ----------
    m : int
        The grid side (for the record).
    classifier, analysis : ClassifierLike, AnalysisConfig
        What the periodic analysis classifies with.
    media : tuple of str
        Media evaluated (training draws from every medium of ``env_config``).
    env_config : EnvConfig
        The environment (training split).
    steps, eval_every, eval_episodes : int
        Learning steps; steps between evaluations; episodes per medium in each.
    seed : int
        Seed of the run; every evaluation replays the episodes of seed ``seed``.
    demo_steps, pretrain_updates : int
        Demonstrations and pre-training before learning.
    progress : callable, optional
        Called with a line of text after each evaluation.

    Returns
    -------
    ConvergenceRun
    """
    run = ConvergenceRun(m, returns={md: [] for md in media}, demo_steps=demo_steps)
    envs = {
        md: medium_env(env_config, md, classifier=classifier, analysis=analysis) for md in media
    }

    def on_eval(history: History) -> None:
        run.steps.append(history.steps)
        for md, env in envs.items():
            ret = evaluate_policy(history.agent, env, eval_episodes, seed)
            run.returns[md].append(float(ret.mean()))
        if progress:
            last = ", ".join(f"{md} {v[-1]:.1f}" for md, v in run.returns.items())
            progress(f"m = {m}, step {history.steps}: evaluation return {last}")

    started = time.perf_counter()
    train_survey_policy(
        steps,
        seed,
        env_config,
        progress=on_eval,
        classifier=classifier,
        analysis=analysis,
        eval_every=eval_every,
        eval_episodes=0,
        demo_steps=demo_steps,
        pretrain_updates=pretrain_updates,
        **PAPER_ACTOR,
    )
    run.wall_s = time.perf_counter() - started
    for md, curve in run.returns.items():
        run.settling[md], run.settled[md] = settling_step(run.steps, curve)
    return run
