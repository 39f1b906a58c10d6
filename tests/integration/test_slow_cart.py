"""The slow, true-physics cart: the simulator's frames with ``engine="gprmax"``.

Skipped when gprMax or h5py (the ``[gprmax]`` extra) is missing. A tiny scene (two lines of
five traces, 1 cm cells) keeps gprMax to a few seconds; it runs on one OpenMP thread.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from scancloud.amplitude import envelope
from scancloud.medium import Medium
from scancloud.scene import Antenna, Area, ObjectMaterial, Pipe, Scene
from scancloud.shapes import with_objects
from schemas.frames import AscanFrame, decode_frame, encode_frame
from workers.simulator import SimulatorSettings, frames, line_runs, plan

ANTENNA = Antenna(freq_hz=500e6, offset_m=0.1, n_samples=128, dt_ns=0.1, time_zero_sample=16)
# a PEC pipe across both lines at x = 0.2 m, axis 0.3 m deep, in eps 4
SCENE = Scene(
    Area(0.0, 0.4, 0.0, 0.1),
    Medium("eps4", 4.0, 0.0, 0.0),
    ANTENNA,
    (Pipe((0.2, -1.0, 0.3), (0.2, 1.0, 0.3), 0.03, ObjectMaterial.PEC),),
    clutter_seed=0,
)


def _settings(engine: str) -> SimulatorSettings:
    return SimulatorSettings(
        engine=engine,
        frame_traces=4,  # the second frame spans both lines
        line_spacing_m=0.1,
        trace_spacing_m=0.1,
        stacks=4,
        seed=3,
        gprmax_cell_m=0.01,
        gprmax_threads=1,
        survey="slow",
        cart="cart-g",
    )


def _run(engine: str, scene: Scene) -> list[AscanFrame]:
    settings = _settings(engine)
    return list(frames(settings, scene, plan(settings, scene), start_s=1.8e9))


def _echo_time_ns(samples: np.ndarray, background: np.ndarray) -> np.ndarray:
    env = envelope((samples - background).astype(np.float64))
    return ANTENNA.t_ns[np.argmax(env, axis=1)]


def test_a_frame_spanning_two_lines_is_split_per_line() -> None:
    settings = _settings("gprmax")
    path = plan(settings, SCENE)
    assert len(path) == 10 and np.unique(path.y_m).size == 2
    assert list(line_runs(path, 4, 8)) == [(4, 5), (5, 8)]
    assert list(line_runs(path, 0, 4)) == [(0, 4)]


@pytest.fixture(scope="module")
def cart_frames() -> dict[str, list[AscanFrame]]:
    pytest.importorskip("gprMax", reason="gprMax (the [gprmax] extra) is not installed")
    pytest.importorskip("h5py", reason="h5py (the [gprmax] extra) is not installed")
    empty = with_objects(SCENE, ())
    return {
        "gprmax": _run("gprmax", SCENE),
        "gprmax_bg": _run("gprmax", empty),
        "fast": _run("fast", SCENE),
        "fast_bg": _run("fast", empty),
    }


def test_gprmax_frames_are_valid_and_shaped_like_the_fast_ones(cart_frames) -> None:
    slow, fast = cart_frames["gprmax"], cart_frames["fast"]
    assert [f.n_traces for f in slow] == [4, 4, 2] == [f.n_traces for f in fast]
    for g, f in zip(slow, fast, strict=True):
        assert g.samples.dtype == np.float32 and g.samples.shape == f.samples.shape
        assert g.n_samples == ANTENNA.n_samples and np.all(np.isfinite(g.samples))
        np.testing.assert_array_equal(g.seq, f.seq)
        np.testing.assert_array_equal(g.x_m, f.x_m)
        decoded = decode_frame(encode_frame(g))
        np.testing.assert_array_equal(decoded.samples, g.samples)
        assert (decoded.dt_ns, decoded.time_zero_sample) == (ANTENNA.dt_ns, 16.0)
    slow_all = np.concatenate([f.samples for f in slow])
    fast_all = np.concatenate([f.samples for f in fast])
    assert not np.allclose(slow_all, fast_all, atol=0.05)  # another engine


def test_gprmax_frames_put_the_pipe_echo_where_the_fast_engine_does(cart_frames) -> None:
    def stacked(key: str) -> np.ndarray:
        return np.concatenate([f.samples for f in cart_frames[key]])

    t_slow = _echo_time_ns(stacked("gprmax"), stacked("gprmax_bg"))
    t_fast = _echo_time_ns(stacked("fast"), stacked("fast_bg"))
    x = np.concatenate([f.x_m for f in cart_frames["fast"]])
    over = np.flatnonzero(np.isclose(x, 0.2))  # the trace above the pipe on each line
    assert over.size == 2
    np.testing.assert_allclose(t_slow[over], t_fast[over], rtol=0.05)
    v = 0.299792458 / 2.0
    assert t_fast[over] == pytest.approx(2 * math.hypot(0.27, 0.05) / v, rel=0.02)
