"""The fast engine against gprMax: the validation cases and how each is compared.

Every case is a 2-D slice along a cart line (gprMax TMz: objects infinite across the line)
and the fast engine's equivalent 3-D scene (a pipe across the line, long enough to act as
infinite), simulated with 2-D spreading. Both are background-removed with their own no-object
run and compared with :func:`scancloud.validation.compare_bscans` (the definitions of
``../shared/data/gprmax/README.md``). The fast engine never sees gprMax's output: velocity,
attenuation and depths come from the scene and, for soil, from the Peplinski model.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scancloud.forward import simulate_ascans
from scancloud.gprmax_engine import Cylinder2D, FractalSoil2D, Slice2D
from scancloud.medium import Medium
from scancloud.peplinski import (
    WATER_GPRMAX_4,
    PeplinskiSoil,
    bin_weights,
    fractal_bins,
    fractal_field,
    path_weights,
)
from scancloud.scene import Antenna, Area, ObjectMaterial, Pipe, Scene
from scancloud.validation import Bscan, BscanComparison, compare_bscans

CROSS_LINE_HALF_LENGTH_M = 5.0
"""Half length of the pipe that stands for a 2-D cylinder (>> the aperture), m."""
FAST_DT_NS = 0.005
"""Sample interval of the fast engine's traces (the comparison resamples onto gprMax's)."""


@dataclass(frozen=True)
class Tolerance:
    apex_rel: float
    peak_rel: float
    min_correlation: float


SHARED_TOLERANCE = Tolerance(0.01, 0.02, 0.95)
SCENE_TOLERANCE = Tolerance(0.03, 1.0, 0.90)  # per-trace peaks are reported, not required


@dataclass(frozen=True)
class Case:
    """One validation scene: its gprMax slice and how strict the comparison is."""

    name: str
    slice2d: Slice2D
    tolerance: Tolerance


def shared_cylinder_slice() -> Slice2D:
    """The shared reference scene (``inputs/cylinder_Bscan_2D.in``) as a :class:`Slice2D`."""
    return Slice2D(
        title="B-scan from a metal cylinder buried in a dielectric half-space",
        length_m=0.240,
        ground_depth_m=0.170,
        air_m=0.040,
        cell_m=0.002,
        time_window_ns=3.0,
        freq_hz=1.5e9,
        offset_m=0.040,
        first_tx_x_m=0.040,
        step_m=0.002,
        n_traces=60,
        eps_r=6.0,
        cylinders=(Cylinder2D(0.120, 0.090, 0.010, None),),
    )


def gprmax_cases() -> tuple[Case, ...]:
    """The three scenes ``scancloud validate-sim`` runs through gprMax itself."""
    base = dict(cell_m=0.002, freq_hz=1.5e9, offset_m=0.040, step_m=0.004, air_m=0.040)
    return (
        Case(
            "PEC, eps 9",
            Slice2D(
                title="metal cylinder, eps 9",
                length_m=0.30,
                ground_depth_m=0.22,
                time_window_ns=5.0,
                first_tx_x_m=0.03,
                n_traces=50,
                eps_r=9.0,
                cylinders=(Cylinder2D(0.17, 0.13, 0.015, None),),
                **base,
            ),
            SCENE_TOLERANCE,
        ),
        Case(
            "PVC 10 cm, eps 5",
            Slice2D(
                title="PVC pipe, eps 5",
                length_m=0.34,
                ground_depth_m=0.24,
                time_window_ns=5.0,
                first_tx_x_m=0.03,
                n_traces=60,
                eps_r=5.0,
                cylinders=(Cylinder2D(0.17, 0.12, 0.050, 3.0),),
                **base,
            ),
            SCENE_TOLERANCE,
        ),
        Case(
            "PEC, fractal soil",
            Slice2D(
                title="metal pipe, Peplinski soil",
                length_m=0.30,
                ground_depth_m=0.20,
                time_window_ns=4.0,
                first_tx_x_m=0.03,
                n_traces=50,
                soil=FractalSoil2D(
                    0.5, 0.5, 2.0, 2.66, 0.05, 0.15, n_materials=10, fractal_dimension=1.5, seed=7
                ),
                cylinders=(Cylinder2D(0.17, 0.08, 0.012, None),),
                **base,
            ),
            SCENE_TOLERANCE,
        ),
    )


def fast_medium(sl: Slice2D) -> Medium:
    """The fast engine's medium for a slice: Peplinski's effective soil, or the host values.

    A fractal soil is the travel-time equivalent of the materials gprMax's ``#fractal_box``
    puts along the apex rays (:func:`soil_weights`), with gprMax 4.0.1's water constants.
    """
    if sl.soil is None:
        return Medium("host", sl.eps_r, sl.sigma_s_per_m, 0.0)
    s = sl.soil
    soil = PeplinskiSoil(
        s.sand_fraction,
        s.clay_fraction,
        s.bulk_density_g_cm3,
        s.sand_density_g_cm3,
        s.water_fraction_low,
        s.water_fraction_high,
        s.n_materials,
        WATER_GPRMAX_4,
    )
    eps, sigma = soil.effective(sl.freq_hz, soil_weights(sl))
    return Medium("peplinski", float(eps), float(sigma), 0.0)


def soil_weights(sl: Slice2D) -> np.ndarray:
    """Proportions of the soil's materials that the slice's reflections travel through.

    gprMax's fractal box is rebuilt from the scene (its cells, dimension and seed; weighting
    1 1 1 as :func:`~scancloud.gprmax_engine.to_gprmax_input` writes it), never from gprMax's
    output; the weights are the length fractions along each cylinder's apex rays
    (transmitter and receiver centred over it, to its crown), averaged over the cylinders;
    the whole box without any. Returns float64 (n_materials,), summing to 1.
    """
    s = sl.soil
    shape = (round(sl.length_m / sl.cell_m), round(sl.ground_depth_m / sl.cell_m), 1)
    field = fractal_field(shape, s.fractal_dimension, s.seed)
    bins = fractal_bins(field, s.n_materials)[:, :, 0]
    if not sl.cylinders:
        return bin_weights(bins, s.n_materials)
    top = sl.ground_depth_m
    rays = []
    for c in sl.cylinders:
        tx, rx = np.clip([c.x_m - sl.offset_m / 2, c.x_m + sl.offset_m / 2], 0.0, sl.length_m)
        crown = (c.x_m, top - c.depth_m + c.radius_m)
        rays.append(path_weights(bins, sl.cell_m, [(tx, top), crown, (rx, top)], s.n_materials))
    return np.mean(rays, axis=0)


def fast_scene(sl: Slice2D, with_objects: bool = True) -> Scene:
    """The 3-D scene whose line ``y = 0`` is the slice (cylinders become crossing pipes)."""
    n_samples = int(np.ceil(sl.time_window_ns / FAST_DT_NS)) + 1
    antenna = Antenna(
        freq_hz=sl.freq_hz,
        offset_m=sl.offset_m,
        n_samples=n_samples,
        dt_ns=FAST_DT_NS,
        time_zero_sample=0,
        noise_std=0.0,
    )
    pipes = (
        tuple(
            Pipe(
                (c.x_m, -CROSS_LINE_HALF_LENGTH_M, c.depth_m),
                (c.x_m, CROSS_LINE_HALF_LENGTH_M, c.depth_m),
                c.radius_m,
                _material(c),
            )
            for c in sl.cylinders
        )
        if with_objects
        else ()
    )
    return Scene(Area(0.0, sl.length_m, -1.0, 1.0), fast_medium(sl), antenna, pipes, clutter_seed=0)


def _material(c: Cylinder2D) -> ObjectMaterial:
    if c.eps_r is None:
        return ObjectMaterial.PEC
    by_eps = {m.eps_r: m for m in ObjectMaterial if m.eps_r is not None}
    if c.eps_r not in by_eps:
        raise ValueError(f"no ObjectMaterial with eps_r {c.eps_r}")
    return by_eps[c.eps_r]


def midpoints_m(sl: Slice2D) -> np.ndarray:
    """Tx-Rx midpoint of every trace of the slice, m."""
    return sl.first_tx_x_m + sl.step_m * np.arange(sl.n_traces) + 0.5 * sl.offset_m


def fast_bscan(sl: Slice2D) -> Bscan:
    """The fast engine's B-scan of a slice, with its no-object run as background."""
    x = midpoints_m(sl)
    y = np.zeros_like(x)
    rng = np.random.default_rng(0)
    full = simulate_ascans(fast_scene(sl), x, y, rng, spreading="2d")
    empty = simulate_ascans(fast_scene(sl, with_objects=False), x, y, rng, spreading="2d")
    return Bscan(full, FAST_DT_NS, 0.0, x, background=empty)


def shared_reference(data_dir: Path) -> Bscan:
    """The shared gprMax cylinder B-scan with its no-object run (``data_dir``: data/gprmax)."""
    meta = json.loads((data_dir / "cylinder_meta.json").read_text())
    dt_ns = float(meta["dt_s"]) * 1e9
    freq_hz = shared_cylinder_slice().freq_hz
    return Bscan(
        np.load(data_dir / "cylinder_Ez.npy"),
        dt_ns,
        float(np.sqrt(2) / freq_hz * 1e9),
        np.asarray(meta["midpoint_x_m"], dtype=np.float64),
        background=np.load(data_dir / "halfspace_bg_Ez.npy"),
    )


def compare_shared(data_dir: Path) -> tuple[BscanComparison, Bscan, Bscan]:
    """The fast engine against the shared gprMax reference; (comparison, ref, candidate)."""
    ref = shared_reference(data_dir)
    cand = fast_bscan(shared_cylinder_slice())
    return compare_bscans(ref, cand), ref, cand


def compare_case(case: Case, workdir: Path) -> tuple[BscanComparison, Bscan, Bscan, float]:
    """Run a case through gprMax (object and background runs) and compare the fast engine.

    Returns the comparison, both B-scans, and gprMax's seconds per trace.
    """
    from scancloud.gprmax_engine import run_gprmax

    full = run_gprmax(case.slice2d, workdir / "object")
    bg = run_gprmax(case.slice2d, workdir / "background", without_objects=True)
    ref = Bscan(full.traces, full.dt_ns, full.delay_ns, full.midpoint_x_m, background=bg.traces)
    cand = fast_bscan(case.slice2d)
    cand = dataclasses.replace(cand, x_m=ref.x_m)
    return compare_bscans(ref, cand), ref, cand, full.seconds_per_trace


def shared_gprmax_dir() -> Path:
    """The shared gprMax reference folder: ``../shared/data/gprmax`` beside the repository.

    ``SCANCLOUD_SHARED_GPRMAX`` overrides it (a checkout elsewhere).
    """
    import os

    default = Path(__file__).resolve().parents[2] / "shared" / "data" / "gprmax"
    return Path(os.environ.get("SCANCLOUD_SHARED_GPRMAX", default))
