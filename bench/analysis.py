"""Latency of one RoI worker analysis (RoI + signature + CNN) at 10 k and 100 k points.

The cloud is what the service stores for a simulated survey: the cart's default scene (4 m x
4 m of dry sand over one metal sphere, with the medium's clutter) surveyed along a dense
lawnmower (1.25 cm lines, 8 mm traces) through the ingest's amplitude analysis
(:func:`scancloud.clouds.survey_cloud`), more noise passes of the same path until it holds
100 k points, then a random subset of each size in survey order. One analysis is what the
worker runs per trigger: :func:`scancloud.analysis.analyse_cloud` with the classifier (RoI,
object properties, 3DmFV signature, CNN inference), with the worker's torch thread count.
Its parts are timed apart on the same cloud, and the baseline, measured in the same run, is a
numpy argsort of the same points' amplitudes (one O(n log n) pass over the cloud).

The classifier is the shipped checkpoint (``scancloud/data/classifier.pt``); when it is missing
an untrained :class:`scancloud.classifier.SignatureNet` of the same architecture is timed
instead (same cost: the weights do not change the work), and the output says so.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from rich.console import Console

from bench._procs import figures_table, load_avg, machine_info, print_machine
from scancloud.analysis import (
    MIN_SIGNATURE_POINTS,
    SCALAR_NAMES,
    AnalysisConfig,
    analyse_cloud,
    analysis_config,
    described_signature,
    focus_input,
)
from scancloud.clouds import survey_cloud
from scancloud.migration import focus_points
from scancloud.roi import find_roi
from scancloud.scene import default_scene
from scancloud.trajectory import lawnmower
from workers.roi_worker import (
    RoiWorkerSettings,
    default_classifier_path,
    load_classifier,
)

SIZES = (10_000, 100_000)
FULL_REPEATS = 30
QUICK_REPEATS = 8
WARMUP = 2
LINE_SPACING_M = 0.0125
TRACE_SPACING_M = 0.008
TARGET_MS = 250.0  # p95 of one analysis at 100 k points
TARGET_POINTS = 100_000


def simulated_cloud(n_points: int, seed: int = 0) -> dict[str, np.ndarray]:
    """At least ``n_points`` points of the default scene's dense survey (noise passes)."""
    scene = default_scene("dry_sand")
    path = lawnmower(scene.area, LINE_SPACING_M, TRACE_SPACING_M)
    parts, total, k = [], 0, 0
    while total < n_points:
        cloud = survey_cloud(scene, path, np.random.default_rng(seed + k), truth=False)
        parts.append(cloud)
        total += len(cloud)
        k += 1
    cols = {
        "x": np.concatenate([c.x_m for c in parts]),
        "y": np.concatenate([c.y_m for c in parts]),
        "depth": np.concatenate([c.depth_m for c in parts]),
        "amplitude": np.concatenate([c.amplitude for c in parts]),
    }
    return {**cols, "traces": np.asarray(len(path) * k), "passes": np.asarray(k)}


def subset(cloud: dict[str, np.ndarray], n: int, seed: int) -> dict[str, np.ndarray]:
    """``n`` points drawn without replacement, kept in survey order."""
    size = cloud["x"].size
    keep = np.sort(np.random.default_rng(seed).choice(size, n, replace=False))
    return {k: cloud[k][keep] for k in ("x", "y", "depth", "amplitude")}


def _times(fn: Callable[[], Any], repeats: int) -> np.ndarray:
    for _ in range(WARMUP):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        t = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t
    return out * 1e3


def _ms(value: float) -> str:
    return f"{value:.2f}" if value < 10 else f"{value:.1f}"


def _stats(ms: np.ndarray) -> dict[str, float]:
    p50, p95 = np.percentile(ms, [50, 95])
    return {"p50_ms": float(p50), "p95_ms": float(p95), "mean_ms": float(ms.mean())}


def classifier_for_timing(settings: RoiWorkerSettings) -> tuple[Any, AnalysisConfig, str]:
    """The shipped classifier (or an untrained net of its architecture), the worker's
    analysis configuration for it, and which classifier it is."""
    path = default_classifier_path()
    if path.is_file():
        classifier, extra = load_classifier(path, settings.device, settings.torch_threads)
        config = analysis_config(extra, classifier.config.m, settings.max_points)
        return classifier, config, f"shipped {path}"
    import torch

    from scancloud.classifier import Classifier, ClassifierConfig, SignatureNet

    torch.manual_seed(0)
    torch.set_num_threads(settings.torch_threads)
    net = SignatureNet(ClassifierConfig(m=8, in_channels=20, n_scalars=len(SCALAR_NAMES)))
    config = analysis_config({}, 8, settings.max_points)
    return (
        Classifier(net, settings.device),
        config,
        (
            f"UNTRAINED SignatureNet (m=8, 20 channels, 7 scalars): {path} is missing "
            "(make it with `scancloud train-classifier`); same architecture, same cost"
        ),
    )


def measure(
    cloud: dict[str, np.ndarray],
    classifier: Any,
    config: AnalysisConfig,
    repeats: int,
    all_threads: int | None = None,
) -> dict[str, Any]:
    """Timings of one analysis of ``cloud`` and of its parts, ms.

    ``all_threads``: also time the CNN with that many torch threads (then restored).
    """
    x, y, d, a = (cloud[k] for k in ("x", "y", "depth", "amplitude"))
    result = analyse_cloud(x, y, d, a, config, classifier)
    use_roi = result.roi.n_roi_points >= MIN_SIGNATURE_POINTS
    keep = result.roi.point_mask if use_roi else np.ones(x.size, bool)
    near = focus_input(result.roi, x, y, keep, config.focus_reach_m)
    sig, scalars = result.signature, result.scalars
    extra = {}
    if all_threads is not None:
        import torch

        before = torch.get_num_threads()
        torch.set_num_threads(all_threads)
        try:
            extra["cnn_all_threads"] = _stats(
                _times(lambda: classifier.predict(sig, scalars), repeats)
            )
        finally:
            torch.set_num_threads(before)
    return {
        "points": int(x.size),
        "roi_points": result.roi.n_roi_points,
        "label": None if result.prediction is None else result.prediction.label,
        "volume_m3": float(result.roi.volume_m3),
        "full": _stats(_times(lambda: analyse_cloud(x, y, d, a, config, classifier), repeats)),
        "roi": _stats(_times(lambda: find_roi(x, y, d, a, config.roi), repeats)),
        "focus": _stats(
            _times(
                lambda: focus_points(x[near], y[near], d[near], a[near], config.migration),
                repeats,
            )
        ),
        "signature": _stats(
            _times(
                lambda: described_signature(result.described, config.m, config.max_points),
                repeats,
            )
        ),
        "cnn": _stats(_times(lambda: classifier.predict(sig, scalars), repeats)),
        "sort": _stats(_times(lambda: np.argsort(a), repeats)),
        **extra,
    }


def main(console: Console, quick: bool = False) -> dict:
    repeats = QUICK_REPEATS if quick else FULL_REPEATS
    info = machine_info()
    print_machine(console, info, f"bench analysis ({'quick' if quick else 'full'})")
    settings = RoiWorkerSettings()
    classifier, config, which = classifier_for_timing(settings)
    # half the survey's own trace spacing, so that every point of the dense cloud is analysed
    # (its random subsets lie farther apart than the spacing; the first-coverage pass still
    # runs and is timed)
    config = dataclasses.replace(config, revisit_radius_m=TRACE_SPACING_M / 2)
    console.print(
        f"classifier: {which}; device {settings.device}, torch threads "
        f"{settings.torch_threads} (the worker's)",
        soft_wrap=True,
    )
    t = time.perf_counter()
    cloud = simulated_cloud(max(SIZES))
    console.print(
        f"simulated cloud: {cloud['x'].size:,} points from {int(cloud['traces']):,} A-scans "
        f"({int(cloud['passes'])} noise pass(es)) in {time.perf_counter() - t:.1f} s; "
        f"{repeats} repeats (+{WARMUP} warm-up) per figure"
    )
    more = info["nproc"] if info["nproc"] > settings.torch_threads else None
    results = {
        n: measure(
            subset(cloud, n, seed=n), classifier, config, repeats, more if n == SIZES[-1] else None
        )
        for n in SIZES
    }
    rows = []
    labels = {
        "full": "one analysis (RoI + signature + CNN)",
        "roi": "  RoI alone (find_roi)",
        "focus": "  migration focus (focus_points, the points focus_input takes)",
        "signature": f"  3DmFV signature ({config.signature_scope} points)",
        "cnn": "  CNN inference",
        "cnn_all_threads": f"  CNN inference with {more} torch threads",
        "sort": "numpy argsort of the points (baseline)",
    }
    for n, r in results.items():
        for key, label in labels.items():
            if key in r:
                s = r[key]
                rows.append(
                    [f"{n:,}", label, *(_ms(s[k]) for k in ("p50_ms", "p95_ms", "mean_ms"))]
                )
    console.print(
        figures_table(
            "One RoI worker analysis of a simulated ScanCloud (default scene, dense survey)",
            ["points", "latency, ms", "p50", "p95", "mean"],
            rows,
        )
    )
    for n, r in results.items():
        console.print(
            f"{n:,} points: RoI {r['roi_points']:,} points, volume {r['volume_m3']:.4f} m3, "
            f"label {r['label']}; analysis p50 / argsort p50 = "
            f"{r['full']['p50_ms'] / r['sort']['p50_ms']:.0f}x"
        )
    at_target = results[TARGET_POINTS]["full"]
    met = at_target["p95_ms"] <= TARGET_MS
    console.print(
        f"target p95 <= {TARGET_MS:g} ms at {TARGET_POINTS:,} points: "
        + ("[green]met[/green]" if met else "[red]not met[/red]")
        + f" (p95 {at_target['p95_ms']:.1f} ms, p50 {at_target['p50_ms']:.1f} ms on "
        f"{info['nproc']} cores); load avg (1 min) now {load_avg()}"
    )
    return {
        "machine": info,
        "classifier": which,
        "torch_threads": settings.torch_threads,
        "results": {str(n): r for n, r in results.items()},
        "target_p95_ms": TARGET_MS,
        "target_met": met,
    }
