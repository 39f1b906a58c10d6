"""Table II: held-out classification accuracy of carts trained on each reward choice.

Four DDPG runs differ only in Algorithm 1's weights (:class:`scancloud.rewards.RewardWeights`):
the amplitude reward alone, the classification confidence alone, the RoI reward alone, and
all three (the shipped weights). Everything else is the shipped training configuration at
the protocol's sizes, with the shipped classifier, the same seed and the same
demonstrations. Each trained actor then surveys held-out scenes of each medium (seeds no
training run drew; :func:`scancloud.survey_eval.held_out_seeds`); its accuracy is the share of
scenes whose last analysis named the true class. The lawnmower surveys the same scenes as a
reference row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

from scancloud.env import EnvConfig
from scancloud.reproduction.convergence import medium_env
from scancloud.rewards import RewardWeights
from scancloud.survey_eval import evaluate_policies, held_out_seeds
from scancloud.survey_policies import ActorPolicy, LawnmowerPolicy, SurveyPolicy
from scancloud.survey_training import PAPER_ACTOR, train_survey_policy

REWARD_CHOICES: dict[str, tuple[float, float, float]] = {
    "amplitude": (1.0, 0.0, 0.0),
    "classification": (0.0, 1.0, 0.0),
    "roi": (0.0, 0.0, 1.0),
    "combined": (1.0, 1.0, 1.0),
}
"""Reward choice -> (w_amp, w_sc, w_roi), as the paper's rows ScanCloud-r^amp, -r^sc, -r^roi
and ScanCloud."""
LAWNMOWER = "lawnmower"
FINAL_EVAL_EPISODES = 4
LINE_SPACING_M = 0.25


@dataclass
class RewardChoiceResult:
    """Accuracy per reward choice (and the lawnmower) and medium, and the runs' returns."""

    accuracy: dict[str, dict[str, float]] = field(default_factory=dict)
    detection: dict[str, dict[str, float]] = field(default_factory=dict)
    scenes_per_medium: int = 0
    final_eval_return: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return {
            "accuracy": self.accuracy,
            "detection": self.detection,
            "scenes_per_medium": self.scenes_per_medium,
            "final_eval_return": self.final_eval_return,
        }


def weights_for(choice: str, base: RewardWeights) -> RewardWeights:
    """``base`` (its analysis period kept) with the weights of ``choice``."""
    w_amp, w_sc, w_roi = REWARD_CHOICES[choice]
    return replace(base, w_amp=w_amp, w_sc=w_sc, w_roi=w_roi)


def reward_choice_table(
    env_config: EnvConfig,
    media: tuple[str, ...],
    steps: int,
    heldout_scenes: int,
    seed: int,
    demo_steps: int,
    pretrain_updates: int,
    progress: Callable[[str], None] | None = None,
) -> RewardChoiceResult:
    """Train one cart per reward choice, then score all of them on the held-out scenes.

    Parameters
    ----------
    env_config : EnvConfig
        The training environment (its weights are replaced per choice).
    media : tuple of str
        Media of the held-out evaluation.
    steps : int
        Learning steps of each run.
    heldout_scenes : int
        Held-out scenes per medium.
    seed : int
        Seed of every run.
    demo_steps, pretrain_updates : int
        The runs' demonstrations and pre-training updates (each run is evaluated once, at
        its end, on training scenes: ``final_eval_return``).
    progress : callable, optional
        Called with a line of text after each run and each medium.

    Returns
    -------
    RewardChoiceResult
    """
    result = RewardChoiceResult(scenes_per_medium=heldout_scenes)
    policies: dict[str, SurveyPolicy] = {}
    for choice in REWARD_CHOICES:
        cfg = replace(env_config, weights=weights_for(choice, env_config.weights))
        history = train_survey_policy(
            steps,
            seed,
            cfg,
            eval_every=steps,
            eval_episodes=FINAL_EVAL_EPISODES,
            demo_steps=demo_steps,
            pretrain_updates=pretrain_updates,
            **PAPER_ACTOR,
        )
        policies[choice] = ActorPolicy(history.agent)
        result.final_eval_return[choice] = (
            history.eval_returns[-1] if history.eval_returns else float("nan")
        )
        if progress:
            progress(f"reward choice {choice}: trained ({history.steps} steps)")
    policies[LAWNMOWER] = LawnmowerPolicy(LINE_SPACING_M)
    seeds = held_out_seeds(heldout_scenes)
    test_config = replace(env_config, split="test")
    for medium in media:
        records = evaluate_policies(medium_env(test_config, medium), policies, seeds)
        for name in policies:
            rs = [r for r in records if r.policy == name]
            objects = [r for r in rs if r.label != "none"]
            result.accuracy.setdefault(name, {})[medium] = sum(r.correct for r in rs) / len(rs)
            result.detection.setdefault(name, {})[medium] = (
                sum(r.detected for r in objects) / len(objects) if objects else float("nan")
            )
        if progress:
            progress(f"held-out scenes of {medium}: scored")
    return result
