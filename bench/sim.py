"""Forward-engine speed: fast-engine A-scans/s next to gprMax 2-D seconds per trace, same scene.

The scene is the cart's default: a 4 m x 4 m dry-sand survey over one metal sphere, with the
medium's clutter field, 512 samples per trace. The fast engine simulates a lawnmower line in
the cart's frames; gprMax runs the 2-D slice through the sphere's centre along that line (the
sphere becomes a cylinder across it) over the same 51.2 ns window, for a few traces.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console

from bench._procs import figures_table, machine_info, print_machine
from scancloud.forward import simulate_ascans
from scancloud.scene import Sphere, default_scene
from scancloud.trajectory import lawnmower

FRAME_TRACES = 100
TARGET_TRACES_PER_S = 20_000
TARGET_RATIO = 1_000


def fast_engine(n_traces: int, frame: int) -> float:
    """A-scans per second of the fast engine over a lawnmower path, ``frame`` traces a call."""
    scene = default_scene("dry_sand")
    path = lawnmower(scene.area, 0.1, 0.02)
    rng = np.random.default_rng(0)
    n = min(n_traces, len(path))
    simulate_ascans(scene, path.x_m[:frame], path.y_m[:frame], rng)  # warm caches
    started = time.perf_counter()
    for lo in range(0, n, frame):
        hi = min(lo + frame, n)
        simulate_ascans(
            scene, path.x_m[lo:hi], path.y_m[lo:hi], rng, heading_rad=path.heading_rad[lo:hi]
        )
    return n / (time.perf_counter() - started)


def gprmax_seconds_per_trace(n_traces: int) -> float:
    """gprMax 2-D wall time per trace for the slice of the default scene through its sphere."""
    from scancloud.gprmax_engine import Cylinder2D, Slice2D, run_gprmax

    scene = default_scene("dry_sand")
    sphere = next(o for o in scene.objects if isinstance(o, Sphere))
    ant, med = scene.antenna, scene.medium
    window_ns = ant.n_samples * ant.dt_ns
    sl = Slice2D(
        title="bench: default scene slice",
        length_m=1.6,
        ground_depth_m=1.3,
        air_m=0.1,
        cell_m=0.005,
        time_window_ns=window_ns,
        freq_hz=ant.freq_hz,
        offset_m=ant.offset_m,
        first_tx_x_m=0.75 - 0.5 * ant.offset_m,
        step_m=0.02,
        n_traces=n_traces,
        eps_r=med.eps_r,
        sigma_s_per_m=med.sigma_s_per_m,
        cylinders=(Cylinder2D(0.8, sphere.centre_m[2], sphere.radius_m, None),),
    )
    with tempfile.TemporaryDirectory() as tmp:
        return run_gprmax(sl, Path(tmp)).seconds_per_trace


def main(console: Console, quick: bool = False) -> dict:
    print_machine(console, machine_info(), f"bench sim ({'quick' if quick else 'full'})")
    n = 5_000 if quick else 20_000
    figures = {
        "fast_traces_per_s_frames_of_100": fast_engine(n, FRAME_TRACES),
        "fast_traces_per_s_batches_of_2000": fast_engine(n, 2000),
    }
    try:
        figures["gprmax_2d_seconds_per_trace"] = gprmax_seconds_per_trace(1 if quick else 3)
    except ImportError as exc:
        console.print(f"[yellow]gprMax baseline skipped: {exc}[/yellow]")
    fast = figures["fast_traces_per_s_frames_of_100"]
    batch = figures["fast_traces_per_s_batches_of_2000"]
    rows = [
        ["fast, frames of 100 (the cart)", f"{fast:,.0f}", f"{1 / fast:.2e}"],
        ["fast, batches of 2000", f"{batch:,.0f}", f"{1 / batch:.2e}"],
    ]
    gpr = figures.get("gprmax_2d_seconds_per_trace")
    if gpr is not None:
        rows.append(["gprMax 2-D FDTD (baseline)", f"{1 / gpr:,.2f}", f"{gpr:.3f}"])
        figures["speedup_vs_gprmax_2d"] = fast * gpr
    console.print(
        figures_table(
            "Forward engines, same scene (512 samples, one sphere + clutter)",
            ["engine", "A-scans/s", "s per A-scan"],
            rows,
        )
    )
    met = fast >= TARGET_TRACES_PER_S
    console.print(
        f"target >= {TARGET_TRACES_PER_S:,} A-scans/s: {'met' if met else 'not met'} "
        f"({fast:,.0f}/s)"
    )
    if gpr is not None:
        ratio = figures["speedup_vs_gprmax_2d"]
        console.print(
            f"target >= {TARGET_RATIO:,}x gprMax 2-D: "
            f"{'met' if ratio >= TARGET_RATIO else 'not met'} ({ratio:,.0f}x)"
        )
    return figures
