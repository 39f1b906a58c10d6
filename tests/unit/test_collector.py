"""ChunkCollector: actions of the actor, episodes across chunks, seeding, child errors, demos."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
import torch

from scancloud.collector import (
    ActorSpec,
    Chunk,
    ChunkCollector,
    CollectorError,
    LocalCollector,
    action_space_seed,
)
from scancloud.ddpg import DDPGAgent, DDPGConfig

HIDDEN = (16, 16)
make_pendulum = partial(gym.make, "Pendulum-v1")


class WalkEnv(gym.Env):
    """A point on a line moved by the action: reward ``-x^2``; terminated when ``|x| > 1.2``,
    truncated after 9 steps; the start is drawn from the env's seeded RNG."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x, self.t = 0.0, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-0.5, 0.5)), 0
        return self._obs(), {}

    def step(self, action):
        self.x += float(action[0])
        self.t += 1
        terminated = abs(self.x) > 1.2
        return self._obs(), -(self.x**2), terminated, not terminated and self.t >= 9, {}

    def _obs(self) -> np.ndarray:
        return np.array([self.x, self.t / 9], np.float32)


class BrokenEnv(WalkEnv):
    """Raises on its third step."""

    def step(self, action):
        if self.t == 2:
            raise ValueError("boom at the third step")
        return super().step(action)


def walk_demonstrator(env: gym.Env) -> Callable[[np.ndarray], np.ndarray]:
    """Drives the point back to 0 (built in the child, from its environment)."""
    low, high = env.action_space.low, env.action_space.high
    return lambda obs: np.clip(-obs[:1], low, high)


def spec_of(env: gym.Env) -> ActorSpec:
    return ActorSpec.from_spaces(env.observation_space, env.action_space, HIDDEN)


def actor_weights(spec: ActorSpec, seed: int) -> dict[str, torch.Tensor]:
    torch.manual_seed(seed)
    return spec.build().state_dict()


def concat(chunks: list[Chunk]) -> tuple[list[np.ndarray], list[tuple[int, float]]]:
    """The transitions and episode ends of consecutive chunks, as one chunk's."""
    arrays = [np.concatenate([c[k] for c in chunks]) for k in range(5)]
    ends, offset = [], 0
    for c in chunks:
        ends += [(i + offset, r) for i, r in c.episode_ends]
        offset += len(c.obs)
    return arrays, ends


def assert_same(a: Chunk, b: Chunk) -> None:
    for x, y in zip(a[:5], b[:5], strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.episode_ends == b.episode_ends
    assert a.open_return == b.open_return


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """The parent's forward passes on one thread, as the child's."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


PENDULUM_SEEDS = {"x": (5, 9), "same as x": (5, 9), "other noise": (5, 10)}
PENDULUM_ORDERS = (("random", 0.0), ("actor", 0.0), ("actor", 0.3))
"""Chunks of 25 random steps, 40 of the actor without noise, 40 with noise (weights sent once)."""


@pytest.fixture(scope="module")
def pendulum_runs() -> tuple[dict[str, torch.Tensor], dict[str, list[Chunk]]]:
    """The same orders to three collectors on Pendulum-v1 (run side by side)."""
    spec = spec_of(make_pendulum())
    state = actor_weights(spec, 3)
    collectors = {
        k: ChunkCollector(make_pendulum, spec, env_seed=e, noise_seed=n)
        for k, (e, n) in PENDULUM_SEEDS.items()
    }
    out: dict[str, list[Chunk]] = {k: [] for k in collectors}
    try:
        for j, (mode, sigma) in enumerate(PENDULUM_ORDERS):
            for c in collectors.values():
                c.start(25 if j == 0 else 40, mode, state if j == 1 else None, sigma)
            for k, c in collectors.items():
                out[k].append(c.result())
    finally:
        for c in collectors.values():
            c.close()
    return state, out


def test_actor_chunks_act_as_the_parents_actor_and_agent(pendulum_runs) -> None:
    state, out = pendulum_runs
    env = make_pendulum()
    spec = spec_of(env)
    actor = spec.build()
    actor.load_state_dict(state)
    _, quiet, noisy = out["x"]
    assert quiet.actions.shape == (40, 1) and quiet.obs.shape == (40, 3)
    assert quiet.actions.dtype == np.float32 and quiet.terminated.dtype == np.float32
    with torch.no_grad():
        expected = [actor(torch.as_tensor(o).unsqueeze(0))[0].numpy() for o in quiet.obs]
    np.testing.assert_array_equal(quiet.actions, np.stack(expected))
    # The noise: DDPGAgent.act(explore=True) with default_rng(noise_seed), drawn from the first
    # actor step on (sigma 0 draws too), the episode running on across the chunks.
    agent = DDPGAgent(
        DDPGConfig(hidden=HIDDEN, noise_sigma=0.3, device="cpu"),
        env.observation_space,
        env.action_space,
        actor_only=True,
    )
    agent.actor.load_state_dict(state)
    rng = np.random.default_rng(PENDULUM_SEEDS["x"][1])
    rng.normal(0.0, 0.0, (40, 1))
    np.testing.assert_array_equal(
        noisy.actions, np.stack([agent.act(o, explore=True, rng=rng) for o in noisy.obs])
    )
    np.testing.assert_array_equal(noisy.obs[0], quiet.next_obs[-1])
    np.testing.assert_array_equal(noisy.obs[1:], noisy.next_obs[:-1])
    assert not noisy.episode_ends
    assert noisy.open_return == pytest.approx(sum(float(c.rewards.sum()) for c in out["x"]))
    assert noisy.env_s > 0 and noisy.act_s > 0


def test_chunks_continue_the_episode_as_the_serial_loop() -> None:
    env = WalkEnv()
    spec = spec_of(env)
    state = actor_weights(spec, 1)
    parts = [7, 13, 30]
    with (
        ChunkCollector(WalkEnv, spec, env_seed=2, noise_seed=4) as split,
        ChunkCollector(WalkEnv, spec, env_seed=2, noise_seed=4) as whole,
    ):
        chunks = []
        for k, n in enumerate(parts):
            split.start(n, "actor", state if k == 0 else None, noise_sigma=0.5)
            chunks.append(split.result())
        whole.start(sum(parts), "actor", state, noise_sigma=0.5)
        one = whole.result()
    arrays, ends = concat(chunks)
    for x, y in zip(arrays, one[:5], strict=True):
        np.testing.assert_array_equal(x, y)
    assert ends == one.episode_ends
    assert chunks[-1].open_return == one.open_return
    # Episodes did end, and one spanned a chunk boundary.
    assert len(one.episode_ends) >= 4
    assert not {7, 20} <= {0, *(i + 1 for i, _ in ends)}
    # The serial loop of ddpg.train with DDPGAgent.act gives the same transitions.
    agent = DDPGAgent(
        DDPGConfig(hidden=HIDDEN, noise_sigma=0.5, device="cpu"),
        env.observation_space,
        env.action_space,
        actor_only=True,
    )
    agent.actor.load_state_dict(state)
    rng = np.random.default_rng(4)
    obs, _ = env.reset(seed=2)
    episode_return, ref_ends = 0.0, []
    for i in range(sum(parts)):
        action = agent.act(obs, explore=True, rng=rng)
        np.testing.assert_array_equal(action, one.actions[i])
        np.testing.assert_array_equal(obs, one.obs[i])
        obs, reward, terminated, truncated, _ = env.step(action)
        np.testing.assert_array_equal(obs, one.next_obs[i])
        assert one.rewards[i] == np.float32(reward) and one.terminated[i] == float(terminated)
        episode_return += float(reward)
        if terminated or truncated:
            ref_ends.append((i, episode_return))
            obs, _ = env.reset()
            episode_return = 0.0
    assert ref_ends == one.episode_ends


def test_same_seeds_same_chunks_other_noise_seed_other_chunks(pendulum_runs) -> None:
    _, out = pendulum_runs
    for a, b in zip(out["x"], out["same as x"], strict=True):
        assert_same(a, b)
    np.testing.assert_array_equal(out["x"][0].obs[0], out["other noise"][0].obs[0])  # env seed
    for a, b in zip(out["x"], out["other noise"], strict=True):
        assert not np.array_equal(a.actions, b.actions)
    # The random actions are the action space's, seeded with action_space_seed(noise_seed).
    space = make_pendulum().action_space
    space.seed(action_space_seed(PENDULUM_SEEDS["x"][1]))
    np.testing.assert_array_equal(
        out["x"][0].actions, np.stack([space.sample() for _ in range(25)])
    )


def test_child_errors_reach_the_parent_and_close_ends_the_child() -> None:
    spec = spec_of(WalkEnv())
    c = ChunkCollector(BrokenEnv, spec, env_seed=0, noise_seed=0)
    c.start(10, "random")
    with pytest.raises(CollectorError, match="boom at the third step") as info:
        c.result()
    assert "Traceback" in str(info.value) and "ValueError" in str(info.value)
    c.start(1, "random")  # the failure sticks: the environment's state is unknown
    with pytest.raises(CollectorError, match="boom"):
        c.result()
    with pytest.raises(ValueError, match="demonstrator"):
        c.start(1, "demo")
    c.close()
    assert not c.is_alive()
    c.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        c.start(1, "random")
    # The parent raising while a (long) chunk runs: the child is terminated, not waited for.
    t = time.perf_counter()
    with pytest.raises(KeyError), ChunkCollector(WalkEnv, spec, 0, 0) as busy:
        busy.start(10**8, "random")
        raise KeyError("parent failed")
    assert not busy.is_alive()
    assert time.perf_counter() - t < 15


def test_demo_chunks_follow_the_demonstrator() -> None:
    spec = spec_of(WalkEnv())
    with ChunkCollector(WalkEnv, spec, 3, 3, demonstrator_factory=walk_demonstrator) as c:
        with pytest.raises(ValueError, match="actor_state"):
            c.start(5, "actor")
        with pytest.raises(RuntimeError, match="no chunk"):
            c.result()
        c.start(30, "demo")
        with pytest.raises(RuntimeError, match="pending"):
            c.start(1, "random")
        chunk = c.result()
        c.start(5, "random", reset=True)
        after = c.result()
    np.testing.assert_array_equal(chunk.actions, np.clip(-chunk.obs[:, :1], -1.0, 1.0))
    assert [i for i, _ in chunk.episode_ends] == [8, 17, 26]  # never terminates: 9-step episodes
    # reset=True abandons the running episode (3 steps in) and starts a new one.
    assert after.obs[0, 1] == 0.0 and not after.episode_ends
    assert after.open_return == pytest.approx(after.rewards.sum())


def test_actor_spec_must_match_the_environment() -> None:
    spec = replace(spec_of(WalkEnv()), action_low=(-2.0,))
    with ChunkCollector(WalkEnv, spec, 0, 0) as c:
        c.start(1, "random")
        with pytest.raises(CollectorError, match="action bounds"):
            c.result()


@pytest.mark.parametrize("local", [False, True])
def test_labels_are_the_demonstrators_actions_for_the_visited_states(local: bool) -> None:
    env = WalkEnv()
    spec = spec_of(env)
    weights = actor_weights(spec, 0)
    if local:
        actor = spec.build()
        actor.load_state_dict(weights)
        collector: ChunkCollector | LocalCollector = LocalCollector(
            env, actor, 4, 4, demonstrator_factory=walk_demonstrator
        )
    else:
        collector = ChunkCollector(WalkEnv, spec, 4, 4, demonstrator_factory=walk_demonstrator)
    with collector as c:
        c.start(20, "actor", weights, noise_sigma=0.3, label=True)
        chunk = c.result()
        c.start(5, "random")
        unlabelled = c.result()
    assert chunk.labels is not None and unlabelled.labels is None
    np.testing.assert_array_equal(chunk.labels, np.clip(-chunk.obs[:, :1], -1.0, 1.0))
    assert not np.allclose(chunk.actions, chunk.labels)  # the actor acted, not the teacher


def test_local_and_child_collectors_step_alike() -> None:
    env = WalkEnv()
    spec = spec_of(env)
    weights = actor_weights(spec, 1)
    actor = spec.build()
    actor.load_state_dict(weights)
    with (
        ChunkCollector(WalkEnv, spec, 6, 6) as child,
        LocalCollector(env, actor, 6, 6) as local,
    ):
        chunks = []
        for c in (child, local):
            c.start(12, "random")
            first = c.result()
            c.start(15, "actor", weights, noise_sigma=0.2)
            chunks.append((first, c.result()))
    for a, b in zip(*chunks, strict=True):
        for x, y in zip(a[:5], b[:5], strict=True):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-6)
        assert a.episode_ends == b.episode_ends
