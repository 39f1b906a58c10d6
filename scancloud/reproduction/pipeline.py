"""``scancloud reproduce``'s steps in order, and the files they write."""

from __future__ import annotations

import dataclasses
import json
import platform
import time
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

from scancloud.env import EnvConfig, default_classifier
from scancloud.machine import cpu_model, usable_cores
from scancloud.reproduction import paper
from scancloud.reproduction.convergence import BAND_SHARE, SMOOTH_EVALS, convergence_run
from scancloud.reproduction.detection import detection_curves
from scancloud.reproduction.grid_size import grid_size_sweep
from scancloud.reproduction.protocol import Protocol
from scancloud.reproduction.report import results_markdown, write_plots
from scancloud.reproduction.reward_choices import reward_choice_table

REPORT_NAME = "reproduction.md"
RESULTS_NAME = "reproduction.json"
CONVERGENCE_RULE = (
    f"the evaluation curve (mean return of the same episodes per medium, training scenes, "
    f"no exploration noise) is smoothed by a trailing mean of {SMOOTH_EVALS} evaluations; "
    f"it has converged at the first evaluation after which it stays within "
    f"{BAND_SHARE:.0%} of its range from its final value; '(>=)' marks a curve still moving "
    "at the end of the run."
)


def _machine() -> str:
    return f"{usable_cores()} cores ({cpu_model()}), Python {platform.python_version()}"


def rewrite_report(out: Path) -> Path:
    """Write ``reproduction.md`` and the plots again from ``out/reproduction.json``.

    For a report whose wording or plots changed since its run; the numbers are the run's.
    """
    path = out / RESULTS_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no {RESULTS_NAME} in {out}: run `scancloud reproduce` first")
    results = json.loads(path.read_text())
    write_plots(results, out)
    (out / REPORT_NAME).write_text(results_markdown(results))
    return out / REPORT_NAME


def reproduce(
    protocol: Protocol,
    out: Path,
    command: str,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run every experiment of ``protocol``; write the report, the JSON and the plots.

    Parameters
    ----------
    protocol : Protocol
        Sizes of the run.
    out : pathlib.Path
        Folder of ``reproduction.md``, ``reproduction.json`` and the PNGs (made if missing).
    command : str
        The command line, for the report.
    log : callable
        Called with a line of text after each step.

    Returns
    -------
    dict
        What ``reproduction.json`` holds.
    """
    import torch

    torch.set_num_threads(1)  # the DDPG runs step their environment in a second process
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    media = paper.MEDIA
    # the paper's cart records on every move (its heading is any angle); the reproduction's
    # figures were made so
    env_config = EnvConfig(max_steps=protocol.max_steps, record_transit=True)
    timings: dict[str, float] = {}

    t = time.perf_counter()
    log("Fig. 6: simulating clouds and training one classifier per grid side")
    grid = grid_size_sweep(
        protocol.ms,
        protocol.per_cell,
        protocol.classifier_epochs,
        protocol.seed,
        workers=protocol.workers,
        progress=log,
    )
    timings["fig6_s"] = time.perf_counter() - t

    t = time.perf_counter()
    runs = []
    for m in protocol.ms:
        log(f"Table III: DDPG with the m = {m} classifier")
        run = convergence_run(
            m,
            grid.classifiers[m],
            grid.analysis[m],
            media,
            env_config,
            steps=protocol.ddpg_steps,
            eval_every=protocol.eval_every,
            eval_episodes=protocol.eval_episodes,
            seed=protocol.seed,
            demo_steps=protocol.demo_steps,
            pretrain_updates=protocol.pretrain_updates,
            progress=log,
        )
        runs.append(run.to_dict())
    timings["table_iii_s"] = time.perf_counter() - t

    t = time.perf_counter()
    log("Table II: one DDPG run per reward choice, scored on held-out scenes")
    table_ii = reward_choice_table(
        env_config,
        media,
        steps=protocol.ddpg_steps,
        heldout_scenes=protocol.heldout_scenes,
        seed=protocol.seed,
        demo_steps=protocol.demo_steps,
        pretrain_updates=protocol.pretrain_updates,
        progress=log,
    )
    timings["table_ii_s"] = time.perf_counter() - t

    t = time.perf_counter()
    log("Fig. 5: detection against bulk density and volumetric water")
    clf, analysis = default_classifier()
    fig5 = detection_curves(
        protocol.bulk_densities,
        protocol.water_fractions,
        fixed_bulk_density=protocol.fig5_bulk_density,
        fixed_water=protocol.fig5_water,
        scenes=protocol.fig5_scenes,
        classifier=clf,
        analysis=analysis,
        seed=protocol.seed,
        progress=lambda k, n: log(f"Fig. 5: point {k} of {n}"),
    )
    timings["fig5_s"] = time.perf_counter() - t

    results: dict[str, Any] = {
        "command": command,
        "protocol": dataclasses.asdict(protocol),
        "machine": _machine(),
        "date": datetime.now().astimezone().isoformat(timespec="seconds"),
        "convergence_rule": CONVERGENCE_RULE,
        "table_ii": table_ii.to_dict(),
        "table_iii": runs,
        "fig5": [dataclasses.asdict(p) for p in fig5],
        "fig6": grid.to_dict(),
        "paper": {
            "table_ii": paper.TABLE_II,
            "table_iii": {str(k): v for k, v in paper.TABLE_III.items()},
        },
        "timings_s": timings,
    }
    results["seconds"] = time.perf_counter() - started
    (out / RESULTS_NAME).write_text(json.dumps(results, indent=1))
    write_plots(results, out)
    (out / REPORT_NAME).write_text(results_markdown(results))
    log(f"report -> {out / REPORT_NAME}")
    return results
