"""``scancloud check-classifier``: a classifier checkpoint on scenes of data seeds it never saw.

The figures ``train-classifier`` reports come from a held-out split of the plans it trained
on; this command draws whole new plans (other data seeds, the checkpoint's own data settings
and analysis), scores the checkpoint on every cloud of them and puts each medium's
full-coverage accuracy, with its binomial standard error, beside the split's figure. The two
estimate the same quantity, so their difference says how far the split's figure can be taken.

``--paired-stacks K`` surveys every scene of the plan a second time at ``K`` stacks (the same
scene, path and noise draws, the noise ``sqrt(K)`` times weaker: ``DataConfig.stacks``) and
scores the checkpoint on both: on the objects the plan's survey detected, the difference is
what a stronger signal would give the classifier on the same objects, and on the objects each
survey detects it is what the accuracy of a survey of that signal-to-noise ratio is.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from cli.train_classifier import _advance, _pct, points_table, stacks_table
from scancloud.analysis import analysis_config
from scancloud.classifier import Classifier, load_checkpoint
from scancloud.classifier_training import Evaluation, evaluate, stack_figures, standard_error
from scancloud.labels import SHAPES
from scancloud.shape_data import DataConfig, Dataset, make_dataset

DATA_FIELDS = (
    "partial_share",
    "partial_fraction",
    "block_share",
    "block_cells",
    "block_cell_m",
    "frontier_share",
    "frontier_steps",
    "line_spacing_m",
    "trace_spacing_m",
    "max_stacks",
    "media",
    "shapes",
)
"""The checkpoint's data settings a fresh plan keeps (its ``extra["data"]``)."""


class CheckError(ValueError):
    """The check cannot run as asked (a data seed the checkpoint trained on, a bad file)."""


def fresh_configs(
    extra: dict[str, Any],
    m: int,
    per_cell: int,
    seeds: tuple[int, ...],
    max_stacks: int | None = None,
    media: tuple[str, ...] | None = None,
    full_coverage: bool = False,
) -> list[DataConfig]:
    """One :class:`DataConfig` per seed: the checkpoint's data settings and analysis, ``m``
    (and ``max_stacks`` instead of the checkpoint's when given); ``media`` keeps only those
    of the checkpoint's media, ``full_coverage`` surveys every scene by the whole lawnmower.

    Raises
    ------
    CheckError
        When a seed is one the checkpoint's training data were drawn with, or a medium is not
        one of the checkpoint's.
    """
    trained = {int(s) for s in extra.get("data_seeds", [])}
    if not trained and isinstance(extra.get("data"), dict) and "seed" in extra["data"]:
        trained = {int(extra["data"]["seed"])}
    if overlap := sorted(trained & set(seeds)):
        raise CheckError(
            f"data seed(s) {', '.join(map(str, overlap))} drew the checkpoint's training data "
            f"(seeds {', '.join(map(str, sorted(trained)))}); choose seeds it never saw"
        )
    saved = extra.get("data") if isinstance(extra.get("data"), dict) else {}
    kept = {k: saved[k] for k in DATA_FIELDS if k in saved}
    for k in ("partial_fraction", "block_cells", "frontier_steps", "media"):
        if k in kept:
            kept[k] = tuple(kept[k])
    if "shapes" in kept:
        names = {str(s): s for s in SHAPES}
        kept["shapes"] = tuple(names[str(s)] for s in kept["shapes"])
    if max_stacks is not None:
        kept["max_stacks"] = max_stacks
    if media:
        known = tuple(kept.get("media", DataConfig().media))
        if unknown := [name for name in media if name not in known]:
            raise CheckError(
                f"medium {', '.join(unknown)} is not one the checkpoint learnt ({', '.join(known)})"
            )
        kept["media"] = tuple(media)
    if full_coverage:
        kept.update(partial_share=0.0, block_share=0.0, frontier_share=0.0)
    analysis = analysis_config(extra, m)
    return [
        DataConfig(**kept, per_cell=per_cell, ms=(m,), seed=s, analysis=analysis) for s in seeds
    ]


def _full_count(ev: Evaluation, medium: str) -> int:
    """The full-coverage clouds of ``medium`` that ``ev`` scored."""
    return sum(ev.count_full_by_points.get(medium, {}).values())


def medium_figures(ev: Evaluation, split: dict[str, float]) -> list[dict]:
    """Per medium: full-coverage accuracy, its count and standard error, beside ``split``."""
    rows = []
    for name, p in ev.accuracy_full_by_medium.items():
        n = _full_count(ev, name)
        rows.append(
            {
                "medium": name,
                "accuracy": p,
                "n": n,
                "standard_error": standard_error(p, n),
                "split_accuracy": split.get(name, math.nan),
            }
        )
    return rows


def paired_figures(clf: Classifier, base: Dataset, paired: Dataset, m: int) -> list[dict]:
    """Per medium, the checkpoint on the same scenes surveyed twice (full coverage).

    Parameters
    ----------
    clf : Classifier
        The checkpoint scored.
    base : Dataset
        The plan as drawn.
    paired : Dataset
        The same plan surveyed at another stack count (``DataConfig.stacks``).
    m : int
        Grid side of the signatures scored.

    Returns
    -------
    list of dict
        ``medium``; ``accuracy`` and ``n`` of the plan's survey; ``accuracy_same_objects``:
        the paired survey on the clouds the plan's survey scores (its detected objects and
        the clouds without one); ``accuracy_own`` and ``n_own``: the paired survey on the
        objects it detects itself; ``detection`` and ``detection_paired``: the rates of both.

    Raises
    ------
    CheckError
        When the two do not hold the same scenes.
    """
    same_scenes = np.array_equal(base.shape, paired.shape) and np.array_equal(
        base.depth_true, paired.depth_true, equal_nan=True
    )
    if not same_scenes or not np.array_equal(base.partial, paired.partial):
        raise CheckError("the paired survey does not hold the plan's scenes")
    idx = np.arange(len(base))
    one = evaluate(clf, base, idx, m)
    same = evaluate(clf, dataclasses.replace(paired, detected=base.detected), idx, m)
    own = evaluate(clf, paired, idx, m)
    return [
        {
            "medium": name,
            "accuracy": one.accuracy_full_by_medium[name],
            "n": _full_count(one, name),
            "accuracy_same_objects": same.accuracy_full_by_medium[name],
            "accuracy_own": own.accuracy_full_by_medium[name],
            "n_own": _full_count(own, name),
            "detection": one.detection_by_medium[name],
            "detection_paired": own.detection_by_medium[name],
        }
        for name in base.media
    ]


def paired_table(paired: list[dict], stacks: int) -> list[str]:
    """The rows of :func:`paired_figures` as a Markdown table."""
    lines = [
        f"| medium | plan's survey: accuracy (clouds) | {stacks} stacks, the same objects | "
        f"{stacks} stacks, the objects it detects (clouds) | detection rate | "
        f"detection rate at {stacks} stacks |",
        "|---" * 6 + "|",
    ]
    for r in paired:
        lines.append(
            f"| {r['medium']} | {_pct(r['accuracy'])} ({r['n']}) | "
            f"{_pct(r['accuracy_same_objects'])} | {_pct(r['accuracy_own'])} ({r['n_own']}) | "
            f"{_pct(r['detection'])} | {_pct(r['detection_paired'])} |"
        )
    return lines


def report_markdown(
    command: str,
    checkpoint: Path,
    extra: dict[str, Any],
    rows: list[dict],
    ev: Evaluation,
    n: int,
    by_stacks: list[dict],
    paired: list[dict] | None = None,
    paired_stacks: int | None = None,
) -> str:
    """The check's Markdown report (with the paired survey's table when given)."""
    lines = [
        "# Classifier on fresh scenes",
        "",
        f"Made by `{command}`: the checkpoint `{checkpoint}` (trained by "
        f"`{extra.get('command', 'unknown')}`) on {n} simulated scenes of data seeds it never "
        "saw, with its own data settings and analysis; every cloud is scored.",
        "",
        "| medium | full-coverage accuracy, fresh scenes | clouds | standard error | "
        "the training run's held-out split |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['medium']} | {_pct(r['accuracy'])} | {r['n']} | "
            f"{_pct(r['standard_error'])} | {_pct(r['split_accuracy'])} |"
        )
    media = [r["medium"] for r in rows]
    lines += ["", "By the points in the cloud (full coverage, clouds in brackets):", ""]
    lines += points_table(ev, media, bound=True)
    if len(by_stacks) > 1:
        lines += ["", "By the stack count of the survey (full coverage):", ""]
        lines += stacks_table(by_stacks, media)
    if paired and paired_stacks:
        lines += [
            "",
            f"The same scenes surveyed again at {paired_stacks} stacks (the same paths and "
            f"noise draws, the noise {paired_stacks**0.5:.2g} times weaker, each trace picked "
            "against its stacked threshold), full coverage:",
            "",
            *paired_table(paired, paired_stacks),
        ]
    lines += [
        "",
        f"All media: full coverage {_pct(ev.accuracy_full)}, partial coverage "
        f"{_pct(ev.accuracy_partial)}, material {_pct(ev.material_accuracy)}, median depth error "
        f"{_pct(ev.depth_rel_err_median)}, median pipe-orientation error "
        f"{ev.pipe_azimuth_err_median_deg:.1f} deg.",
        "",
        "A split's figure and a fresh plan's estimate the same accuracy; they differ by their "
        "sampling errors (and by how much the design was chosen on the split).",
        "",
    ]
    return "\n".join(lines)


def run_check(
    console: Console,
    checkpoint: Path,
    report: Path,
    per_cell: int,
    seeds: tuple[int, ...],
    workers: int,
    command: str,
    max_stacks: int | None = None,
    media: tuple[str, ...] | None = None,
    full_coverage: bool = False,
    paired_stacks: int | None = None,
) -> list[dict]:
    """Simulate the fresh plans, score the checkpoint, print and write the report (and .json).

    ``media`` and ``full_coverage`` narrow the plans (:func:`fresh_configs`);
    ``paired_stacks`` surveys each of their scenes again at that stack count
    (:func:`paired_figures`).

    Raises
    ------
    CheckError
        When the checkpoint cannot be read, a seed is one it trained on or a medium one it
        did not learn.
    """
    started = time.perf_counter()
    try:
        clf, extra = load_checkpoint(checkpoint)
    except ValueError as exc:
        raise CheckError(str(exc)) from None
    m = clf.config.m
    cfgs = fresh_configs(extra, m, per_cell, seeds, max_stacks, media, full_coverage)
    data = _simulate(console, cfgs, workers, "")
    idx = np.arange(len(data))
    ev = evaluate(clf, data, idx, m)
    split = (extra.get("evaluation") or {}).get("accuracy_full_by_medium", {})
    rows = medium_figures(ev, split)
    by_stacks = stack_figures(clf, data, idx, m)
    table = Table(title=f"fresh scenes (data seeds {', '.join(map(str, seeds))}), m = {m}")
    for col in ("medium", "full-coverage acc.", "clouds", "std. error", "training split"):
        table.add_column(col)
    for r in rows:
        table.add_row(
            r["medium"],
            _pct(r["accuracy"]),
            str(r["n"]),
            _pct(r["standard_error"]),
            _pct(r["split_accuracy"]),
        )
    console.print(table)
    for r in by_stacks if len(by_stacks) > 1 else []:
        console.print(
            f"{r['stacks']} stacks: full coverage {_pct(r['accuracy'])} of {r['n']} "
            f"(standard error {_pct(r['standard_error'])})"
        )
    paired = None
    if paired_stacks is not None:
        again = [dataclasses.replace(cfg, stacks=paired_stacks) for cfg in cfgs]
        paired = paired_figures(
            clf, data, _simulate(console, again, workers, f" at {paired_stacks} stacks"), m
        )
        for r in paired:
            console.print(
                f"{r['medium']}: {_pct(r['accuracy'])} of {r['n']}; at {paired_stacks} stacks "
                f"{_pct(r['accuracy_same_objects'])} on the same objects, "
                f"{_pct(r['accuracy_own'])} of the {r['n_own']} it detects"
            )
    console.print(
        f"full coverage {_pct(ev.accuracy_full)}, partial {_pct(ev.accuracy_partial)}, material "
        f"{_pct(ev.material_accuracy)} ({(time.perf_counter() - started) / 60:.1f} min)"
    )
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text(
        report_markdown(
            command, checkpoint, extra, rows, ev, len(data), by_stacks, paired, paired_stacks
        )
    )
    figures = {
        "command": command,
        "media": rows,
        "stacks": by_stacks,
        "paired_stacks": paired_stacks,
        "paired": paired,
        "evaluation": dataclasses.asdict(ev),
    }
    report.with_suffix(".json").write_text(json.dumps(figures, indent=1))
    console.print(f"report -> {report}")
    return rows


def _simulate(console: Console, cfgs: list[DataConfig], workers: int, what: str) -> Dataset:
    """Every plan of ``cfgs`` simulated and joined, with a progress bar each."""
    parts = []
    for cfg in cfgs:
        total = cfg.per_cell * len(cfg.media) * len(cfg.shapes)
        with Progress(console=console) as bar:
            task = bar.add_task(f"simulating clouds, seed {cfg.seed}{what}", total=total)
            parts.append(make_dataset(cfg, workers, functools.partial(_advance, bar, task)))
    return Dataset.concat(parts)
