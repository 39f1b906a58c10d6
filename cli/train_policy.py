"""``scancloud train``: DDPG on the adaptive-survey environment; checkpoint, report, plot."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from scancloud.ddpg import DDPGConfig, History
from scancloud.env import EnvConfig, early_end_rule, recording_rule
from scancloud.survey_training import POLICY_CONFIG, train_survey_policy


def plot_returns(history: History, path: Path) -> None:
    """Episode returns (and their running mean) and evaluation returns against steps (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    steps, returns = np.asarray(history.episode_steps), np.asarray(history.episode_returns)
    if returns.size:
        ax.plot(steps, returns, ".", ms=3, alpha=0.35, label="training episode (with noise)")
        k = max(1, min(20, returns.size // 5))
        run = np.convolve(returns, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1 :], run, "-", lw=1.5, label=f"running mean of {k}")
    if history.eval_steps:
        ax.errorbar(
            history.eval_steps,
            history.eval_returns,
            yerr=history.eval_stds,
            fmt="o-",
            ms=4,
            capsize=2,
            label="evaluation (deterministic)",
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title("DDPG on ScanCloud/Survey-v0")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def report_markdown(
    command: str, cfg: DDPGConfig, env_cfg: EnvConfig, history: History, plot: str
) -> str:
    """The Markdown training report."""
    last = history.episode_returns[-20:]
    lines = [
        "# DDPG on the adaptive survey: training report",
        "",
        f"Made by `{command}` in {history.wall_s / 60:.1f} min "
        f"({history.steps_per_s:.0f} environment steps/s with learning, "
        f"{history.updates_per_s:.0f} updates/s).",
        "",
        f"Environment `ScanCloud/Survey-v0`, training scene seeds only; {history.steps} steps, "
        f"{len(history.episode_returns)} episodes; analysis every "
        f"{env_cfg.weights.interval} steps, at most {env_cfg.max_steps} steps per episode; "
        f"{recording_rule(env_cfg)}; {early_end_rule(env_cfg)}.",
        "",
        f"DDPG: hidden {list(cfg.hidden)}, actor lr {cfg.actor_lr}, critic lr {cfg.critic_lr}, "
        f"gamma {cfg.gamma}, tau {cfg.tau}, buffer {cfg.buffer_size}, batch {cfg.batch_size}, "
        f"noise sigma {cfg.noise_sigma}, {cfg.learning_starts} random warm-up steps, "
        f"one update every {cfg.train_freq} steps; the environment steps in a child process "
        f"in chunks of {cfg.collect_chunk} steps (0: serial).",
        "",
        *(
            [
                f"Residual actor: its action is `{cfg.base_policy}`'s (the frontier survey, "
                f"`scancloud.frontier`, {cfg.base_args.get('stacks', 1)} stack(s) an A-scan) "
                "plus the network's correction, at most "
                + (
                    ", ".join(
                        f"{v:g} ({name})"
                        for v, name in zip(
                            cfg.residual_scale, ("heading", "speed", "stacks"), strict=False
                        )
                    )
                    if isinstance(cfg.residual_scale, tuple)
                    else f"{cfg.residual_scale:g}"
                )
                + " of the action's half-range.",
                "",
            ]
            if cfg.base_policy
            else []
        ),
        f"Demonstrations (`scancloud.survey_policies.FrontierPolicy`): {cfg.demo_steps} steps "
        f"in {len(history.demo_returns)} episodes, mean return "
        f"{np.mean(history.demo_returns) if history.demo_returns else float('nan'):.2f}; "
        f"{cfg.pretrain_updates} pre-training updates (behaviour-cloning loss "
        + " -> ".join(
            f"{x:.3g}"
            for x in history.pretrain_bc_losses[:: max(1, len(history.pretrain_bc_losses) // 4)]
        )
        + f"); Q-filtered behaviour cloning of weight {cfg.bc_weight} during learning"
        + (
            ", on the learner's states relabelled by the demonstrator (DAgger)."
            if cfg.relabel
            else "."
        ),
        "",
        f"![returns]({plot})",
        "",
        f"| steps | evaluation return (mean of {cfg.eval_episodes}) | std |",
        "|---|---|---|",
    ]
    for s, r, sd in zip(history.eval_steps, history.eval_returns, history.eval_stds, strict=True):
        lines.append(f"| {s} | {r:.2f} | {sd:.2f} |")
    if last:
        lines += [
            "",
            f"Mean return of the last {len(last)} training episodes: {np.mean(last):.2f}.",
        ]
    lines += [
        "",
        f"The saved actor is that of the best evaluation (step {history.best_step}).",
        "Held-out comparison against the lawnmower, a random walk and the demonstrator: "
        "`scancloud evaluate`.",
    ]
    return "\n".join(lines) + "\n"


def run_policy_training(
    console: Console,
    steps: int,
    seed: int,
    out: Path,
    report_dir: Path,
    command: str,
    threads: int = 1,
    overrides: dict[str, int] | None = None,
) -> History:
    """Train, keep the best evaluation's actor (an inference checkpoint) at ``out``, and write
    the report, its JSON and the returns plot."""
    import torch

    torch.set_num_threads(threads)
    overrides = dict(overrides or {})
    base_stacks = overrides.pop("base_stacks", 1)
    cfg = DDPGConfig(**{**asdict(POLICY_CONFIG), "total_steps": steps, **overrides})
    env_cfg = EnvConfig()
    started = time.perf_counter()
    with Progress(
        TextColumn("[bold]train[/]"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TextColumn("{task.fields[note]}"),
        TimeRemainingColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("train", total=steps, note="")

        def progress(h: History) -> None:
            note = f"eval {h.eval_returns[-1]:.1f}" if h.eval_returns else ""
            bar.update(task, completed=h.steps, note=note)

        out.parent.mkdir(parents=True, exist_ok=True)
        bar.update(task, note=f"{cfg.demo_steps} demonstration steps, then pre-training")
        history = train_survey_policy(
            steps, seed, env_cfg, progress, best_path=out, base_stacks=base_stacks, **overrides
        )
        cfg = history.agent.cfg
    report_dir.mkdir(parents=True, exist_ok=True)
    plot = report_dir / "policy_returns.png"
    plot_returns(history, plot)
    (report_dir / "policy_training.md").write_text(
        report_markdown(command, cfg, env_cfg, history, plot.name)
    )
    figures = {
        "command": command,
        "seconds": time.perf_counter() - started,
        "config": asdict(cfg),
        "steps_per_s": history.steps_per_s,
        "updates_per_s": history.updates_per_s,
        "eval_steps": history.eval_steps,
        "eval_returns": history.eval_returns,
        "best_step": history.best_step,
        "demo_returns": history.demo_returns,
        "pretrain_bc_losses": history.pretrain_bc_losses,
        "episode_steps": history.episode_steps,
        "episode_returns": history.episode_returns,
    }
    (report_dir / "policy_training.json").write_text(json.dumps(figures, indent=1))
    console.print(f"actor -> {out}; report -> {report_dir / 'policy_training.md'}")
    return history
