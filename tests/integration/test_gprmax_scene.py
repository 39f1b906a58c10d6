"""Tests of scancloud.gprmax_scene{,2d,3d}: scenes as gprMax slices and 3-D models, and real runs.

The geometry tests need no gprMax; the runs are skipped when gprMax or h5py (the ``[gprmax]``
extra) is missing. Runs use one OpenMP thread: on a shared, oversubscribed machine gprMax's
spinning OpenMP threads are many times slower than one thread.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from scancloud.amplitude import envelope
from scancloud.forward import simulate_ascans
from scancloud.gprmax_engine import Cylinder2D, Rect2D, to_gprmax_input
from scancloud.gprmax_scene import MARGIN_CELLS, PML_CELLS, clutter_eps_r, to_antenna_axis
from scancloud.gprmax_scene2d import box_interval, cut_pipe, run_scene_2d, slice_from_scene
from scancloud.gprmax_scene3d import (
    CELL_BUDGET_3D,
    direct_wave_peak_3d,
    run_scene_3d,
    to_gprmax_input_3d,
)
from scancloud.medium import C0_M_PER_NS, DEFAULT_MEDIA, Medium, reflection_coefficient
from scancloud.scene import Antenna, Area, Box, ObjectMaterial, Pipe, Scene, Sphere
from scancloud.shapes import with_objects

CELL = 0.005
ANTENNA = Antenna(freq_hz=500e6, offset_m=0.1, n_samples=256, noise_std=0.0)
HOST = Medium("host", 4.0, 0.001, 0.0)
SPHERE = Sphere((0.3, 0.53, 0.4), 0.1, ObjectMaterial.PEC)  # 3 cm off the line y = 0.5
CROSSING = Pipe((0.6, -1.0, 0.3), (0.6, 2.0, 0.3), 0.05, ObjectMaterial.PVC)  # across the line
OBLIQUE = Pipe((0.0, 0.0, 0.5), (1.0, 1.0, 0.5), 0.04, ObjectMaterial.PEC)  # at 45 degrees
BOX = Box((0.85, 0.5, 0.3), (0.2, 0.1, 0.06), 0.0, ObjectMaterial.CONCRETE)
SCENE = Scene(Area(0.0, 1.0, 0.0, 1.0), HOST, ANTENNA, (SPHERE, CROSSING, OBLIQUE, BOX), 0)
X = np.arange(0.1, 0.9001, 0.02)


def _x0(sl, x_m: np.ndarray) -> float:
    """Scene x of the slice's x = 0 (the slice's midpoints are the sorted x_m minus it)."""
    x0 = float(np.sort(x_m)[0] - sl.midpoint_x_m[0])
    np.testing.assert_allclose(sl.midpoint_x_m + x0, np.sort(x_m), atol=1e-9)
    return x0


# --- the slice (no gprMax needed) -------------------------------------------------------------


def test_the_slice_holds_the_cuts_of_the_bodies() -> None:
    sl = slice_from_scene(SCENE, 0.5, X, CELL)
    x0 = _x0(sl, X)
    circle = Cylinder2D(0.3 - x0, 0.4, math.sqrt(0.1**2 - 0.03**2), None, 0.0)
    pipe = Cylinder2D(0.6 - x0, 0.3, 0.05, 3.0, 0.0)
    assert len(sl.cylinders) == 2
    for got, want in zip(sl.cylinders, (circle, pipe), strict=True):
        assert (got.x_m, got.depth_m, got.radius_m) == pytest.approx(
            (want.x_m, want.depth_m, want.radius_m)
        )
        assert got.eps_r == want.eps_r
    (ellipse,) = sl.ellipses  # the 45-degree pipe: a / sin 45 along the line, a in depth
    assert (ellipse.x_m, ellipse.depth_m) == pytest.approx((0.5 - x0, 0.5))
    assert (ellipse.half_width_m, ellipse.half_height_m) == pytest.approx((0.04 * 2**0.5, 0.04))
    assert ellipse.eps_r is None
    (rect,) = sl.rects
    assert (rect.x_min_m + x0, rect.x_max_m + x0, rect.top_m, rect.bottom_m) == pytest.approx(
        (0.75, 0.95, 0.27, 0.33)
    )
    assert (rect.eps_r, rect.sigma_s_per_m) == (8.0, 0.01)
    assert (sl.eps_r, sl.sigma_s_per_m, sl.soil, sl.freq_hz) == (4.0, 0.001, None, 500e6)


def test_the_slice_spans_the_area_on_the_grid_with_padding() -> None:
    sl = slice_from_scene(SCENE, 0.5, X, CELL)
    x0, pad = _x0(sl, X), (PML_CELLS + MARGIN_CELLS) * CELL
    assert x0 <= SCENE.area.x_min_m - pad + 1e-9
    assert x0 + sl.length_m >= SCENE.area.x_max_m + pad - 1e-9
    assert sl.air_m == pytest.approx(pad)
    assert sl.ground_depth_m == pytest.approx(0.54 + pad)  # the 45-degree pipe's bottom
    assert sl.first_tx_x_m / CELL == pytest.approx(round(sl.first_tx_x_m / CELL))
    assert (sl.step_m, sl.offset_m, sl.n_traces) == pytest.approx((0.02, 0.1, X.size))
    delay_ns = math.sqrt(2) / 500e6 * 1e9
    assert sl.time_window_ns == pytest.approx(delay_ns + ANTENNA.t_ns[-1] + 2 * ANTENNA.dt_ns)


def test_a_line_run_backwards_puts_the_receiver_behind() -> None:
    sl = slice_from_scene(SCENE, 0.5, X[::-1], CELL)
    x0 = _x0(sl, X)
    np.testing.assert_allclose(sl.tx_x_m + x0, X + 0.05, atol=1e-9)  # Tx trails, heading -x
    np.testing.assert_allclose(sl.rx_x_m + x0, X - 0.05, atol=1e-9)
    one = slice_from_scene(SCENE, 0.5, [0.4], CELL, heading_rad=math.pi)
    assert one.offset_m == pytest.approx(-0.1)


@pytest.mark.parametrize(
    ("x_m", "kwargs", "match"),
    [
        (np.arange(0.1, 0.5, 0.013), {}, "trace step"),
        (np.array([0.1, 0.12, 0.15]), {}, "equally spaced"),
        (X, {"cell_m": 0.003}, "antenna offset_m"),
        (X, {"heading_rad": 0.5 * math.pi}, "heading_rad"),
    ],
)
def test_lines_off_the_grid_are_refused(x_m: np.ndarray, kwargs: dict, match: str) -> None:
    kwargs = {"cell_m": CELL, **kwargs}
    with pytest.raises(ValueError, match=match):
        slice_from_scene(SCENE, 0.5, x_m, **kwargs)


def test_a_pipe_along_the_line_is_a_rectangle_and_a_missed_body_is_left_out() -> None:
    along = Pipe((0.1, 0.51, 0.2), (0.9, 0.51, 0.2), 0.03, ObjectMaterial.WATER)
    (rect,) = cut_pipe(along, 0.5, CELL)
    h = math.sqrt(0.03**2 - 0.01**2)
    assert isinstance(rect, Rect2D)
    assert (rect.x_min_m, rect.x_max_m, rect.top_m, rect.bottom_m) == pytest.approx(
        (0.1, 0.9, 0.2 - h, 0.2 + h)
    )
    assert cut_pipe(along, 0.6, CELL) == []
    sloped = Pipe((0.1, 0.5, 0.2), (0.9, 0.5, 0.4), 0.03, ObjectMaterial.PEC)
    chain = cut_pipe(sloped, 0.5, CELL)
    assert len(chain) > 10 and all(isinstance(c, Cylinder2D) for c in chain)
    assert (chain[0].x_m, chain[0].depth_m, chain[-1].x_m, chain[-1].depth_m) == pytest.approx(
        (0.1, 0.2, 0.9, 0.4)
    )
    sl = slice_from_scene(
        with_objects(SCENE, (Sphere((0.5, 0.7, 0.4), 0.1, ObjectMaterial.PEC),)), 0.5, X, CELL
    )
    assert sl.cylinders == () and sl.ellipses == () and sl.rects == ()


def test_a_rotated_box_is_cut_in_its_chord() -> None:
    box = Box((0.0, 0.0, 0.5), (0.4, 0.2, 0.1), math.pi / 4, ObjectMaterial.PEC)
    # along y = 0 the rotated footprint |u| <= 0.2, |v| <= 0.1 gives |x| <= 0.1 sqrt(2)
    assert box_interval(box, 0.0) == pytest.approx((-0.1 * 2**0.5, 0.1 * 2**0.5))
    assert box_interval(box, 0.3) is None


def test_layers_soil_and_clutter_come_with_the_ground() -> None:
    pavement = Scene(SCENE.area, DEFAULT_MEDIA["pavement"], ANTENNA, (SPHERE,), clutter_seed=5)
    sl = slice_from_scene(pavement, 0.5, X, CELL)
    assert sl.layers == DEFAULT_MEDIA["pavement"].layers
    boxes = [ln for ln in to_gprmax_input(sl).splitlines() if ln.startswith("#box:")]
    assert [b.split()[-1] for b in boxes] == ["ground", "layer0", "layer1"]
    soil = Scene(SCENE.area, DEFAULT_MEDIA["peplinski_soil"], ANTENNA, (SPHERE,), clutter_seed=5)
    s = slice_from_scene(soil, 0.5, X, CELL, depth_m=0.6).soil
    assert s is not None and (s.sand_fraction, s.n_materials, s.seed) == (0.5, 10, 5)
    busy = Scene(SCENE.area, Medium("c", 4.0, 0.0, 1.0), ANTENNA, (), clutter_seed=1)
    clutter = slice_from_scene(busy, 0.5, X, CELL, depth_m=1.0).clutter
    assert clutter and all(1.0 <= c.eps_r <= 81.0 and c.depth_m < 1.0 for c in clutter)
    assert slice_from_scene(busy, 0.5, X, CELL, depth_m=1.0, clutter=False).clutter == ()
    assert slice_from_scene(busy, 0.5, X, CELL).clutter == ()  # clutter does not deepen it
    r = np.array([-0.2, 0.0, 0.3])
    np.testing.assert_allclose(reflection_coefficient(4.0, clutter_eps_r(r, 4.0)), r)


def test_resampling_onto_our_axis_shifts_by_the_ricker_delay() -> None:
    ant = Antenna(freq_hz=500e6, n_samples=64, dt_ns=0.1, time_zero_sample=8)
    dt, delay = 0.0117, 2.0
    ramp = np.arange(1000, dtype=np.float64)[None, :] * dt  # value = gprMax time
    out = to_antenna_axis(ramp, dt, delay, ant)
    assert out.dtype == np.float32 and out.shape == (1, 64)
    np.testing.assert_allclose(out[0], ant.t_ns + delay, atol=1e-5)
    late = to_antenna_axis(ramp[:, :100], dt, delay, ant)  # gprMax's window ends at 1.16 ns
    assert np.all(late[0, ant.t_ns + delay > 99 * dt] == 0)


def test_the_3d_input_maps_the_scene_with_y_up() -> None:
    sphere = Sphere((0.1, 0.2, 0.15), 0.05, ObjectMaterial.PEC)
    box = Box((0.2, 0.1, 0.3), (0.1, 0.06, 0.06), 0.0, ObjectMaterial.CONCRETE)
    scene = Scene(Area(0.0, 0.3, 0.0, 0.3), HOST, ANTENNA, (sphere, box), 0)
    lines = to_gprmax_input_3d(scene, 0.15, 0.15, 0.0, 0.01).splitlines()
    pad = (PML_CELLS + MARGIN_CELLS) * 0.01

    def args(command: str, material: str = "") -> list[str]:
        return next(ln for ln in lines if ln.startswith(command) and ln.endswith(material)).split()[
            1:
        ]

    ground = 0.33 + pad  # the box's bottom, plus the padding
    side = 0.3 + 2 * pad
    assert [float(v) for v in args("#domain")] == pytest.approx([side, ground + pad, side])
    # gprMax (X, Y, Z) = (x - x0, ground - depth, y - y0), Y up
    want = [0.1 + pad, ground - 0.15, 0.2 + pad, 0.05]
    assert [float(v) for v in args("#sphere")[:4]] == pytest.approx(want)
    want = [0.15 + pad, ground - 0.33, 0.07 + pad, 0.25 + pad, ground - 0.27, 0.13 + pad]
    assert [float(v) for v in args("#box", "body1")[:6]] == pytest.approx(want)
    dipole = args("#hertzian_dipole")
    assert dipole[0] == "z"  # horizontal, across the heading (+x)
    assert [float(v) for v in dipole[1:4]] == pytest.approx([0.1 + pad, ground, 0.15 + pad])
    across = to_gprmax_input_3d(scene, 0.15, 0.15, 0.5 * math.pi, 0.01)
    assert "#hertzian_dipole: x " in across
    rotated = Box((0.15, 0.15, 0.2), (0.1, 0.1, 0.05), 0.3, ObjectMaterial.PEC)
    text = to_gprmax_input_3d(with_objects(scene, (rotated,)), 0.15, 0.15)
    assert text.count("#triangle:") == 2


def test_big_3d_scenes_are_refused() -> None:
    big = Scene(Area(0.0, 4.0, 0.0, 4.0), HOST, ANTENNA, (SPHERE,), 0)
    with pytest.raises(ValueError, match=f"{CELL_BUDGET_3D:,}"):
        to_gprmax_input_3d(big, 2.0, 2.0, 0.0, 0.01)


# --- real gprMax runs -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gprmax_available() -> None:
    pytest.importorskip("gprMax", reason="gprMax (the [gprmax] extra) is not installed")
    pytest.importorskip("h5py", reason="h5py (the [gprmax] extra) is not installed")


def _peak_times_ns(traces: np.ndarray, background: np.ndarray, antenna: Antenna) -> np.ndarray:
    """Envelope peak time of each background-removed trace, ns on our axis (parabolic fit)."""
    env = envelope((traces - background).astype(np.float64))
    k = np.clip(np.argmax(env, axis=1), 1, env.shape[1] - 2)
    rows = np.arange(env.shape[0])
    a, b, c = env[rows, k - 1], env[rows, k], env[rows, k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    return antenna.t_ns[k] + shift * antenna.dt_ns


# 1 GHz over a PEC pipe (radius 2 cm, axis 15 cm deep) crossing the line y = 0 at x = 0.2 m
PIPE_ANTENNA = Antenna(
    freq_hz=1e9, offset_m=0.04, n_samples=400, dt_ns=0.02, time_zero_sample=50, noise_std=0.0
)
PIPE_SCENE = Scene(
    Area(0.0, 0.4, -0.2, 0.2),
    Medium("eps6", 6.0, 0.0, 0.0),
    PIPE_ANTENNA,
    (Pipe((0.2, -5.0, 0.15), (0.2, 5.0, 0.15), 0.02, ObjectMaterial.PEC),),
    clutter_seed=0,
)
PIPE_X = np.arange(0.12, 0.2801, 0.04)


@pytest.fixture(scope="module")
def pipe_runs(
    gprmax_available: None, tmp_path_factory: pytest.TempPathFactory
) -> tuple[np.ndarray, np.ndarray]:
    """The pipe scene through gprMax (4 mm cells), with and without the pipe."""
    work = tmp_path_factory.mktemp("pipe")
    kw = {"cell_m": 0.004, "omp_threads": 1}
    full = run_scene_2d(PIPE_SCENE, 0.0, PIPE_X, work / "full", **kw)
    empty = run_scene_2d(PIPE_SCENE, 0.0, PIPE_X, work / "empty", without_objects=True, **kw)
    return full, empty


def test_2d_traces_come_in_our_layout_with_a_unit_direct_wave(pipe_runs) -> None:
    full, empty = pipe_runs
    for run in (full, empty):
        assert run.dtype == np.float32 and run.shape == (PIPE_X.size, PIPE_ANTENNA.n_samples)
        assert np.all(np.isfinite(run))
    env = envelope(empty.astype(np.float64))
    early = PIPE_ANTENNA.t_ns < 1.5  # the direct and ground waves, before any echo
    assert env[:, early].max(axis=1) == pytest.approx(1.0, abs=0.02)
    assert empty[0, np.argmax(np.abs(empty[0]))] > 0  # positive main lobe, like ours
    assert np.abs(full - empty).max() > 0.05


def test_2d_pipe_echo_arrives_at_the_fast_engines_two_way_time(pipe_runs) -> None:
    full, empty = pipe_runs
    rng = np.random.default_rng(0)
    y = np.zeros_like(PIPE_X)
    fast = simulate_ascans(PIPE_SCENE, PIPE_X, y, rng, spreading="2d")
    fast_bg = simulate_ascans(with_objects(PIPE_SCENE, ()), PIPE_X, y, rng, spreading="2d")
    t_gprmax = _peak_times_ns(full, empty, PIPE_ANTENNA)
    t_fast = _peak_times_ns(fast, fast_bg, PIPE_ANTENNA)
    apex = PIPE_X.size // 2
    np.testing.assert_allclose(t_gprmax[apex], t_fast[apex], rtol=0.03)
    np.testing.assert_allclose(t_gprmax, t_fast, rtol=0.03)
    v = C0_M_PER_NS / math.sqrt(6.0)
    assert t_fast[apex] == pytest.approx(2 * math.hypot(0.13, 0.02) / v, rel=0.01)
    assert t_gprmax[0] == pytest.approx(t_gprmax[-1], rel=0.01)  # symmetric hyperbola


# 500 MHz over a PEC sphere (radius 6 cm, centre 20 cm deep), 1 cm cells, one trace above it
SPHERE_ANTENNA = Antenna(
    freq_hz=500e6, offset_m=0.1, n_samples=110, dt_ns=0.05, time_zero_sample=0, noise_std=0.0
)
SPHERE_SCENE = Scene(
    Area(0.0, 0.2, 0.0, 0.2),
    Medium("eps4", 4.0, 0.0, 0.0),
    SPHERE_ANTENNA,
    (Sphere((0.1, 0.1, 0.2), 0.06, ObjectMaterial.PEC),),
    clutter_seed=0,
)


def test_3d_sphere_echo_arrives_at_the_two_way_time(gprmax_available: None, tmp_path: Path) -> None:
    kw = {"cell_m": 0.01, "omp_threads": 1}
    peak = direct_wave_peak_3d(SPHERE_SCENE, 0.1, 0.1, tmp_path / "direct", **kw)
    full = run_scene_3d(SPHERE_SCENE, 0.1, 0.1, tmp_path / "full", direct_peak=peak, **kw)
    empty = run_scene_3d(
        SPHERE_SCENE, 0.1, 0.1, tmp_path / "empty", direct_peak=peak, without_objects=True, **kw
    )
    assert full.shape == (1, SPHERE_ANTENNA.n_samples) and full.dtype == np.float32
    assert envelope(empty.astype(np.float64))[0].max() == pytest.approx(1.0, abs=0.03)
    (t_ns,) = _peak_times_ns(full, empty, SPHERE_ANTENNA)
    expected = 2 * math.hypot(0.2 - 0.06, 0.05) / (C0_M_PER_NS / 2.0)  # via the sphere's top
    assert t_ns == pytest.approx(expected, rel=0.05)
    # the echo level over the direct wave: the fast engine's calibration (SPREADING_REF_M,
    # measured at 5 mm cells) holds on this coarser grid within its discretisation
    rng = np.random.default_rng(0)
    bare = with_objects(SPHERE_SCENE, ())
    fast = simulate_ascans(SPHERE_SCENE, [0.1], [0.1], rng) - simulate_ascans(
        bare, [0.1], [0.1], rng
    )
    ratio = (
        envelope(fast.astype(np.float64)).max() / envelope((full - empty).astype(np.float64)).max()
    )
    assert 0.6 < ratio < 1.6, ratio
