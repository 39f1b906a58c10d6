"""Tests of scancloud.forward (and the scene it reads): pulses, geometry, noise, determinism."""

import dataclasses
import json
import math

import numpy as np
import pytest

from scancloud.forward import (
    Scatterers,
    antenna_positions,
    clutter_scatterers,
    simulate_ascans,
    sphere_arrivals,
    synthesise,
)
from scancloud.medium import C0_M_PER_NS, Medium
from scancloud.reflectors import SPREADING_REF_M
from scancloud.scene import (
    Antenna,
    ObjectMaterial,
    Scene,
    Sphere,
    default_scene,
)
from scancloud.wavelet import ricker


def quiet(scene: Scene, **antenna: float) -> Scene:
    """The scene without clutter and noise (and with antenna fields overridden)."""
    medium = dataclasses.replace(scene.medium, clutter=0.0)
    ant = dataclasses.replace(scene.antenna, noise_std=0.0, **antenna)
    return dataclasses.replace(scene, medium=medium, antenna=ant)


def noiseless(scene: Scene) -> Scene:
    """The scene with a noise-free antenna (clutter kept)."""
    return dataclasses.replace(scene, antenna=dataclasses.replace(scene.antenna, noise_std=0.0))


def object_response(scene: Scene, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Traces of ``scene`` minus those of the same scene without objects, same noise seed."""
    empty = dataclasses.replace(scene, objects=())
    full = simulate_ascans(scene, x_m, y_m, np.random.default_rng(7))
    return full - simulate_ascans(empty, x_m, y_m, np.random.default_rng(7))


def test_synthesise_matches_exact_ricker_pulses() -> None:
    antenna = Antenna()
    rng = np.random.default_rng(0)
    time_ns = rng.uniform(-2.0, 45.0, size=(20, 4))
    amplitude = rng.normal(size=(20, 4))
    got = synthesise(
        [(time_ns[:, :1], amplitude[:, :1]), (time_ns[:, 1:], amplitude[:, 1:])], 20, antenna
    )
    exact = ricker(antenna.t_ns - time_ns[..., None], antenna.freq_hz)
    exact = (exact * amplitude[..., None]).sum(axis=1)
    assert got.dtype == np.float32
    assert got.shape == (20, antenna.n_samples)
    np.testing.assert_allclose(got, exact, atol=1e-4 * np.abs(amplitude).max())


def test_synthesise_items_of_any_width_and_empty_ones() -> None:
    # the arrivals may come as items of different widths, some empty: one pass over all their
    # columns sums the same pulses as one item holding them all
    antenna = Antenna()
    rng = np.random.default_rng(3)
    time_ns = rng.uniform(0.0, 40.0, size=(5, 6))
    amplitude = rng.normal(size=(5, 6))
    empty = (np.empty((5, 0)), np.empty((5, 0)))
    items = [empty, (time_ns[:, :2], amplitude[:, :2]), empty, (time_ns[:, 2:], amplitude[:, 2:])]
    whole = synthesise([(time_ns, amplitude)], 5, antenna)
    np.testing.assert_allclose(synthesise(items, 5, antenna), whole, rtol=0, atol=1e-6)
    assert not synthesise([empty], 5, antenna).any()
    assert not synthesise([], 5, antenna).any()


def test_sphere_arrivals_exact_geometry_and_amplitude() -> None:
    # sphere of radius 0.5 centred 1 m deep under the origin; antenna midpoint at (1, 0) with
    # Tx and Rx 0.3 m apart along y: the closest surface point is off vertical by 45 degrees
    spheres = Scatterers(np.array([[0.0, 0.0, 1.0]]), np.array([0.5]), np.array([-0.6]))
    tx, rx = antenna_positions(np.array([1.0]), np.array([0.0]), np.array([np.pi / 2]), 0.3)
    np.testing.assert_allclose(tx, [[1.0, -0.15, 0.0]], atol=1e-15)
    np.testing.assert_allclose(rx, [[1.0, 0.15, 0.0]], atol=1e-15)
    medium = Medium("test", eps_r=4.0, sigma_s_per_m=0.01, clutter=0.0)
    time_ns, amplitude = sphere_arrivals(spheres, tx, rx, medium)
    p = np.array([0.0, 0.0, 1.0]) + 0.5 * np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    path = np.linalg.norm(p - tx[0]) + np.linalg.norm(p - rx[0])
    alpha = 0.5 * 0.01 * 376.730313668 / 2.0
    expected = -0.6 * SPREADING_REF_M / path * math.exp(-alpha * path) * 0.5 * (1.0 / (1.0 + path))
    assert time_ns.shape == amplitude.shape == (1, 1)
    assert time_ns[0, 0] == pytest.approx(path / (C0_M_PER_NS / 2.0), rel=1e-12)
    assert amplitude[0, 0] == pytest.approx(expected, rel=1e-7)


def test_direct_wave_is_identical_in_every_trace_with_unit_amplitude() -> None:
    scene = dataclasses.replace(quiet(default_scene()), objects=())
    traces = simulate_ascans(
        scene, np.linspace(0, 4, 5), np.linspace(4, 0, 5), np.random.default_rng(0)
    )
    np.testing.assert_array_equal(traces, np.broadcast_to(traces[0], traces.shape))
    t_ns = scene.antenna.t_ns
    expected = ricker(t_ns - scene.antenna.offset_m / C0_M_PER_NS, scene.antenna.freq_hz)
    np.testing.assert_allclose(traces[0], expected, atol=1e-4)


@pytest.mark.parametrize("offset_m", [0.1, 0.5])
@pytest.mark.parametrize("medium", ["dry_sand", "wet_sand"])
def test_trace_above_sphere_peaks_at_two_way_time(medium: str, offset_m: float) -> None:
    scene = quiet(default_scene(medium), offset_m=offset_m)
    response = object_response(scene, np.array([2.0]), np.array([2.0]))[0]
    top_m = 0.8 - 0.15
    path_m = 2.0 * math.hypot(offset_m / 2.0, top_m)
    t_ns = path_m / scene.medium.velocity_m_per_ns
    expected = t_ns / scene.antenna.dt_ns + scene.antenna.time_zero_sample
    assert abs(int(np.argmax(np.abs(response))) - expected) <= 1.0
    assert response[round(expected)] < 0  # metal flips the pulse


def test_far_trace_arrives_later_and_weaker() -> None:
    scene = quiet(default_scene())
    response = object_response(scene, np.array([2.0, 1.4, 0.5]), np.full(3, 2.0))
    peak_index = np.argmax(np.abs(response), axis=1)
    peak = np.abs(response).max(axis=1)
    assert np.all(np.diff(peak_index) > 0)
    assert np.all(np.diff(peak) < 0)


def test_bigger_sphere_reflects_more() -> None:
    base = quiet(default_scene())
    amplitudes = []
    for radius_m in (0.05, 0.15, 0.4):  # same top depth 0.5 m: same path, only size differs
        sphere = Sphere((2.0, 2.0, 0.5 + radius_m), radius_m, ObjectMaterial.PEC)
        scene = dataclasses.replace(base, objects=(sphere,))
        amplitudes.append(np.abs(object_response(scene, np.array([2.0]), np.array([2.0]))).max())
    assert amplitudes[0] < amplitudes[1] < amplitudes[2]


def test_material_sets_polarity_and_strength() -> None:
    base = quiet(default_scene())
    x, y = np.array([2.0]), np.array([2.0])

    def response(material: ObjectMaterial) -> np.ndarray:
        sphere = Sphere((2.0, 2.0, 0.8), 0.15, material)
        return object_response(dataclasses.replace(base, objects=(sphere,)), x, y)[0]

    metal, pvc, air = (
        response(m) for m in (ObjectMaterial.METAL, ObjectMaterial.PVC, ObjectMaterial.AIR)
    )
    i = int(np.argmax(np.abs(metal)))
    assert metal[i] < 0 < air[i]  # into a slower medium flips, into a faster one does not
    assert pvc[i] > 0
    assert np.abs(pvc).max() < np.abs(air).max() < np.abs(metal).max()


def test_heading_reversal_swaps_tx_and_rx_without_changing_the_trace() -> None:
    scene = quiet(default_scene(), offset_m=0.4)
    x, y = np.array([1.7, 2.3]), np.array([2.2, 1.9])
    forward = simulate_ascans(scene, x, y, np.random.default_rng(0), heading_rad=0.0)
    back = simulate_ascans(scene, x, y, np.random.default_rng(0), heading_rad=np.pi)
    across = simulate_ascans(scene, x, y, np.random.default_rng(0), heading_rad=np.pi / 2)
    np.testing.assert_allclose(forward, back, atol=1e-6)
    assert np.abs(forward - across).max() > 1e-3


def test_noise_std_scales_as_one_over_sqrt_stacks() -> None:
    scene = dataclasses.replace(default_scene(), objects=())
    clean = simulate_ascans(noiseless(scene), np.ones(1), np.ones(1), np.random.default_rng(0))
    x = np.ones(400)
    stds = []
    for stacks in (1, 4, 16, 100):
        noisy = simulate_ascans(scene, x, x, np.random.default_rng(stacks), stacks=stacks)
        stds.append(float(np.std(noisy - clean)))
    # the clutter is fixed by the scene, so the difference is the noise alone
    np.testing.assert_allclose(stds, scene.antenna.noise_std / np.sqrt([1, 4, 16, 100]), rtol=0.02)


def test_stacks_per_trace() -> None:
    scene = dataclasses.replace(default_scene(), objects=())
    clean = simulate_ascans(noiseless(scene), np.ones(1), np.ones(1), np.random.default_rng(0))
    stacks = np.repeat([1, 100], 200)
    noise = simulate_ascans(scene, np.ones(400), np.ones(400), np.random.default_rng(3), stacks)
    noise -= clean
    assert np.std(noise[:200]) / np.std(noise[200:]) == pytest.approx(10.0, rel=0.03)
    with pytest.raises(ValueError, match="stacks"):
        simulate_ascans(scene, np.ones(2), np.ones(2), np.random.default_rng(0), stacks=0)


def test_same_seed_same_traces_different_seed_different_noise() -> None:
    scene = default_scene("peplinski_soil")
    x, y = np.linspace(0.5, 3.5, 8), np.full(8, 2.0)
    a = simulate_ascans(scene, x, y, np.random.default_rng(42))
    b = simulate_ascans(scene, x, y, np.random.default_rng(42))
    c = simulate_ascans(scene, x, y, np.random.default_rng(43))
    assert a.dtype == np.float32
    assert a.shape == (8, 512)
    np.testing.assert_array_equal(a, b)
    diff = a - c
    assert np.std(diff) == pytest.approx(scene.antenna.noise_std * math.sqrt(2), rel=0.1)


def test_clutter_is_fixed_by_the_scene_seed_and_grows_with_clutter() -> None:
    scene = default_scene("peplinski_soil")
    a, b = clutter_scatterers(scene), clutter_scatterers(scene)
    np.testing.assert_array_equal(a.centre_m, b.centre_m)
    other = clutter_scatterers(dataclasses.replace(scene, clutter_seed=1))
    assert not np.array_equal(a.centre_m, other.centre_m)
    low = clutter_scatterers(
        dataclasses.replace(
            scene, medium=dataclasses.replace(scene.medium, clutter=0.5 * scene.medium.clutter)
        )
    )
    assert 0 < len(low) < len(a)
    assert np.std(low.reflection) < np.std(a.reflection)
    # cached per scene, and read-only so that no caller can change the cached field
    assert clutter_scatterers(scene) is a
    with pytest.raises(ValueError, match="read-only"):
        a.centre_m[0, 0] = 0.0
    area = scene.area
    assert np.all((a.centre_m[:, 0] >= area.x_min_m) & (a.centre_m[:, 0] <= area.x_max_m))
    assert np.all(a.centre_m[:, 2] > a.radius_m)


def test_scene_dict_round_trip_through_json() -> None:
    scene = dataclasses.replace(
        default_scene("wet_sand"),
        objects=(
            Sphere((2.0, 2.0, 0.8), 0.15, ObjectMaterial.PEC),
            Sphere((1.0, 3.0, 0.5), 0.05, ObjectMaterial.WATER),
        ),
        clutter_seed=12,
    )
    d = json.loads(json.dumps(scene.to_dict()))
    back = Scene.from_dict(d)
    assert back == scene
    assert isinstance(back.objects, tuple)
    assert isinstance(back.objects[0].centre_m, tuple)
    with pytest.raises(ValueError, match="version"):
        Scene.from_dict({**d, "version": 99})


def test_default_scene() -> None:
    scene = default_scene()
    assert (scene.area.x_min_m, scene.area.x_max_m, scene.area.y_min_m, scene.area.y_max_m) == (
        0.0,
        4.0,
        0.0,
        4.0,
    )
    (sphere,) = scene.objects
    assert sphere.centre_m == (2.0, 2.0, 0.8)
    assert sphere.radius_m == 0.15
    assert sphere.material is ObjectMaterial.PEC
    assert sphere.reflection_coefficient(scene.medium) == -1.0
    with pytest.raises(ValueError, match="unknown medium"):
        default_scene("lava")
