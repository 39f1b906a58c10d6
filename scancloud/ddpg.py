"""Deep deterministic policy gradient (DDPG), after Lillicrap et al. (2015), in torch.

An actor :math:`\\mu(s)` and a critic :math:`Q(s, a)`, each with a target copy that follows it by
a soft update, learn off-policy from a replay buffer of transitions. Exploration adds Gaussian
noise to the actor's action in training; evaluation uses the actor alone. :func:`train` runs the
loop on any Gymnasium environment with Box observation and Box action spaces and returns a
:class:`History`; every random draw comes from the ``numpy.random.Generator`` it is given, so a
seeded run on CPU reproduces exactly.

References
----------
.. [1] T. P. Lillicrap, J. J. Hunt, A. Pritzel, N. Heess, T. Erez, Y. Tassa, D. Silver and
       D. Wierstra, "Continuous control with deep reinforcement learning", arXiv:1509.02971,
       2015.
"""

from __future__ import annotations

import copy
import itertools
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple, Protocol, Self, TypeVar

import gymnasium as gym
import numpy as np
import torch
from torch import nn

CHECKPOINT_FORMAT = "scancloud.ddpg"
CHECKPOINT_VERSION = 1
_FINAL_INIT = 3e-3  # the paper's uniform init of the output layers, Sec. 7
_M = TypeVar("_M", bound=nn.Module)


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of a DDPG run.

    Seeds are not configured here: :func:`train` draws the torch seed, the environment's reset
    seeds and the action-space seed from the ``numpy.random.Generator`` it is given.
    """

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the hidden layers of the actor and of the critic (ReLU)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Soft-update rate of the target networks: ``target <- tau * source + (1 - tau) * target``."""
    buffer_size: int = 50_000
    """Transitions the replay buffer holds (the paper's 5e4); the oldest are overwritten."""
    batch_size: int = 32
    """Minibatch of one gradient update (the paper's 32)."""
    noise_sigma: float = 0.1
    """Standard deviation of the Gaussian exploration noise, in units of the action half-range."""
    learning_starts: int = 1_000
    """Environment steps with uniformly random actions before the first update."""
    train_freq: int = 1
    """Environment steps between two rounds of updates."""
    gradient_steps: int = 1
    """Gradient updates per round."""
    total_steps: int = 20_000
    """Environment steps of the whole run."""
    eval_every: int = 1_000
    """Environment steps between two deterministic evaluations (0: only at the end)."""
    eval_episodes: int = 10
    """Episodes of one evaluation."""
    device: str = "auto"
    """Torch device: ``"auto"`` is CUDA when available, else CPU."""


class Transitions(NamedTuple):
    """A minibatch of transitions, numpy arrays with a leading batch axis ``n``.

    ``obs`` and ``next_obs`` are float32 (n, obs_dim), ``actions`` float32 (n, action_dim),
    ``rewards`` float32 (n,), ``terminated`` float32 (n,) with 1 where the episode ended in a
    terminal state (no bootstrap; a time-limit truncation is not terminal).
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray


class ReplayBuffer:
    """Preallocated ring buffer of transitions.

    Parameters
    ----------
    capacity : int
        Transitions held; once full, each :meth:`add` overwrites the oldest.
    obs_dim, action_dim : int
        Sizes of a flattened observation and action.
    """

    def __init__(self, capacity: int, obs_dim: int, action_dim: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, action_dim), np.float32)
        self.rewards = np.zeros(capacity, np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
    ) -> None:
        """Store one transition (arrays are flattened), overwriting the oldest when full."""
        i = self.pos
        self.obs[i] = np.ravel(obs)
        self.actions[i] = np.ravel(action)
        self.rewards[i] = reward
        self.next_obs[i] = np.ravel(next_obs)
        self.terminated[i] = float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Transitions:
        """``batch_size`` transitions drawn uniformly with replacement.

        Returns
        -------
        Transitions
            Copies (fancy indexing), safe to keep after later :meth:`add` calls.
        """
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Transitions(
            self.obs[idx],
            self.actions[idx],
            self.rewards[idx],
            self.next_obs[idx],
            self.terminated[idx],
        )


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    last = layers[-1]
    assert isinstance(last, nn.Linear)
    nn.init.uniform_(last.weight, -_FINAL_INIT, _FINAL_INIT)
    nn.init.uniform_(last.bias, -_FINAL_INIT, _FINAL_INIT)
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy :math:`\\mu(s)`: an MLP whose tanh output is scaled to the bounds.

    Parameters
    ----------
    obs_dim : int
        Size of a flattened observation.
    action_low, action_high : numpy.ndarray
        float (action_dim,), finite bounds of the Box action space.
    hidden : tuple of int
        Hidden-layer widths.
    """

    def __init__(
        self, obs_dim: int, action_low: np.ndarray, action_high: np.ndarray, hidden: tuple[int, ...]
    ) -> None:
        super().__init__()
        low = torch.as_tensor(np.ravel(action_low), dtype=torch.float32)
        high = torch.as_tensor(np.ravel(action_high), dtype=torch.float32)
        self.net = _mlp([obs_dim, *hidden, low.numel()])
        self.register_buffer("action_scale", (high - low) / 2)
        self.register_buffer("action_bias", (high + low) / 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Actions, float32 (n, action_dim), within the bounds, for ``obs`` (n, obs_dim)."""
        return torch.tanh(self.net(obs)) * self.action_scale + self.action_bias


class Critic(nn.Module):
    """Action value :math:`Q(s, a)`: an MLP over the concatenated observation and action."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.net = _mlp([obs_dim + action_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q values, float32 (n,), of ``actions`` (n, action_dim) in ``obs`` (n, obs_dim)."""
        return self.net(torch.cat([obs, actions], dim=-1)).squeeze(-1)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Move ``target``'s parameters toward ``source``'s, in place.

    Notes
    -----
    :math:`\\theta' \\leftarrow \\tau \\theta + (1 - \\tau) \\theta'` for every parameter;
    ``tau = 1`` copies, ``tau = 0`` keeps. Buffers (the actor's action scale) are not touched.
    """
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.lerp_(s, tau)


def resolve_device(device: str) -> torch.device:
    """``"auto"`` is CUDA when available, else CPU; any other name is passed to torch."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def _box(space: gym.Space) -> gym.spaces.Box:
    if not isinstance(space, gym.spaces.Box):
        raise TypeError(f"DDPG needs Box spaces, got {space!r}")
    return space


@dataclass
class _Learner:
    critic: Critic
    actor_target: Actor
    critic_target: Critic
    actor_opt: torch.optim.Adam
    critic_opt: torch.optim.Adam


class DDPGAgent:
    """Actor, critic, their targets and optimisers, on one torch device.

    Parameters
    ----------
    cfg : DDPGConfig
        Network sizes, learning rates, gamma, tau, noise.
    observation_space, action_space : gymnasium.spaces.Box
        The environment's spaces; the action bounds must be finite.
    seed : int
        Seed of the network initialisation (the global torch RNG is left as it was).
    device : str, optional
        Overrides ``cfg.device``.
    actor_only : bool
        Build the actor alone (inference); :meth:`update` then raises.
    """

    def __init__(
        self,
        cfg: DDPGConfig,
        observation_space: gym.spaces.Box,
        action_space: gym.spaces.Box,
        seed: int = 0,
        device: str | None = None,
        actor_only: bool = False,
    ) -> None:
        self.cfg = cfg
        self.observation_space = _box(observation_space)
        self.action_space = _box(action_space)
        low, high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("DDPG needs finite action bounds")
        self.action_low, self.action_high = low.ravel(), high.ravel()
        self.device = resolve_device(device or cfg.device)
        obs_dim, action_dim = int(np.prod(observation_space.shape)), low.size
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.actor = Actor(obs_dim, low, high, cfg.hidden).to(self.device)
            self._learner: _Learner | None = None
            if not actor_only:
                critic = Critic(obs_dim, action_dim, cfg.hidden).to(self.device)
                self._learner = _Learner(
                    critic,
                    _frozen_copy(self.actor),
                    _frozen_copy(critic),
                    torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr),
                    torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr),
                )

    @property
    def critic(self) -> Critic:
        """The critic (raises on an actor-only agent)."""
        return self._require_learner().critic

    def _require_learner(self) -> _Learner:
        if self._learner is None:
            raise RuntimeError("this agent holds the actor only (loaded with actor_only=True)")
        return self._learner

    def act(
        self, obs: np.ndarray, explore: bool = False, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """The action for one observation.

        Parameters
        ----------
        obs : numpy.ndarray
            One observation, of the observation space's shape.
        explore : bool
            Add Gaussian noise of ``cfg.noise_sigma`` half-ranges (training); none when False.
        rng : numpy.random.Generator, optional
            Source of the noise; required when ``explore``.

        Returns
        -------
        numpy.ndarray
            float32, of the action space's shape, within its bounds.
        """
        x = torch.as_tensor(np.ravel(obs), dtype=torch.float32, device=self.device)
        with torch.no_grad():
            a = self.actor(x.unsqueeze(0))[0].cpu().numpy().astype(np.float64)
        if explore:
            if rng is None:
                raise ValueError("explore=True needs an rng")
            half = (self.action_high - self.action_low) / 2
            noise = rng.normal(0.0, self.cfg.noise_sigma, a.shape) * half
            a = np.clip(a + noise, self.action_low, self.action_high)
        return a.astype(np.float32).reshape(self.action_space.shape)

    def update(self, batch: Transitions) -> dict[str, float]:
        """One gradient step of the critic, then of the actor, then the soft target updates.

        Notes
        -----
        Critic: minimise :math:`(Q(s, a) - y)^2` with
        :math:`y = r + \\gamma (1 - d) Q'(s', \\mu'(s'))`, ``d`` the terminated flag. Actor:
        minimise :math:`-Q(s, \\mu(s))`. Targets: :func:`soft_update` with ``cfg.tau``.

        Returns
        -------
        dict
            ``critic_loss`` (mean squared TD error before the step), ``actor_loss`` and ``q``
            (mean Q of the batch), floats.
        """
        ln = self._require_learner()
        obs, actions, rewards, next_obs, terminated = (
            torch.as_tensor(x, device=self.device) for x in batch
        )
        with torch.no_grad():
            next_q = ln.critic_target(next_obs, ln.actor_target(next_obs))
            y = rewards + self.cfg.gamma * (1.0 - terminated) * next_q
        q = ln.critic(obs, actions)
        critic_loss = torch.mean((q - y) ** 2)
        ln.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        ln.critic_opt.step()

        actor_loss = -ln.critic(obs, self.actor(obs)).mean()
        ln.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        ln.actor_opt.step()

        soft_update(ln.critic_target, ln.critic, self.cfg.tau)
        soft_update(ln.actor_target, self.actor, self.cfg.tau)
        return {
            "critic_loss": float(critic_loss.detach()),
            "actor_loss": float(actor_loss.detach()),
            "q": float(q.detach().mean()),
        }

    def state_dict(self) -> dict[str, Any]:
        """The checkpoint dict: format, version, config, space bounds, weights, optimisers.

        Everything in it is a tensor, a number, a string or a container of them, so
        ``torch.load(..., weights_only=True)`` reads it.
        """
        obs_space = self.observation_space
        state: dict[str, Any] = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "config": asdict(self.cfg),
            "obs_low": torch.as_tensor(obs_space.low).clone(),
            "obs_high": torch.as_tensor(obs_space.high).clone(),
            "action_low": torch.as_tensor(self.action_space.low).clone(),
            "action_high": torch.as_tensor(self.action_space.high).clone(),
            "actor": self.actor.state_dict(),
        }
        if self._learner is not None:
            ln = self._learner
            state |= {
                "critic": ln.critic.state_dict(),
                "actor_target": ln.actor_target.state_dict(),
                "critic_target": ln.critic_target.state_dict(),
                "actor_opt": ln.actor_opt.state_dict(),
                "critic_opt": ln.critic_opt.state_dict(),
            }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Load weights (and optimiser states) from :meth:`state_dict`'s dict.

        An actor-only agent reads the actor alone; a full agent needs a full checkpoint.
        """
        _check_format(state)
        self.actor.load_state_dict(state["actor"])
        if self._learner is not None:
            if "critic" not in state:
                raise ValueError("the checkpoint holds the actor only")
            ln = self._learner
            ln.critic.load_state_dict(state["critic"])
            ln.actor_target.load_state_dict(state["actor_target"])
            ln.critic_target.load_state_dict(state["critic_target"])
            ln.actor_opt.load_state_dict(state["actor_opt"])
            ln.critic_opt.load_state_dict(state["critic_opt"])

    def save(self, path: str | Path, actor_only: bool = False) -> None:
        """Write :meth:`state_dict` to ``path`` (through a temporary file, then a rename).

        ``actor_only`` leaves out the critic, the targets and the optimisers: a checkpoint
        for inference (about a sixth of the size), which :meth:`load` reads with
        ``actor_only=True``.
        """
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        state = self.state_dict()
        if actor_only:
            keep = ("format", "version", "config", "actor")
            state = {k: v for k, v in state.items() if k in keep or k.endswith(("_low", "_high"))}
        torch.save(state, tmp)
        os.replace(tmp, path)

    @classmethod
    def load(
        cls, path: str | Path | BinaryIO, device: str = "auto", actor_only: bool = False
    ) -> Self:
        """An agent from a :meth:`save` checkpoint, its tensors mapped onto ``device``.

        Parameters
        ----------
        path : str, pathlib.Path or binary file object
            The checkpoint.
        device : str
            Where to put the networks (``"cpu"`` reads a CUDA-trained checkpoint on CPU).
        actor_only : bool
            Read the actor alone, for inference.
        """
        dev = resolve_device(device)
        state = torch.load(path, map_location=dev, weights_only=True)
        _check_format(state)
        cfg_dict = dict(state["config"])
        cfg = DDPGConfig(**(cfg_dict | {"hidden": tuple(cfg_dict["hidden"])}))
        obs_space, action_space = (
            gym.spaces.Box(low, high, dtype=low.dtype)
            for low, high in (
                (state[f"{k}_low"].cpu().numpy(), state[f"{k}_high"].cpu().numpy())
                for k in ("obs", "action")
            )
        )
        agent = cls(cfg, obs_space, action_space, device=str(dev), actor_only=actor_only)
        agent.load_state_dict(state)
        return agent


def _frozen_copy(module: _M) -> _M:
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


def _check_format(state: dict[str, Any]) -> None:
    if state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"not a DDPG checkpoint (format {state.get('format')!r})")
    if state.get("version") != CHECKPOINT_VERSION:
        raise ValueError(
            f"DDPG checkpoint version {state.get('version')!r}, this code reads "
            f"{CHECKPOINT_VERSION}"
        )


class Policy(Protocol):
    """Anything that maps one observation to one action, as :meth:`DDPGAgent.act` does."""

    def act(self, obs: np.ndarray) -> np.ndarray: ...


def evaluate_policy(agent: Policy, env: gym.Env, episodes: int, seed: int) -> np.ndarray:
    """Returns of ``episodes`` deterministic episodes (no exploration noise).

    ``agent`` is a :class:`DDPGAgent` (its :meth:`~DDPGAgent.act` without exploration) or any
    other :class:`Policy`.

    Episode ``i`` starts from ``env.reset(seed=seed + i)``, so the same ``seed`` gives the same
    initial states and, for a deterministic environment, the same returns.

    Returns
    -------
    numpy.ndarray
        float64 (episodes,), the undiscounted return of each episode.
    """
    returns = np.zeros(episodes)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
            returns[i] += float(reward)
            done = terminated or truncated
    return returns


@dataclass
class History:
    """What a :func:`train` run did.

    Episode and evaluation records are parallel lists: ``episode_returns[k]`` ended at
    environment step ``episode_steps[k]``; ``eval_returns[k]`` (mean of the evaluation's
    episodes) was measured after step ``eval_steps[k]``. Losses are means over the updates of
    each evaluation window, recorded at ``loss_steps``.
    """

    steps: int = 0
    updates: int = 0
    episode_steps: list[int] = field(default_factory=list)
    episode_returns: list[float] = field(default_factory=list)
    eval_steps: list[int] = field(default_factory=list)
    eval_returns: list[float] = field(default_factory=list)
    eval_stds: list[float] = field(default_factory=list)
    loss_steps: list[int] = field(default_factory=list)
    critic_losses: list[float] = field(default_factory=list)
    actor_losses: list[float] = field(default_factory=list)
    wall_s: float = field(default=0.0, compare=False)
    """Whole run, evaluations included."""
    update_s: float = field(default=0.0, compare=False)
    """Time spent in :meth:`DDPGAgent.update` (sampling included)."""
    eval_s: float = field(default=0.0, compare=False)
    """Time spent in evaluations."""
    eval_seed: int | None = None
    """Seed of every evaluation's first episode (each evaluation replays the same episodes)."""
    best_step: int | None = None
    """Step of the best evaluation (set when :func:`train` was given ``best_path``)."""
    agent: DDPGAgent | None = field(default=None, compare=False, repr=False)
    """The trained agent (not compared: two histories are equal when their records are)."""

    @property
    def steps_per_s(self) -> float:
        """Environment steps per second of training (evaluations excluded)."""
        return self.steps / max(self.wall_s - self.eval_s, 1e-12)

    @property
    def updates_per_s(self) -> float:
        """Gradient updates per second spent updating."""
        return self.updates / max(self.update_s, 1e-12)

    def first_eval_step(self, threshold: float) -> int | None:
        """The first evaluation step whose mean return reached ``threshold`` (None: never)."""
        pairs = zip(self.eval_steps, self.eval_returns, strict=True)
        return next((s for s, r in pairs if r >= threshold), None)


def train(
    cfg: DDPGConfig,
    env: gym.Env,
    rng: np.random.Generator,
    *,
    eval_env: gym.Env | None = None,
    progress: Callable[[History], None] | None = None,
    checkpoint_path: str | Path | None = None,
    best_path: str | Path | None = None,
) -> History:
    """Train a DDPG agent on ``env`` for ``cfg.total_steps`` environment steps.

    Parameters
    ----------
    cfg : DDPGConfig
        The run's hyperparameters.
    env : gymnasium.Env
        Box observation and Box action spaces. An episode that ends ``terminated`` is not
        bootstrapped; one cut by ``truncated`` (a time limit) is.
    rng : numpy.random.Generator
        The run's only source of randomness: the torch initialisation seed, the reset seed
        of ``env``, the action-space seed (random warm-up actions), the replay samples, the
        exploration noise and the evaluation seed are all drawn from it.
    eval_env : gymnasium.Env, optional
        Where to evaluate every ``cfg.eval_every`` steps and at the end; by default a new
        instance of ``env.spec`` (no evaluation when ``env`` has no spec).
    progress : callable, optional
        Called with the history after each evaluation.
    checkpoint_path : str or pathlib.Path, optional
        Where to :meth:`DDPGAgent.save` after each evaluation and at the end.

    best_path : str or pathlib.Path, optional
        Where to save the actor (an actor-only checkpoint) each time an evaluation's mean
        return is the best so far; ``history.best_step`` names that evaluation's step.
    Returns
    -------
    History
        Returns, evaluations, losses and timings, and the trained agent (``history.agent``).
    """
    t_start = time.perf_counter()
    obs_space, action_space = _box(env.observation_space), _box(env.action_space)
    # One seeding block: every seed comes from rng.
    torch_seed, env_seed, space_seed, eval_seed = (int(s) for s in rng.integers(0, 2**31, 4))
    agent = DDPGAgent(cfg, obs_space, action_space, seed=torch_seed)
    action_space.seed(space_seed)
    own_eval = eval_env is None and env.spec is not None
    if own_eval:
        assert env.spec is not None
        eval_env = gym.make(env.spec)
    buffer = ReplayBuffer(cfg.buffer_size, int(np.prod(obs_space.shape)), agent.action_low.size)
    history = History(agent=agent, eval_seed=eval_seed)
    window: list[dict[str, float]] = []

    def evaluate() -> None:
        t = time.perf_counter()
        if eval_env is not None and cfg.eval_episodes > 0:
            returns = evaluate_policy(agent, eval_env, cfg.eval_episodes, eval_seed)
            history.eval_steps.append(history.steps)
            history.eval_returns.append(float(returns.mean()))
            history.eval_stds.append(float(returns.std()))
        if window:
            history.loss_steps.append(history.steps)
            history.critic_losses.append(float(np.mean([w["critic_loss"] for w in window])))
            history.actor_losses.append(float(np.mean([w["actor_loss"] for w in window])))
            window.clear()
        if checkpoint_path is not None:
            agent.save(checkpoint_path)
        improved = history.eval_returns and (
            history.best_step is None
            or history.eval_returns[-1] > max(history.eval_returns[:-1], default=-np.inf)
        )
        if best_path is not None and improved:
            agent.save(best_path, actor_only=True)
            history.best_step = history.steps
        history.eval_s += time.perf_counter() - t
        history.wall_s = time.perf_counter() - t_start
        if progress is not None:
            progress(history)

    try:
        obs, _ = env.reset(seed=env_seed)
        episode_return = 0.0
        for step in range(1, cfg.total_steps + 1):
            if step <= cfg.learning_starts:
                action = action_space.sample()
            else:
                action = agent.act(obs, explore=True, rng=rng)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            buffer.add(obs, action, float(reward), next_obs, terminated)
            episode_return += float(reward)
            obs = next_obs
            history.steps = step
            if terminated or truncated:
                history.episode_steps.append(step)
                history.episode_returns.append(episode_return)
                obs, _ = env.reset()
                episode_return = 0.0
            if step > cfg.learning_starts and step % cfg.train_freq == 0:
                t = time.perf_counter()
                for _ in range(cfg.gradient_steps):
                    window.append(agent.update(buffer.sample(cfg.batch_size, rng)))
                history.updates += cfg.gradient_steps
                history.update_s += time.perf_counter() - t
            if cfg.eval_every > 0 and step % cfg.eval_every == 0:
                evaluate()
        if cfg.eval_every <= 0 or cfg.total_steps % cfg.eval_every != 0:
            evaluate()
    finally:
        if own_eval and eval_env is not None:
            eval_env.close()
    history.wall_s = time.perf_counter() - t_start
    return history
