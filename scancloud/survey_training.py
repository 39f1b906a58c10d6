"""DDPG on the adaptive survey: the configuration ``scancloud train`` and its bench use."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np

from scancloud.analysis import AnalysisConfig, ClassifierLike
from scancloud.ddpg import DDPGConfig, History, train
from scancloud.env import EnvConfig, SurveyEnv
from scancloud.survey_policies import FrontierPolicy, frontier_config

FRONTIER_BASE = "scancloud.frontier:frontier_survey"
"""The residual actor's base policy: :class:`scancloud.frontier.FrontierSurvey`."""

POLICY_CONFIG = DDPGConfig(
    hidden=(128, 128),
    actor_lr=1e-4,
    noise_sigma=0.1,
    learning_starts=0,
    train_freq=2,
    eval_every=2_500,
    eval_episodes=8,
    demo_steps=20_000,
    pretrain_updates=20_000,
    bc_weight=2.0,
    relabel=True,
    relabel_with_base=True,
    collect_chunk=50,
    base_policy=FRONTIER_BASE,
    residual_scale=(0.0, 0.5, 0.5),
)
"""DDPG on the survey: the paper's buffer (5e4) and minibatch (32); 128 x 128 networks (as
accurate on the validation scenes as 256 x 256, whose updates take half as long again; see
``docs/adaptive.md``); a residual actor on the
frontier survey (:data:`FRONTIER_BASE`) that leaves the heading to it and corrects speed and
stacks by up to half their range; learning from demonstrations of
:class:`~scancloud.survey_policies.FrontierPolicy` (20,000 steps, 20,000 pre-training updates,
then a Q-filtered behaviour-cloning term of weight 2, against Fujimoto and Gu's normalised Q
term, on the learner's states relabelled by the demonstrator, whose labels are the base's
actions stored with the transitions) in place of random warm-up steps; actor learning rate 1e-4;
exploration noise 0.1 of the half-range; evaluations (8 episodes) every 2,500 steps on training
scenes (held-out scenes are for ``scancloud evaluate`` alone). Chosen on 100 training scenes
among the runs listed in ``docs/adaptive.md``. Without demonstrations (``demo_steps=0``) a plain
actor learnt from random exploration alone never beat a random walk."""


PAPER_ACTOR: dict[str, object] = {
    "base_policy": "",
    "relabel_with_base": False,
    "bc_weight": 0.4,
    "actor_lr": 1e-3,
    "hidden": (256, 256),
}
"""Overrides of :data:`POLICY_CONFIG` that give the paper's actor, a plain MLP (no residual
base), with the behaviour cloning it was trained with before the residual actor; the
reproduction (:mod:`scancloud.reproduction`) trains this one, with the 256 x 256 networks its
report was made with."""


def train_survey_policy(
    steps: int,
    seed: int,
    env_config: EnvConfig | None = None,
    progress: Callable[[History], None] | None = None,
    best_path: str | Path | None = None,
    classifier: ClassifierLike | None = None,
    analysis: AnalysisConfig | None = None,
    base_stacks: int = 1,
    **overrides: object,
) -> History:
    """Train DDPG on :class:`~scancloud.env.SurveyEnv` (training scene seeds only).

    Parameters
    ----------
    steps : int
        Environment steps.
    seed : int
        Seed of the whole run (:func:`scancloud.ddpg.train` draws every seed from it).
    env_config : EnvConfig, optional
        The environment (its defaults when None).
    progress : callable, optional
        Called with the history after each evaluation.
    best_path : str or pathlib.Path, optional
        Where to keep the actor of the best evaluation (:func:`scancloud.ddpg.train`).
    classifier, analysis : ClassifierLike, AnalysisConfig, optional
        What the periodic analysis classifies with (:class:`~scancloud.env.SurveyEnv`; the
        shipped classifier when None).
    base_stacks : int
        The frontier survey's stack count, as the residual actor's base and as the
        demonstrator (with the default :data:`FRONTIER_BASE` and no ``base_args``).
    **overrides
        Fields of :data:`POLICY_CONFIG` to change.

    Returns
    -------
    History
        With the trained agent in ``history.agent``.
    """
    cfg = DDPGConfig(**{**asdict(POLICY_CONFIG), "total_steps": steps, **overrides})
    env_config = env_config or EnvConfig()
    if env_config.split != "train":
        raise ValueError("DDPG trains on the training scenes only (split='train')")
    make_env = partial(SurveyEnv, env_config, classifier, analysis)
    env, eval_env = make_env(), make_env()
    if cfg.base_policy == FRONTIER_BASE and not cfg.base_args:
        cfg = replace(cfg, base_args=frontier_config(env, stacks=base_stacks).to_dict())
    return train(
        cfg,
        env,
        np.random.default_rng(seed),
        eval_env=eval_env,
        progress=progress,
        best_path=best_path,
        demonstrator=partial(frontier_demonstrator, stacks=base_stacks),
        env_factory=make_env,
    )


def frontier_demonstrator(env: gym.Env, stacks: int = 1) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> action`` of :class:`~scancloud.survey_policies.FrontierPolicy` (of ``stacks``
    stacks) in ``env`` (module level, so that :func:`scancloud.ddpg.train` can send it, or a
    :func:`functools.partial` of it, to its child process)."""
    survey = env.unwrapped
    if not isinstance(survey, SurveyEnv):
        raise TypeError(f"the frontier survey steers a SurveyEnv, not {type(survey).__name__}")
    teacher = FrontierPolicy(stacks=stacks)
    return partial(teacher.act, survey)
