"""Our DDPG (:mod:`scancloud.ddpg`) on Gymnasium ``Pendulum-v1``, beside Stable-Baselines3's.

The figure is the mean deterministic evaluation return (10 episodes from fixed initial
states, no exploration noise) every 1,000 steps of a 20,000-step run, and the first step at
which it reached -200 (rl-baselines3-zoo reports -152 +- 94 for its DDPG on Pendulum-v1). The
full run trains two seeds. The baseline, measured in the same run on the same environment and
device, is Stable-Baselines3's DDPG with the same hyperparameters (learning rate, net size,
buffer 5e4, batch 32, tau, gamma, Gaussian noise, warm-up, one update per step, steps) and
the same evaluations; both report gradient updates per second of updating and environment
steps per second of training (evaluations excluded). Both run with one torch thread, the
fastest setting for these small networks on CPU.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, replace
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from rich.console import Console

from bench._procs import figures_table, load_avg, machine_info, print_machine
from scancloud.ddpg import DDPGConfig, History, evaluate_policy, resolve_device, train

ENV_ID = "Pendulum-v1"
FULL_STEPS = 20_000
QUICK_STEPS = 3_000
FULL_SEEDS = (0, 1)
QUICK_SEEDS = (0,)
TARGET_RETURN = -200.0
ZOO_DDPG = "-152 +- 94"
TORCH_THREADS = 1
CONFIG = DDPGConfig(
    hidden=(256, 256),
    actor_lr=1e-3,
    critic_lr=1e-3,
    gamma=0.99,
    tau=0.005,
    buffer_size=50_000,
    batch_size=32,
    noise_sigma=0.1,
    learning_starts=1_000,
    train_freq=1,
    gradient_steps=1,
    total_steps=FULL_STEPS,
    eval_every=1_000,
    eval_episodes=10,
)
EVAL_SEED = 10_000


class _SB3Policy:
    """An SB3 model seen through the ``act(obs)`` of :func:`evaluate_policy`."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.model.predict(obs, deterministic=True)[0]


def run_ours(cfg: DDPGConfig, seed: int, on_eval: Callable[[History], None]) -> History:
    """One seeded training run of our DDPG, evaluated on its own ``Pendulum-v1``."""
    env, eval_env = gym.make(ENV_ID), gym.make(ENV_ID)
    try:
        return train(cfg, env, np.random.default_rng(seed), eval_env=eval_env, progress=on_eval)
    finally:
        env.close()
        eval_env.close()


def run_sb3(cfg: DDPGConfig, seed: int) -> dict[str, Any] | None:
    """The same run with Stable-Baselines3's DDPG; None when it is not installed."""
    try:
        from stable_baselines3 import DDPG
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        return None

    class TimedDDPG(DDPG):
        update_s = 0.0

        def train(self, gradient_steps: int, batch_size: int = 100) -> None:
            t = time.perf_counter()
            super().train(gradient_steps, batch_size)
            self.update_s += time.perf_counter() - t

    env, eval_env = gym.make(ENV_ID), gym.make(ENV_ID)
    steps: list[int] = []
    returns: list[float] = []
    eval_s = [0.0]

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % cfg.eval_every == 0:
                t = time.perf_counter()
                r = evaluate_policy(_SB3Policy(self.model), eval_env, cfg.eval_episodes, EVAL_SEED)
                steps.append(self.num_timesteps)
                returns.append(float(r.mean()))
                eval_s[0] += time.perf_counter() - t
            return True

    half = (env.action_space.high - env.action_space.low) / 2
    model = TimedDDPG(
        "MlpPolicy",
        env,
        learning_rate=cfg.actor_lr,
        buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=cfg.gamma,
        train_freq=cfg.train_freq,
        gradient_steps=cfg.gradient_steps,
        action_noise=NormalActionNoise(np.zeros_like(half), cfg.noise_sigma * half),
        policy_kwargs={"net_arch": list(cfg.hidden)},
        seed=seed,
        device=str(resolve_device(cfg.device)),
    )
    t = time.perf_counter()
    try:
        model.learn(cfg.total_steps, callback=Evaluate())
    finally:
        env.close()
        eval_env.close()
    wall = time.perf_counter() - t
    updates = int(model._n_updates)
    return {
        "eval_steps": steps,
        "eval_returns": returns,
        "updates": updates,
        "updates_per_s": updates / max(model.update_s, 1e-12),
        "steps_per_s": cfg.total_steps / max(wall - eval_s[0], 1e-12),
        "wall_s": wall,
    }


def _first(steps: list[int], returns: list[float]) -> int | None:
    return next((s for s, r in zip(steps, returns, strict=True) if r >= TARGET_RETURN), None)


def _step_text(step: int | None) -> str:
    return "never" if step is None else f"{step:,}"


def _row(
    name: str,
    returns: list[float],
    first: int | None,
    updates_per_s: float,
    steps_per_s: float,
    wall_s: float,
) -> list[str]:
    return [
        name,
        f"{returns[-1]:.1f}",
        f"{max(returns):.1f}",
        _step_text(first),
        f"{updates_per_s:.0f}",
        f"{steps_per_s:.0f}",
        f"{wall_s:.0f}",
    ]


def main(console: Console, quick: bool = False) -> dict:
    steps = QUICK_STEPS if quick else FULL_STEPS
    seeds = QUICK_SEEDS if quick else FULL_SEEDS
    cfg = replace(CONFIG, total_steps=steps)
    info = machine_info()
    print_machine(console, info, f"bench ddpg-pendulum ({'quick' if quick else 'full'})")
    device = resolve_device(cfg.device)
    threads = torch.get_num_threads()
    torch.set_num_threads(TORCH_THREADS)
    console.print(
        f"{ENV_ID}, {steps:,} steps, seeds {', '.join(map(str, seeds))}; device {device}, "
        f"torch threads {TORCH_THREADS}; hidden {cfg.hidden}, lr {cfg.actor_lr:g}/"
        f"{cfg.critic_lr:g}, gamma {cfg.gamma}, tau {cfg.tau}, buffer {cfg.buffer_size:,}, "
        f"batch {cfg.batch_size}, noise sigma {cfg.noise_sigma} half-ranges, warm-up "
        f"{cfg.learning_starts:,}, {cfg.gradient_steps} update / {cfg.train_freq} step; "
        f"evaluation: {cfg.eval_episodes} deterministic episodes every {cfg.eval_every:,} steps",
        soft_wrap=True,
    )
    try:
        ours: dict[int, History] = {}
        for seed in seeds:
            with console.status(f"our DDPG, seed {seed}") as status:

                def on_eval(h: History, seed: int = seed, status: Any = status) -> None:
                    status.update(
                        f"our DDPG, seed {seed}: step {h.steps:,}/{steps:,}, "
                        f"eval return {h.eval_returns[-1]:.1f}"
                    )

                ours[seed] = run_ours(cfg, seed, on_eval)
        with console.status(f"Stable-Baselines3 DDPG, seed {seeds[0]}"):
            sb3 = run_sb3(cfg, seeds[0])
    finally:
        torch.set_num_threads(threads)

    rows = []
    for seed, h in ours.items():
        first = h.first_eval_step(TARGET_RETURN)
        rows.append(
            _row(
                f"ours, seed {seed}",
                h.eval_returns,
                first,
                h.updates_per_s,
                h.steps_per_s,
                h.wall_s,
            )
        )
    if sb3 is not None:
        first = _first(sb3["eval_steps"], sb3["eval_returns"])
        rows.append(
            _row(
                f"Stable-Baselines3, seed {seeds[0]}",
                sb3["eval_returns"],
                first,
                sb3["updates_per_s"],
                sb3["steps_per_s"],
                sb3["wall_s"],
            )
        )
    console.print(
        figures_table(
            f"DDPG on {ENV_ID}: mean deterministic evaluation return, speed",
            [
                "run",
                "final return",
                "best return",
                f"first step >= {TARGET_RETURN:g}",
                "updates/s",
                "env steps/s",
                "wall s",
            ],
            rows,
        )
    )
    if sb3 is None:
        console.print(
            "[yellow]stable_baselines3 is not installed: no baseline measured[/yellow] "
            "(install it with `pip install -e '.\\[bench]'`)"
        )
    else:
        speed = np.mean([h.updates_per_s for h in ours.values()]) / sb3["updates_per_s"]
        console.print(f"our updates/s / Stable-Baselines3's: {speed:.2f}x (same device, threads)")
    reached = {s: h.first_eval_step(TARGET_RETURN) for s, h in ours.items()}
    met = all(step is not None for step in reached.values())
    verdict = "[green]met[/green]" if met else "[red]not met[/red]"
    if quick:
        verdict = f"not judged in quick mode (the target is for {FULL_STEPS:,} steps)"
    console.print(
        f"target mean eval return >= {TARGET_RETURN:g} within {steps:,} steps "
        f"(rl-baselines3-zoo DDPG: {ZOO_DDPG}): "
        + verdict
        + " ("
        + "; ".join(f"seed {s}: {_step_text(step)}" for s, step in reached.items())
        + f"); load avg (1 min) now {load_avg()}"
    )
    return {
        "machine": info,
        "config": asdict(cfg),
        "ours": {
            str(s): {
                "eval_steps": h.eval_steps,
                "eval_returns": h.eval_returns,
                "first_step_reached": h.first_eval_step(TARGET_RETURN),
                "updates_per_s": h.updates_per_s,
                "steps_per_s": h.steps_per_s,
                "wall_s": h.wall_s,
            }
            for s, h in ours.items()
        },
        "sb3": sb3,
        "target_return": TARGET_RETURN,
        "target_met": None if quick else met,
    }
