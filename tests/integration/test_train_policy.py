"""``scancloud train`` and ``scancloud evaluate`` as a user runs them (short runs)."""

from __future__ import annotations

import json

import numpy as np
import torch

from scancloud.ddpg import DDPGAgent
from scancloud.env import TEST_SEED_STRIDE, SurveyEnv, decode_action
from scancloud.survey_eval import VALIDATION_START
from scancloud.survey_training import FRONTIER_BASE
from tests.conftest import run_cli


def test_train_then_evaluate(tmp_path) -> None:
    actor, reports = tmp_path / "policy.pt", tmp_path / "results"
    run_cli(
        "train",
        "--steps",
        "400",
        "--seed",
        "3",
        "--demo-steps",
        "300",
        "--pretrain",
        "50",
        "--base-stacks",
        "2",
        "--out",
        str(actor),
        "--report-dir",
        str(reports),
    )
    agent = DDPGAgent.load(actor, device="cpu", actor_only=True)
    env = SurveyEnv()
    assert agent.observation_space.shape == env.observation_space.shape
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(agent.act(obs))
    figures = json.loads((reports / "policy_training.json").read_text())
    assert figures["episode_steps"] and figures["episode_steps"][-1] <= 400
    assert figures["eval_steps"] == [400]
    assert (reports / "policy_returns.png").stat().st_size > 1000
    text = (reports / "policy_training.md").read_text()
    assert (
        "scancloud train --steps 400 --seed 3 --demo-steps 300 --pretrain 50 --base-stacks 2"
        in (text)
    )
    assert len(figures["demo_returns"]) >= 2 and len(figures["pretrain_bc_losses"]) == 10
    # the shipped configuration's residual actor: the heading is the frontier survey's
    assert agent.cfg.base_policy == FRONTIER_BASE and agent.cfg.residual_scale[0] == 0.0
    assert "at most 0 (heading), 0.5 (speed), 0.5 (stacks) of the action's half-range" in text
    # the base (and demonstrator) of --base-stacks 2 stacks two on every A-scan
    assert agent.cfg.base_args["stacks"] == 2 and "2 stack(s) an A-scan" in text
    base = agent.actor.base(torch.as_tensor(obs).unsqueeze(0))[0].numpy()
    assert decode_action(base, env.cfg)[2] == 2

    report = tmp_path / "evaluation.md"
    out = run_cli("evaluate", "--scenes", "2", "--checkpoint", str(actor), "--report", str(report))
    assert "of the lawnmower's A-scans to a correct class" in out.stdout
    data = json.loads(report.with_suffix(".json").read_text())
    assert set(data["summary"]) == {"ddpg", "lawnmower", "random_walk", "frontier"}
    assert len(data["episodes"]) == 8
    assert all(e["scene_seed"] % TEST_SEED_STRIDE == 0 for e in data["episodes"])
    assert np.isfinite(data["summary"]["lawnmower"]["accuracy"])
    # the lawnmower stacks one: its shots are its A-scans
    for e in data["episodes"]:
        assert e["shots"] >= e["ascans"] and (
            e["policy"] != "lawnmower" or e["shots"] == e["ascans"]
        )
    assert "held-out evaluation" in report.read_text().lower()

    # validation scenes, for choosing between carts: training-split seeds, a report of its own
    report = tmp_path / "validation.md"
    out = run_cli(
        "evaluate",
        "--scenes",
        "1",
        "--validation",
        "--checkpoint",
        str(actor),
        "--report",
        str(report),
    )
    data = json.loads(report.with_suffix(".json").read_text())
    assert data["split"] == "validation" and len(data["episodes"]) == 4
    assert all(e["scene_seed"] == VALIDATION_START for e in data["episodes"])
    assert "validation evaluation" in report.read_text().lower()


def test_evaluate_without_an_actor_says_how_to_make_one(tmp_path) -> None:
    out = run_cli("evaluate", "--checkpoint", str(tmp_path / "x.pt"), timeout_s=120, expect=1)
    assert "scancloud train" in out.stdout
