"""Tests of scancloud.analysis: gain correction, bright core, object geometry, the analysis."""

import math
from dataclasses import replace

import numpy as np
import pytest

from scancloud.analysis import (
    BRIGHT_SHARE,
    MIN_SIGNATURE_POINTS,
    SCALAR_NAMES,
    TOP_WINDOW_M,
    AnalysisConfig,
    ObjectProperties,
    analyse_cloud,
    arm_harmonics,
    bright_core,
    described_signature,
    focus_shape,
    gain_corrected,
    object_properties,
    principal_plan,
    scalar_features,
)
from scancloud.fisher import signature
from scancloud.medium import C0_M_PER_NS
from scancloud.migration import focus_points
from scancloud.reflectors import SPREADING_REF_M


def test_gain_corrected_exact_formula() -> None:
    a = np.array([0.01, 0.02, 0.5])
    d = np.array([0.5, 1.0, 0.25])
    alpha = 0.3
    got = gain_corrected(a, d, alpha)
    expected = a * (2 * d / SPREADING_REF_M) * np.exp(alpha * 2 * d)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, expected, rtol=1e-14)
    # lossless: spreading only
    np.testing.assert_allclose(gain_corrected(a, d, 0.0), a * 2 * d / SPREADING_REF_M, rtol=1e-14)
    # at half the reference path with no loss the amplitude is unchanged
    assert gain_corrected(0.7, SPREADING_REF_M / 2, 0.0) == pytest.approx(0.7, rel=1e-14)


def test_gain_corrected_scalar_and_list_inputs() -> None:
    got = gain_corrected([1.0, 2.0], [0.103, 0.103], 0.0)
    np.testing.assert_allclose(got, [1.0, 2.0], rtol=1e-12)


def test_bright_core_hand_examples() -> None:
    # 95th percentile of 1..10 is 9.55 (linear): the core is a >= 4.775
    a = np.arange(1.0, 11.0)
    assert BRIGHT_SHARE == 0.5
    np.testing.assert_array_equal(bright_core(a), a >= 5.0)
    # percentile of [1, 2, 3, 4, 10] is 8.8: only the 10 is in the core
    np.testing.assert_array_equal(
        bright_core(np.array([1.0, 2.0, 3.0, 4.0, 10.0])), [False, False, False, False, True]
    )
    # equal amplitudes: all in the core
    assert bright_core(np.full(4, 0.3)).all()
    empty = bright_core(np.empty(0))
    assert empty.shape == (0,)
    assert empty.dtype == bool


def line_cloud(azimuth_deg: float, length: float = 1.0, n: int = 201, seed: int = 0) -> tuple:
    """Bright points along a line through (1, 2) plus dim shallow points off it."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-length / 2, length / 2, n)
    u = np.array([math.cos(math.radians(azimuth_deg)), math.sin(math.radians(azimuth_deg))])
    jitter = rng.normal(0.0, 0.003, n)
    x = 1.0 + t * u[0] - jitter * u[1]
    y = 2.0 + t * u[1] + jitter * u[0]
    depth = rng.uniform(0.6, 0.7, n)
    amp = rng.uniform(0.6, 1.0, n)
    # dim, shallower points away from the line: not in the core
    k = 30
    x = np.concatenate([x, rng.uniform(0, 2, k)])
    y = np.concatenate([y, rng.uniform(1, 3, k)])
    depth = np.concatenate([depth, rng.uniform(0.05, 0.2, k)])
    amp = np.concatenate([amp, rng.uniform(0.01, 0.1, k)])
    return x, y, depth, amp, n


@pytest.mark.parametrize("azimuth", [30.0, 75.0, 120.0, 150.0])
def test_object_properties_line(azimuth: float) -> None:
    x, y, depth, amp, n = line_cloud(azimuth)
    props = object_properties(x, y, depth, amp)
    assert isinstance(props, ObjectProperties)
    assert props.n_core == n
    assert 0.0 <= props.orientation_deg < 180.0
    diff = (props.orientation_deg - azimuth + 90.0) % 180.0 - 90.0
    assert abs(diff) < 1.0
    assert props.depth_m == pytest.approx(float(np.percentile(depth[:n], 5)), abs=1e-12)
    assert props.depth_m > 0.6  # the dim shallow points are not the object's top
    assert props.extent_major_m == pytest.approx(0.9, abs=0.02)  # 5-95 % of a 1 m line
    assert props.extent_minor_m < 0.02
    assert props.elongation > 0.99
    assert props.centre_m[0] == pytest.approx(1.0, abs=0.02)
    assert props.centre_m[1] == pytest.approx(2.0, abs=0.02)


def test_object_properties_line_length_scales_extent() -> None:
    x, y, depth, amp, _ = line_cloud(30.0, length=2.0)
    props = object_properties(x, y, depth, amp)
    assert props is not None
    assert props.extent_major_m == pytest.approx(1.8, abs=0.03)


def test_object_properties_round_blob() -> None:
    # rings of equally spaced points: an isotropic covariance
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    radii = np.array([0.05, 0.1, 0.15, 0.2])
    r, a = np.meshgrid(radii, angles)
    x = 0.5 + (r * np.cos(a)).ravel()
    y = -0.3 + (r * np.sin(a)).ravel()
    depth = np.full(x.size, 0.4)
    amp = np.ones(x.size)
    props = object_properties(x, y, depth, amp)
    assert props is not None
    assert props.elongation == pytest.approx(0.0, abs=1e-6)
    assert props.extent_major_m == pytest.approx(props.extent_minor_m, rel=0.05)
    assert props.centre_m == pytest.approx((0.5, -0.3), abs=1e-12)
    assert props.depth_m == pytest.approx(0.4)


def test_object_properties_gaussian_blob() -> None:
    rng = np.random.default_rng(5)
    x, y = rng.normal(0, 0.1, (2, 4000))
    props = object_properties(x, y, rng.uniform(0.5, 1.0, 4000), np.ones(4000))
    assert props is not None
    assert props.elongation < 0.1


def test_object_properties_single_point_and_empty() -> None:
    e = np.empty(0)
    assert object_properties(e, e, e, e) is None
    one = np.array([1.0])
    props = object_properties(one, one * 2, one * 0.5, one)
    assert props is not None
    assert props.n_core == 1
    assert props.elongation == 0.0
    assert props.extent_major_m == props.extent_minor_m == 0.0
    assert props.depth_m == pytest.approx(0.5)


def test_object_properties_to_dict() -> None:
    x, y, depth, amp, _ = line_cloud(30.0)
    props = object_properties(x, y, depth, amp)
    assert props is not None
    d = props.to_dict()
    assert d["size_m"] == props.extent_major_m
    assert d["centre_m"] == list(props.centre_m)
    assert set(d) == {
        "depth_m",
        "centre_m",
        "orientation_deg",
        "size_m",
        "extent_minor_m",
        "elongation",
        "n_core",
    }


def test_scalar_features_empty_is_zeros() -> None:
    e = np.empty(0)
    out = scalar_features(e, e, None, 0.5)
    assert out.shape == (len(SCALAR_NAMES),)
    assert out.dtype == np.float32
    assert not out.any()


def test_scalar_features_values() -> None:
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.3, 0.9, 100)
    amp = rng.uniform(0.005, 0.05, 100)
    props = ObjectProperties(0.35, (0.0, 0.0), 10.0, 0.8, 0.1, 0.9, 40)
    alpha = 1.5
    out = scalar_features(depth, amp, props, alpha)
    level = np.log10(gain_corrected(amp, depth, alpha))
    expected = [
        np.percentile(level, 50),
        np.percentile(level, 90),
        0.35,
        0.8,
        0.1,
        np.percentile(depth, 95) - np.percentile(depth, 5),
        2.0,
        0.0,  # no polarity given
        0.0,  # no velocity given
        0.0,  # no focused cells given
        0.0,
        0.0,
        0.0,  # no polarity, no top polarity
        0.0,  # no arms
        0.0,
        0.0,
        0.0,
    ]
    assert out.shape == (len(SCALAR_NAMES),)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, expected, rtol=1e-6)
    # without properties the geometry entries stay 0
    bare = scalar_features(depth, amp, None, alpha)
    np.testing.assert_array_equal(bare[2:5], 0.0)
    np.testing.assert_array_equal(bare[[0, 1, 5, 6]], out[[0, 1, 5, 6]])
    # polarity: the amplitude-weighted mean sign of the bright core; host eps from velocity
    sign = np.where(amp > np.median(amp), -1.0, 1.0)
    full = scalar_features(depth, amp, props, alpha, sign, 0.15)
    core = amp >= 0.5 * np.percentile(amp, 95)
    assert full[7] == pytest.approx(np.average(sign[core], weights=amp[core]), rel=1e-5)
    assert full[8] == pytest.approx((C0_M_PER_NS / 0.15) ** 2, rel=1e-6)
    # top polarity: the core's points within TOP_WINDOW_M of its 5th-percentile depth
    top = core & (depth <= np.percentile(depth[core], 5) + TOP_WINDOW_M)
    assert 0 < top.sum() < core.sum()
    assert full[12] == pytest.approx(np.average(sign[top], weights=amp[top]), rel=1e-5)
    # the focused plan's extents, fill and arm harmonics are passed through
    focus = scalar_features(depth, amp, props, alpha, focus=(1.5, 0.2, 0.7, 0.1, 0.2, 0.3, 0.4))
    np.testing.assert_allclose(focus[9:12], [1.5, 0.2, 0.7], rtol=1e-6)
    np.testing.assert_allclose(focus[13:17], [0.1, 0.2, 0.3, 0.4], rtol=1e-6)


def _arms(azimuths: list[float], length: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    pts = [[0.0, 0.0, 0.5]]
    for a in azimuths:
        for r in np.linspace(0.2, length, 9):
            pts.append([r * math.cos(a), r * math.sin(a), 0.5])
    w = np.ones(len(pts))
    w[0] = 2.0  # the junction is the peak
    return np.array(pts), w


@pytest.mark.parametrize(
    ("azimuths", "expected"),
    [
        ([0.0, math.pi], (0.0, 1.0, 0.0, 1.0)),  # a straight pipe through the peak
        ([0.4, 0.4 + math.pi / 2], (math.sqrt(0.5), 0.0, math.sqrt(0.5), 1.0)),  # an L
        ([0.0, math.pi, math.pi / 2], (1 / 3, 1 / 3, 1 / 3, 1.0)),  # a T
        ([0.3 + k * math.pi / 2 for k in range(4)], (0.0, 0.0, 0.0, 1.0)),  # an X
    ],
)
def test_arm_harmonics_of_ideal_shapes(azimuths: list[float], expected: tuple) -> None:
    pts, w = _arms(azimuths)
    np.testing.assert_allclose(arm_harmonics(pts, w), expected, atol=1e-12)
    # rotation invariant
    c, s = math.cos(1.1), math.sin(1.1)
    rot = pts @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(arm_harmonics(rot, w), expected, atol=1e-12)


def test_arm_harmonics_without_far_cells() -> None:
    assert arm_harmonics(np.zeros((0, 3)), np.zeros(0)) == (0.0,) * 4
    near = np.array([[0.0, 0.0, 0.5], [0.05, 0.0, 0.5]])
    assert arm_harmonics(near, np.array([1.0, 0.5])) == (0.0,) * 4


def test_principal_plan_rotates_a_line_onto_the_first_axis() -> None:
    t = np.linspace(-1.0, 1.0, 21)
    xy = np.stack([2.0 + 0.6 * t, 1.0 + 0.8 * t], axis=1)  # a line at atan2(0.8, 0.6)
    got = principal_plan(xy, np.ones(t.size))
    np.testing.assert_allclose(np.abs(got[:, 0]), np.abs(t), atol=1e-12)
    np.testing.assert_allclose(got[:, 1], 0.0, atol=1e-12)


def test_focus_shape_of_a_straight_strip_fills_its_rectangle() -> None:
    cell = 0.05
    gx, gy = np.meshgrid(np.arange(40) * cell, np.arange(2) * cell, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.5)], axis=1)
    major, minor, fill = focus_shape(pts, np.ones(gx.size), cell)
    assert major > minor > 0
    assert major == pytest.approx(np.percentile(gx, 95) - np.percentile(gx, 5) + cell)
    assert fill == pytest.approx(80 * cell**2 / (major * minor))
    # an L of the same cells' count spans a larger rectangle: a lower fill
    lx = np.concatenate([np.arange(40) * cell, np.zeros(40)])
    ly = np.concatenate([np.zeros(40), np.arange(1, 41) * cell])
    lpts = np.stack([lx, ly, np.full(80, 0.5)], axis=1)
    assert focus_shape(lpts, np.ones(80), cell)[2] < fill
    assert focus_shape(np.zeros((0, 3)), np.zeros(0), cell) == (0.0, 0.0, 0.0)


def test_layered_medium_corrects_the_object_depth() -> None:
    from scancloud.medium import DEFAULT_MEDIA

    pav = DEFAULT_MEDIA["pavement"]
    host_depth = 0.5
    true = pav.depth_from_host_depth(host_depth)
    # the courses are faster than the host, so the true depth is larger
    assert true > host_depth
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 2, 200), rng.uniform(0, 2, 200)
    d = np.full(200, host_depth) + rng.uniform(0, 0.05, 200)
    a = np.exp(-((x - 1) ** 2 + (y - 1) ** 2))
    plain = analyse_cloud(x, y, d, a, AnalysisConfig(m=3))
    layered = analyse_cloud(x, y, d, a, AnalysisConfig(m=3, medium=pav))
    assert plain.properties is not None and layered.properties is not None
    assert layered.properties.depth_m == pytest.approx(
        pav.depth_from_host_depth(plain.properties.depth_m), rel=1e-12
    )


def test_scalar_features_zero_amplitude_is_floored() -> None:
    out = scalar_features(np.array([0.5]), np.array([0.0]), None, 0.0)
    assert out[0] == pytest.approx(-9.0)
    assert np.isfinite(out).all()


def test_analyse_empty_cloud() -> None:
    e = np.empty(0)
    an = analyse_cloud(e, e, e, e, AnalysisConfig(m=4))
    assert an.roi.empty
    assert an.roi.n_roi_points == 0
    assert an.properties is None
    assert an.signature.shape == (20, 4, 4, 4)
    assert an.signature.dtype == np.float32
    assert not an.signature.any()
    assert an.scalars.shape == (len(SCALAR_NAMES),)
    assert not an.scalars.any()
    assert an.prediction is None
    assert an.r_sc == 0.0


class FakePrediction:
    confidence = 0.625


class FakeClassifier:
    """Records what analyse_cloud passes to predict."""

    def __init__(self) -> None:
        self.calls: list[tuple[np.ndarray, np.ndarray | None]] = []

    def predict(self, signature: np.ndarray, scalars: np.ndarray | None = None) -> FakePrediction:
        self.calls.append((signature, scalars))
        return FakePrediction()


def blob_cloud(seed: int = 0) -> tuple[np.ndarray, ...]:
    """Weak uniform clutter over 2 x 2 x 1 m and a bright blob at (1, 1, 0.5), picked on
    A-scans 0.05 m apart (the points of an A-scan share its position)."""
    rng = np.random.default_rng(seed)
    n_bg, n_obj = 3000, 300
    x = np.concatenate([rng.uniform(0, 2, n_bg), rng.normal(1.0, 0.05, n_obj)])
    y = np.concatenate([rng.uniform(0, 2, n_bg), rng.normal(1.0, 0.05, n_obj)])
    x, y = np.round(x / 0.05) * 0.05, np.round(y / 0.05) * 0.05
    d = np.concatenate([rng.uniform(0.05, 1.0, n_bg), rng.normal(0.5, 0.03, n_obj)])
    a = np.concatenate([rng.uniform(0.002, 0.01, n_bg), rng.uniform(0.05, 0.1, n_obj)])
    return x, y, d, a


@pytest.mark.parametrize("m", [3, 5])
def test_analyse_cloud_with_fake_classifier(m: int) -> None:
    x, y, d, a = blob_cloud()
    clf = FakeClassifier()
    cfg = AnalysisConfig(m=m, attenuation_np_per_m=0.5)
    an = analyse_cloud(x, y, d, a, cfg, classifier=clf)
    assert len(clf.calls) == 1
    sig, scalars = clf.calls[0]
    assert sig.shape == (20, m, m, m)
    assert scalars is not None
    assert scalars.shape == (len(SCALAR_NAMES),)
    assert sig is an.signature
    assert scalars is an.scalars
    assert isinstance(an.prediction, FakePrediction)
    assert an.r_sc == 0.625
    # the RoI finds the blob, and the result is the composition of the documented steps
    assert an.roi.n_roi_points >= MIN_SIGNATURE_POINTS
    assert an.roi.point_mask[-300:].mean() > 0.9
    keep = an.roi.point_mask
    props = object_properties(x[keep], y[keep], d[keep], a[keep])
    assert an.properties == props
    assert props is not None
    assert props.centre_m == pytest.approx((1.0, 1.0), abs=0.02)
    # the default scope: the migrated cloud's focused cells, weighted by their focus
    fp, fw = focus_points(x, y, d, a, cfg.migration)
    assert fp.shape[0] >= MIN_SIGNATURE_POINTS
    px, py = principal_plan(fp[:, :2], fw).T  # in the plan's principal frame
    want = signature(px, py, fp[:, 2], m, fw, max_points=cfg.max_points)
    np.testing.assert_array_equal(an.signature, want)
    np.testing.assert_array_equal(an.described, np.column_stack([px, py, fp[:, 2], fw]))
    unrotated = analyse_cloud(x, y, d, a, replace(cfg, rotate_plan=False))
    np.testing.assert_array_equal(
        unrotated.signature,
        signature(fp[:, 0], fp[:, 1], fp[:, 2], m, fw, max_points=cfg.max_points),
    )
    np.testing.assert_array_equal(described_signature(an.described, m, cfg.max_points), want)
    core_scope = analyse_cloud(x, y, d, a, replace(cfg, signature_scope="core"))
    core = bright_core(a[keep])
    sx, sy, sd = x[keep][core], y[keep][core], d[keep][core]
    np.testing.assert_array_equal(
        core_scope.signature, signature(sx, sy, sd, m, max_points=cfg.max_points)
    )
    roi_scope = analyse_cloud(x, y, d, a, replace(cfg, signature_scope="roi"))
    np.testing.assert_array_equal(
        roi_scope.signature, signature(x[keep], y[keep], d[keep], m, max_points=cfg.max_points)
    )
    focus = (*focus_shape(fp, fw, cfg.migration.cell_m), *arm_harmonics(fp, fw))
    np.testing.assert_array_equal(
        an.scalars, scalar_features(d[keep], a[keep], props, 0.5, focus=focus)
    )


def test_analyse_cloud_tiny_cloud_uses_all_points() -> None:
    rng = np.random.default_rng(2)
    x, y, d = rng.uniform(0, 1, (3, 5))
    a = rng.uniform(0.01, 0.1, 5)
    an = analyse_cloud(x, y, d, a, AnalysisConfig(m=3))
    assert an.roi.n_roi_points < MIN_SIGNATURE_POINTS
    assert an.properties == object_properties(x, y, d, a)
    np.testing.assert_array_equal(an.signature, signature(x, y, d, 3, max_points=4096))
    assert an.scalars[6] == pytest.approx(math.log10(5))
    assert an.prediction is None


def test_analyse_cloud_deterministic() -> None:
    x, y, d, a = blob_cloud(seed=3)
    first = analyse_cloud(x, y, d, a, AnalysisConfig(m=4))
    second = analyse_cloud(list(x), list(y), list(d), list(a), AnalysisConfig(m=4))
    np.testing.assert_array_equal(first.signature, second.signature)
    np.testing.assert_array_equal(first.scalars, second.scalars)
    np.testing.assert_array_equal(first.roi.point_mask, second.roi.point_mask)


def test_a_cloud_covered_twice_is_analysed_as_its_first_coverage() -> None:
    x, y, d, a = blob_cloud(seed=4)
    cfg = AnalysisConfig(m=4)
    once = analyse_cloud(x, y, d, a, cfg)
    assert once.analysed is None  # every spot recorded once: every point read
    # the blob's A-scans recorded again 1 cm beside the first, with other picks
    blob = slice(-300, None)
    rx, ry = x[blob] + 0.01, y[blob]
    rd, ra = d[blob] + 0.05, a[blob] * 2.0
    twice = analyse_cloud(np.r_[x, rx], np.r_[y, ry], np.r_[d, rd], np.r_[a, ra], cfg)
    np.testing.assert_array_equal(twice.analysed, np.r_[np.ones(x.size, bool), np.zeros(300, bool)])
    np.testing.assert_array_equal(twice.signature, once.signature)
    np.testing.assert_array_equal(twice.scalars, once.scalars)
    assert twice.roi.n_points == x.size + 300
    np.testing.assert_array_equal(
        twice.roi.point_mask, np.r_[once.roi.point_mask, np.zeros(300, bool)]
    )
    assert twice.roi.box == once.roi.box
    # with revisit_radius_m=None every point is read
    every = analyse_cloud(
        np.r_[x, rx], np.r_[y, ry], np.r_[d, rd], np.r_[a, ra], replace(cfg, revisit_radius_m=None)
    )
    assert every.analysed is None
    assert not np.array_equal(every.signature, once.signature)
    with pytest.raises(ValueError, match="revisit_radius_m"):
        AnalysisConfig(revisit_radius_m=0.0)


def test_focus_input_widens_the_roi_plan_box_by_the_reach() -> None:
    from scancloud.analysis import focus_input
    from scancloud.clouds import survey_cloud
    from scancloud.roi import find_roi
    from scancloud.scene import default_scene
    from scancloud.trajectory import lawnmower

    scene = default_scene()
    c = survey_cloud(scene, lawnmower(scene.area, 0.25, 0.05), np.random.default_rng(0))
    x, y = c.x_m, c.y_m
    roi = find_roi(x, y, c.depth_m, c.amplitude)
    keep = roi.point_mask
    assert roi.box is not None and 0 < keep.sum() < keep.size
    assert focus_input(roi, x, y, keep, None).all()
    (x0, y0, _), (x1, y1, _) = roi.box
    near = focus_input(roi, x, y, keep, 0.5)
    inside = (x >= x0 - 0.5) & (x <= x1 + 0.5) & (y >= y0 - 0.5) & (y <= y1 + 0.5)
    np.testing.assert_array_equal(near, inside)
    assert near[keep].all() and near.sum() > keep.sum()
