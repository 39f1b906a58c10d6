"""Untrained actors for the tests that serve or run one."""

from __future__ import annotations

from scancloud.ddpg import DDPGConfig
from scancloud.frontier import FrontierConfig
from scancloud.survey_training import FRONTIER_BASE


def residual_config(hidden: tuple[int, ...] = (64, 64)) -> DDPGConfig:
    """A small residual actor on the frontier survey, as the shipped one is (CPU): its
    headings are the survey's, its speed and stacks corrected by up to half their range."""
    return DDPGConfig(
        hidden=hidden,
        device="cpu",
        base_policy=FRONTIER_BASE,
        base_args=FrontierConfig().to_dict(),
        residual_scale=(0.0, 0.5, 0.5),
    )
