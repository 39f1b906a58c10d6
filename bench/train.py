"""Environment steps per second of DDPG training on the adaptive survey, periodic RoI included.

The figure is :func:`scancloud.ddpg.train` on ``ScanCloud/Survey-v0`` in the ``scancloud
train`` configuration (:data:`scancloud.survey_training.POLICY_CONFIG`: the environment
stepping in a child process, chunks of 50 steps, while the parent learns; one update of
replay, demonstration and relabelled minibatches every second step), in environment steps
per second of learning (evaluations, demonstrations and pre-training excluded). Baselines
measured in the same run: the same configuration stepping serially in one process, the
environment alone driven by the frontier survey (the residual actor's base; the ceiling of
the parallel loop) and the updates alone on random transitions. Target: at least 300 steps/s
on 2 cores.
"""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from functools import partial

import numpy as np
import torch
from rich.console import Console

from bench._procs import (
    cpu_ticks,
    figures_table,
    load_avg,
    machine_info,
    print_machine,
    steal_share,
)
from scancloud.ddpg import (
    DDPGAgent,
    DDPGConfig,
    History,
    ReplayBuffer,
    Transitions,
    draw_update,
    train,
)
from scancloud.env import EnvConfig, SurveyEnv
from scancloud.survey_policies import FrontierPolicy
from scancloud.survey_training import POLICY_CONFIG, frontier_demonstrator

TARGET_STEPS_PER_S = 300.0
FULL_STEPS, QUICK_STEPS = 6_000, 1_200
DEMO_STEPS, PRETRAIN = 500, 100


def env_only(env: SurveyEnv, steps: int, seed: int) -> float:
    """Steps/s of the environment driven by the frontier survey (the residual actor's base:
    training's actions but for the learnt corrections; random actions would be transit
    mostly, which records nothing)."""
    policy = FrontierPolicy()
    obs, _ = env.reset(seed=seed)
    policy.reset(env)
    t = time.perf_counter()
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(policy.act(env, obs))
        if term or trunc:
            obs, _ = env.reset()
            policy.reset(env)
    return steps / (time.perf_counter() - t)


def updates_only(cfg: DDPGConfig, env: SurveyEnv, updates: int, seed: int) -> float:
    """Updates/s of DDPG alone, on a buffer of random transitions (with demonstration and
    label minibatches from it when ``cfg`` learns from demonstrations), drawn as
    :func:`scancloud.ddpg.train` draws them (a residual actor's base actions stored with the
    transitions, computed once each)."""
    agent = DDPGAgent(cfg, env.observation_space, env.action_space, seed=seed)
    obs_dim = env.observation_space.shape[0]
    rng = np.random.default_rng(seed)
    n = 2_000
    obs = rng.uniform(0, 1, (n, obs_dim)).astype(np.float32)
    rows = Transitions(
        obs,
        rng.uniform(-1, 1, (n, 3)).astype(np.float32),
        rng.normal(size=n).astype(np.float32),
        obs,
        np.zeros(n, np.float32),
    )
    bases = agent.stored_bases(rows)
    buf = ReplayBuffer(cfg.buffer_size, obs_dim, 3, with_base=bases is not None)
    buf.extend(rows, bases)
    demos = buf if cfg.demo_steps > 0 else None
    labels = buf if demos is not None and cfg.relabel else None
    t = time.perf_counter()
    for _ in range(updates):
        batch, demo, label, base = draw_update(
            cfg.batch_size, rng, buf, demos, labels, agent.device
        )
        agent.update(batch, demo, labels=label, base_actions=base)
    return updates / (time.perf_counter() - t)


def loop_split(history: History) -> str:
    """Where the parallel loop's learning time went: the learner's share updating and waiting
    for the child, and the child's time per step stepping the environment and acting."""
    wall = max(history.wall_s - history.eval_s - history.demo_s, 1e-12)
    steps = max(history.steps, 1)
    return (
        f"parallel loop: the learner updated {history.update_s / wall:.0%} of the time and "
        f"waited for the child {history.wait_s / wall:.0%}; the child stepped the environment "
        f"{history.collect_env_s / steps * 1e3:.2f} ms a step and acted "
        f"{history.collect_act_s / steps * 1e3:.2f} ms a step"
    )


def main(console: Console, quick: bool = False) -> None:
    """Print steps/s with learning beside the environment alone and the updates alone."""
    torch.set_num_threads(1)
    ticks = cpu_ticks()
    info = machine_info()
    print_machine(console, info, "bench train: DDPG on ScanCloud/Survey-v0")
    steps = QUICK_STEPS if quick else FULL_STEPS
    env = SurveyEnv(EnvConfig())
    cfg = DDPGConfig(
        **{
            **asdict(POLICY_CONFIG),
            "total_steps": steps,
            "eval_every": 0,
            "eval_episodes": 0,
            "demo_steps": DEMO_STEPS,
            "pretrain_updates": PRETRAIN,
        }
    )

    def run(chunk: int) -> History:
        return train(
            replace(cfg, collect_chunk=chunk),
            env,
            np.random.default_rng(0),
            demonstrator=frontier_demonstrator,
            env_factory=partial(SurveyEnv, EnvConfig()),
        )

    history = run(cfg.collect_chunk)
    serial = run(0)
    learning = history.steps_per_s
    alone = env_only(env, steps // 2, seed=1)
    upd = updates_only(cfg, env, max(200, steps // 4), seed=2)
    met = "met" if learning >= TARGET_STEPS_PER_S else "NOT met"
    rows = [
        [
            f"training, env in a child process ({cfg.collect_chunk}-step chunks)",
            f"{learning:.0f} steps/s",
            f"{history.updates_per_s:.0f}",
        ],
        [
            "training, serial (one process)",
            f"{serial.steps_per_s:.0f} steps/s",
            f"{serial.updates_per_s:.0f}",
        ],
        ["environment alone (frontier survey's actions)", f"{alone:.0f} steps/s", "-"],
        ["DDPG updates alone", "-", f"{upd:.0f}"],
    ]
    console.print(
        figures_table(
            f"{steps} steps after {DEMO_STEPS} demonstration steps and {PRETRAIN} pre-training "
            f"updates, analysis every {env.cfg.weights.interval} steps, one update every "
            f"{cfg.train_freq} steps, 1 torch thread per process",
            ["run", "environment steps/s", "updates/s"],
            rows,
        )
    )
    console.print(loop_split(history))
    console.print(
        f"steps/s with learning {learning:.1f} (target >= {TARGET_STEPS_PER_S:.0f} on 2 cores): "
        f"{met}; load avg (1 min) at the end {load_avg()}"
        + ("" if (steal := steal_share(ticks)) is None else f"; CPU time stolen {steal:.0%}")
    )
