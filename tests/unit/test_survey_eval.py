"""Scoring survey policies: episodes, held-out seeds, the summary table."""

from __future__ import annotations

import json
import math
from functools import partial

import numpy as np
import pytest

from scancloud.env import EnvConfig, SurveyEnv
from scancloud.survey_eval import (
    EpisodeRecord,
    evaluate_in_processes,
    evaluate_policies,
    held_out_policies,
    held_out_seeds,
    run_episode,
    scene_seeds,
    summarise,
    validation_seeds,
)
from scancloud.survey_policies import LawnmowerPolicy, RandomWalkPolicy


def record(policy: str, seed: int, label: str, predicted: str, to_correct: float) -> EpisodeRecord:
    return EpisodeRecord(
        policy=policy,
        scene_seed=seed,
        medium="dry_sand",
        label=label,
        predicted=predicted,
        correct=label == predicted,
        detected=label != "none" and predicted != "none",
        ascans=1000,
        distance_m=50.0,
        ascans_to_correct=to_correct,
        distance_to_correct_m=to_correct / 20,
        shots=2000 if policy == "ddpg" else 1000,
        shots_to_correct=to_correct * (2 if policy == "ddpg" else 1),
        steps=100,
        episode_return=1.0,
    )


def test_held_out_seeds_are_the_test_split() -> None:
    assert held_out_seeds(4) == [0, 5, 10, 15]
    assert held_out_seeds(2, start=6) == [10, 15]


def test_validation_seeds_are_training_seeds_from_their_start() -> None:
    assert validation_seeds(5) == [188, 189, 191, 192, 193]
    assert validation_seeds(2, start=4) == [4, 6]
    assert scene_seeds("validation", 3) == validation_seeds(3)
    assert scene_seeds("test", 3) == [0, 5, 10]
    with pytest.raises(ValueError, match="split must be one of"):
        scene_seeds("train", 3)


def test_summary_by_hand() -> None:
    nan = math.nan
    recs = [
        record("lawnmower", 0, "pipe", "pipe", 800),
        record("lawnmower", 5, "T", "X", nan),
        record("lawnmower", 10, "none", "none", 100),
        record("ddpg", 0, "pipe", "pipe", 400),
        record("ddpg", 5, "T", "T", 300),
        record("ddpg", 10, "none", "sphere", nan),
    ]
    s = summarise(recs)
    assert s["lawnmower"]["accuracy"] == pytest.approx(2 / 3)
    assert s["lawnmower"]["detection_rate"] == 1.0
    assert s["lawnmower"]["ascans_to_correct_median"] == 450
    assert s["ddpg"]["accuracy"] == pytest.approx(2 / 3)
    assert s["ddpg"]["ascans_to_correct_median"] == 350
    # only scene 0 was right for both: 400 / 800
    assert s["ddpg"]["ascans_to_correct_ratio_median"] == 0.5
    assert s["ddpg"]["paired_scenes"] == 1
    # the ddpg cart of these records stacks two: 800 shots against 800
    assert s["ddpg"]["shots_to_correct_median"] == 700
    assert s["ddpg"]["shots_to_correct_ratio_median"] == 1.0
    assert s["lawnmower"]["ascans_to_correct_ratio_median"] == 1.0


def test_policies_run_on_held_out_scenes_only() -> None:
    env = SurveyEnv(EnvConfig(max_steps=12, split="test"))
    recs = evaluate_policies(
        env, {"lawnmower": LawnmowerPolicy(), "random_walk": RandomWalkPolicy(1)}, [0, 5]
    )
    assert [(r.policy, r.scene_seed) for r in recs] == [
        ("lawnmower", 0),
        ("random_walk", 0),
        ("lawnmower", 5),
        ("random_walk", 5),
    ]
    per_step = round(max(env.cfg.speed_m_per_s) * env.cfg.step_s / env.cfg.trace_spacing_m)
    for r in recs:
        # at most a full-speed move's A-scans a step; none on a transit move
        assert 0 < r.steps <= 12 and 0 <= r.ascans <= per_step * r.steps
        assert r.ascans > 0 or r.policy == "random_walk"
        # the lawnmower stacks one, the random walk from one to eight
        assert r.ascans <= r.shots <= env.cfg.max_stacks * r.ascans
        assert r.shots == r.ascans or r.policy == "random_walk"
        if not math.isnan(r.ascans_to_correct):
            assert r.ascans_to_correct <= r.ascans
            assert r.ascans_to_correct <= r.shots_to_correct <= r.shots
    with pytest.raises(ValueError, match="training seed"):
        evaluate_policies(env, {"lawnmower": LawnmowerPolicy()}, [7])


def test_episode_records_the_first_correct_analysis() -> None:
    env = SurveyEnv(EnvConfig(max_steps=200, confidence_stop=2.0, split="test"))
    r = run_episode(env, LawnmowerPolicy(), "lawnmower", scene_seed=10)
    assert r.label == "box" and r.correct
    assert 0 < r.ascans_to_correct <= r.ascans
    assert r.distance_to_correct_m <= r.distance_m


def test_processes_give_the_serial_records_in_scene_order() -> None:
    setup = partial(held_out_policies, None, 0.25, EnvConfig(max_steps=12, split="test"))
    seeds = [0, 5, 10]
    env, policies = setup()
    assert list(policies) == ["lawnmower", "random_walk", "frontier"]
    serial = evaluate_policies(env, policies, seeds)
    counts: list[int] = []
    parallel = evaluate_in_processes(setup, seeds, workers=2, progress=counts.append)
    # NaN-safe comparison of every field, the random walk's headings included
    assert json.dumps([r.to_dict() for r in parallel]) == json.dumps([r.to_dict() for r in serial])
    assert counts[-1] == len(serial) == 9
    with pytest.raises(ValueError, match="training seed"):
        evaluate_in_processes(setup, [0, 3], workers=2)
    with pytest.raises(ValueError, match="workers"):
        evaluate_in_processes(setup, seeds, workers=0)


def test_random_walk_depends_on_its_scene_not_on_the_episodes_before() -> None:
    env = SurveyEnv(EnvConfig(max_steps=5, split="test"))
    walk = RandomWalkPolicy(seed=2)

    def actions(scene_seed: int) -> np.ndarray:
        env.reset(seed=0, options={"scene_seed": scene_seed})
        walk.reset(env)
        return np.array([walk.act(env) for _ in range(3)])

    first = actions(5)
    actions(10)
    np.testing.assert_array_equal(actions(5), first)
    assert not np.array_equal(actions(10), first)


def test_held_out_policies_refuse_training_scenes() -> None:
    with pytest.raises(ValueError, match="split='test'"):
        held_out_policies(None, env_config=EnvConfig(split="train"))
    with pytest.raises(ValueError, match="split='train'"):
        held_out_policies(None, env_config=EnvConfig(split="test"), validation=True)


def test_validation_runs_on_training_scenes_and_refuses_held_out_ones() -> None:
    setup = partial(
        held_out_policies, None, 0.25, EnvConfig(max_steps=6, split="train"), validation=True
    )
    env, policies = setup()
    seeds = validation_seeds(2)
    recs = evaluate_policies(env, {"lawnmower": policies["lawnmower"]}, seeds)
    assert [r.scene_seed for r in recs] == seeds and all(r.steps == 6 for r in recs)
    with pytest.raises(ValueError, match="held-out seed, not a training one"):
        evaluate_policies(env, policies, [188, 190])
    with pytest.raises(ValueError, match="held-out seed, not a training one"):
        evaluate_in_processes(setup, [190], workers=2, split="train")
