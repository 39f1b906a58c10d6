"""Tests of scancloud.gprmax_engine: the input file it writes and real gprMax runs.

The tests that run gprMax are skipped when it is not installed (the ``[gprmax]`` extra); those
that compare with the shared reference are skipped when ``shared/data/gprmax`` is missing.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from scancloud.amplitude import envelope
from scancloud.gprmax_engine import (
    Cylinder2D,
    FractalSoil2D,
    GprMaxError,
    GprMaxResult,
    Invocation,
    Slice2D,
    read_gprmax_traces,
    run_gprmax,
    to_gprmax_input,
)
from scancloud.medium import C0_M_PER_NS
from scancloud.sim_validation import shared_cylinder_slice, shared_gprmax_dir
from scancloud.validation import compare_bscans, envelope_peaks, normalised_dot

SHARED_GPRMAX = shared_gprmax_dir()

# inputs/cylinder_Bscan_2D.in as a slice: PEC cylinder of radius 0.010 m, centre 0.090 m deep
SHARED_SCENE = shared_cylinder_slice()

# a tiny scene: 60 x 60 cells, 531 iterations, 3 traces centred over a PEC cylinder
TINY = Slice2D(
    title="tiny PEC cylinder",
    length_m=0.120,
    ground_depth_m=0.090,
    air_m=0.030,
    cell_m=0.002,
    time_window_ns=2.5,
    freq_hz=1.5e9,
    offset_m=0.020,
    first_tx_x_m=0.046,
    step_m=0.004,
    n_traces=3,
    eps_r=6.0,
    cylinders=(Cylinder2D(x_m=0.060, depth_m=0.050, radius_m=0.010, eps_r=None),),
)


def _normalise(token: str) -> str | float:
    try:
        return float(f"{float(token):.9g}")
    except ValueError:
        return token


def command_set(text: str, *, with_title: bool = True) -> set[tuple]:
    """The hash commands of a gprMax input as a set, material and waveform names resolved.

    Order, whitespace, comments (lines that are not ``#command:``) and the names given to
    materials and waveforms do not matter: a reference to a name becomes its definition.
    """
    commands = []
    for line in text.splitlines():
        name, sep, rest = line.strip().partition(":")
        if name.startswith("#") and sep and " " not in name:
            commands.append((name, rest.split()))
    named = {"#material", "#waveform", "#soil_peplinski"}
    definitions = {
        args[-1]: (name, *map(_normalise, args[:-1])) for name, args in commands if name in named
    }
    out = set()
    for name, args in commands:
        if name == "#title":
            if with_title:
                out.add((name, " ".join(args)))
        elif name in named:
            out.add(definitions[args[-1]])
        else:
            out.add((name, *(definitions.get(a, _normalise(a)) for a in args)))
    return out


def test_command_set_ignores_order_comments_and_names() -> None:
    a = "#material: 6 0 1 0 a\n#box: 0 0 0 1 1 1 a\n#title: t\n"
    b = "Some comment\n#title: t\n#box: 0.0 0 0 1 1 1.000 other\n#material: 6.0 0 1 0 other\n"
    assert command_set(a) == command_set(b)
    assert command_set(a) != command_set(a.replace("6 0 1", "5 0 1"))


# --- the input file (no gprMax needed) --------------------------------------------------------


def _shared_input(name: str) -> str:
    path = SHARED_GPRMAX / "inputs" / name
    if not path.is_file():
        pytest.skip(f"shared gprMax input not found at {path}")
    return path.read_text()


def test_the_shared_cylinder_scene_is_reproduced_command_for_command() -> None:
    expected = command_set(_shared_input("cylinder_Bscan_2D.in"))
    assert command_set(to_gprmax_input(SHARED_SCENE)) == expected


def test_the_background_run_is_the_shared_half_space_scene() -> None:
    expected = command_set(_shared_input("halfspace_Bscan_2D.in"), with_title=False)
    text = to_gprmax_input(SHARED_SCENE, without_objects=True)
    assert command_set(text, with_title=False) == expected


def test_dielectric_cylinders_get_their_own_material() -> None:
    sl = dataclasses.replace(
        TINY,
        cylinders=(
            Cylinder2D(0.05, 0.04, 0.005, eps_r=80.0, sigma_s_per_m=0.5),
            Cylinder2D(0.07, 0.03, 0.004, eps_r=None),
        ),
    )
    cmds = command_set(to_gprmax_input(sl))
    assert (
        "#cylinder",
        0.05,
        0.05,
        0.0,
        0.05,
        0.05,
        0.002,
        0.005,
        ("#material", 80, 0.5, 1, 0),
    ) in (cmds)
    assert ("#cylinder", 0.07, 0.06, 0.0, 0.07, 0.06, 0.002, 0.004, "pec") in cmds
    assert not any(c[0] == "#cylinder" for c in command_set(to_gprmax_input(sl, True)))


def test_fractal_soil_fills_the_ground_with_a_peplinski_mix() -> None:
    soil = FractalSoil2D(0.5, 0.5, 2.0, 2.66, 0.001, 0.25, n_materials=8, seed=7)
    cmds = command_set(to_gprmax_input(dataclasses.replace(TINY, soil=soil)))
    mix = ("#soil_peplinski", 0.5, 0.5, 2.0, 2.66, 0.001, 0.25)
    assert mix in cmds
    box = ("#fractal_box", 0.0, 0.0, 0.0, 0.12, 0.09, 0.002, 1.5, 1.0, 1.0, 1.0, 8.0, mix)
    assert (*box, "ground", 7.0) in cmds
    assert not any(c[0] == "#box" for c in cmds)


def test_the_time_window_is_written_in_seconds() -> None:
    text = to_gprmax_input(dataclasses.replace(TINY, time_window_ns=1e9))
    assert "#time_window: 1.0\n" in text  # an integer would mean iterations to gprMax


def test_positions_follow_the_steps() -> None:
    np.testing.assert_allclose(TINY.tx_x_m, [0.046, 0.050, 0.054])
    np.testing.assert_allclose(TINY.rx_x_m, [0.066, 0.070, 0.074])
    np.testing.assert_allclose(TINY.midpoint_x_m, [0.056, 0.060, 0.064])
    assert TINY.delay_ns == pytest.approx(math.sqrt(2) / 1.5)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"first_tx_x_m": 0.047}, "first_tx_x_m"),
        ({"offset_m": 0.021}, "offset_m"),
        ({"first_tx_x_m": 0.110}, "outside the slice"),
        ({"n_traces": 0}, "n_traces"),
        ({"eps_r": 0.5}, "eps_r"),
        ({"cylinders": (Cylinder2D(0.06, 0.2, 0.01, None),)}, "cylinder"),
        ({"title": "two\nlines"}, "title"),
    ],
)
def test_bad_slices_are_rejected(change: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(TINY, **change)


def test_bad_objects_are_rejected() -> None:
    with pytest.raises(ValueError, match="radius_m"):
        Cylinder2D(0.1, 0.1, 0.0, None)
    with pytest.raises(ValueError, match="eps_r"):
        Cylinder2D(0.1, 0.1, 0.01, 0.5)
    with pytest.raises(ValueError, match="water_fraction_high"):
        FractalSoil2D(0.5, 0.5, 2.0, 2.66, 0.3, 0.2)


def test_missing_output_files_are_an_error(tmp_path: Path) -> None:
    pytest.importorskip("h5py", reason="h5py (the [gprmax] extra) is not installed")
    with pytest.raises(GprMaxError, match="did not write"):
        read_gprmax_traces([tmp_path / "slice1.h5"])


# --- real gprMax runs -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def gprmax_available() -> None:
    pytest.importorskip("gprMax", reason="gprMax (the [gprmax] extra) is not installed")
    pytest.importorskip("h5py", reason="h5py (the [gprmax] extra) is not installed")


@pytest.fixture(scope="module")
def tiny_runs(
    gprmax_available: None, tmp_path_factory: pytest.TempPathFactory
) -> tuple[GprMaxResult, GprMaxResult]:
    """The tiny scene with and without its cylinder."""
    workdir = tmp_path_factory.mktemp("tiny")
    return run_gprmax(TINY, workdir), run_gprmax(TINY, workdir, without_objects=True)


def test_tiny_run_shape_sampling_and_positions(tiny_runs: tuple[GprMaxResult, ...]) -> None:
    obj, bg = tiny_runs
    dt_2d_ns = TINY.cell_m / (math.sqrt(2.0) * C0_M_PER_NS)  # 2-D Courant limit
    n_samples = math.ceil(TINY.time_window_ns / dt_2d_ns) + 1
    for run in (obj, bg):
        assert run.traces.dtype == np.float32
        assert run.traces.shape == (3, n_samples)
        assert run.dt_ns == pytest.approx(dt_2d_ns, rel=1e-9)
        assert run.delay_ns == pytest.approx(TINY.delay_ns)
        np.testing.assert_allclose(run.midpoint_x_m, TINY.midpoint_x_m)
        assert 0 < run.seconds_per_trace < 120  # a sanity bound, not a timing target
        assert np.all(np.isfinite(run.traces))
    assert np.abs(obj.traces - bg.traces).max() > 0.01 * np.abs(bg.traces).max()


def test_tiny_run_echo_arrives_at_the_two_way_time(tiny_runs: tuple[GprMaxResult, ...]) -> None:
    obj, bg = tiny_runs
    _, sample = envelope_peaks(envelope((obj.traces - bg.traces).astype(np.float64)))
    twt_ns = sample * obj.dt_ns - obj.delay_ns
    cyl = TINY.cylinders[0]
    top = np.array([cyl.x_m, -(cyl.depth_m - cyl.radius_m)])  # closest point, y up from surface
    tx, rx = np.array([TINY.tx_x_m[1], 0.0]), np.array([TINY.rx_x_m[1], 0.0])
    path_m = np.linalg.norm(tx - top) + np.linalg.norm(top - rx)
    expected_ns = path_m / (C0_M_PER_NS / math.sqrt(TINY.eps_r))
    assert twt_ns[1] == pytest.approx(expected_ns, rel=0.03)
    assert twt_ns[0] == pytest.approx(twt_ns[2], rel=1e-3)  # symmetric about the cylinder
    assert twt_ns[0] > twt_ns[1]


def test_the_subprocess_invocation_gives_the_same_traces(
    gprmax_available: None, tmp_path: Path
) -> None:
    one = dataclasses.replace(TINY, first_tx_x_m=0.050, n_traces=1)  # one file, no index
    in_process = run_gprmax(one, tmp_path / "api")
    child = run_gprmax(one, tmp_path / "cli", invocation=Invocation.SUBPROCESS)
    assert in_process.traces.shape == (1, child.traces.shape[1])
    np.testing.assert_array_equal(in_process.traces, child.traces)
    assert child.dt_ns == in_process.dt_ns


def test_a_fractal_soil_slice_runs(gprmax_available: None, tmp_path: Path) -> None:
    soil = FractalSoil2D(0.5, 0.5, 2.0, 2.66, 0.001, 0.25, seed=3)
    sl = dataclasses.replace(TINY, first_tx_x_m=0.050, n_traces=1, soil=soil)
    run = run_gprmax(sl, tmp_path)
    again = run_gprmax(sl, tmp_path, without_objects=True)
    assert np.all(np.isfinite(run.traces))
    assert np.abs(run.traces - again.traces).max() > 0  # the cylinder is there
    homogeneous = run_gprmax(dataclasses.replace(sl, soil=None), tmp_path / "h")
    assert not np.allclose(run.traces, homogeneous.traces)


@pytest.fixture(scope="module")
def shared_reference() -> dict[str, np.ndarray]:
    if not SHARED_GPRMAX.is_dir():
        pytest.skip(f"shared gprMax reference data not found at {SHARED_GPRMAX}")
    names = ("cylinder_Ez", "halfspace_bg_Ez", "cylinder_x")
    return {n: np.load(SHARED_GPRMAX / f"{n}.npy") for n in names}


def test_the_engine_reproduces_the_shared_gprmax_traces(
    gprmax_available: None, shared_reference: dict[str, np.ndarray], tmp_path: Path
) -> None:
    first, n = 29, 3  # traces 29..31, the apex (30) in the middle
    sl = dataclasses.replace(
        SHARED_SCENE,
        first_tx_x_m=SHARED_SCENE.first_tx_x_m + first * SHARED_SCENE.step_m,
        n_traces=n,
    )
    obj, bg = run_gprmax(sl, tmp_path), run_gprmax(sl, tmp_path, without_objects=True)
    ref, ref_bg = shared_reference["cylinder_Ez"], shared_reference["halfspace_bg_Ez"]
    rows = slice(first, first + n)
    np.testing.assert_allclose(obj.midpoint_x_m, shared_reference["cylinder_x"][rows], atol=1e-9)
    assert obj.traces.shape == (n, ref.shape[1])
    for got, want in ((obj.traces, ref[rows]), (bg.traces, ref_bg[rows])):
        for k in range(n):
            assert normalised_dot(got[k], want[k]) > 0.999
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-4 * np.abs(want).max())
    reference = dataclasses.replace(obj.as_bscan(bg), traces=ref[rows], background=ref_bg[rows])
    c = compare_bscans(reference, obj.as_bscan(bg))
    assert c.apex_trace_ref == c.apex_trace_cand == 1
    assert c.apex_time_ref_ns + obj.delay_ns == pytest.approx(2.285, abs=obj.dt_ns)
    assert c.passes(apex_tol=1e-3, peak_tol=1e-3, min_corr=0.999)


@pytest.mark.parametrize("invocation", list(Invocation))
def test_missing_gprmax_says_how_to_install_it(
    invocation: Invocation, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "gprMax", None)  # makes `import gprMax` fail
    with pytest.raises(ImportError, match=r"scancloud\[gprmax\]"):
        run_gprmax(TINY, tmp_path, invocation=invocation)
