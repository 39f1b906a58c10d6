"""Score survey policies on held-out scenes: detection, accuracy, A-scans to a correct class.

:func:`run_episode` drives one :class:`~scancloud.env.SurveyEnv` episode with a policy and
records when the periodic analysis first named the scene's true class; :func:`evaluate_policies`
runs every policy on the same held-out scene seeds (``split="test"``: seeds no training run
drew) and :func:`summarise` makes the table ``scancloud evaluate`` prints.

Definitions (per episode; object scenes are those with a buried object):

* *detected*: an object scene whose last analysis named an object (any class but ``none``);
* *correct*: the last analysis named the scene's true class (``none`` for an empty scene);
* *A-scans to correct*: A-scans recorded when an analysis first named the true class (NaN
  when none did); likewise the distance driven.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from scancloud.env import SurveyEnv, is_test_seed
from scancloud.survey_policies import SurveyPolicy


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode's outcome (see the module docstring)."""

    policy: str
    scene_seed: int
    medium: str
    label: str
    predicted: str | None
    correct: bool
    detected: bool
    ascans: int
    distance_m: float
    ascans_to_correct: float
    distance_to_correct_m: float
    steps: int
    episode_return: float

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return asdict(self)


def run_episode(
    env: SurveyEnv, policy: SurveyPolicy, name: str, scene_seed: int, seed: int = 0
) -> EpisodeRecord:
    """Run ``policy`` on the scene of ``scene_seed`` until the episode ends.

    Parameters
    ----------
    env : SurveyEnv
        The environment (its configuration fixes the step limit, analysis period, early end).
    policy : SurveyPolicy
        What chooses each action.
    name : str
        The policy's name in the record.
    scene_seed : int
        The scene.
    seed : int
        Seed of the episode's receiver noise and start position.

    Returns
    -------
    EpisodeRecord
    """
    obs, info = env.reset(seed=seed, options={"scene_seed": scene_seed})
    policy.reset(env)
    first_ascans = first_distance = math.nan
    total = 0.0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.act(env, obs))
        total += reward
        done = terminated or truncated
        if info["analysed"] and info["class_correct"] and math.isnan(first_ascans):
            first_ascans, first_distance = float(info["ascans"]), float(info["distance_m"])
    label = info["label"]
    return EpisodeRecord(
        policy=name,
        scene_seed=scene_seed,
        medium=info["medium"],
        label=label,
        predicted=info["predicted"],
        correct=bool(info["class_correct"]),
        detected=label != "none" and info["predicted"] not in (None, "none"),
        ascans=int(info["ascans"]),
        distance_m=float(info["distance_m"]),
        ascans_to_correct=first_ascans,
        distance_to_correct_m=first_distance,
        steps=int(info["steps"]),
        episode_return=total,
    )


def held_out_seeds(n: int, start: int = 0) -> list[int]:
    """The first ``n`` held-out scene seeds from ``start`` (multiples of the test stride)."""
    seeds, s = [], start
    while len(seeds) < n:
        if is_test_seed(s):
            seeds.append(s)
        s += 1
    return seeds


def evaluate_policies(
    env: SurveyEnv,
    policies: Mapping[str, SurveyPolicy],
    scene_seeds: Iterable[int],
    progress: Callable[[int], None] | None = None,
) -> list[EpisodeRecord]:
    """Every policy on every scene (same noise seed per scene), in scene order.

    Raises
    ------
    ValueError
        When a scene seed is not a held-out one.
    """
    records = []
    for k, scene_seed in enumerate(scene_seeds):
        if not is_test_seed(scene_seed):
            raise ValueError(f"scene seed {scene_seed} is a training seed, not a held-out one")
        for name, policy in policies.items():
            records.append(run_episode(env, policy, name, scene_seed, seed=k))
            if progress:
                progress(len(records))
    return records


def _median(values: list[float]) -> float:
    v = np.asarray([x for x in values if not math.isnan(x)], np.float64)
    return float(np.median(v)) if v.size else math.nan


def summarise(records: list[EpisodeRecord], reference: str = "lawnmower") -> dict[str, dict]:
    """Per policy: episodes, detection rate, accuracy, medians to a correct class, and the
    paired ratio of A-scans to a correct class against ``reference`` (scenes both got right).
    """
    by_policy: dict[str, list[EpisodeRecord]] = {}
    for r in records:
        by_policy.setdefault(r.policy, []).append(r)
    ref = {r.scene_seed: r for r in by_policy.get(reference, [])}
    out = {}
    for name, rs in by_policy.items():
        objects = [r for r in rs if r.label != "none"]
        paired = [
            r.ascans_to_correct / ref[r.scene_seed].ascans_to_correct
            for r in rs
            if r.scene_seed in ref
            and not math.isnan(r.ascans_to_correct)
            and not math.isnan(ref[r.scene_seed].ascans_to_correct)
        ]
        out[name] = {
            "episodes": len(rs),
            "detection_rate": float(np.mean([r.detected for r in objects]))
            if objects
            else math.nan,
            "accuracy": float(np.mean([r.correct for r in rs])),
            "ascans_median": _median([float(r.ascans) for r in rs]),
            "ascans_to_correct_median": _median([r.ascans_to_correct for r in rs]),
            "distance_to_correct_median_m": _median([r.distance_to_correct_m for r in rs]),
            "ascans_to_correct_ratio_median": _median(paired),
            "paired_scenes": len(paired),
        }
    return out
