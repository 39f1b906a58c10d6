"""DDPG on the adaptive survey: the configuration ``scancloud train`` and its bench use."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from scancloud.ddpg import DDPGConfig, History, train
from scancloud.env import EnvConfig, SurveyEnv

POLICY_CONFIG = DDPGConfig(
    hidden=(256, 256),
    noise_sigma=0.2,
    learning_starts=2_000,
    eval_every=2_500,
    eval_episodes=8,
)
"""DDPG on the survey: the paper's buffer (5e4) and minibatch (32), wider exploration than on
Pendulum (the heading spans the whole circle), evaluations (8 episodes) every 2,500 steps on
training scenes (held-out scenes are for ``scancloud evaluate`` alone)."""


def train_survey_policy(
    steps: int,
    seed: int,
    env_config: EnvConfig | None = None,
    progress: Callable[[History], None] | None = None,
    best_path: str | Path | None = None,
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
    env, eval_env = SurveyEnv(env_config), SurveyEnv(env_config)
    return train(
        cfg,
        env,
        np.random.default_rng(seed),
        eval_env=eval_env,
        progress=progress,
        best_path=best_path,
    )
