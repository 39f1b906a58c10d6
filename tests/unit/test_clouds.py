"""Tests of scancloud.clouds: offline ScanClouds of a surveyed scene, partial paths."""

import dataclasses

import numpy as np
import pytest

from scancloud.amplitude import depth_from_twt
from scancloud.clouds import ScanCloud, acquisition, block_path, partial_path, survey_cloud
from scancloud.medium import Medium
from scancloud.scene import Antenna, Area, ObjectMaterial, Scene, Sphere
from scancloud.trajectory import Trajectory, lawnmower

CENTRE = (0.5, 0.5, 0.5)
RADIUS = 0.1
AREA = Area(0.0, 1.0, 0.0, 1.0)


def sphere_scene(clutter: float = 0.0, objects: bool = True) -> Scene:
    medium = Medium("lossless", eps_r=4.0, sigma_s_per_m=0.0, clutter=clutter)
    sphere = Sphere(CENTRE, RADIUS, ObjectMaterial.PEC)
    return Scene(AREA, medium, Antenna(), (sphere,) if objects else (), clutter_seed=0)


def path() -> Trajectory:
    return lawnmower(AREA, 0.1, 0.05)


def expected_twt_ns(scene: Scene, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Two-way time to the sphere's nearest surface point from a midpoint (offset corrected)."""
    reach = np.sqrt((x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2 + CENTRE[2] ** 2) - RADIUS
    half_offset = 0.5 * scene.antenna.offset_m
    return 2.0 * np.sqrt(reach**2 + half_offset**2) / scene.medium.velocity_m_per_ns


def strongest_per_trace(cloud: ScanCloud) -> np.ndarray:
    """Index of each trace's strongest point."""
    order = np.lexsort((-cloud.amplitude, cloud.trace))
    first = np.r_[True, np.diff(cloud.trace[order]) != 0]
    return order[first]


@pytest.fixture(scope="module")
def cloud() -> ScanCloud:
    return survey_cloud(sphere_scene(), path(), np.random.default_rng(1))


def test_acquisition_from_scene() -> None:
    scene = sphere_scene()
    acq = acquisition(scene)
    assert acq.dt_ns == scene.antenna.dt_ns
    assert acq.time_zero_sample == scene.antenna.time_zero_sample
    assert acq.antenna_freq_hz == scene.antenna.freq_hz
    assert acq.antenna_offset_m == scene.antenna.offset_m
    assert acq.velocity_m_per_ns == scene.medium.velocity_m_per_ns


def test_survey_cloud_columns(cloud: ScanCloud) -> None:
    n = len(cloud)
    assert n > 100
    for col in (cloud.x_m, cloud.y_m, cloud.depth_m, cloud.twt_ns, cloud.amplitude):
        assert col.shape == (n,)
        assert col.dtype == np.float64
    assert cloud.trace.dtype == np.int64
    assert cloud.is_object is not None
    assert cloud.is_object.shape == (n,)
    assert cloud.is_object.dtype == bool
    assert cloud.xyz.shape == (n, 3)
    np.testing.assert_array_equal(cloud.xyz[:, 2], cloud.depth_m)
    assert (cloud.amplitude > 0).all()


def test_survey_cloud_trace_indexes_path(cloud: ScanCloud) -> None:
    p = path()
    assert cloud.trace.min() >= 0
    assert cloud.trace.max() < len(p)
    assert (np.diff(cloud.trace) >= 0).all()  # recording order
    np.testing.assert_array_equal(cloud.x_m, p.x_m[cloud.trace])
    np.testing.assert_array_equal(cloud.y_m, p.y_m[cloud.trace])
    scene = sphere_scene()
    depth = depth_from_twt(cloud.twt_ns, scene.medium.velocity_m_per_ns, scene.antenna.offset_m)
    np.testing.assert_allclose(cloud.depth_m, depth, rtol=1e-6)


def test_survey_cloud_apex_at_sphere_time(cloud: ScanCloud) -> None:
    scene = sphere_scene()
    assert cloud.is_object is not None
    best = strongest_per_trace(cloud)
    best = best[cloud.is_object[best]]
    apex = best[np.argmin(cloud.twt_ns[best])]
    t0 = 2.0 * np.hypot(CENTRE[2] - RADIUS, 0.5 * scene.antenna.offset_m)
    t0 /= scene.medium.velocity_m_per_ns
    assert cloud.twt_ns[apex] == pytest.approx(t0, rel=0.03)
    assert cloud.depth_m[apex] == pytest.approx(CENTRE[2] - RADIUS, rel=0.03)
    # the apex is over the sphere, and so is the strongest point of the cloud
    assert np.hypot(cloud.x_m[apex] - 0.5, cloud.y_m[apex] - 0.5) < 0.06
    top = int(np.argmax(cloud.amplitude))
    assert cloud.is_object[top]
    assert cloud.twt_ns[top] == pytest.approx(t0, rel=0.03)


def test_survey_cloud_object_points_lie_on_the_sphere_hyperbola(cloud: ScanCloud) -> None:
    assert cloud.is_object is not None
    obj = cloud.is_object
    assert obj.sum() > 0.3 * len(cloud)
    err = np.abs(cloud.twt_ns - expected_twt_ns(sphere_scene(), cloud.x_m, cloud.y_m))
    # most object points are within a quarter period of the sphere's echo time
    assert np.mean(err[obj] < 0.5) > 0.9
    # the strongest points are the sphere's
    strong = cloud.amplitude >= 0.5 * cloud.amplitude.max()
    assert obj[strong].all()
    assert (np.hypot(cloud.x_m[strong] - 0.5, cloud.y_m[strong] - 0.5) < 0.35).all()
    w = cloud.amplitude[strong]
    assert np.average(cloud.x_m[strong], weights=w) == pytest.approx(0.5, abs=0.03)
    assert np.average(cloud.y_m[strong], weights=w) == pytest.approx(0.5, abs=0.03)


def test_survey_cloud_deterministic_for_a_seed(cloud: ScanCloud) -> None:
    again = survey_cloud(sphere_scene(), path(), np.random.default_rng(1))
    for name in ("x_m", "y_m", "depth_m", "twt_ns", "amplitude", "trace", "is_object"):
        np.testing.assert_array_equal(getattr(again, name), getattr(cloud, name))
    other = survey_cloud(sphere_scene(), path(), np.random.default_rng(2))
    assert len(other) != len(cloud) or not np.array_equal(other.amplitude, cloud.amplitude)


def test_survey_cloud_frame_invariance(cloud: ScanCloud) -> None:
    for frame in (64, 96):
        small = survey_cloud(sphere_scene(), path(), np.random.default_rng(1), frame_traces=frame)
        for name in ("x_m", "y_m", "depth_m", "twt_ns", "amplitude", "trace", "is_object"):
            np.testing.assert_array_equal(getattr(small, name), getattr(cloud, name), err_msg=name)


def test_survey_cloud_frame_invariance_any_split() -> None:
    # frames that are not a multiple of the background's 32-trace block: same points up to
    # float32 rounding
    scene = sphere_scene(clutter=0.3)
    ref = survey_cloud(scene, path(), np.random.default_rng(1), frame_traces=512)
    for frame in (7, 50, 100):
        got = survey_cloud(scene, path(), np.random.default_rng(1), frame_traces=frame)
        np.testing.assert_array_equal(got.trace, ref.trace)
        assert got.is_object is not None
        assert ref.is_object is not None
        np.testing.assert_array_equal(got.is_object, ref.is_object)
        np.testing.assert_allclose(got.amplitude, ref.amplitude, rtol=1e-5)
        np.testing.assert_allclose(got.twt_ns, ref.twt_ns, atol=1e-4)


def test_survey_cloud_truth_off(cloud: ScanCloud) -> None:
    bare = survey_cloud(sphere_scene(), path(), np.random.default_rng(1), truth=False)
    assert bare.is_object is None
    np.testing.assert_array_equal(bare.amplitude, cloud.amplitude)
    np.testing.assert_array_equal(bare.trace, cloud.trace)


def test_survey_cloud_without_objects() -> None:
    # quiet medium: no object, no point
    quiet = survey_cloud(sphere_scene(objects=False), path(), np.random.default_rng(1))
    assert quiet.is_object is not None
    assert not quiet.is_object.any()
    # cluttered medium: points, none of them an object's
    scene = sphere_scene(clutter=0.5, objects=False)
    cluttered = survey_cloud(scene, path(), np.random.default_rng(1))
    assert len(cluttered) > 0
    assert cluttered.is_object is not None
    assert cluttered.is_object.shape == (len(cluttered),)
    assert not cluttered.is_object.any()


def test_survey_cloud_stacks_reduce_noise_only() -> None:
    scene = sphere_scene()
    one = survey_cloud(scene, path(), np.random.default_rng(1), stacks=1)
    many = survey_cloud(scene, path(), np.random.default_rng(1), stacks=16)
    # the sphere's apex does not move with stacking
    assert many.twt_ns[np.argmax(many.amplitude)] == pytest.approx(
        one.twt_ns[np.argmax(one.amplitude)], abs=0.05
    )
    per_trace = np.full(len(path()), 4)
    stacked = survey_cloud(scene, path(), np.random.default_rng(1), stacks=per_trace)
    assert len(stacked) > 0


def test_survey_cloud_empty_path() -> None:
    empty = Trajectory(np.empty(0), np.empty(0), np.empty(0))
    cloud = survey_cloud(sphere_scene(), empty, np.random.default_rng(0))
    assert len(cloud) == 0
    assert cloud.is_object is not None
    assert cloud.is_object.shape == (0,)


def test_partial_path_contiguous_stretch() -> None:
    full = path()
    n = len(full)
    for seed in range(5):
        for fraction in (0.01, 0.3, 0.5, 1.0):
            part = partial_path(full, fraction, np.random.default_rng(seed))
            k = max(1, round(fraction * n))
            assert len(part) == k
            # find where the stretch starts and check it is consecutive
            starts = [
                s
                for s in range(n - k + 1)
                if np.array_equal(full.x_m[s : s + k], part.x_m)
                and np.array_equal(full.y_m[s : s + k], part.y_m)
                and np.array_equal(full.heading_rad[s : s + k], part.heading_rad)
            ]
            assert starts


def test_partial_path_whole_and_deterministic() -> None:
    full = path()
    whole = partial_path(full, 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(whole.x_m, full.x_m)
    a = partial_path(full, 0.4, np.random.default_rng(7))
    b = partial_path(full, 0.4, np.random.default_rng(7))
    np.testing.assert_array_equal(a.x_m, b.x_m)
    np.testing.assert_array_equal(a.y_m, b.y_m)
    tiny = partial_path(full, 1e-6, np.random.default_rng(0))
    assert len(tiny) == 1


@pytest.mark.parametrize("fraction", [0.0, -0.1, 1.01, float("nan")])
def test_partial_path_validates_fraction(fraction: float) -> None:
    with pytest.raises(ValueError, match="fraction"):
        partial_path(path(), fraction, np.random.default_rng(0))


def make_cloud(n: int, truth: bool = True) -> ScanCloud:
    r = np.arange(n, dtype=np.float64)
    return ScanCloud(
        r,
        r + 10,
        r / 10,
        r * 2,
        r + 0.5,
        np.arange(n, dtype=np.int64),
        np.where(r % 3 == 0, -1, 1).astype(np.int8),
        (r % 2 == 0) if truth else None,
    )


def test_subset_mask_and_indices() -> None:
    c = make_cloud(6)
    s = c.subset(np.array([True, False, True, False, False, True]))
    assert len(s) == 3
    np.testing.assert_array_equal(s.x_m, [0, 2, 5])
    np.testing.assert_array_equal(s.y_m, [10, 12, 15])
    np.testing.assert_array_equal(s.depth_m, [0.0, 0.2, 0.5])
    np.testing.assert_array_equal(s.twt_ns, [0, 4, 10])
    np.testing.assert_array_equal(s.amplitude, [0.5, 2.5, 5.5])
    np.testing.assert_array_equal(s.trace, [0, 2, 5])
    assert s.is_object is not None
    np.testing.assert_array_equal(s.is_object, [True, True, False])
    idx = c.subset([4, 1])
    np.testing.assert_array_equal(idx.x_m, [4, 1])
    np.testing.assert_array_equal(idx.trace, [4, 1])
    none = make_cloud(4, truth=False).subset([0, 3])
    assert none.is_object is None
    assert len(c.subset(np.zeros(6, bool))) == 0


def test_empty_cloud() -> None:
    e = ScanCloud.empty()
    assert len(e) == 0
    assert e.xyz.shape == (0, 3)
    assert e.trace.dtype == np.int64
    assert e.is_object is not None
    assert e.is_object.dtype == bool
    assert e.is_object.shape == (0,)
    assert len(e.subset(np.zeros(0, bool))) == 0


def test_scene_without_objects_keeps_medium() -> None:
    scene = sphere_scene(clutter=0.2)
    bare = dataclasses.replace(scene, objects=(), label=None)
    assert bare.medium == scene.medium


def test_block_path_of_one_corner_cell_is_its_lawnmower() -> None:
    area = Area(0.0, 4.0, 0.0, 4.0)
    p = block_path(area, (0.1, 0.1), (1, 1), np.random.default_rng(0))
    # three lines (y = 0, 0.25, 0.5) of eleven traces (x = 0 ... 0.5), boustrophedon
    np.testing.assert_allclose(np.unique(p.y_m), [0.0, 0.25, 0.5])
    np.testing.assert_allclose(p.x_m[:11], np.arange(11) * 0.05, atol=1e-12)
    np.testing.assert_allclose(p.x_m[11:22], np.arange(11)[::-1] * 0.05, atol=1e-12)
    np.testing.assert_allclose(p.heading_rad[11:22], np.pi)
    assert len(p) == 33


def test_block_paths_hold_the_centre_within_their_sides_and_the_area() -> None:
    area = Area(0.0, 4.0, 0.0, 4.0)
    rng = np.random.default_rng(3)
    sides = set()
    for _ in range(200):
        c = (float(rng.uniform(0, 4)), float(rng.uniform(0, 4)))
        p = block_path(area, c, (1, 4), rng)
        x0, x1, y0, y1 = p.x_m.min(), p.x_m.max(), p.y_m.min(), p.y_m.max()
        assert x0 >= 0 and x1 <= 4 and y0 >= 0 and y1 <= 4
        # the cell of the centre is inside the block (to the last trace of its lines)
        assert x0 <= (c[0] // 0.5) * 0.5 + 1e-9 and (c[0] // 0.5 + 1) * 0.5 <= x1 + 0.05 + 1e-9
        assert y0 <= (c[1] // 0.5) * 0.5 + 1e-9 and (c[1] // 0.5 + 1) * 0.5 <= y1 + 1e-9
        assert x1 - x0 <= 2.0 + 1e-9 and y1 - y0 <= 2.0 + 1e-9  # at most four cells
        sides.add(round((y1 - y0) / 0.5))
    assert sides == {1, 2, 3, 4}  # every side is drawn (some clipped at the edges)
    a = block_path(area, (2.2, 1.3), (2, 3), np.random.default_rng(5))
    b = block_path(area, (2.2, 1.3), (2, 3), np.random.default_rng(5))
    np.testing.assert_array_equal(a.x_m, b.x_m)
    with pytest.raises(ValueError, match="cells"):
        block_path(area, (1.0, 1.0), (0, 2), rng)
    with pytest.raises(ValueError, match="cells"):
        block_path(area, (1.0, 1.0), (3, 2), rng)
