"""``scancloud evaluate``: the DDPG cart against a lawnmower and a random walk, held out (or on
validation scenes, to choose between carts)."""

from __future__ import annotations

import json
import math
import time
from functools import partial
from pathlib import Path

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from scancloud.env import EnvConfig, early_end_rule, recording_rule
from scancloud.survey_eval import (
    VALIDATION_START,
    EpisodeRecord,
    evaluate_in_processes,
    held_out_policies,
    scene_seeds,
    summarise,
)

N_POLICIES = 4
"""ddpg, lawnmower, random_walk, frontier (:func:`scancloud.survey_eval.held_out_policies`)."""
TARGET_RATIO = 0.6
"""The learned cart should need at most this share of the lawnmower's A-scans."""
COLUMNS = (
    ("episodes", "scenes", "{:.0f}"),
    ("detection_rate", "detection", "pct"),
    ("accuracy", "accuracy", "pct"),
    ("ascans_median", "A-scans (median)", "{:.0f}"),
    ("ascans_to_correct_median", "A-scans to correct (median)", "{:.0f}"),
    ("distance_to_correct_median_m", "distance to correct (median, m)", "{:.1f}"),
    (
        "ascans_to_correct_ratio_median",
        "A-scans to correct / lawnmower's (paired median)",
        "{:.2f}",
    ),
    (
        "shots_to_correct_ratio_median",
        "shots to correct / lawnmower's (paired median)",
        "{:.2f}",
    ),
    ("paired_scenes", "paired scenes", "{:.0f}"),
)


def _fmt(value: float, how: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{100 * value:.1f} %" if how == "pct" else how.format(value)


def verdict(summary: dict[str, dict]) -> tuple[bool, str]:
    """Whether DDPG met the target: ratio at most :data:`TARGET_RATIO`, accuracy no worse."""
    d, lm = summary.get("ddpg"), summary.get("lawnmower")
    if d is None or lm is None:
        return False, "no ddpg or lawnmower result"
    ratio = d["ascans_to_correct_ratio_median"]
    ok = not math.isnan(ratio) and ratio <= TARGET_RATIO and d["accuracy"] >= lm["accuracy"]
    return ok, (
        f"DDPG needs {_fmt(ratio, '{:.2f}')} of the lawnmower's A-scans to a correct class "
        f"(target <= {TARGET_RATIO}) at accuracy {_fmt(d['accuracy'], 'pct')} against "
        f"{_fmt(lm['accuracy'], 'pct')}: {'met' if ok else 'not met'}"
    )


def report_markdown(
    command: str,
    summary: dict[str, dict],
    by_medium: dict[str, dict],
    verdict_line: str,
    s: float,
    validation: bool = False,
) -> str:
    """The Markdown evaluation report (of held-out scenes, or of validation scenes)."""
    env_cfg = EnvConfig(split="train" if validation else "test")  # held_out_policies'
    scenes = (
        f"validation seeds (the training split's from {VALIDATION_START}, not multiples of 5), "
        "for choosing between carts; held-out scores come from `scancloud evaluate` without "
        "`--validation`"
        if validation
        else "held-out seeds (multiples of 5), never drawn in training"
    )
    lines = [
        f"# Adaptive survey: {'validation' if validation else 'held-out'} evaluation",
        "",
        f"Made by `{command}` in {s / 60:.1f} min. Scenes: {scenes}; each policy surveys the "
        "same scenes with the same noise; "
        f"{recording_rule(env_cfg)}; {early_end_rule(env_cfg)}.",
        "",
        "| policy | " + " | ".join(c[1] for c in COLUMNS) + " |",
        "|---" * (len(COLUMNS) + 1) + "|",
    ]
    for name, row in summary.items():
        lines.append(f"| {name} | " + " | ".join(_fmt(row[k], how) for k, _, how in COLUMNS) + " |")
    lines += ["", f"**{verdict_line}.**", "", "Accuracy by medium:", ""]
    media = sorted({m for v in by_medium.values() for m in v})
    lines += ["| policy | " + " | ".join(media) + " |", "|---" * (len(media) + 1) + "|"]
    for name, row in by_medium.items():
        lines.append(f"| {name} | " + " | ".join(_fmt(row.get(m), "pct") for m in media) + " |")
    lines += [
        "",
        "Detection: object scenes whose last analysis named an object. Accuracy: the last",
        "analysis named the true class. A-scans to correct: when an analysis first named the",
        "true class. The paired ratio is over the scenes both the policy and the lawnmower got",
        "right at some point; shots are A-scans times their stacks (the same as A-scans for a",
        "cart of one stack). `frontier` is the hand-written echo-seeking survey DDPG learns",
        "from (`scancloud.survey_policies.FrontierPolicy`), scored as a baseline of its own.",
    ]
    return "\n".join(lines) + "\n"


def accuracy_by_medium(records: list[EpisodeRecord]) -> dict[str, dict[str, float]]:
    """Per policy and medium, the share of correct episodes."""
    out: dict[str, dict[str, list[bool]]] = {}
    for r in records:
        out.setdefault(r.policy, {}).setdefault(r.medium, []).append(r.correct)
    return {p: {m: sum(v) / len(v) for m, v in d.items()} for p, d in out.items()}


def run_evaluation(
    console: Console,
    scenes: int,
    checkpoint: Path,
    report: Path,
    line_spacing_m: float,
    command: str,
    workers: int = 1,
    validation: bool = False,
) -> bool:
    """Run the four policies on ``scenes`` held-out (or validation) scenes in ``workers``
    processes; print and write the report.

    Returns False (and runs nothing) when the actor checkpoint is missing.
    """
    import torch

    torch.set_num_threads(1)
    if not checkpoint.is_file():
        console.print(f"[red]no actor checkpoint at {checkpoint}: make it with `scancloud train`")
        return False
    setup = partial(held_out_policies, str(checkpoint), line_spacing_m, validation=validation)
    started = time.perf_counter()
    with Progress(console=console) as bar:
        task = bar.add_task("episodes", total=scenes * N_POLICIES)
        records = evaluate_in_processes(
            setup,
            scene_seeds("validation" if validation else "test", scenes),
            workers,
            progress=lambda n: bar.update(task, completed=n),
            split="train" if validation else "test",
        )
    summary = summarise(records)
    _, line = verdict(summary)
    what = "validation" if validation else "held-out"
    table = Table(title=f"{what} evaluation, {scenes} scenes")
    table.add_column("policy")
    for _, title, _ in COLUMNS:
        table.add_column(title, justify="right")
    for name, row in summary.items():
        table.add_row(name, *(_fmt(row[k], how) for k, _, how in COLUMNS))
    console.print(table)
    console.print(line)
    seconds = time.perf_counter() - started
    report.parent.mkdir(parents=True, exist_ok=True)
    by_medium = accuracy_by_medium(records)
    report.write_text(report_markdown(command, summary, by_medium, line, seconds, validation))
    report.with_suffix(".json").write_text(
        json.dumps(
            {
                "command": command,
                "split": what,
                "summary": summary,
                "accuracy_by_medium": by_medium,
                "episodes": [r.to_dict() for r in records],
            },
            indent=1,
        )
    )
    console.print(f"report -> {report}")
    return True
