"""DDPG: replay buffer, soft update, actor bounds, acting, checkpoints, seeding, learning."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from scancloud.ddpg import (
    Actor,
    DDPGAgent,
    DDPGConfig,
    ReplayBuffer,
    Transitions,
    evaluate_policy,
    resolve_device,
    soft_update,
    train,
)

SMALL = DDPGConfig(
    hidden=(32, 32),
    total_steps=600,
    learning_starts=200,
    eval_every=300,
    eval_episodes=1,
    device="cpu",
)


class TargetActionEnv(gym.Env):
    """One-step episodes with reward -(a - target)^2: the optimal action is ``target``."""

    def __init__(self, target: float = 0.6) -> None:
        self.target = target
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action):
        reward = -float((action[0] - self.target) ** 2)
        return self._obs(), reward, True, False, {}

    def _obs(self) -> np.ndarray:
        return self.np_random.uniform(-1.0, 1.0, 2).astype(np.float32)


def pendulum_agent(seed: int = 0, **kw) -> DDPGAgent:
    env = gym.make("Pendulum-v1")
    return DDPGAgent(replace(SMALL, **kw), env.observation_space, env.action_space, seed=seed)


def test_replay_buffer_wraps_and_samples_shapes() -> None:
    buf = ReplayBuffer(3, obs_dim=2, action_dim=1)
    for i in range(5):
        buf.add(np.full(2, i), np.array([i]), float(i), np.full(2, i + 1), terminated=i == 4)
    assert len(buf) == 3 and buf.pos == 2
    # slots 0, 1 were overwritten by transitions 3, 4; slot 2 still holds transition 2
    np.testing.assert_array_equal(buf.obs[:, 0], [3, 4, 2])
    np.testing.assert_array_equal(buf.rewards, [3, 4, 2])
    np.testing.assert_array_equal(buf.terminated, [0, 1, 0])
    batch = buf.sample(7, np.random.default_rng(0))
    assert batch.obs.shape == (7, 2) and batch.next_obs.shape == (7, 2)
    assert batch.actions.shape == (7, 1) and batch.rewards.shape == (7,)
    assert batch.terminated.shape == (7,) and batch.obs.dtype == np.float32
    assert set(batch.rewards) <= {2.0, 3.0, 4.0}
    np.testing.assert_array_equal(batch.next_obs[:, 0], batch.obs[:, 0] + 1)
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(2, 1, 1).sample(1, np.random.default_rng(0))


def _filled(value: float) -> nn.Linear:
    layer = nn.Linear(2, 1)
    nn.init.constant_(layer.weight, value)
    nn.init.constant_(layer.bias, value)
    return layer


@pytest.mark.parametrize(("tau", "expected"), [(1.0, 3.0), (0.0, 1.0), (0.5, 2.0), (0.25, 1.5)])
def test_soft_update(tau: float, expected: float) -> None:
    target, source = _filled(1.0), _filled(3.0)
    soft_update(target, source, tau)
    for p in target.parameters():
        torch.testing.assert_close(p, torch.full_like(p, expected))
    for p in source.parameters():
        torch.testing.assert_close(p, torch.full_like(p, 3.0))


def test_actor_output_within_asymmetric_bounds() -> None:
    low, high = np.array([-2.0, 0.0]), np.array([2.0, 5.0])
    torch.manual_seed(0)
    actor = Actor(3, low, high, hidden=(16,))
    with torch.no_grad():
        nn.init.normal_(actor.net[-1].weight, std=10.0)  # saturate the tanh
        a = actor(torch.randn(2000, 3) * 100).numpy()
    assert np.all(a >= low - 1e-6) and np.all(a <= high + 1e-6)
    assert a[:, 1].min() < 0.1 and a[:, 1].max() > 4.9  # reaches both ends


def test_act_deterministic_without_exploration_noisy_with() -> None:
    agent = pendulum_agent()
    obs = np.array([0.3, -0.9, 1.5], np.float32)
    a0, a1 = agent.act(obs), agent.act(obs)
    np.testing.assert_array_equal(a0, a1)
    assert a0.shape == (1,) and a0.dtype == np.float32
    rng = np.random.default_rng(0)
    noisy = np.array([agent.act(obs, explore=True, rng=rng) for _ in range(50)])
    assert np.all(noisy != a0) and np.unique(noisy).size == 50
    assert np.all(np.abs(noisy) <= 2.0)
    assert abs(float(noisy.std()) - 0.1 * 2.0) < 0.08  # sigma 0.1 of the half-range 2
    with pytest.raises(ValueError, match="rng"):
        agent.act(obs, explore=True)


def test_update_targets_bootstrap_only_when_not_terminated() -> None:
    agent = pendulum_agent(gamma=0.9)
    rng = np.random.default_rng(1)
    obs, next_obs = rng.normal(size=(2, 8, 3)).astype(np.float32)
    actions = rng.uniform(-2, 2, (8, 1)).astype(np.float32)
    rewards = rng.normal(size=8).astype(np.float32)
    terminated = np.array([1, 0] * 4, np.float32)
    t = {k: torch.as_tensor(v) for k, v in dict(o=obs, a=actions, n=next_obs).items()}
    with torch.no_grad():
        q = agent.critic(t["o"], t["a"]).numpy()
        ln = agent._learner
        next_q = ln.critic_target(t["n"], ln.actor_target(t["n"])).numpy()
    y = rewards + 0.9 * (1 - terminated) * next_q
    losses = agent.update(Transitions(obs, actions, rewards, next_obs, terminated))
    assert losses["critic_loss"] == pytest.approx(float(np.mean((q - y) ** 2)), rel=1e-5)


def test_save_load_round_trip(tmp_path: Path) -> None:
    agent = pendulum_agent(seed=3)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(20, 3)).astype(np.float32)
    path = tmp_path / "ddpg.pt"
    agent.save(path)
    full = DDPGAgent.load(path, device="cpu")
    actor_only = DDPGAgent.load(path, device="cpu", actor_only=True)
    for o in obs:
        np.testing.assert_array_equal(full.act(o), agent.act(o))
        np.testing.assert_array_equal(actor_only.act(o), agent.act(o))
    assert full.cfg == agent.cfg
    for a, b in zip(full.critic.parameters(), agent.critic.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    batch = Transitions(
        obs,
        rng.uniform(-2, 2, (20, 1)).astype(np.float32),
        np.zeros(20, np.float32),
        obs,
        np.zeros(20, np.float32),
    )
    assert np.isfinite(full.update(batch)["critic_loss"])
    with pytest.raises(RuntimeError, match="actor only"):
        actor_only.update(batch)
    slim = tmp_path / "actor.pt"
    agent.save(slim, actor_only=True)
    assert slim.stat().st_size < path.stat().st_size / 3
    inference = DDPGAgent.load(slim, device="cpu", actor_only=True)
    np.testing.assert_array_equal(inference.act(obs[0]), agent.act(obs[0]))
    with pytest.raises(ValueError, match="actor only"):
        DDPGAgent.load(slim, device="cpu")
    torch.save({"format": "other"}, tmp_path / "x.pt")
    with pytest.raises(ValueError, match="not a DDPG checkpoint"):
        DDPGAgent.load(tmp_path / "x.pt", device="cpu")


def test_auto_device_is_cuda_when_available() -> None:
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("cpu").type == "cpu"


def test_seeded_training_reproduces_exactly(tmp_path: Path) -> None:
    def run(seed: int, path: Path | None = None):
        return train(
            SMALL, gym.make("Pendulum-v1"), np.random.default_rng(seed), checkpoint_path=path
        )

    h1, h2, h3 = run(7, tmp_path / "c.pt"), run(7), run(8)
    assert h1 == h2  # records only: steps, returns, evaluations, losses
    assert h1.steps == 600 and h1.updates == 400 and h1.episode_steps == [200, 400, 600]
    assert h1.eval_steps == [300, 600] and len(h1.critic_losses) == 2
    assert h1.episode_returns != h3.episode_returns
    saved = DDPGAgent.load(tmp_path / "c.pt", device="cpu", actor_only=True)
    env = gym.make("Pendulum-v1")
    assert h1.agent is not None
    np.testing.assert_array_equal(
        evaluate_policy(saved, env, 2, seed=5), evaluate_policy(h1.agent, env, 2, seed=5)
    )


def test_best_evaluation_actor_is_kept(tmp_path: Path) -> None:
    cfg = replace(SMALL, total_steps=1200, eval_every=200, eval_episodes=2)
    best = tmp_path / "best.pt"
    h = train(cfg, gym.make("Pendulum-v1"), np.random.default_rng(4), best_path=best)
    k = int(np.argmax(h.eval_returns))
    assert h.best_step == h.eval_steps[k]
    kept = DDPGAgent.load(best, device="cpu", actor_only=True)
    env = gym.make("Pendulum-v1")
    # the kept actor replays that evaluation exactly (same episodes, no noise)
    again = evaluate_policy(kept, env, cfg.eval_episodes, seed=h.eval_seed)
    assert again.mean() == pytest.approx(h.eval_returns[k], rel=1e-5)
    assert k != len(h.eval_returns) - 1  # this run's best is not its last actor
    assert evaluate_policy(h.agent, env, cfg.eval_episodes, h.eval_seed).mean() != again.mean()


BANDIT = DDPGConfig(
    hidden=(32, 32),
    actor_lr=3e-3,
    critic_lr=3e-3,
    total_steps=1500,
    learning_starts=100,
    eval_every=500,
    eval_episodes=20,
    device="cpu",
)
"""Learns :class:`TargetActionEnv`'s optimal action in 1,500 steps."""


def train_bandit(cfg: DDPGConfig, seed: int, **kw):
    """:func:`train` on :class:`TargetActionEnv` (target 0.6), evaluated on another one."""
    return train(
        cfg, TargetActionEnv(0.6), np.random.default_rng(seed), eval_env=TargetActionEnv(0.6), **kw
    )


def test_learns_the_optimal_action_of_a_bandit() -> None:
    cfg = BANDIT
    h = train_bandit(cfg, 0)
    assert h.agent is not None
    obs = np.random.default_rng(1).uniform(-1, 1, (50, 2)).astype(np.float32)
    actions = np.array([h.agent.act(o)[0] for o in obs])
    # the untrained actor outputs ~0 (output layer initialised within +-3e-3)
    assert abs(actions.mean() - 0.6) < 0.1 and np.all(np.abs(actions - 0.6) < 0.2), actions
    assert h.eval_returns[-1] > -0.02  # the untrained actor's is about -0.36
    assert h.critic_losses[-1] < h.critic_losses[0] / 20


DEMO = replace(
    BANDIT,
    total_steps=1,
    learning_starts=0,
    eval_every=0,
    demo_steps=300,
    pretrain_updates=600,
    bc_weight=1.0,
)


def test_demonstrations_pretrain_the_actor() -> None:
    h = train_bandit(DEMO, 0, demonstrator=lambda env: lambda obs: np.array([0.6], np.float32))
    assert h.agent is not None
    # one-step episodes: one return per demonstration, each the demonstrator's reward (0)
    assert len(h.demo_returns) == 300 and max(h.demo_returns) == pytest.approx(0.0, abs=1e-12)
    assert h.steps == 1 and h.updates == 601  # demonstration steps are not counted as steps
    assert len(h.pretrain_bc_losses) == 10
    assert h.pretrain_bc_losses[-1] < h.pretrain_bc_losses[0] / 10
    obs = np.random.default_rng(1).uniform(-1, 1, (50, 2)).astype(np.float32)
    actions = np.array([h.agent.act(o)[0] for o in obs])
    assert np.all(np.abs(actions - 0.6) < 0.1), actions  # untrained: ~0


def test_q_filter_drops_demonstrations_the_critic_rates_below_the_actor() -> None:
    # the demonstrator is wrong (-0.6, reward -1.44); learning must leave it for 0.6
    cfg = replace(DEMO, total_steps=1500, pretrain_updates=100, noise_sigma=0.3)
    h = train_bandit(cfg, 0, demonstrator=lambda env: lambda obs: np.array([-0.6], np.float32))
    assert h.agent is not None
    obs = np.random.default_rng(1).uniform(-1, 1, (50, 2)).astype(np.float32)
    actions = np.array([h.agent.act(o)[0] for o in obs])
    assert abs(actions.mean() - 0.6) < 0.15, actions
    ln = h.agent
    demos = Transitions(
        obs[:32],
        np.full((32, 1), -0.6, np.float32),
        np.full(32, -1.44, np.float32),
        obs[:32],
        np.ones(32, np.float32),
    )
    out = ln.update(demos, demos)
    assert out["bc_share"] < 0.1  # the critic now rates -0.6 below the actor's action


@pytest.mark.parametrize("relabel", [False, True])
def test_seeded_training_with_demonstrations_reproduces(relabel: bool) -> None:
    cfg = replace(DEMO, total_steps=200, pretrain_updates=50, demo_steps=100, relabel=relabel)

    def run(seed: int):
        return train_bandit(cfg, seed, demonstrator=lambda env: lambda obs: obs[:1] * 0.5)

    h1, h2 = run(3), run(3)
    assert h1 == h2 and len(h1.critic_losses) == 1


def test_the_relabelled_q_filter_compares_the_stepped_critics_values_of_the_labels() -> None:
    # with labels, the Q-filter keeps a label where the critic (after its step) rates the
    # label's action above the actor's (before its step) on the label's observation
    env = TargetActionEnv()
    agent = DDPGAgent(DEMO, env.observation_space, env.action_space, seed=0)
    rng = np.random.default_rng(4)

    def rows(actions: np.ndarray) -> Transitions:
        obs = rng.uniform(-1, 1, (32, 2)).astype(np.float32)
        reward = -((actions[:, 0] - 0.6) ** 2)
        return Transitions(obs, actions, reward, obs, np.ones(32, np.float32))

    def draw() -> np.ndarray:
        return rng.uniform(-1, 1, (32, 1)).astype(np.float32)

    for _ in range(200):  # a critic that has learnt something of the reward
        agent.update(rows(draw()), rows(draw()))
    batch, demos, labels = rows(draw()), rows(draw()), rows(draw())
    before = copy.deepcopy(agent.actor)
    out = agent.update(batch, demos, labels=labels)
    with torch.no_grad():
        obs, label_actions = torch.as_tensor(labels.obs), torch.as_tensor(labels.actions)
        keep = agent.critic(obs, label_actions) > agent.critic(obs, before(obs))
    assert 0.0 < out["bc_share"] < 1.0
    assert out["bc_share"] == pytest.approx(float(keep.float().mean()), abs=1e-6)


def test_behaviour_cloning_follows_the_labels_when_given() -> None:
    env = TargetActionEnv()
    agent = DDPGAgent(DEMO, env.observation_space, env.action_space, seed=0)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (32, 2)).astype(np.float32)

    def batch(action: float) -> Transitions:
        return Transitions(
            obs,
            np.full((32, 1), action, np.float32),
            np.zeros(32, np.float32),
            obs,
            np.ones(32, np.float32),
        )

    for _ in range(300):
        out = agent.update(batch(0.0), batch(-0.5), imitate=True, labels=batch(0.7))
    assert out["bc_share"] == 1.0  # pre-training clones unfiltered
    assert np.allclose([agent.act(o)[0] for o in obs], 0.7, atol=0.05)


def test_parallel_collection_reproduces_and_learns() -> None:
    # the environment steps in a child process, 50 steps a chunk, while the parent learns
    cfg = replace(BANDIT, collect_chunk=50)

    h1, h2 = (train_bandit(cfg, 0, env_factory=TargetActionEnv) for _ in range(2))
    assert h1 == h2 and h1.steps == 1500 and h1.updates == 1400
    assert h1.eval_steps == [500, 1000, 1500] and len(h1.episode_returns) == 1500
    assert h1.eval_returns[-1] > -0.02  # as the serial loop learns it
    # the loop's time split: the learner's updates and waits fit in its learning time, and
    # the child's stepping and acting were timed
    learning = h1.wall_s - h1.eval_s - h1.demo_s
    assert h1.wait_s >= 0.0 and h1.update_s + h1.wait_s <= learning
    assert h1.collect_env_s > 0.0 and h1.collect_act_s > 0.0


def test_parallel_collection_needs_an_env_factory() -> None:
    with pytest.raises(ValueError, match="env_factory"):
        train(replace(SMALL, collect_chunk=10), TargetActionEnv(), np.random.default_rng(0))


def _rows(n: int, seed: int = 0) -> Transitions:
    """``n`` random transitions of 3-float observations and 2-float actions."""
    rng = np.random.default_rng(seed)
    return Transitions(
        rng.normal(size=(n, 3)).astype(np.float32),
        rng.normal(size=(n, 2)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        rng.normal(size=(n, 3)).astype(np.float32),
        (rng.random(n) < 0.5).astype(np.float32),
    )


def test_extend_stores_as_repeated_adds_do() -> None:
    rows = _rows(7)
    one, many = ReplayBuffer(5, 3, 2), ReplayBuffer(5, 3, 2)
    for i in range(7):  # wraps: the last 5 are kept
        one.add(*(x[i] for x in rows[:4]), bool(rows.terminated[i]))
    many.extend(Transitions(*(x[:3] for x in rows)))
    many.extend(Transitions(*(x[3:] for x in rows)))
    assert (one.pos, one.size) == (many.pos, many.size) == (2, 5)
    for a, b in zip(one.stored(), many.stored(), strict=True):
        np.testing.assert_array_equal(a, b)


RESIDUAL = replace(
    BANDIT,
    base_policy="scancloud.ddpg:constant_policy",
    base_args={"action": [0.4]},
)


def test_a_residual_actor_starts_at_its_base_and_learns_the_correction() -> None:
    env = TargetActionEnv()
    obs = np.random.default_rng(1).uniform(-1, 1, (50, 2)).astype(np.float32)
    untrained = DDPGAgent(RESIDUAL, env.observation_space, env.action_space, seed=0)
    # the network's output layer starts within +-3e-3: the action is the base's
    assert np.allclose([untrained.act(o)[0] for o in obs], 0.4, atol=0.01)
    # learnt in a child process (the spec carries the base), as the survey trains
    h = train_bandit(replace(RESIDUAL, collect_chunk=50), 0, env_factory=TargetActionEnv)
    assert h.agent is not None
    actions = np.array([h.agent.act(o)[0] for o in obs])
    assert np.all(np.abs(actions - 0.6) < 0.1), actions
    assert sum(p.numel() for p in h.agent.actor.parameters() if p.requires_grad) == sum(
        p.numel() for p in h.agent.actor.net.parameters()
    )


def test_residual_scale_bounds_the_correction(tmp_path: Path) -> None:
    cfg = replace(RESIDUAL, base_args={"action": [0.0]}, residual_scale=0.1)
    h = train_bandit(cfg, 0)
    assert h.agent is not None
    obs = np.random.default_rng(1).uniform(-1, 1, (50, 2)).astype(np.float32)
    actions = np.array([h.agent.act(o)[0] for o in obs])
    assert np.all(actions <= 0.1 + 1e-6) and actions.mean() > 0.09  # pushed to its bound
    h.agent.save(tmp_path / "r.pt", actor_only=True)
    back = DDPGAgent.load(tmp_path / "r.pt", device="cpu", actor_only=True)
    assert back.cfg.base_policy == cfg.base_policy and back.cfg.residual_scale == 0.1
    np.testing.assert_array_equal([back.act(o) for o in obs], [h.agent.act(o) for o in obs])
    # a scale of 0 leaves the dimension to the base
    h = train_bandit(replace(RESIDUAL, residual_scale=(0.0,), total_steps=300), 0)
    assert h.agent is not None
    np.testing.assert_allclose([h.agent.act(o)[0] for o in obs], 0.4, atol=1e-6)
    env = TargetActionEnv()
    with pytest.raises(ValueError, match="one per action dimension"):
        DDPGAgent(
            replace(RESIDUAL, residual_scale=(0.1, 0.2)), env.observation_space, env.action_space
        )


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("os:system", "only ScanCloud's own modules"),
        ("scancloud.ddpg", "expected 'scancloud.<module>:<factory>'"),
        ("scancloud.ddpg:no_such_factory", "has no factory 'no_such_factory'"),
    ],
)
def test_a_base_policy_must_name_a_scancloud_factory(spec: str, message: str) -> None:
    env = TargetActionEnv()
    with pytest.raises(ValueError, match=message):
        DDPGAgent(replace(SMALL, base_policy=spec), env.observation_space, env.action_space)


def test_a_buffer_with_base_actions_keeps_them_beside_their_rows() -> None:
    rows = _rows(7)
    base, next_base = rows.obs[:, :2] * 10, rows.next_obs[:, :2] * 10  # one per row, to trace
    buf = ReplayBuffer(5, 3, 2, with_base=True)
    buf.extend(Transitions(*(x[:3] for x in rows)), (base[:3], next_base[:3]))
    buf.extend(Transitions(*(x[3:] for x in rows)), (base[3:], next_base[3:]))
    # wrapped as the rows did: each slot's base actions are its own row's
    np.testing.assert_array_equal(buf.base, buf.obs[:, :2] * 10)
    np.testing.assert_array_equal(buf.next_base, buf.next_obs[:, :2] * 10)
    # indices() draws what sample() draws
    idx = buf.indices(9, np.random.default_rng(4))
    for a, b in zip(buf.take(idx), buf.sample(9, np.random.default_rng(4)), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="needs bases"):
        buf.extend(rows)
    with pytest.raises(ValueError, match="holds no bases"):
        ReplayBuffer(5, 3, 2).extend(rows, (base, next_base))
    with pytest.raises(ValueError, match="extend"):
        buf.add(rows.obs[0], rows.actions[0], 0.0, rows.next_obs[0], False)


def test_labels_from_the_stored_base_are_the_demonstrators() -> None:
    # the demonstrator is the base's own rule (a constant): labelling in the child process by
    # asking it, or in the learner from the stored base actions, trains the same agent
    cfg = replace(
        RESIDUAL, demo_steps=100, pretrain_updates=50, bc_weight=1.0, relabel=True, total_steps=300
    )

    def run(c: DDPGConfig):
        h = train_bandit(c, 2, demonstrator=lambda env: lambda obs: np.array([0.4], np.float32))
        assert h.agent is not None
        return h, h.agent.actor.state_dict()

    (h1, a1), (h2, a2) = run(cfg), run(replace(cfg, relabel_with_base=True))
    assert h1 == h2
    for k in a1:
        assert torch.equal(a1[k], a2[k]), k
    with pytest.raises(ValueError, match="relabel_with_base needs"):
        replace(BANDIT, relabel_with_base=True)
