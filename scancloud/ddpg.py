"""Deep deterministic policy gradient (DDPG), after Lillicrap et al. (2015), in torch.

An actor :math:`\\mu(s)` and a critic :math:`Q(s, a)`, each with a target copy that follows it by
a soft update, learn off-policy from a replay buffer of transitions. Exploration adds Gaussian
noise to the actor's action in training; evaluation uses the actor alone. :func:`train` runs the
loop on any Gymnasium environment with Box observation and Box action spaces and returns a
:class:`History`; every random draw comes from the ``numpy.random.Generator`` it is given, so a
seeded run on CPU reproduces exactly.

With ``DDPGConfig.base_policy`` the actor is residual [5]_: its action is a fixed policy's
(a torch module of the observation) plus the network's output, clipped to the bounds; the
network starts near zero, so learning starts from the base policy and refines it.

Given a demonstrator (any ``obs -> action`` callable), :func:`train` learns from
demonstrations as Nair et al. [2]_ do: the demonstrator's transitions fill a buffer of their own
that is never overwritten, the critic learns from both buffers, and the actor's loss adds a
behaviour-cloning term on the demonstrations, kept only where the critic rates the
demonstrated action above the actor's (the Q-filter). Pre-training updates on the
demonstrations alone come first (as in DDPGfD [3]_; the actor imitates, unfiltered, while the
critic learns the demonstrator's values); exploration then starts from the demonstrated
behaviour instead of a random one.

References
----------
.. [1] T. P. Lillicrap, J. J. Hunt, A. Pritzel, N. Heess, T. Erez, Y. Tassa, D. Silver and
       D. Wierstra, "Continuous control with deep reinforcement learning", arXiv:1509.02971,
       2015.
.. [2] A. Nair, B. McGrew, M. Andrychowicz, W. Zaremba and P. Abbeel, "Overcoming exploration
       in reinforcement learning with demonstrations", ICRA 2018, arXiv:1709.10089.
.. [3] M. Vecerik, T. Hester, J. Scholz, F. Wang, O. Pietquin, B. Piot, N. Heess,
       T. Rothoerl, T. Lampe and M. Riedmiller, "Leveraging demonstrations for deep
       reinforcement learning on robotics problems with sparse rewards", arXiv:1707.08817, 2017.
.. [4] S. Ross, G. Gordon and D. Bagnell, "A reduction of imitation learning and structured
       prediction to no-regret online learning", AISTATS 2011.
.. [5] T. Silver, K. Allen, J. Tenenbaum and L. Kaelbling, "Residual policy learning",
       arXiv:1812.06298, 2018.
"""

from __future__ import annotations

import copy
import importlib
import itertools
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple, Protocol, Self, TypeVar

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from scancloud.collector import ActorSpec, Chunk, ChunkCollector, LocalCollector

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
    demo_steps: int = 0
    """Environment steps of the demonstrator recorded before learning (with a demonstrator
    given to :func:`train`; they replace the random warm-up)."""
    pretrain_updates: int = 0
    """Gradient updates on the demonstrations alone before the first exploring step."""
    bc_weight: float = 0.0
    """Weight of the Q-filtered behaviour-cloning term of the actor's loss (0: off)."""
    collect_chunk: int = 0
    """0: the serial loop (each step, then its updates). ``k > 0``: the environment steps
    in a child process (:class:`scancloud.collector.ChunkCollector`) ``k`` steps at a time,
    with the actor's weights as they were when the chunk began, while this process makes the
    previous chunk's updates: the two cores work at once, the policy acting lags by one chunk,
    and a seeded run still reproduces (the schedule is fixed, never timed)."""
    relabel: bool = False
    """Also ask the demonstrator what it would do in each observation the learner visits,
    and clone those labels (DAgger [4]_) instead of the demonstrations' own actions."""
    relabel_with_base: bool = False
    """With ``relabel`` and a residual base that is the demonstrator's own rule (the frontier
    survey for both, of one configuration): take each label from the base actions stored with
    the transition instead of asking the demonstrator in the child process. The labels are
    the same (the base acts on each row alone), computed once for a whole chunk."""
    base_policy: str = ""
    """Residual learning [5]_: ``"module:factory"`` of a torch module without trainable
    parameters, ``factory(**base_args)``, whose action the actor's output is added to (clipped
    to the bounds); ``""``: a plain actor. Only modules of the ``scancloud`` package are
    imported, so a checkpoint cannot name arbitrary code."""
    base_args: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the base policy's factory (plain numbers and strings)."""
    residual_scale: float | tuple[float, ...] = 1.0
    """A residual actor's largest correction, in half-ranges of the action (1: any action);
    one per action dimension when a tuple (0 leaves that dimension to the base)."""

    def __post_init__(self) -> None:
        # sequences arrive as lists from JSON and checkpoints: hold them as tuples
        object.__setattr__(self, "hidden", tuple(self.hidden))
        if not isinstance(self.residual_scale, int | float):
            object.__setattr__(self, "residual_scale", tuple(map(float, self.residual_scale)))
        if self.relabel_with_base and not (self.relabel and self.base_policy):
            raise ValueError("relabel_with_base needs relabel and a base_policy")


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


BaseActions = tuple[torch.Tensor | None, torch.Tensor | None, torch.Tensor | None]
"""A residual actor's base actions for one update: of its observations (batch then
demonstrations), its next observations, and its relabelled observations (None without)."""


class ReplayBuffer:
    """Preallocated ring buffer of transitions.

    Parameters
    ----------
    capacity : int
        Transitions held; once full, each :meth:`add` overwrites the oldest.
    obs_dim, action_dim : int
        Sizes of a flattened observation and action.
    with_base : bool
        Also hold a residual actor's base actions of each transition's observation and next
        observation (``base``, ``next_base``), given to :meth:`extend` when the rows are
        stored: the base depends on the observation alone, so it is computed once per stored
        transition instead of once per sampled row (:func:`train`).
    """

    def __init__(
        self, capacity: int, obs_dim: int, action_dim: int, with_base: bool = False
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, action_dim), np.float32)
        self.rewards = np.zeros(capacity, np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        shape = (capacity if with_base else 0, action_dim)
        self.base, self.next_base = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
        self.with_base = with_base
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
        if self.with_base:
            raise ValueError("a buffer with base actions takes rows through extend(rows, bases)")
        i = self.pos
        self.obs[i] = np.ravel(obs)
        self.actions[i] = np.ravel(action)
        self.rewards[i] = reward
        self.next_obs[i] = np.ravel(next_obs)
        self.terminated[i] = float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def extend(self, rows: Transitions, bases: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Store many transitions (as :meth:`add` would, one after another), vectorised;
        ``bases``: the base actions of their ``obs`` and ``next_obs`` (with ``with_base``)."""
        if (bases is not None) != self.with_base:
            raise ValueError(f"this buffer {'needs' if self.with_base else 'holds no'} bases")
        n = len(rows.rewards)
        if n > self.capacity:
            rows = Transitions(*(x[n - self.capacity :] for x in rows))
            bases = (
                None if bases is None else (bases[0][-self.capacity :], bases[1][-self.capacity :])
            )
            n = self.capacity
        idx = (self.pos + np.arange(n)) % self.capacity
        if bases is not None:
            self.base[idx], self.next_base[idx] = bases
        self.obs[idx] = rows.obs.reshape(n, -1)
        self.actions[idx] = rows.actions.reshape(n, -1)
        self.rewards[idx] = rows.rewards
        self.next_obs[idx] = rows.next_obs.reshape(n, -1)
        self.terminated[idx] = rows.terminated
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def stored(self) -> Transitions:
        """Every transition held, in storage order (views, not copies)."""
        n = self.size
        return Transitions(
            self.obs[:n], self.actions[:n], self.rewards[:n], self.next_obs[:n], self.terminated[:n]
        )

    def sample(self, batch_size: int, rng: np.random.Generator) -> Transitions:
        """``batch_size`` transitions drawn uniformly with replacement.

        Returns
        -------
        Transitions
            Copies (fancy indexing), safe to keep after later :meth:`add` calls.
        """
        return self.take(self.indices(batch_size, rng))

    def indices(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """The rows :meth:`sample` draws (the same draws of ``rng``)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        return rng.integers(0, self.size, size=batch_size)

    def take(self, idx: np.ndarray) -> Transitions:
        """The transitions of rows ``idx`` (copies)."""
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
    base : torch.nn.Module, optional
        A residual actor's base policy (``obs -> action``, no trainable parameters): the
        action is ``clip(base(obs) + residual_scale * half_range * tanh(net(obs)))`` (its
        gradient the unclipped sum's, a straight-through clip). None:
        the plain actor, ``bias + half_range * tanh(net(obs))``.
    residual_scale : float or sequence of float
        A residual actor's largest correction, in half-ranges (one, or one per dimension).
    """

    def __init__(
        self,
        obs_dim: int,
        action_low: np.ndarray,
        action_high: np.ndarray,
        hidden: tuple[int, ...],
        base: nn.Module | None = None,
        residual_scale: float | Sequence[float] = 1.0,
    ) -> None:
        super().__init__()
        low = torch.as_tensor(np.ravel(action_low), dtype=torch.float32)
        high = torch.as_tensor(np.ravel(action_high), dtype=torch.float32)
        self.net = _mlp([obs_dim, *hidden, low.numel()])
        self.register_buffer("action_scale", (high - low) / 2)
        self.register_buffer("action_bias", (high + low) / 2)
        if base is not None and any(p.requires_grad for p in base.parameters()):
            raise ValueError("a residual actor's base policy must have no trainable parameters")
        self.base = base
        scale = torch.as_tensor(residual_scale, dtype=torch.float32).reshape(-1)
        if scale.numel() not in (1, low.numel()) or torch.any(scale < 0):
            raise ValueError(
                f"residual_scale must be one value >= 0 or one per action dimension "
                f"({low.numel()}), got {residual_scale}"
            )
        scale = scale.expand(low.shape).clone()
        self.register_buffer("residual_scale", scale, persistent=False)  # from the config

    def forward(self, obs: torch.Tensor, base_action: torch.Tensor | None = None) -> torch.Tensor:
        """Actions, float32 (n, action_dim), within the bounds, for ``obs`` (n, obs_dim).

        ``base_action``: a residual actor's base actions for ``obs``, when already computed
        (the base depends on the observation alone).
        """
        out = torch.tanh(self.net(obs)) * self.action_scale
        if self.base is None:
            return out + self.action_bias
        low = self.action_bias - self.action_scale
        high = self.action_bias + self.action_scale
        if base_action is None:
            base_action = self.base(obs)
        action = base_action + self.residual_scale * out
        # clipped to the bounds, with the gradient of the unclipped sum: a hard clip's zero
        # gradient would leave a correction that once overshot a bound there for good
        return action + (torch.clamp(action, low, high) - action).detach()


class ConstantPolicy(nn.Module):
    """A base policy of one fixed action whatever the observation (a nominal set point)."""

    def __init__(self, action: list[float]) -> None:
        super().__init__()
        self.register_buffer("action", torch.as_tensor(action, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The action, repeated for each of ``obs``'s rows."""
        return self.action.expand(obs.shape[0], -1)


def constant_policy(action: list[float]) -> ConstantPolicy:
    """The factory of :class:`ConstantPolicy` (``base_policy="scancloud.ddpg:constant_policy"``)."""
    return ConstantPolicy(action)


def build_base(spec: str, args: Mapping[str, Any]) -> nn.Module | None:
    """The base policy ``"module:factory"`` names (:attr:`DDPGConfig.base_policy`), or None.

    Raises
    ------
    ValueError
        When ``spec`` is malformed, names a module outside the ``scancloud`` package, or its
        factory is missing.
    """
    if not spec:
        return None
    module, _, name = spec.partition(":")
    if not name or not module.startswith("scancloud."):
        raise ValueError(
            f"base policy {spec!r}: expected 'scancloud.<module>:<factory>' (only ScanCloud's "
            "own modules are imported)"
        )
    factory = getattr(importlib.import_module(module), name, None)
    if not callable(factory):
        raise ValueError(f"base policy {spec!r}: {module} has no factory {name!r}")
    base = factory(**args)
    base.requires_grad_(False)
    return base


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
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


def _adam(params: Iterable[nn.Parameter], lr: float) -> torch.optim.Adam:
    """Adam with its fused kernel (one call per step for all parameters: the per-parameter
    loop of the default costs about twice as much for these small networks on the CPU)."""
    return torch.optim.Adam(params, lr=lr, fused=True)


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
    actor_params: list[nn.Parameter]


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
            base = build_base(cfg.base_policy, cfg.base_args)
            self.actor = Actor(obs_dim, low, high, cfg.hidden, base, cfg.residual_scale).to(
                self.device
            )
            self._learner: _Learner | None = None
            if not actor_only:
                critic = Critic(obs_dim, action_dim, cfg.hidden).to(self.device)
                self._learner = _Learner(
                    critic,
                    _frozen_copy(self.actor),
                    _frozen_copy(critic),
                    _adam(self.actor.parameters(), cfg.actor_lr),
                    _adam(critic.parameters(), cfg.critic_lr),
                    [p for p in self.actor.parameters() if p.requires_grad],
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
        with torch.inference_mode():
            a = self.actor(x.unsqueeze(0))[0].cpu().numpy().astype(np.float64)
        if explore:
            if rng is None:
                raise ValueError("explore=True needs an rng")
            half = (self.action_high - self.action_low) / 2
            noise = rng.normal(0.0, self.cfg.noise_sigma, a.shape) * half
            a = np.clip(a + noise, self.action_low, self.action_high)
        return a.astype(np.float32).reshape(self.action_space.shape)

    def update(
        self,
        batch: Transitions,
        demos: Transitions | None = None,
        imitate: bool = False,
        labels: Transitions | None = None,
        base_actions: BaseActions | None = None,
    ) -> dict[str, float]:
        """One gradient step of the critic, then of the actor, then the soft target updates.

        Parameters
        ----------
        batch : Transitions
            A minibatch of the replay buffer.
        demos : Transitions, optional
            A minibatch of demonstrations: the critic and the actor learn from it too, and the
            actor's loss adds ``cfg.bc_weight`` times its Q-filtered behaviour-cloning term.
        imitate : bool
            Pre-training: the actor's loss is the behaviour-cloning term on ``demos`` alone,
            unfiltered (a critic that has seen only the demonstrated actions extrapolates
            arbitrarily to others, so neither its gradient nor its filter can be trusted yet).
        labels : Transitions, optional
            Observations the learner visited with the demonstrator's action for each (only
            ``obs`` and ``actions`` are read): the behaviour-cloning term uses them instead of
            ``demos`` (DAgger's relabelling, so the actor also learns what the demonstrator
            does in the states its own mistakes lead to).
        base_actions : BaseActions, optional
            A residual actor's base actions for these batches, computed before
            (:meth:`base_actions`); computed here (in one call of the base) when None.

        Notes
        -----
        Critic: minimise :math:`(Q(s, a) - y)^2` with
        :math:`y = r + \\gamma (1 - d) Q'(s', \\mu'(s'))`, ``d`` the terminated flag. Actor:
        minimise :math:`-Q(s, \\mu(s))`, plus, on the demonstrations :math:`(s_D, a_D)`,
        :math:`\\lambda\\,\\mathrm{mean}(\\|\\mu(s_D) - a_D\\|^2 [Q(s_D, a_D) > Q(s_D, \\mu(s_D))])`
        (Nair et al.'s Q-filter), the Q term then divided by the batch's mean
        :math:`|Q(s, \\mu(s))|` (Fujimoto and Gu's TD3+BC normalisation, so that ``bc_weight``
        does not depend on the scale of the rewards). Targets: :func:`soft_update` with
        ``cfg.tau``.

        Returns
        -------
        dict
            ``critic_loss`` (mean squared TD error before the step), ``actor_loss`` and ``q``
            (mean Q of the batch), floats; with ``demos`` also ``bc_loss`` and ``bc_share``
            (the share of demonstrations the Q-filter kept).
        """
        ln = self._require_learner()
        if base_actions is None:
            base_actions = self.base_actions([(batch, demos, labels)])[0] or (None, None, None)
        n_demo = 0 if demos is None else len(demos.obs)
        if demos is not None:
            batch = Transitions(
                *(np.concatenate([b, d]) for b, d in zip(batch, demos, strict=True))
            )
        obs, actions, rewards, next_obs, terminated = (
            torch.as_tensor(x, device=self.device) for x in batch
        )
        label_obs = None if labels is None else torch.as_tensor(labels.obs, device=self.device)
        base, base_next, base_labels = base_actions
        with torch.no_grad():
            next_q = ln.critic_target(next_obs, ln.actor_target(next_obs, base_next))
            y = rewards + self.cfg.gamma * (1.0 - terminated) * next_q
        q = ln.critic(obs, actions)
        critic_loss = torch.mean((q - y) ** 2)
        ln.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        ln.critic_opt.step()

        if imitate and not n_demo:
            raise ValueError("imitate=True needs demonstrations")
        bc = bool(n_demo and (self.cfg.bc_weight > 0 or imitate))
        relabelled = bc and labels is not None
        if relabelled:
            # the relabelled observations go through the actor with the batch's (one call);
            # the critic's gradient is needed on the batch's rows alone: the Q-filter's two Q
            # values of the labels are compared, not learnt from, so they come without one
            assert label_obs is not None
            bc_actions = torch.as_tensor(labels.actions, device=self.device)
            n, k = len(obs), len(label_obs)
            both = torch.cat([obs, label_obs])
            mu_all = self.actor(both, None if base is None else torch.cat([base, base_labels]))
            mu, bc_mu = mu_all[:n], mu_all[n:]
            q_mu = ln.critic(obs, mu)
            with torch.no_grad():
                q_bc = ln.critic(torch.cat([label_obs, label_obs]), torch.cat([bc_mu, bc_actions]))
            bc_q_mu, bc_q_label = q_bc[:k], q_bc[k:]
        else:
            mu = self.actor(obs, base)
            q_mu = ln.critic(obs, mu)
        actor_loss = -q_mu.mean()
        extra: dict[str, float] = {}
        if bc:
            if not relabelled:
                bc_obs, bc_actions = obs[-n_demo:], actions[-n_demo:]
                bc_mu, bc_q_mu = mu[-n_demo:], q_mu[-n_demo:]
                with torch.no_grad():
                    bc_q_label = ln.critic(bc_obs, bc_actions)
            keep = (bc_q_label > bc_q_mu.detach()).float()
            if imitate:
                keep = torch.ones_like(keep)
            bc_loss = (keep * ((bc_mu - bc_actions) ** 2).sum(dim=-1)).mean()
            q_scale = q_mu.detach().abs().mean().clamp_min(1e-6)
            rl_loss = actor_loss / q_scale + self.cfg.bc_weight * bc_loss
            actor_loss = bc_loss if imitate else rl_loss
            extra = {"bc_loss": float(bc_loss.detach()), "bc_share": float(keep.mean())}
        # the actor's gradient alone: backward() would also fill the critic's weight
        # gradients, which its next step discards (one matrix product per critic layer)
        params = ln.actor_params
        for p, g in zip(params, torch.autograd.grad(actor_loss, params), strict=True):
            p.grad = g
        ln.actor_opt.step()

        soft_update(ln.critic_target, ln.critic, self.cfg.tau)
        soft_update(ln.actor_target, self.actor, self.cfg.tau)
        return {
            "critic_loss": float(critic_loss.detach()),
            "actor_loss": float(actor_loss.detach()),
            "q": float(q.detach().mean()),
        } | extra

    def base_actions(
        self, draws: Sequence[tuple[Transitions, Transitions | None, Transitions | None]]
    ) -> list[BaseActions | None]:
        """The base actions of many updates' ``(batch, demos, labels)`` in one call of the base.

        The base acts on each row alone, so each update's share is what :meth:`update` would
        compute for it (bit for bit); one call for all saves the base's per-call cost. A list
        of Nones for a plain actor (:meth:`update` then needs none).
        """
        if self.actor.base is None or not draws:
            return [None] * len(draws)
        parts: list[np.ndarray] = []
        for batch, demos, labels in draws:
            parts += [batch.obs] + ([] if demos is None else [demos.obs])
            parts += [batch.next_obs] + ([] if demos is None else [demos.next_obs])
            parts += [] if labels is None else [labels.obs]
        out = iter(torch.split(self._base(np.concatenate(parts)), [len(p) for p in parts]))
        result: list[BaseActions | None] = []
        for _, demos, labels in draws:
            obs = next(out) if demos is None else torch.cat([next(out), next(out)])
            nxt = next(out) if demos is None else torch.cat([next(out), next(out)])
            result.append((obs, nxt, None if labels is None else next(out)))
        return result

    def _base(self, obs: np.ndarray) -> torch.Tensor:
        """A residual actor's base actions of rows ``obs`` (one call of the base)."""
        assert self.actor.base is not None
        with torch.no_grad():
            return self.actor.base(torch.as_tensor(obs, device=self.device))

    def stored_bases(self, rows: Transitions) -> tuple[np.ndarray, np.ndarray] | None:
        """The base actions of ``rows.obs`` and ``rows.next_obs`` (one call of the base), as a
        buffer ``with_base`` stores them; None for a plain actor."""
        if self.actor.base is None:
            return None
        n = len(rows.obs)
        both = self._base(np.concatenate([rows.obs, rows.next_obs])).cpu().numpy()
        return both[:n], both[n:]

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
        cfg = DDPGConfig(**cfg_dict)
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
    demo_s: float = field(default=0.0, compare=False)
    """Time spent demonstrating and pre-training (before the first learning step)."""
    wait_s: float = field(default=0.0, compare=False)
    """Time the learner spent waiting for the learning steps' chunks (the parallel loop: the
    child still stepping; the serial loop: the stepping itself)."""
    collect_env_s: float = field(default=0.0, compare=False)
    """Time the learning steps' chunks spent in ``env.step`` and ``env.reset``."""
    collect_act_s: float = field(default=0.0, compare=False)
    """Time the learning steps' chunks spent choosing actions (actor, noise)."""
    eval_seed: int | None = None
    """Seed of every evaluation's first episode (each evaluation replays the same episodes)."""
    best_step: int | None = None
    """Step of the best evaluation (set when :func:`train` was given ``best_path``)."""
    demo_returns: list[float] = field(default_factory=list)
    """Returns of the demonstrator's episodes (the last one may be cut by ``demo_steps``)."""
    pretrain_bc_losses: list[float] = field(default_factory=list)
    """Mean behaviour-cloning loss of each tenth of the pre-training updates."""
    agent: DDPGAgent | None = field(default=None, compare=False, repr=False)
    """The trained agent (not compared: two histories are equal when their records are)."""

    @property
    def steps_per_s(self) -> float:
        """Environment steps per second of training (evaluations, demonstrations and
        pre-training excluded)."""
        return self.steps / max(self.wall_s - self.eval_s - self.demo_s, 1e-12)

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
    demonstrator: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]] | None = None,
    env_factory: Callable[[], gym.Env] | None = None,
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
        of ``env``, the seed of the exploration noise and random warm-up actions
        (:mod:`scancloud.collector`), the replay samples and the evaluation seed are all
        drawn from it.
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
    demonstrator : callable, optional
        ``env -> (obs -> action)``: builds, for the environment it is given, the policy to
        learn from (see the module docstring). It acts for ``cfg.demo_steps`` steps before
        learning, then ``cfg.pretrain_updates`` updates learn from its transitions alone, and
        every later update adds a minibatch of them. Demonstration steps are not counted in
        ``history.steps``. Picklable (a module-level function) with ``cfg.collect_chunk``.
    env_factory : callable, optional
        ``() -> env``, picklable, building an environment like ``env`` in the child process
        that steps it when ``cfg.collect_chunk > 0`` (``env`` then serves for its spaces).

    Returns
    -------
    History
        Returns, evaluations, losses and timings, and the trained agent (``history.agent``).
    """
    t_start = time.perf_counter()
    obs_space, action_space = _box(env.observation_space), _box(env.action_space)
    # One seeding block: every seed comes from rng.
    torch_seed, env_seed, noise_seed, eval_seed = (int(s) for s in rng.integers(0, 2**31, 4))
    agent = DDPGAgent(cfg, obs_space, action_space, seed=torch_seed)
    own_eval = eval_env is None and env.spec is not None
    if own_eval:
        assert env.spec is not None
        eval_env = gym.make(env.spec)
    with_base = agent.actor.base is not None
    buffer = ReplayBuffer(
        cfg.buffer_size, int(np.prod(obs_space.shape)), agent.action_low.size, with_base
    )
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

    parallel = cfg.collect_chunk > 0
    if parallel and env_factory is None:
        raise ValueError("collect_chunk > 0 steps a child's environment: give env_factory")
    if parallel:
        assert env_factory is not None
        spec = ActorSpec.from_spaces(
            obs_space, action_space, cfg.hidden, cfg.base_policy, cfg.base_args, cfg.residual_scale
        )
        source: ChunkCollector | LocalCollector = ChunkCollector(
            env_factory, spec, env_seed, noise_seed, demonstrator
        )
    else:
        source = LocalCollector(env, agent.actor, env_seed, noise_seed, demonstrator)

    def learn(batches: int, demos: ReplayBuffer | None, labels: ReplayBuffer | None) -> None:
        t = time.perf_counter()
        for _ in range(batches):
            batch, demo, label, base = draw_update(
                cfg.batch_size, rng, buffer, demos, labels, agent.device
            )
            window.append(agent.update(batch, demo, labels=label, base_actions=base))
        history.updates += batches
        history.update_s += time.perf_counter() - t

    try:
        demos = labels = None
        if demonstrator is not None and cfg.demo_steps > 0:
            t_demo = time.perf_counter()
            source.start(cfg.demo_steps, "demo")
            demos = _demonstrations(source.result(), history, agent)
            _pretrain(agent, demos, cfg, rng, history)
            if cfg.relabel:  # the demonstrations are labelled already
                labels = ReplayBuffer(
                    cfg.buffer_size, demos.obs.shape[1], demos.actions.shape[1], with_base
                )
                n = len(demos)
                labels.extend(
                    demos.stored(), (demos.base[:n], demos.next_base[:n]) if with_base else None
                )
            history.demo_s = time.perf_counter() - t_demo

        def order(done: int, reset: bool = False) -> None:
            """Start the chunk after step ``done``: up to the next evaluation or warm-up end."""
            ends = [cfg.total_steps, done + (cfg.collect_chunk or 1)]
            if cfg.eval_every > 0:
                ends.append((done // cfg.eval_every + 1) * cfg.eval_every)
            if done < cfg.learning_starts:
                ends.append(cfg.learning_starts)
            actor = done >= cfg.learning_starts
            source.start(
                min(ends) - done,
                "actor" if actor else "random",
                agent.actor.state_dict() if actor and parallel else None,
                cfg.noise_sigma,
                reset=reset,
                label=actor and labels is not None and not cfg.relabel_with_base,
            )

        order(0, reset=demos is not None)
        step = 0
        while step < cfg.total_steps:
            t_wait = time.perf_counter()
            chunk = source.result()
            history.wait_s += time.perf_counter() - t_wait
            history.collect_env_s += chunk.env_s
            history.collect_act_s += chunk.act_s
            n = len(chunk.rewards)
            if parallel and step + n < cfg.total_steps:
                order(step + n)  # the child steps on with these weights while we learn
            rows = Transitions(*chunk[:5])
            bases = agent.stored_bases(rows)  # once per stored transition
            buffer.extend(rows, bases)
            if labels is not None and step >= cfg.learning_starts:  # the actor's chunks
                said = bases[0] if cfg.relabel_with_base and bases is not None else chunk.labels
                if said is not None:
                    labels.extend(Transitions(chunk.obs, said, *chunk[2:5]), bases)
            for i, ret in chunk.episode_ends:
                history.episode_steps.append(step + i + 1)
                history.episode_returns.append(ret)
            due = [
                s
                for s in range(step + 1, step + n + 1)
                if s > cfg.learning_starts and s % cfg.train_freq == 0
            ]
            learn(len(due) * cfg.gradient_steps, demos, labels)
            step += n
            history.steps = step
            if cfg.eval_every > 0 and step % cfg.eval_every == 0:
                evaluate()
            if not parallel and step < cfg.total_steps:
                order(step)
        if cfg.eval_every <= 0 or cfg.total_steps % cfg.eval_every != 0:
            evaluate()
    finally:
        source.close()
        if own_eval and eval_env is not None:
            eval_env.close()
    history.wall_s = time.perf_counter() - t_start
    return history


def draw_update(
    batch_size: int,
    rng: np.random.Generator,
    buffer: ReplayBuffer,
    demos: ReplayBuffer | None,
    labels: ReplayBuffer | None,
    device: torch.device,
) -> tuple[Transitions, Transitions | None, Transitions | None, BaseActions | None]:
    """One update's minibatches (demonstrations, then labels, then replay, as ``rng`` draws
    them) and, from buffers ``with_base``, their stored base actions (None without)."""
    demo_rows = None if demos is None else (demos, demos.indices(batch_size, rng))
    label_rows = None if labels is None else (labels, labels.indices(batch_size, rng))
    batch_rows = (buffer, buffer.indices(batch_size, rng))
    base = None
    if buffer.with_base:
        base = _stored([batch_rows] + ([demo_rows] if demo_rows else []), label_rows, device)
    demo, label = (None if r is None else r[0].take(r[1]) for r in (demo_rows, label_rows))
    return buffer.take(batch_rows[1]), demo, label, base


def _stored(
    rows: list[tuple[ReplayBuffer, np.ndarray]],
    label_rows: tuple[ReplayBuffer, np.ndarray] | None,
    device: torch.device,
) -> BaseActions:
    """The stored base actions of an update's rows: of ``obs`` and ``next_obs`` over ``rows``
    (batch, then demonstrations) and of the relabelled ``obs`` of ``label_rows``."""

    def cat(name: str) -> torch.Tensor:
        parts = [getattr(b, name)[i] for b, i in rows]
        return torch.as_tensor(np.concatenate(parts), device=device)

    labels = None
    if label_rows is not None:
        labels = torch.as_tensor(label_rows[0].base[label_rows[1]], device=device)
    return cat("base"), cat("next_base"), labels


def _demonstrations(chunk: Chunk, history: History, agent: DDPGAgent) -> ReplayBuffer:
    """The demonstrator's chunk as a buffer of its own (with the agent's base actions when
    it has a base); its episodes' returns in ``history``."""
    rows = Transitions(*chunk[:5])
    bases = agent.stored_bases(rows)
    demos = ReplayBuffer(
        len(chunk.rewards), chunk.obs.shape[1], chunk.actions.shape[1], bases is not None
    )
    demos.extend(rows, bases)
    history.demo_returns.extend(ret for _, ret in chunk.episode_ends)
    if not chunk.episode_ends or chunk.episode_ends[-1][0] != len(chunk.rewards) - 1:
        history.demo_returns.append(chunk.open_return)  # the episode the chunk cut off
    return demos


def _pretrain(
    agent: DDPGAgent,
    demos: ReplayBuffer,
    cfg: DDPGConfig,
    rng: np.random.Generator,
    history: History,
) -> None:
    """``cfg.pretrain_updates`` updates on the demonstrations alone (the actor imitates)."""
    pretrain_window: list[float] = []
    t = time.perf_counter()
    for k in range(cfg.pretrain_updates):
        i, j = demos.indices(cfg.batch_size, rng), demos.indices(cfg.batch_size, rng)
        base = _stored([(demos, i), (demos, j)], None, agent.device) if demos.with_base else None
        loss = agent.update(demos.take(i), demos.take(j), imitate=True, base_actions=base)
        pretrain_window.append(loss["bc_loss"])
        if (k + 1) % max(1, cfg.pretrain_updates // 10) == 0:
            history.pretrain_bc_losses.append(float(np.mean(pretrain_window)))
            pretrain_window.clear()
    history.updates += cfg.pretrain_updates
    history.update_s += time.perf_counter() - t
