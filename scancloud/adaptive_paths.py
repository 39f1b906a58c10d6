"""Paths of the frontier survey over given scenes: the trajectories an adaptive cart drives.

The classifier learns from lawnmower clouds; the adaptive cart's clouds differ. The frontier
survey (:mod:`scancloud.frontier`) covers a few cells around the echoes in lines along x, the
lines of a cell's row in the order its score picks them, and stops wherever the survey
settles. :func:`frontier_path` drives the survey through :class:`scancloud.env.SurveyEnv` over
a scene for a number of steps and returns where it recorded, so that
:mod:`scancloud.shape_data` can survey the scene along that path as it surveys the
lawnmower's (``DataConfig.frontier_share``). The environment's recording rule holds
(:func:`scancloud.env.on_survey_line`): its moves along y between lines and rows record
nothing. (Before that rule they recorded, and lines across the survey lines, which no
lawnmower cloud holds, misled the classifier: ``docs/adaptive.md``.)
"""

from __future__ import annotations

import functools

import numpy as np

from scancloud.env import EnvConfig, SurveyEnv
from scancloud.rewards import RewardWeights
from scancloud.scene import Scene
from scancloud.survey_policies import FrontierPolicy
from scancloud.trajectory import Trajectory


@functools.cache
def _path_env(max_steps: int) -> SurveyEnv:
    """An environment that never analyses (the frontier survey reads no analysis)."""
    weights = RewardWeights(interval=max_steps + 1)
    return SurveyEnv(EnvConfig(max_steps=max_steps, weights=weights))


def frontier_path(scene: Scene, steps: int, rng: np.random.Generator) -> Trajectory:
    """Where the frontier survey records over ``scene`` in its first ``steps`` steps.

    Parameters
    ----------
    scene : Scene
        The scene surveyed (its area bounds the cart).
    steps : int
        Steps of the survey (fewer when the battery runs out first), >= 1.
    rng : numpy.random.Generator
        Draws the seed of the episode: the cart's start on the area's edge and the receiver
        noise the survey's picks (hence its path) see.

    Returns
    -------
    Trajectory
        Every A-scan position of the survey in recording order, with the heading of its move.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    env = _path_env(max(200, steps))
    obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"scene": scene})
    policy = FrontierPolicy()
    policy.reset(env)
    headings: list[np.ndarray] = []
    for _ in range(steps):
        before = env.trace_positions().shape[0]
        obs, _, terminated, truncated, _ = env.step(policy.act(env, obs))
        headings.append(np.full(env.trace_positions().shape[0] - before, env.heading))
        if terminated or truncated:
            break
    xy = env.trace_positions()
    return Trajectory(xy[:, 0].copy(), xy[:, 1].copy(), np.concatenate(headings))
