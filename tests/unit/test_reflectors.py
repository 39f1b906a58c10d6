"""Extended reflectors of the forward engine: pipes, boxes, layers, surfaces, shapes."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from scancloud.forward import (
    Scatterers,
    antenna_positions,
    audible,
    clutter_scatterers,
    simulate_ascans,
    sphere_arrivals,
    synthesise,
)
from scancloud.medium import DEFAULT_MEDIA, Medium, velocity_m_per_ns
from scancloud.reflectors import (
    SPREADING_REF_M,
    box_arrivals,
    far_side_echo,
    layer_arrivals,
    pipe_arrivals,
    surface_height_m,
)
from scancloud.scene import Antenna, Area, Box, ObjectMaterial, Pipe, Scene, ShapeClass
from scancloud.shapes import pipe_shape, random_scene

SAND = Medium("sand", 4.0, 0.0, 0.0)
V = SAND.velocity_m_per_ns


def _zero_offset(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return antenna_positions(x, y, np.zeros_like(x), 0.0)


def test_pipe_apex_time_and_far_side_echo_of_a_dielectric_pipe() -> None:
    pipe = Pipe((1.0, -3.0, 0.5), (1.0, 3.0, 0.5), 0.05, ObjectMaterial.PVC)
    tx, rx = _zero_offset(np.array([1.0, 1.3]), np.zeros(2))
    specular, ends, far = pipe_arrivals((pipe,), tx, rx, SAND, 500e6)
    assert specular[0][0, 0] == pytest.approx(2 * (0.5 - 0.05) / V, rel=1e-12)
    slant = 2 * (math.hypot(0.3, 0.5) - 0.05) / V
    assert specular[0][1, 0] == pytest.approx(slant, rel=1e-12)  # the hyperbola
    factor, delay = far_side_echo(3.0, SAND, 0.05)
    assert delay == pytest.approx(4 * 0.05 / velocity_m_per_ns(3.0))
    np.testing.assert_allclose(far[0], specular[0] + delay)
    np.testing.assert_allclose(far[1], specular[1] * factor)
    assert np.sign(far[1][0, 0]) == -np.sign(specular[1][0, 0])
    assert np.all(np.abs(ends[1]) < np.abs(specular[1][:, :1]))  # end diffractions are weaker
    metal = dataclasses.replace(pipe, material=ObjectMaterial.PEC)
    assert len(pipe_arrivals((metal,), tx, rx, SAND, 500e6)) == 2  # no far side
    assert far_side_echo(None, SAND, 0.05) == (0.0, 0.0)


def test_pipe_reflection_fades_past_its_end_and_the_end_diffracts() -> None:
    pipe = Pipe((0.0, 0.0, 0.6), (2.0, 0.0, 0.6), 0.05, ObjectMaterial.PEC)  # along x
    x = np.array([1.0, 2.0, 3.0])
    tx, rx = _zero_offset(x, np.zeros(3))
    specular, ends = pipe_arrivals((pipe,), tx, rx, SAND, 500e6)
    amp = np.abs(specular[1][:, 0])
    assert amp[1] == pytest.approx(0.5 * amp[0], rel=0.02)  # taper midpoint at the end
    assert amp[2] == 0.0  # more than a Fresnel radius past the end
    end_b = np.abs(ends[1][:, 1])  # the diffraction of the end at x = 2
    assert end_b[2] > 0 and end_b[1] > end_b[2]


def test_box_top_is_a_flat_mirror_inside_and_diffracts_at_its_edges() -> None:
    box = Box((1.0, 1.0, 0.55), (0.6, 0.6, 0.1), 0.3, ObjectMaterial.CONCRETE)
    tx, rx = _zero_offset(np.array([1.0, 2.5]), np.array([1.0, 1.0]))
    ((time_ns, amp),) = box_arrivals((box,), tx, rx, SAND, 500e6)
    assert time_ns[0, 0] == pytest.approx(2 * 0.5 / V)
    r = box.reflection_coefficient(SAND)
    # R L_ref / L, vertical
    assert amp[0, 0] == pytest.approx(r * SPREADING_REF_M / (2 * 0.5), rel=1e-9)
    assert abs(amp[1, 0]) < 0.3 * abs(amp[0, 0])


def test_layer_interfaces_arrive_at_their_two_way_times() -> None:
    pavement = DEFAULT_MEDIA["pavement"]
    tx, rx = _zero_offset(np.zeros(2), np.zeros(2))
    arrivals = layer_arrivals(pavement, tx, rx)
    times = [t[0, 0] for t, _ in arrivals]
    np.testing.assert_allclose(times, pavement.interfaces().two_way_time_ns, rtol=1e-12)
    asphalt = pavement.layers[0]
    alpha = Medium("a", asphalt.eps_r, asphalt.sigma_s_per_m, 0.0).attenuation_np_per_m
    r = pavement.interfaces().reflection[0]
    want = r * SPREADING_REF_M / (2 * 0.08) * math.exp(-2 * alpha * 0.08)
    assert arrivals[0][1][0, 0] == pytest.approx(want, rel=1e-9)


def test_surface_height_is_fixed_by_the_seed_with_the_given_rms() -> None:
    x, y = np.meshgrid(np.linspace(0, 20, 200), np.linspace(0, 20, 200))
    h = surface_height_m(x, y, 0.02, seed=3)
    np.testing.assert_array_equal(h, surface_height_m(x, y, 0.02, seed=3))
    assert not np.array_equal(h, surface_height_m(x, y, 0.02, seed=4))
    assert np.std(h) == pytest.approx(0.02, rel=0.25)
    assert not surface_height_m(x, y, 0.0, seed=3).any()


def test_culling_inaudible_clutter_changes_no_trace() -> None:
    scene = Scene(
        Area(0, 4, 0, 4),
        dataclasses.replace(DEFAULT_MEDIA["dry_sand"], clutter=0.2),
        Antenna(noise_std=0.0),
        (),
        clutter_seed=5,
    )
    x = np.linspace(0.5, 1.5, 50)
    y = np.full(50, 0.5)
    tx, rx = antenna_positions(x, y, np.zeros(50), scene.antenna.offset_m)
    everything = clutter_scatterers(scene)
    kept = audible(everything, tx, rx, 1.0)
    assert 0 < len(kept) < len(everything)
    full = synthesise([sphere_arrivals(everything, tx, rx, scene.medium)], 50, scene.antenna)
    culled = synthesise([sphere_arrivals(kept, tx, rx, scene.medium)], 50, scene.antenna)
    np.testing.assert_allclose(culled, full, atol=1e-7)
    assert isinstance(kept, Scatterers)


@pytest.mark.parametrize("shape", [ShapeClass.PIPE, ShapeClass.T, ShapeClass.L, ShapeClass.X])
def test_pipe_shapes_have_their_segments_and_round_trip(shape: ShapeClass) -> None:
    pipes = pipe_shape(shape, (2.0, 2.0, 0.7), 1.6, 0.4, 0.05, ObjectMaterial.WATER)
    assert len(pipes) == (1 if shape is ShapeClass.PIPE else 2)
    assert all(p.start_m[2] == p.end_m[2] == 0.7 for p in pipes)
    main = {ShapeClass.PIPE: 1.6, ShapeClass.T: 1.6, ShapeClass.L: 0.8, ShapeClass.X: 1.6}[shape]
    assert pipes[0].length_m == pytest.approx(main)
    scene = Scene(Area(0, 4, 0, 4), DEFAULT_MEDIA["wet_sand"], Antenna(), pipes, 1, label=shape)
    again = Scene.from_dict(json.loads(json.dumps(scene.to_dict())))
    assert again == scene


def test_random_scenes_are_seeded_and_cover_the_shapes() -> None:
    a = [random_scene(np.random.default_rng(s)) for s in range(40)]
    b = [random_scene(np.random.default_rng(s)) for s in range(40)]
    assert a == b
    assert {s.label for s in a} == set(ShapeClass)
    assert {s.medium.name for s in a} == set(DEFAULT_MEDIA)
    for s in a:
        assert Scene.from_dict(json.loads(json.dumps(s.to_dict()))) == s
        traces = simulate_ascans(s, np.array([2.0]), np.array([2.0]), np.random.default_rng(0))
        assert traces.shape == (1, s.antenna.n_samples) and np.isfinite(traces).all()


def test_fast_engine_matches_the_shared_gprmax_cylinder() -> None:
    from scancloud.sim_validation import SHARED_TOLERANCE, compare_shared, shared_gprmax_dir

    shared = shared_gprmax_dir()
    if not (shared / "cylinder_Ez.npy").exists():
        pytest.skip(f"shared gprMax data not found at {shared}")
    c, _, _ = compare_shared(shared)
    tol = SHARED_TOLERANCE
    assert c.apex_trace_ref == c.apex_trace_cand == 30
    assert c.apex_rel_err < tol.apex_rel
    assert c.peak_rel_err_max < tol.peak_rel and c.n_peak_traces >= 30
    assert c.correlation >= tol.min_correlation
