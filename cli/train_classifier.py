"""``scancloud train-classifier``: simulate labelled clouds, train, evaluate, report, save."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.progress import Progress, TaskID
from rich.table import Table

from scancloud.classifier import SHAPES, Classifier, load_checkpoint, save_checkpoint
from scancloud.classifier_training import (
    MATERIAL_NAMES,
    POINT_BANDS,
    Evaluation,
    TrainConfig,
    band_name,
    device,
    evaluate,
    split,
    stack_figures,
    train_classifier,
)
from scancloud.shape_data import DataConfig, Dataset, make_dataset


def _pct(v: float) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f} %"


def _matrix(names: Sequence[str], rows: list[list[int]]) -> list[str]:
    """A confusion matrix as Markdown table lines (after a blank line)."""
    lines = ["", "| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for name, row in zip(names, rows, strict=True):
        lines.append(f"| {name} | " + " | ".join(str(v) for v in row) + " |")
    return lines


def stacks_table(by_stacks: Sequence[dict], media: Sequence[str]) -> list[str]:
    """The rows of :func:`~scancloud.classifier_training.stack_figures` as a Markdown table."""
    lines = [
        "| stacks | all media | clouds | standard error | " + " | ".join(media) + " |",
        "|---" * (4 + len(media)) + "|",
    ]
    for r in by_stacks:
        lines.append(
            f"| {r['stacks']} | {_pct(r['accuracy'])} | {r['n']} | "
            f"{_pct(r['standard_error'])} | "
            + " | ".join(_pct(r["by_medium"][k]) for k in media)
            + " |"
        )
    return lines


def points_table(ev: Evaluation, media: Sequence[str], bound: bool = False) -> list[str]:
    """Full-coverage accuracy per medium and point band (clouds in brackets), as Markdown.

    ``bound`` adds the accuracy the medium would have if every cloud of the bands above the
    first were right (the first band's errors alone): how far a better reading of the larger
    clouds could take it.
    """
    bands = [band_name(b) for b in POINT_BANDS]
    head = [f"{b} points" for b in bands]
    if bound:
        head.append(f"bound: every cloud of {POINT_BANDS[1][0]} points or more right")
    lines = ["| medium | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for name in media:
        acc, count = ev.accuracy_full_by_points[name], ev.count_full_by_points[name]
        cells = [f"{_pct(acc[b])} ({count[b]})" for b in bands]
        if bound:
            n = sum(count.values())
            wrong = count[bands[0]] * (1.0 - acc[bands[0]]) if count[bands[0]] else 0.0
            cells.append(_pct(1.0 - wrong / n if n else math.nan))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def report_markdown(
    command: str,
    data_cfg: DataConfig,
    train_cfg: TrainConfig,
    evals: dict[int, Evaluation],
    main_m: int,
    seconds: float,
    sweep_epochs: int | None = None,
    data_seeds: Sequence[int] | None = None,
    reused: bool = False,
    by_stacks: Sequence[dict] = (),
) -> str:
    """The Markdown report of one run (the main grid side in detail, accuracy against m).

    ``reused``: the checkpoint's grid side was read from the checkpoint that ``command``
    had trained, not trained again (``seconds`` is then this run's time alone).
    ``by_stacks``: the main grid side's held-out figures per stack count
    (:func:`~scancloud.classifier_training.stack_figures`), tabled when there are several.
    """
    seeds = list(data_seeds or (data_cfg.seed,))
    ev = evals[main_m]
    names = [str(s) for s in SHAPES]
    lines = [
        "# Shape and material classifier: held-out report",
        "",
        f"Made by `{command}` in {seconds / 60:.1f} min"
        + (
            f"; the m = {main_m} checkpoint is the one this command trained, read back and "
            "evaluated on the same held-out split (`--reuse-checkpoint`), the other grid sides "
            "trained in this run."
            if reused
            else "."
        ),
        "",
        f"Data: {data_cfg.per_cell} scenes per (medium, shape)"
        + (" and data seed" if len(seeds) > 1 else "")
        + f", {len(SHAPES)} shapes x "
        f"{len(data_cfg.media)} media; {100 * data_cfg.partial_share:.0f} % surveyed along a "
        f"partial path ({data_cfg.partial_fraction[0]:.0%}-{data_cfg.partial_fraction[1]:.0%} "
        "of the lawnmower)"
        + (
            f", {100 * data_cfg.block_share:.0f} % over a block of "
            f"{data_cfg.block_cells[0]}-{data_cfg.block_cells[1]} x "
            f"{data_cfg.block_cells[0]}-{data_cfg.block_cells[1]} cells of "
            f"{data_cfg.block_cell_m} m around the object (counted as partial)"
            if data_cfg.block_share
            else ""
        )
        + (
            f", {100 * data_cfg.frontier_share:.0f} % along the frontier survey's path over "
            f"the scene ({data_cfg.frontier_steps[0]}-{data_cfg.frontier_steps[1]} steps; "
            "counted as partial)"
            if data_cfg.frontier_share
            else ""
        )
        + (
            f"; each scene surveyed with 1 to {data_cfg.max_stacks} stacks (drawn uniformly)"
            if data_cfg.max_stacks > 1
            else ""
        )
        + f"; lawnmower {data_cfg.line_spacing_m} m x {data_cfg.trace_spacing_m} "
        f"m; {'seeds ' + ', '.join(map(str, seeds)) if len(seeds) > 1 else f'seed {seeds[0]}'}"
        f". Held-out split {train_cfg.test_share:.0%} stratified by "
        f"(medium, shape): {ev.n_test} scenes never trained on. Epochs {train_cfg.epochs}"
        + (
            f" (the other grid sides of the sweep: {sweep_epochs})."
            if sweep_epochs and sweep_epochs != train_cfg.epochs
            else "."
        )
        + (
            " Shape loss weighted by medium: "
            + ", ".join(f"{k} {w:g}" for k, w in train_cfg.medium_weights)
            + " (the others 1)."
            if train_cfg.medium_weights
            else ""
        )
        + (
            f" The checkpoint averages {train_cfg.members} networks trained apart (seeds "
            f"{train_cfg.seed} to {train_cfg.seed + train_cfg.members - 1}); the sweep's "
            "are single networks."
            if train_cfg.members > 1
            else ""
        ),
        "",
        "Accuracy counts clouds with no object and objects that left at least 8 echo points;",
        "undetected objects are the detection rate's (trained as `none`).",
        "",
        f"## Grid m = {main_m}",
        "",
        "| medium | shape accuracy, full coverage | detection rate | material accuracy |"
        " RoI recall | RoI precision | RoI core recall | RoI energy recall |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in data_cfg.media:
        r = ev.roi_by_medium[name]
        lines.append(
            f"| {name} | {_pct(ev.accuracy_full_by_medium[name])} | "
            f"{_pct(ev.detection_by_medium[name])} | {_pct(ev.material_by_medium[name])} | "
            f"{_pct(r['recall'])} | {_pct(r['precision'])} | {_pct(r['core_recall'])} | "
            f"{_pct(r['energy_recall'])} |"
        )
    lines += [
        "",
        f"- shape accuracy, full coverage: {_pct(ev.accuracy_full)}; partial coverage: "
        f"{_pct(ev.accuracy_partial)}",
        f"- material accuracy (detected objects): {_pct(ev.material_accuracy)} over "
        f"{', '.join(MATERIAL_NAMES)}",
        f"- median depth error (object's top): {_pct(ev.depth_rel_err_median)}; by medium: "
        + ", ".join(f"{k} {_pct(v)}" for k, v in ev.depth_rel_err_by_medium.items()),
        f"- median straight-pipe orientation error: {ev.pipe_azimuth_err_median_deg:.1f} deg",
        "",
        "Shape accuracy, full coverage, by the points in the cloud (clouds scored in brackets):",
        "",
        *points_table(ev, data_cfg.media),
        "",
        "Confusion (full coverage; rows true, columns predicted):",
        *_matrix(names, ev.confusion),
    ]
    if len(by_stacks) > 1:
        lines += ["", "Shape accuracy, full coverage, by the stack count of the survey:", ""]
        lines += stacks_table(by_stacks, data_cfg.media)
    if ev.material_confusion:
        lines += [
            "",
            "Material confusion (detected objects, all coverages; rows true, columns predicted):",
            *_matrix(MATERIAL_NAMES, ev.material_confusion),
        ]
    lines += ["", "## Accuracy against m (full coverage, held out)", "", "| m | accuracy |"]
    lines.append("|---|---|")
    for m in sorted(evals):
        lines.append(f"| {m} | {_pct(evals[m].accuracy_full)} |")
    lines += [
        "",
        "RoI recall counts every point the object made, hyperbola tails included; core recall",
        "only the object's points within 0.25 m of its plan; energy recall weighs them by",
        "amplitude squared.",
        "",
    ]
    return "\n".join(lines)


def parse_medium_weights(text: str, media: Sequence[str]) -> tuple[tuple[str, float], ...]:
    """``"peplinski_soil=3,wet_sand=0.5"`` as ``(name, weight)`` pairs (empty text: none).

    Raises
    ------
    ValueError
        When an item is not ``name=number``, a medium is named twice, or
        :class:`~scancloud.classifier_training.TrainConfig` refuses the weights (not positive
        and finite, or a medium not among ``media``).
    """
    pairs: list[tuple[str, float]] = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        name, sep, value = item.partition("=")
        try:
            weight = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ValueError(f"{item!r} is not medium=weight")
        pairs.append((name.strip(), weight))
    names = [n for n, _ in pairs]
    if len(set(names)) != len(names):
        raise ValueError(f"a medium is weighted twice in {text!r}")
    TrainConfig(medium_weights=tuple(pairs)).check_media(media)
    return tuple(pairs)


class NotReusableError(ValueError):
    """``--reuse-checkpoint`` of a missing checkpoint or of one another command made."""


def _reusable(checkpoint: Path, command: str) -> Classifier:
    """The classifier of ``checkpoint`` when ``command`` made it (see :func:`run_training`)."""
    if not checkpoint.exists():
        raise NotReusableError(f"--reuse-checkpoint: {checkpoint} does not exist; train it first")
    clf, extra = load_checkpoint(checkpoint, device())
    made_by = extra.get("command")
    if made_by != command:
        raise NotReusableError(
            f"--reuse-checkpoint: {checkpoint} was made by {made_by!r}, not by {command!r}; "
            "its held-out split would not be this run's"
        )
    return clf


def _advance(bar: Progress, task: TaskID, done: int) -> None:
    bar.update(task, completed=done)


def run_training(
    console: Console,
    checkpoint: Path,
    report: Path,
    per_cell: int,
    ms: tuple[int, ...],
    main_m: int,
    epochs: int,
    workers: int,
    seed: int,
    data_path: Path | None,
    command: str,
    sweep_epochs: int | None = None,
    members: int = 1,
    data_seeds: tuple[int, ...] | None = None,
    reuse_checkpoint: bool = False,
    medium_weights: tuple[tuple[str, float], ...] = (),
    block_share: float = 0.0,
    frontier_share: float = 0.0,
    max_stacks: int = 1,
) -> dict[int, Evaluation]:
    """Make (or load) the data, train one network per m, evaluate, write report and checkpoint.

    The data are one plan of ``per_cell`` scenes per (medium, shape) for each of
    ``data_seeds`` (``(seed,)`` when None), joined in that order; ``data_path`` caches the
    whole.

    The checkpoint's grid side ``main_m`` trains ``members`` networks for ``epochs`` each;
    the other sides of the accuracy-against-m sweep one network for ``sweep_epochs``
    (``epochs`` when None). With ``reuse_checkpoint`` the checkpoint's grid side is not
    trained: the existing ``checkpoint``, which must have been made by ``command`` on these
    data, is evaluated on the same held-out split (to finish a sweep without training the
    checkpoint again). ``medium_weights`` weigh the shape loss by medium
    (:attr:`scancloud.classifier_training.TrainConfig.medium_weights`), every grid side's;
    ``block_share`` of the scenes are surveyed over a block of cells around the object
    (:attr:`scancloud.shape_data.DataConfig.block_share`), ``frontier_share`` along the
    frontier survey's path (:attr:`~scancloud.shape_data.DataConfig.frontier_share`).

    Raises
    ------
    NotReusableError
        With ``reuse_checkpoint``, when the checkpoint is missing or another command made it.
    """
    started = time.perf_counter()
    reused = _reusable(checkpoint, command) if reuse_checkpoint else None
    if main_m not in ms:
        ms = (*ms, main_m)
    seeds = data_seeds or (seed,)
    data_cfgs = [
        DataConfig(
            per_cell=per_cell,
            ms=tuple(sorted(set(ms))),
            seed=s,
            block_share=block_share,
            frontier_share=frontier_share,
            max_stacks=max_stacks,
        )
        for s in seeds
    ]
    data_cfg = data_cfgs[0]
    train_cfg = TrainConfig(
        epochs=epochs, seed=seed, members=members, medium_weights=medium_weights
    )
    train_cfg.check_media(data_cfg.media)  # an unknown medium fails before any simulation
    if data_path is not None and data_path.exists():
        data = Dataset.load(str(data_path))
        console.print(f"data: {len(data)} samples from {data_path}")
    else:
        parts = []
        for cfg in data_cfgs:
            n = per_cell * len(cfg.media) * len(cfg.shapes)
            with Progress(console=console) as bar:
                task = bar.add_task(f"simulating clouds, seed {cfg.seed}", total=n)
                tick = functools.partial(_advance, bar, task)
                parts.append(make_dataset(cfg, workers, tick))
        data = Dataset.concat(parts)
        if data_path is not None:
            data.save(str(data_path))
    sweep_cfg = dataclasses.replace(train_cfg, epochs=sweep_epochs or epochs, members=1)
    evals: dict[int, Evaluation] = {}
    by_stacks: list[dict] = []
    # the checkpoint's grid side first, then the others: the report is rewritten after each
    for m in (main_m, *(k for k in data_cfg.ms if k != main_m)):
        cfg = train_cfg if m == main_m else sweep_cfg
        if m == main_m and reused is not None:
            test_idx = split(data, train_cfg.test_share, train_cfg.seed)[1]
            evals[m] = evaluate(reused, data, test_idx, m)
            by_stacks = stack_figures(reused, data, test_idx, m)
            console.print(
                f"m = {m} (read from {checkpoint}): held-out full-coverage accuracy "
                f"{_pct(evals[m].accuracy_full)}"
            )
            continue
        with Progress(console=console) as bar:
            task = bar.add_task(f"training m = {m}", total=cfg.epochs * cfg.members)

            def tick(epoch: int, loss: float, acc: float, bar=bar, task=task) -> None:
                bar.update(task, completed=epoch)

            clf, history, test_idx = train_classifier(data, m, cfg, tick)
        evals[m] = evaluate(clf, data, test_idx, m)
        console.print(f"m = {m}: held-out full-coverage accuracy {_pct(evals[m].accuracy_full)}")
        if m == main_m:
            by_stacks = stack_figures(clf, data, test_idx, m)
            save_checkpoint(
                checkpoint,
                clf.net.cpu(),
                {
                    "command": command,
                    "data": dataclasses.asdict(data_cfg),
                    "data_seeds": list(seeds),
                    "analysis": dataclasses.asdict(data_cfg.analysis),
                    "train": {k: v for k, v in dataclasses.asdict(train_cfg).items()},
                    "history": dataclasses.asdict(history),
                    "evaluation": dataclasses.asdict(evals[m]),
                },
            )
        seconds = time.perf_counter() - started
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(
            report_markdown(
                command,
                data_cfg,
                train_cfg,
                evals,
                main_m,
                seconds,
                sweep_cfg.epochs,
                seeds,
                reuse_checkpoint,
                by_stacks,
            )
        )
        figures: dict = {str(k): dataclasses.asdict(e) for k, e in evals.items()}
        if len(by_stacks) > 1:
            figures["stacks"] = by_stacks
        report.with_suffix(".json").write_text(json.dumps(figures, indent=1))
    ev = evals[main_m]
    table = Table(title=f"held-out figures, m = {main_m}")
    for col in ("medium", "shape acc.", "detected", "material acc.", "RoI recall", "RoI prec."):
        table.add_column(col)
    for name in data_cfg.media:
        r = ev.roi_by_medium[name]
        table.add_row(
            name,
            _pct(ev.accuracy_full_by_medium[name]),
            _pct(ev.detection_by_medium[name]),
            _pct(ev.material_by_medium[name]),
            _pct(r["recall"]),
            _pct(r["precision"]),
        )
    console.print(table)
    console.print(
        f"depth error median {_pct(ev.depth_rel_err_median)}, pipe orientation error median "
        f"{ev.pipe_azimuth_err_median_deg:.1f} deg; accuracy against m: "
        + ", ".join(f"{m}: {_pct(e.accuracy_full)}" for m, e in sorted(evals.items()))
    )
    console.print(f"checkpoint {checkpoint}, report {report} ({seconds / 60:.1f} min)")
    return evals
