"""Training-data speed: labelled clouds per second from one worker and from a pool of them.

``scancloud train-classifier`` and ``check-classifier`` simulate, pick and analyse their
clouds in a process pool (:func:`scancloud.shape_data.make_dataset`). The figure is the pool's
rate on all the usable cores; its baselines, measured in the same run on the same plan (7
shapes in each of the 4 media), are one worker alone and the same pool whose workers keep
their libraries' default native threads (``make_dataset(..., one_thread_each=False)``: the
pool as it was before :func:`scancloud.parallel.single_threaded`, each worker's BLAS
spinning a thread per core).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rich.console import Console

from bench._procs import figures_table, machine_info, print_machine, usable_cores
from scancloud.shape_data import DataConfig, make_dataset

TARGET_SCALING = 0.8
"""The pool must reach this share of ``workers`` times one worker's rate."""


def _rate(make: Callable[[], int], n: int) -> float:
    """Clouds per second of ``make``, which returns the number of clouds it made."""
    started = time.perf_counter()
    made = make()
    seconds = time.perf_counter() - started
    if made != n:
        raise RuntimeError(f"made {made} clouds of the plan's {n}")
    return n / seconds


def main(console: Console, quick: bool = False) -> dict:
    """Print and return the clouds-per-second figures and whether the pool scales."""
    print_machine(console, machine_info(), f"bench clouds ({'quick' if quick else 'full'})")
    workers = max(usable_cores(), 1)
    cfg = DataConfig(per_cell=2 if quick else 6, ms=(8,), seed=5)
    n = cfg.per_cell * len(cfg.media) * len(cfg.shapes)
    make_dataset(DataConfig(per_cell=1, ms=(8,), media=("dry_sand",), seed=5))  # warm imports
    one = _rate(lambda: len(make_dataset(cfg, workers=1)), n)
    pool = _rate(lambda: len(make_dataset(cfg, workers=workers)), n)
    unlimited = _rate(lambda: len(make_dataset(cfg, workers, one_thread_each=False)), n)
    figures = {
        "clouds": n,
        "workers": workers,
        "clouds_per_s_one_worker": one,
        "clouds_per_s_pool": pool,
        "clouds_per_s_pool_default_threads": unlimited,
        "scaling": pool / one,
    }
    rows = [
        [f"pool of {workers}, one thread each", f"{pool:.1f}", f"{pool / one:.2f}x"],
        ["one worker (baseline)", f"{one:.1f}", "1.00x"],
        [
            f"pool of {workers}, default threads (baseline)",
            f"{unlimited:.1f}",
            f"{unlimited / one:.2f}x",
        ],
    ]
    console.print(
        figures_table(
            f"Labelled clouds, {n} scenes (7 shapes x 4 media, m = 8)",
            ["maker", "clouds/s", "against one worker"],
            rows,
        )
    )
    target = TARGET_SCALING * workers
    met = pool / one >= target
    figures["met"] = met
    console.print(
        f"target: the pool >= {target:.1f}x one worker: {'met' if met else 'not met'} "
        f"({pool / one:.2f}x)"
    )
    return figures
