"""The frontier survey: its choice of cell on tiny maps, its lawnmower lines in the env, its
batched form, and the residual actor built on it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from scancloud.ddpg import DDPGAgent, DDPGConfig, Transitions
from scancloud.env import EnvConfig, SurveyEnv, decode_action
from scancloud.frontier import FrontierSurvey
from scancloud.observation import ObservationConfig, observation_layout, observation_size
from scancloud.survey_policies import FrontierPolicy, frontier_config, frontier_target
from scancloud.survey_training import FRONTIER_BASE, POLICY_CONFIG

CFG = ObservationConfig(map_cells=4)
LAY = observation_layout(CFG)


def observation(x: float, y: float, coverage=None, level=None) -> np.ndarray:
    obs = np.zeros(observation_size(CFG), np.float32)
    obs[LAY["cart"].start : LAY["cart"].start + 4] = [x, y, 1.0, 0.0]
    if coverage is not None:
        obs[LAY["coverage"]] = np.asarray(coverage, np.float32).ravel()
    if level is not None:
        obs[LAY["map_amplitude"]] = np.asarray(level, np.float32).ravel()
    return obs


def test_nothing_seen_heads_for_the_nearest_cell() -> None:
    assert frontier_target(observation(-0.9, -0.9), CFG) == (-0.75, -0.75)
    assert frontier_target(observation(0.6, -0.1), CFG) == (0.75, -0.25)


def test_an_echo_draws_the_survey_to_its_uncovered_neighbours() -> None:
    coverage = np.zeros((4, 4))
    level = np.zeros((4, 4))
    coverage[0, :] = 1.0  # the first row (y = -0.75) was surveyed
    level[0, :] = 0.2  # clutter
    level[0, 3] = 0.9  # an echo under the cell at x = 0.75
    # the cart sits at the row's left end: the empty cell above it is nearest, but the cells
    # beside the echo come first
    assert frontier_target(observation(-0.9, -0.75, coverage, level), CFG) in {
        (0.25, -0.25),
        (0.75, -0.25),
    }
    # without the echo, the nearest uncovered cell
    level[0, 3] = 0.2
    assert frontier_target(observation(-0.9, -0.75, coverage, level), CFG) == (-0.75, -0.25)


def test_covered_cells_are_never_chosen_while_others_remain() -> None:
    coverage = np.ones((4, 4))
    coverage[3, 0] = 0.0
    assert frontier_target(observation(0.9, -0.9, coverage), CFG) == (-0.75, 0.75)


def test_the_frontier_survey_drives_lawnmower_lines() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    policy = FrontierPolicy()
    obs, _ = env.reset(seed=0, options={"scene_seed": 5})
    policy.reset(env)
    headings = []
    along_x_y = []
    for _ in range(60):
        action = policy.act(env, obs)
        heading, _, stacks = decode_action(action, env.cfg)
        before = env.xy
        obs, _, terminated, truncated, _ = env.step(action)
        headings.append(heading)
        if abs(math.sin(heading)) < 1e-6 and math.dist(before, env.xy) > 0:
            along_x_y.append(env.xy[1])
        assert stacks == 1
        if terminated or truncated:
            break
    # every move is along x or along y
    assert all(min(abs(math.sin(h)), abs(math.cos(h))) < 1e-6 for h in headings)
    # the moves along x lie on the 0.25 m lines (line centres at 0.125 + k 0.25, within 5 cm)
    offsets = (np.asarray(along_x_y) - 0.125) / 0.25
    assert len(offsets) > 20 and np.all(np.abs(offsets - np.round(offsets)) * 0.25 <= 0.05 + 1e-9)


def test_a_stacking_frontier_survey_moves_as_the_one_stack_survey_with_its_stacks() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    one, two = FrontierPolicy(), FrontierPolicy(stacks=2)
    obs, _ = env.reset(seed=0, options={"scene_seed": 5})
    one.reset(env)
    two.reset(env)
    for _ in range(30):
        a1, a2 = one.act(env, obs), two.act(env, obs)
        np.testing.assert_array_equal(a1[:2], a2[:2])
        assert decode_action(a1, env.cfg)[2] == 1 and decode_action(a2, env.cfg)[2] == 2
        obs, _, terminated, truncated, info = env.step(a2)
        if terminated or truncated:
            break
    # a two-stack A-scan is two shots (scancloud.env's battery and info)
    assert info["ascans"] > 0 and info["shots"] == 2 * info["ascans"]
    with pytest.raises(ValueError, match=r"stacks must be in 1 \.\. 8"):
        FrontierSurvey(replace(frontier_config(env), stacks=9))


def test_the_batched_survey_acts_as_the_policy_does_one_step_at_a_time() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    policy = FrontierPolicy()
    obs, _ = env.reset(seed=1, options={"scene_seed": 10})
    policy.reset(env)
    observations, actions = [], []
    rng = np.random.default_rng(0)
    for _ in range(80):
        action = policy.act(env, obs)
        observations.append(obs)
        actions.append(action)
        # every fourth move a random one, so that the survey also meets states it would avoid
        step = rng.uniform(-1, 1, 3).astype(np.float32) if len(actions) % 4 == 0 else action
        obs, _, terminated, truncated, _ = env.step(step)
        if terminated or truncated:
            break
    survey = FrontierSurvey(frontier_config(env))
    with torch.no_grad():
        batched = survey(torch.as_tensor(np.array(observations))).numpy()
    np.testing.assert_array_equal(batched, np.array(actions))


def test_a_residual_actor_on_the_frontier_base_is_the_survey_plus_its_correction() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    obs, _ = env.reset(seed=0, options={"scene_seed": 15})
    cfg = DDPGConfig(
        hidden=(16,),
        device="cpu",
        base_policy=FRONTIER_BASE,
        base_args=frontier_config(env).to_dict(),
        residual_scale=0.5,
    )
    agent = DDPGAgent(cfg, env.observation_space, env.action_space, seed=0, actor_only=True)
    last = agent.actor.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.tensor([0.2, 0.0, 0.4]))
    policy = FrontierPolicy()
    policy.reset(env)
    for _ in range(30):
        expected = policy.act(env, obs) + 0.5 * np.tanh([0.2, 0.0, 0.4])
        np.testing.assert_allclose(agent.act(obs), np.clip(expected, -1, 1), atol=1e-6)
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        if terminated or truncated:
            break


def test_the_base_computed_once_learns_as_per_batch_calls_would() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    env.reset(seed=0, options={"scene_seed": 20})
    cfg = replace(
        POLICY_CONFIG, hidden=(32, 32), device="cpu", base_args=frontier_config(env).to_dict()
    )
    rng = np.random.default_rng(0)
    low, high = env.observation_space.low, env.observation_space.high

    def batch(n: int) -> Transitions:
        return Transitions(
            rng.uniform(low, high, (n, low.size)).astype(np.float32),
            rng.uniform(-1, 1, (n, 3)).astype(np.float32),
            rng.normal(size=n).astype(np.float32),
            rng.uniform(low, high, (n, low.size)).astype(np.float32),
            np.zeros(n, np.float32),
        )

    one_call, per_batch, before = (
        DDPGAgent(cfg, env.observation_space, env.action_space, seed=1) for _ in range(3)
    )
    # no base given: each forward pass calls the base itself
    per_batch.base_actions = lambda draws: [(None, None, None)] * len(draws)
    draws = [(batch(16), batch(16), batch(16)) for _ in range(10)]
    draws += [(batch(16), None, None)]  # no demonstrations: the base of the batch alone
    bases = before.base_actions(draws)  # every update's base in one call, before any update
    for (b, d, labels), base in zip(draws, bases, strict=True):
        out = one_call.update(b, d, labels=labels)
        assert out == per_batch.update(b, d, labels=labels)
        assert out == before.update(b, d, labels=labels, base_actions=base)
    for agent in (per_batch, before):
        for p, q in zip(one_call.actor.parameters(), agent.actor.parameters(), strict=True):
            assert torch.equal(p, q)
