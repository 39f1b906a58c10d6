"""Environment stepping in a child process, in chunks, for overlapping it with learning.

A :class:`ChunkCollector` owns one environment in a child process (the ``"spawn"`` start
method; torch there runs on one thread). The parent orders a chunk of ``steps`` environment
steps with :meth:`~ChunkCollector.start`, which returns at once, does other work (gradient
updates), and collects the transitions with :meth:`~ChunkCollector.result`. Which weights act
in a chunk, and how long it is, is decided by the parent's calls alone, never by timing, so a
seeded run reproduces exactly however fast either process is.

The episode runs on across chunks as in the serial loop of :func:`scancloud.ddpg.train`: the
first reset is ``env.reset(seed=env_seed)``, each later one ``env.reset()``, right after the
step that ended an episode (``terminated`` or ``truncated``).

Seeding in the child: the exploration noise of ``"actor"`` chunks comes from
``numpy.random.default_rng(noise_seed)``, created once; the uniform actions of ``"random"``
chunks from ``env.action_space``, seeded once with :func:`action_space_seed` of
``noise_seed`` (a stream independent of the noise's: Gymnasium seeds a space exactly as
``default_rng`` does, so seeding both with ``noise_seed`` would replay the same bits). Both
streams run on across chunks. The torch seed of the child plays no part: an ``"actor"`` chunk
acts with the weights the parent sent.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import time
import traceback
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import TYPE_CHECKING, Any, NamedTuple, Self

import gymnasium as gym
import numpy as np

if TYPE_CHECKING:
    import torch

    from scancloud.ddpg import Actor

MODES = ("random", "actor", "demo")
"""What can act in a chunk: uniform samples of the action space, the actor, the demonstrator."""
START_METHOD = "spawn"
"""The multiprocessing start method of the child (a fresh interpreter: no inherited state)."""
_CLOSE_TIMEOUT_S = 10.0


class CollectorError(RuntimeError):
    """The child failed (an exception in the environment, the actor or the demonstrator, or
    the child died); the message carries the child's traceback."""


@dataclass(frozen=True)
class ActorSpec:
    """What the child needs to rebuild a :class:`scancloud.ddpg.Actor` (weights come apart).

    Attributes
    ----------
    obs_dim : int
        Size of a flattened observation.
    action_low, action_high : tuple of float
        Bounds of the Box action space, flattened.
    hidden : tuple of int
        Hidden-layer widths.
    base_policy : str
        A residual actor's base (:attr:`scancloud.ddpg.DDPGConfig.base_policy`; "" for none).
    base_args : tuple of (str, value) pairs
        Its factory's keyword arguments.
    residual_scale : float or tuple of float
        Its largest correction, in half-ranges (one, or one per action dimension).
    """

    obs_dim: int
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    hidden: tuple[int, ...]
    base_policy: str = ""
    base_args: tuple[tuple[str, Any], ...] = ()
    residual_scale: float | tuple[float, ...] = 1.0

    @classmethod
    def from_spaces(
        cls,
        observation_space: gym.Space,
        action_space: gym.Space,
        hidden: tuple[int, ...],
        base_policy: str = "",
        base_args: Mapping[str, Any] | None = None,
        residual_scale: float | tuple[float, ...] = 1.0,
    ) -> Self:
        """The spec of an actor for these (Box) spaces, as :class:`scancloud.ddpg.DDPGAgent`
        builds it."""
        if not isinstance(observation_space, gym.spaces.Box) or not isinstance(
            action_space, gym.spaces.Box
        ):
            raise TypeError("ActorSpec needs Box spaces")
        low = action_space.low.astype(np.float64).ravel()
        high = action_space.high.astype(np.float64).ravel()
        return cls(
            int(np.prod(observation_space.shape)),
            tuple(float(v) for v in low),
            tuple(float(v) for v in high),
            tuple(int(h) for h in hidden),
            base_policy,
            tuple(sorted((base_args or {}).items())),
            residual_scale,
        )

    def build(self) -> Actor:
        """A new actor of this spec (randomly initialised, on CPU)."""
        from scancloud.ddpg import Actor, build_base  # here: scancloud.ddpg imports this module

        base = build_base(self.base_policy, dict(self.base_args))
        low, high = np.array(self.action_low), np.array(self.action_high)
        return Actor(self.obs_dim, low, high, self.hidden, base, self.residual_scale)


class Chunk(NamedTuple):
    """The transitions of one chunk of ``n`` steps, shaped as :class:`scancloud.ddpg.Transitions`.

    ``obs`` and ``next_obs`` are float32 (n, obs_dim), ``actions`` float32 (n, action_dim),
    ``rewards`` and ``terminated`` float32 (n,). ``next_obs[i]`` is the observation the step
    returned (the last of its episode when the step ended one), not the reset's.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    episode_ends: list[tuple[int, float]]
    """``(i, return)`` for each step ``i`` (index in the chunk) that ended an episode
    (terminated or truncated), with the undiscounted return of that whole episode (summed
    across chunk boundaries)."""
    open_return: float
    """Return so far of the episode still running after the chunk's last step (0.0 when that
    step ended one)."""
    env_s: float
    """Child seconds spent in ``env.step`` and ``env.reset`` for this chunk."""
    act_s: float
    """Child seconds spent choosing the actions (actor forward pass, noise, demonstrator)."""
    labels: np.ndarray | None = None
    """float32 (n, action_dim): the demonstrator's action for each ``obs`` (chunks started
    with ``label=True``; DAgger's relabelling), else None."""


def action_space_seed(noise_seed: int) -> int:
    """The seed of the child's ``env.action_space`` (``"random"`` chunks) for ``noise_seed``.

    The first word of the first spawned child of ``numpy.random.SeedSequence(noise_seed)``: a
    stream independent of ``default_rng(noise_seed)``'s, which draws the exploration noise.
    """
    return int(np.random.SeedSequence(noise_seed).spawn(1)[0].generate_state(1)[0])


def _as_numpy_state(state: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Weights as numpy arrays (they pickle as raw bytes, far cheaper than torch tensors)."""
    out: dict[str, np.ndarray] = {}
    for k, v in state.items():
        arr = v.detach().cpu().numpy() if hasattr(v, "detach") else v
        out[k] = np.ascontiguousarray(arr)
    return out


class _Stepper:
    """The child's side: the environment, its running episode, the actor and the seeded
    streams."""

    def __init__(
        self,
        env_factory: Callable[[], gym.Env],
        actor_spec: ActorSpec,
        env_seed: int,
        noise_seed: int,
        demonstrator_factory: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]] | None,
        actor: Actor | None = None,
    ) -> None:
        import torch

        self.env = env_factory()
        space = self.env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise TypeError(f"the collector needs a Box action space, got {space!r}")
        self.action_low = space.low.astype(np.float64).ravel()
        self.action_high = space.high.astype(np.float64).ravel()
        if not (
            np.array_equal(self.action_low, actor_spec.action_low)
            and np.array_equal(self.action_high, actor_spec.action_high)
        ):
            raise ValueError("the actor spec's action bounds are not the environment's")
        self.env_seed = env_seed
        space.seed(action_space_seed(noise_seed))
        self.noise_rng = np.random.default_rng(noise_seed)
        self.actor_spec = actor_spec
        if actor is None:
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(0)  # the initial weights are always replaced by the parent's
                actor = actor_spec.build().eval()
            actor.requires_grad_(False)
        self.actor = actor
        self.demonstrator = None if demonstrator_factory is None else demonstrator_factory(self.env)
        self.obs: np.ndarray | None = None
        self.episode_return = 0.0

    def load(self, state: Mapping[str, np.ndarray]) -> None:
        import torch

        self.actor.load_state_dict({k: torch.from_numpy(v) for k, v in state.items()})

    def _act(self, obs: np.ndarray, mode: str, noise_sigma: float) -> np.ndarray:
        """One action, exactly as :meth:`scancloud.ddpg.DDPGAgent.act` (explore=True) or
        ``train``'s warm-up and demonstration loops choose it."""
        import torch

        space = self.env.action_space
        if mode == "random":
            return space.sample()
        if mode == "demo":
            assert self.demonstrator is not None
            return np.asarray(self.demonstrator(obs), np.float32)
        x = torch.as_tensor(np.ravel(obs), dtype=torch.float32)
        with torch.inference_mode():
            a = self.actor(x.unsqueeze(0))[0].numpy().astype(np.float64)
        half = (self.action_high - self.action_low) / 2
        noise = self.noise_rng.normal(0.0, noise_sigma, a.shape) * half
        a = np.clip(a + noise, self.action_low, self.action_high)
        return a.astype(np.float32).reshape(space.shape)

    def run(self, steps: int, mode: str, noise_sigma: float, reset: bool, label: bool) -> Chunk:
        env = self.env
        env_s = act_s = 0.0
        t = time.perf_counter()
        if self.obs is None:
            self.obs, _ = env.reset(seed=self.env_seed)
        elif reset:
            self.obs, _ = env.reset()
        if reset:
            self.episode_return = 0.0
        env_s += time.perf_counter() - t
        obs_dim, act_dim = self.actor_spec.obs_dim, len(self.actor_spec.action_low)
        obs_buf = np.zeros((steps, obs_dim), np.float32)
        next_buf = np.zeros((steps, obs_dim), np.float32)
        act_buf = np.zeros((steps, act_dim), np.float32)
        rew_buf = np.zeros(steps, np.float32)
        term_buf = np.zeros(steps, np.float32)
        ends: list[tuple[int, float]] = []
        labels = np.zeros((steps, act_dim), np.float32) if label else None
        if label and self.demonstrator is None:
            raise ValueError("label=True needs a demonstrator")
        for i in range(steps):
            t0 = time.perf_counter()
            action = self._act(self.obs, mode, noise_sigma)
            if labels is not None:
                assert self.demonstrator is not None
                labels[i] = np.ravel(self.demonstrator(self.obs))
            t1 = time.perf_counter()
            next_obs, reward, terminated, truncated, _ = env.step(action)
            t2 = time.perf_counter()
            obs_buf[i] = np.ravel(self.obs)
            act_buf[i] = np.ravel(action)
            rew_buf[i] = float(reward)
            next_buf[i] = np.ravel(next_obs)
            term_buf[i] = float(terminated)
            self.episode_return += float(reward)
            self.obs = next_obs
            act_s += t1 - t0
            env_s += t2 - t1
            if terminated or truncated:
                ends.append((i, self.episode_return))
                t3 = time.perf_counter()
                self.obs, _ = env.reset()
                env_s += time.perf_counter() - t3
                self.episode_return = 0.0
        return Chunk(
            obs_buf,
            act_buf,
            rew_buf,
            next_buf,
            term_buf,
            ends,
            self.episode_return,
            env_s,
            act_s,
            labels,
        )


def _child_main(
    conn: Connection,
    env_factory: Callable[[], gym.Env],
    actor_spec: ActorSpec,
    env_seed: int,
    noise_seed: int,
    demonstrator_factory: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]] | None,
) -> None:
    """The child's loop: one reply (``("ok", chunk)`` or ``("error", traceback)``) per order.

    After a failure (building the environment included) every later order is answered with
    the same error: the environment's state is unknown. Exits on ``("close",)`` or when the
    parent's end of the pipe closes.
    """
    import torch

    torch.set_num_threads(1)
    stepper: _Stepper | None = None
    failure: str | None = None
    try:
        stepper = _Stepper(env_factory, actor_spec, env_seed, noise_seed, demonstrator_factory)
    except Exception:
        failure = traceback.format_exc()
    try:
        while True:
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                break
            if msg[0] == "close":
                break
            _, steps, mode, state, noise_sigma, reset, label = msg
            if failure is None:
                assert stepper is not None
                try:
                    if state is not None:
                        stepper.load(state)
                    reply: tuple[str, Any] = (
                        "ok",
                        stepper.run(steps, mode, noise_sigma, reset, label),
                    )
                except Exception:
                    failure = traceback.format_exc()
            if failure is not None:
                reply = ("error", failure)
            conn.send(reply)
    finally:
        if stepper is not None:
            with contextlib.suppress(Exception):
                stepper.env.close()
        conn.close()


def _shutdown(process: BaseProcess, conn: Connection, graceful: bool) -> None:
    """Stop the child: a close order (when it is idle), then terminate, then kill."""
    if graceful and process.is_alive():
        with contextlib.suppress(BrokenPipeError, OSError):
            conn.send(("close",))
        process.join(_CLOSE_TIMEOUT_S)
    if process.is_alive():
        process.terminate()
        process.join(_CLOSE_TIMEOUT_S)
    if process.is_alive():
        process.kill()
        process.join()
    conn.close()


class ChunkCollector:
    """One environment stepping in a child process, a chunk of steps per order.

    Parameters
    ----------
    env_factory : callable
        ``() -> gymnasium.Env`` with a Box action space, picklable (a module-level function,
        or a ``functools.partial`` of one, e.g. ``partial(gym.make, "Pendulum-v1")``); called
        once, in the child.
    actor_spec : ActorSpec
        The actor that acts in ``"actor"`` chunks (its bounds must be the environment's).
    env_seed : int
        Seed of the environment's first reset.
    noise_seed : int
        Seed of the exploration noise and of the random actions (see the module docstring).
    demonstrator_factory : callable, optional
        ``env -> (obs -> action)``, picklable; called once in the child with its environment.
        Needed for ``"demo"`` chunks.

    Notes
    -----
    The child starts here, without waiting: its start-up (a fresh interpreter importing
    torch, Gymnasium and the environment's modules, then building the environment) overlaps
    with the caller's work and delays the first :meth:`result`. Use as a context manager, or
    call :meth:`close`; a collector that is garbage-collected, and the interpreter's exit,
    stop the child too. With the spawn start method the caller's main module is imported in
    the child, so a script must guard its entry point with ``if __name__ == "__main__"``.
    """

    def __init__(
        self,
        env_factory: Callable[[], gym.Env],
        actor_spec: ActorSpec,
        env_seed: int,
        noise_seed: int,
        demonstrator_factory: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]] | None = None,
    ) -> None:
        ctx = mp.get_context(START_METHOD)
        self._conn, child_conn = ctx.Pipe(duplex=True)
        self._process = ctx.Process(
            target=_child_main,
            args=(child_conn, env_factory, actor_spec, env_seed, noise_seed, demonstrator_factory),
            name="scancloud-collector",
            daemon=True,
        )
        self._process.start()
        child_conn.close()  # so that the child's death reads as EOF here
        self._finalizer = weakref.finalize(self, _shutdown, self._process, self._conn, False)
        self._has_demo = demonstrator_factory is not None
        self._has_weights = False
        self._pending = False
        self._closed = False

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def pending(self) -> bool:
        """Whether a chunk was started and its :meth:`result` not yet taken."""
        return self._pending

    def is_alive(self) -> bool:
        """Whether the child process is running."""
        return self._process.is_alive()

    def start(
        self,
        steps: int,
        mode: str,
        actor_state: Mapping[str, torch.Tensor | np.ndarray] | None = None,
        noise_sigma: float = 0.0,
        *,
        reset: bool = False,
        label: bool = False,
    ) -> None:
        """Order the next chunk; returns at once (the child steps while the caller works).

        Parameters
        ----------
        steps : int
            Environment steps of the chunk (>= 1).
        mode : str
            What acts: ``"random"`` (``env.action_space.sample()``), ``"actor"`` (the actor,
            plus Gaussian noise of ``noise_sigma`` action half-ranges, clipped to the bounds,
            as :meth:`scancloud.ddpg.DDPGAgent.act` with ``explore=True``; the noise is drawn
            even when ``noise_sigma`` is 0) or ``"demo"`` (the demonstrator).
        actor_state : dict, optional
            The actor's ``state_dict()`` (CPU tensors or numpy arrays), loaded before the
            chunk; None keeps the weights last sent. The first ``"actor"`` chunk needs it.
            The weights are copied at this call: later updates do not reach this chunk.
        noise_sigma : float
            Standard deviation of the exploration noise (``"actor"`` only).
        reset : bool
            Abandon the running episode (it is not reported) and start the chunk from a new
            one, ``env.reset()``, as :func:`scancloud.ddpg.train` does after demonstrating.
        label : bool
            Also record the demonstrator's action for every observation (``Chunk.labels``).

        Raises
        ------
        RuntimeError
            When a chunk is pending (take its :meth:`result` first) or the collector is closed.
        ValueError
            For a bad ``steps`` or ``mode``, ``"actor"`` without weights, ``"demo"`` without
            a demonstrator.
        """
        if self._closed:
            raise RuntimeError("the collector is closed")
        if self._pending:
            raise RuntimeError("a chunk is pending: take its result() first")
        if steps < 1:
            raise ValueError(f"steps must be >= 1, got {steps}")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if (mode == "demo" or label) and not self._has_demo:
            raise ValueError('"demo" chunks and labels need a demonstrator_factory')
        state = None if actor_state is None else _as_numpy_state(actor_state)
        if mode == "actor" and state is None and not self._has_weights:
            raise ValueError('the first "actor" chunk needs actor_state')
        order = ("chunk", int(steps), mode, state, float(noise_sigma), bool(reset), bool(label))
        try:
            self._conn.send(order)
        except (BrokenPipeError, ConnectionResetError) as e:
            raise CollectorError(
                f"the collector's child is gone (exit code {self._process.exitcode})"
            ) from e
        self._has_weights = self._has_weights or state is not None
        self._pending = True

    def result(self) -> Chunk:
        """Wait for the chunk :meth:`start` ordered and return it.

        Raises
        ------
        CollectorError
            When the child failed (the message holds its traceback) or died.
        RuntimeError
            When no chunk is pending.
        """
        if not self._pending:
            raise RuntimeError("no chunk is pending: start() one first")
        self._pending = False
        try:
            status, payload = self._conn.recv()
        except (EOFError, OSError) as e:
            self._process.join(1.0)
            raise CollectorError(
                f"the collector's child died (exit code {self._process.exitcode})"
            ) from e
        if status == "error":
            raise CollectorError(f"the collector's child failed:\n{payload}")
        return payload

    def close(self) -> None:
        """Stop the child (idempotent). A pending chunk is abandoned: the child is
        terminated rather than waited for."""
        if self._closed:
            return
        self._closed = True
        self._finalizer.detach()
        _shutdown(self._process, self._conn, graceful=not self._pending)
        self._pending = False


class LocalCollector:
    """:class:`ChunkCollector`'s interface, stepping in this process with a live actor.

    The serial schedule of :func:`scancloud.ddpg.train`: a chunk runs when its
    :meth:`result` is asked for, with the actor's weights of that moment (``actor_state`` is
    not needed: the actor is shared), under the same seeding as the child's.

    Parameters
    ----------
    env : gymnasium.Env
        The environment (stepped here).
    actor : scancloud.ddpg.Actor
        The actor that acts in ``"actor"`` chunks, shared with the learner.
    env_seed, noise_seed : int
        As :class:`ChunkCollector`'s.
    demonstrator_factory : callable, optional
        ``env -> (obs -> action)``, called once with ``env``.
    """

    def __init__(
        self,
        env: gym.Env,
        actor: Actor,
        env_seed: int,
        noise_seed: int,
        demonstrator_factory: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]] | None = None,
    ) -> None:
        spec = ActorSpec.from_spaces(env.observation_space, env.action_space, hidden=())
        self._stepper = _Stepper(
            lambda: env, spec, env_seed, noise_seed, demonstrator_factory, actor=actor
        )
        self._order: tuple[int, str, float, bool, bool] | None = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(
        self,
        steps: int,
        mode: str,
        actor_state: Mapping[str, Any] | None = None,
        noise_sigma: float = 0.0,
        *,
        reset: bool = False,
        label: bool = False,
    ) -> None:
        """Note the order (:meth:`ChunkCollector.start`'s parameters; ``actor_state`` is
        ignored)."""
        if self._order is not None:
            raise RuntimeError("a chunk is pending: take its result() first")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self._order = (int(steps), mode, float(noise_sigma), bool(reset), bool(label))

    def result(self) -> Chunk:
        """Run the ordered chunk now and return it."""
        if self._order is None:
            raise RuntimeError("no chunk is pending: start() one first")
        order, self._order = self._order, None
        import torch

        with torch.no_grad():
            return self._stepper.run(*order)

    def close(self) -> None:
        """Nothing to stop (the environment belongs to the caller)."""
