"""Tests of scancloud.fisher: grid mixture, normalisation, raw 3DmFV features, signature."""

from __future__ import annotations

import itertools
import math
import tracemalloc

import numpy as np
import pytest

from scancloud.fisher import (
    FEATURE_NAMES,
    N_FEATURES,
    fisher_features,
    fisher_vector,
    grid_gaussians,
    mirror_signature,
    normalise_cloud,
    normalise_features,
    signature,
    subsample_indices,
)


def _cloud(n: int, seed: int = 0) -> np.ndarray:
    """An anisotropic cloud (n, 3) in metres, not centred, not in the unit ball."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * [2.0, 0.7, 0.3] + [10.0, -4.0, 1.5]


def _dense_features(points: np.ndarray, m: int, weights: np.ndarray | None = None) -> np.ndarray:
    """The 3DmFV-Net formulas written out over (points, Gaussians, axes), for small inputs."""
    g = grid_gaussians(m)
    mu, w, s = g.means, g.weights, g.sigma
    n = points.shape[0]
    a = np.ones(n) if weights is None else weights * n / weights.sum()
    u = (points[:, None, :] - mu[None, :, :]) / s  # (n, K, 3)
    log_p = np.log(w) - 0.5 * (u**2).sum(axis=-1)
    gamma = np.exp(log_p - log_p.max(axis=1, keepdims=True))
    gamma /= gamma.sum(axis=1, keepdims=True)
    d_pi = a[:, None] * (gamma - w) / np.sqrt(w)
    d_mu = a[:, None, None] * gamma[..., None] * u / np.sqrt(w)[:, None]
    d_sigma = a[:, None, None] * gamma[..., None] * (u**2 - 1) / np.sqrt(2 * w)[:, None]
    rows = [d_pi.max(axis=0), d_pi.sum(axis=0)]
    for d in (d_mu, d_sigma):
        rows += [*d.max(axis=0).T, *d.min(axis=0).T, *d.sum(axis=0).T]
    return np.array(rows) / n


# -- the mixture -----------------------------------------------------------------------------


def test_grid_means_for_m3_are_exactly_the_product_of_thirds() -> None:
    g = grid_gaussians(3)
    thirds = [-2 / 3, 0.0, 2 / 3]
    assert g.axis.tolist() == thirds
    assert g.means.tolist() == [list(p) for p in itertools.product(thirds, repeat=3)]
    assert g.sigma == 1 / 3
    assert np.all(g.weights == 1 / 27)


@pytest.mark.parametrize("m", range(3, 12))
def test_grid_is_linspace_symmetric_and_x_major(m: int) -> None:
    g = grid_gaussians(m)
    np.testing.assert_allclose(g.axis, np.linspace(1 / m - 1, 1 - 1 / m, m), rtol=0, atol=1e-15)
    assert np.array_equal(g.axis, -g.axis[::-1])
    cube = g.means.reshape(m, m, m, 3)
    i, j, k = 0, 1 % m, m - 1
    assert cube[i, j, k].tolist() == [g.axis[i], g.axis[j], g.axis[k]]
    assert g.n == m**3 and g.weights.sum() == pytest.approx(1.0)
    assert g.sigma == pytest.approx(1 / m)


@pytest.mark.parametrize("bad", [2, 12, 0, -5, 3.5, 8.0, "8", None, True, [8]])
def test_bad_m_raises_a_clear_value_error(bad: object) -> None:
    with pytest.raises(ValueError, match=r"m must be an integer in \[3, 11\]"):
        grid_gaussians(bad)  # type: ignore[arg-type]


def test_mixture_is_immutable_and_cached() -> None:
    g = grid_gaussians(5)
    assert grid_gaussians(np.int64(5)) is g
    with pytest.raises(ValueError, match="read-only"):
        g.means[0, 0] = 1.0


def test_bad_sigma_raises() -> None:
    with pytest.raises(ValueError, match="sigma"):
        grid_gaussians(4, sigma=0.0)


# -- normalisation ---------------------------------------------------------------------------


@pytest.mark.parametrize("centre", ["bbox", "centroid"])
def test_normalise_cloud_fits_the_unit_ball_and_keeps_the_aspect_ratio(centre: str) -> None:
    p = _cloud(500)
    cloud = normalise_cloud(p, centre=centre)  # type: ignore[arg-type]
    norms = np.linalg.norm(cloud.points, axis=1)
    assert norms.max() == pytest.approx(1.0)
    np.testing.assert_allclose(cloud.points * cloud.scale + cloud.centre, p, atol=1e-12)
    extent = np.ptp(p, axis=0)
    np.testing.assert_allclose(np.ptp(cloud.points, axis=0), extent / cloud.scale, rtol=1e-12)
    if centre == "bbox":
        np.testing.assert_allclose(cloud.points.min(0), -cloud.points.max(0), atol=1e-12)
    else:
        np.testing.assert_allclose(cloud.points.mean(0), 0.0, atol=1e-12)


def test_weighted_centroid() -> None:
    p = np.array([[0.0, 0, 0], [4.0, 0, 0]])
    cloud = normalise_cloud(p, np.array([3.0, 1.0]), centre="centroid")
    np.testing.assert_allclose(cloud.centre, [1.0, 0, 0])
    assert cloud.scale == pytest.approx(3.0)


@pytest.mark.parametrize("p", [np.array([[1.0, 2.0, 3.0]]), np.full((20, 3), 7.5)])
def test_degenerate_clouds_do_not_divide_by_zero(p: np.ndarray) -> None:
    cloud = normalise_cloud(p)
    assert cloud.scale == 1.0
    assert np.array_equal(cloud.points, np.zeros_like(p))
    v = fisher_vector(cloud.points, grid_gaussians(4))
    assert np.isfinite(v).all()


@pytest.mark.parametrize(
    "p",
    [np.empty((0, 3)), np.zeros((4, 2)), np.zeros(3)],
    ids=["empty", "two-columns", "1-d"],
)
def test_normalise_cloud_rejects_bad_shapes(p: np.ndarray) -> None:
    with pytest.raises(ValueError, match="points"):
        normalise_cloud(p)


def test_normalise_cloud_rejects_bad_weights_and_centre() -> None:
    p = _cloud(5)
    for w in (np.ones(4), -np.ones(5), np.zeros(5), np.full(5, np.nan)):
        with pytest.raises(ValueError, match="weights"):
            normalise_cloud(p, w, centre="centroid")
    with pytest.raises(ValueError, match="centre"):
        normalise_cloud(p, centre="median")  # type: ignore[arg-type]


# -- raw features ----------------------------------------------------------------------------


def test_hand_checked_single_point_at_the_central_gaussian() -> None:
    """m = 3, one point at the mean (0, 0, 0) of Gaussian 13: the features by hand.

    A grid neighbour at offset n = (n_x, n_y, n_z), n_d in {-1, 0, 1}, lies 2 |n_d| / 3 away per
    axis with sigma = 1/3, so u_d = -2 n_d and its density is exp(-2 |n|^2) times that of the
    central Gaussian; the normaliser is (1 + 2 e^-2)^3. With N = 1, max = min = sum.
    """
    g = grid_gaussians(3)
    raw = fisher_features(np.zeros((1, 3)), g)
    w = 1 / 27
    z = (1 + 2 * math.exp(-2)) ** 3
    expected = np.empty((N_FEATURES, 27))
    for kk, n in enumerate(itertools.product((-1, 0, 1), repeat=3)):
        gamma = math.exp(-2 * sum(v * v for v in n)) / z
        u = [-2 * v for v in n]
        d_pi = (gamma - w) / math.sqrt(w)
        d_mu = [gamma * ud / math.sqrt(w) for ud in u]
        d_sigma = [gamma * (ud * ud - 1) / math.sqrt(2 * w) for ud in u]
        expected[:, kk] = [d_pi, d_pi, *d_mu * 3, *d_sigma * 3]
    np.testing.assert_allclose(raw, expected, rtol=1e-6, atol=1e-9)
    # the central Gaussian explicitly: zero mean gradient, sigma gradient -gamma / sqrt(2 w)
    gamma0 = 1 / z
    np.testing.assert_allclose(raw[2:11, 13], 0.0, atol=1e-12)
    np.testing.assert_allclose(raw[11:, 13], -gamma0 / math.sqrt(2 * w), rtol=1e-6)
    np.testing.assert_allclose(raw[:2, 13], (gamma0 - w) / math.sqrt(w), rtol=1e-6)


@pytest.mark.parametrize("m", [3, 4, 6])
def test_features_match_the_dense_reference_formulas(m: int) -> None:
    p = normalise_cloud(_cloud(257, seed=m)).points
    np.testing.assert_allclose(
        fisher_features(p, grid_gaussians(m), chunk=50), _dense_features(p, m), atol=1e-8
    )


def test_weighted_features_match_the_dense_formulas_and_drop_zero_weights() -> None:
    p = normalise_cloud(_cloud(120, seed=3)).points
    w = np.random.default_rng(4).uniform(0.1, 2.0, 120)
    w[::5] = 0.0
    got = fisher_features(p, grid_gaussians(4), chunk=33, weights=w)
    np.testing.assert_allclose(got, _dense_features(p[w > 0], 4, w[w > 0]), atol=1e-8)
    same = fisher_features(p, grid_gaussians(4), weights=np.full(120, 2.5))
    np.testing.assert_allclose(same, fisher_features(p, grid_gaussians(4)), atol=1e-12)


def test_channel_layout_puts_gaussian_ijk_at_index_ijk() -> None:
    g = grid_gaussians(3)
    target = (0, 1, 2)
    point = np.array([[g.axis[0], g.axis[1], g.axis[2]]])
    v = fisher_vector(point, g)
    pi_max = v[FEATURE_NAMES.index("pi_max")]
    assert np.unravel_index(np.argmax(pi_max), pi_max.shape) == target
    sigma_sum_x = v[FEATURE_NAMES.index("sigma_sum_x")]
    assert np.unravel_index(np.argmin(sigma_sum_x), sigma_sum_x.shape) == target


def test_far_points_do_not_underflow() -> None:
    p = np.array([[100.0, -100.0, 100.0], [0.0, 0.0, 0.0], [1e6, 0.0, 0.0]])
    raw = fisher_features(p, grid_gaussians(5))
    assert np.isfinite(raw).all()


# -- the normalised vector -------------------------------------------------------------------


def test_feature_names() -> None:
    assert len(FEATURE_NAMES) == N_FEATURES == 20
    assert len(set(FEATURE_NAMES)) == 20
    assert FEATURE_NAMES[:2] == ("pi_max", "pi_sum")
    assert FEATURE_NAMES[-1] == "sigma_sum_z"


@pytest.mark.parametrize("m", range(3, 12))
def test_shape_dtype_and_unit_channel_norms(m: int) -> None:
    p = normalise_cloud(_cloud(60, seed=m)).points
    v = fisher_vector(p, grid_gaussians(m))
    assert v.shape == (20, m, m, m)
    assert v.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(v.reshape(20, -1), axis=1), 1.0, rtol=1e-5)


def test_global_l2_gives_a_unit_vector() -> None:
    p = normalise_cloud(_cloud(200)).points
    v = fisher_vector(p, grid_gaussians(5), l2="global")
    assert float(np.linalg.norm(v)) == pytest.approx(1.0, rel=1e-5)


def test_normalise_features_is_signed_sqrt_then_l2() -> None:
    raw = np.zeros((20, 8))
    raw[0, :2] = [4.0, -9.0]
    raw[1, 0] = 1e-30  # below the 1e-12 floor: sqrt(1e-12) with its sign kept
    v = normalise_features(raw)
    np.testing.assert_allclose(v[0, :2], np.array([2.0, -3.0]) / math.sqrt(13.0))
    assert v[1, 0] == pytest.approx(1.0)
    assert np.all(v[2:] == 0.0)  # an all-zero channel stays zero
    with pytest.raises(ValueError, match="l2"):
        normalise_features(raw, "max")  # type: ignore[arg-type]


def test_chunking_does_not_change_the_result() -> None:
    p = normalise_cloud(_cloud(1000)).points
    g = grid_gaussians(6)
    np.testing.assert_allclose(
        fisher_vector(p, g, chunk=7), fisher_vector(p, g, chunk=10**6), rtol=0, atol=1e-6
    )
    with pytest.raises(ValueError, match="chunk"):
        fisher_vector(p, g, chunk=0)


def test_point_order_does_not_matter() -> None:
    p = normalise_cloud(_cloud(700)).points
    perm = np.random.default_rng(9).permutation(700)
    g = grid_gaussians(7)
    np.testing.assert_allclose(fisher_vector(p[perm], g), fisher_vector(p, g), rtol=0, atol=1e-6)


def test_signature_is_invariant_to_translation_and_uniform_scale() -> None:
    p = _cloud(800)
    ref = signature(p[:, 0], p[:, 1], p[:, 2], 6, max_points=None)
    moved = p * 3.7 + [120.0, -55.0, 2.0]
    got = signature(moved[:, 0], moved[:, 1], moved[:, 2], 6, max_points=None)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6)
    a, b = normalise_cloud(p), normalise_cloud(moved)
    np.testing.assert_allclose(a.points, b.points, atol=1e-12)
    assert b.scale == pytest.approx(3.7 * a.scale)


def test_signature_shape_anisotropy_survives() -> None:
    """A long thin cloud and a round one of the same points count differ."""
    rng = np.random.default_rng(5)
    ball = rng.normal(size=(500, 3))
    rod = ball * [3.0, 0.2, 0.2]
    s_ball = signature(*ball.T, 5)
    s_rod = signature(*rod.T, 5)
    assert float(np.abs(s_ball - s_rod).max()) > 0.05


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_raise(bad: float) -> None:
    p = normalise_cloud(_cloud(10)).points
    p[3, 1] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        fisher_vector(p, grid_gaussians(3))
    with pytest.raises(ValueError, match="NaN or inf"):
        normalise_cloud(p)
    with pytest.raises(ValueError, match="NaN or inf"):
        signature(p[:, 0], p[:, 1], p[:, 2], 3)


def test_empty_cloud_raises() -> None:
    with pytest.raises(ValueError, match="empty"):
        fisher_vector(np.empty((0, 3)), grid_gaussians(3))
    with pytest.raises(ValueError, match="empty"):
        signature(np.array([]), np.array([]), np.array([]), 3)


def test_signature_rejects_ragged_columns_and_bad_m() -> None:
    with pytest.raises(ValueError, match="one length"):
        signature(np.zeros(3), np.zeros(3), np.zeros(4), 4)
    with pytest.raises(ValueError, match=r"\[3, 11\]"):
        signature(np.zeros(3), np.zeros(3), np.zeros(3), 12)


def test_signature_equals_the_chain() -> None:
    p = _cloud(300)
    w = np.random.default_rng(1).uniform(0.5, 1.5, 300)
    got = signature(p[:, 0], p[:, 1], p[:, 2], 4, w, centre="centroid")
    q = normalise_cloud(p, w, centre="centroid").points
    np.testing.assert_array_equal(got, fisher_vector(q, grid_gaussians(4), weights=w))


# -- subsampling -----------------------------------------------------------------------------


def test_subsample_is_deterministic_and_order_independent() -> None:
    p = _cloud(5000)
    idx = subsample_indices(p, 700)
    assert idx.shape == (700,) and idx.dtype == np.int64
    assert np.all(np.diff(idx) > 0)
    assert np.array_equal(subsample_indices(p, 700), idx)
    perm = np.random.default_rng(2).permutation(5000)
    idx_perm = subsample_indices(p[perm], 700)
    assert sorted(map(tuple, p[perm][idx_perm])) == sorted(map(tuple, p[idx]))
    assert np.array_equal(subsample_indices(p, 5000), np.arange(5000))
    with pytest.raises(ValueError, match="max_points"):
        subsample_indices(p, 0)


def test_subsampled_signature_is_order_independent_and_close_to_the_full_one() -> None:
    p = _cloud(6000)
    perm = np.random.default_rng(3).permutation(6000)
    s = signature(*p.T, 5, max_points=2000)
    np.testing.assert_allclose(signature(*p[perm].T, 5, max_points=2000), s, atol=1e-6)
    full = signature(*p.T, 5, max_points=None)
    sums = [FEATURE_NAMES.index(n) for n in FEATURE_NAMES if "_sum" in n]
    a, b = s[sums].ravel(), full[sums].ravel()
    assert float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) > 0.995


# -- memory ----------------------------------------------------------------------------------


def test_memory_is_bounded_by_the_chunk_not_the_cloud() -> None:
    p = normalise_cloud(_cloud(6000)).points
    g = grid_gaussians(11)
    tracemalloc.start()
    try:
        fisher_vector(p, g)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # a dense (n, K, 3) float64 intermediate would be 6000 * 1331 * 24 bytes = 183 MiB
    assert peak < 48 * 2**20


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_mirroring_the_cloud_mirrors_the_signature(axis: int) -> None:
    rng = np.random.default_rng(axis)
    pts = rng.normal(size=(400, 3)) * [1.0, 0.5, 0.2] + [0.3, -0.1, 0.8]
    flipped = pts.copy()
    flipped[:, axis] *= -1
    a = signature(*pts.T, 5, max_points=None)
    b = signature(*flipped.T, 5, max_points=None)
    np.testing.assert_allclose(mirror_signature(a, axis), b, atol=1e-6)
    np.testing.assert_array_equal(mirror_signature(mirror_signature(a, axis), axis), a)
    batch = np.stack([a, a])
    np.testing.assert_array_equal(mirror_signature(batch, axis)[1], mirror_signature(a, axis))
