"""Tests of scancloud.roi: Renyi entropy, profiles, Otsu, voxels, alpha shape, r_roi, find_roi."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from scancloud.roi import (
    RoiConfig,
    RoiResult,
    alpha_shape_volume,
    entropy_profiles,
    find_roi,
    grid_geometry,
    occupied_voxels,
    otsu_thresholds,
    r_roi,
    renyi_entropy,
    singular_slices,
    slice_entropy_profiles,
    voxel_energy,
    voxel_index,
)

ALPHAS = [0.0, 0.5, 1.0, 2.0, 3.0, 7.5, math.inf]

# -- Renyi entropy ---------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("n", [1, 2, 7, 100, 4096])
def test_entropy_of_uniform_is_log_n(alpha: float, n: int) -> None:
    h = renyi_entropy(np.full(n, 0.25), alpha)
    assert isinstance(h, float)
    assert h == pytest.approx(math.log(n), rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_entropy_of_a_delta_is_zero(alpha: float) -> None:
    p = np.zeros(9)
    p[4] = 3.0
    assert renyi_entropy(p, alpha) == 0.0


@pytest.mark.parametrize("alpha", ALPHAS)
def test_entropy_ignores_zeros_and_scale(alpha: float) -> None:
    rng = np.random.default_rng(1)
    p = rng.random(12)
    padded = np.concatenate([p, np.zeros(5)])
    assert renyi_entropy(padded, alpha) == pytest.approx(renyi_entropy(p, alpha), rel=1e-12)
    assert renyi_entropy(1e-9 * p, alpha) == pytest.approx(renyi_entropy(p, alpha), rel=1e-12)


def test_shannon_matches_the_definition() -> None:
    p = np.array([0.5, 0.25, 0.125, 0.125])
    assert renyi_entropy(p, 1.0) == pytest.approx(-np.sum(p * np.log(p)), rel=1e-14)
    assert renyi_entropy(p, 2.0) == pytest.approx(-np.log(np.sum(p**2)), rel=1e-14)
    assert renyi_entropy(p, math.inf) == pytest.approx(-np.log(0.5), rel=1e-14)
    assert renyi_entropy(p, 0.0) == pytest.approx(np.log(4), rel=1e-14)


def test_renyi_is_non_increasing_in_alpha() -> None:
    rng = np.random.default_rng(2)
    p = rng.random((50, 30)) ** 3
    p[rng.random(p.shape) < 0.3] = 0.0
    p[:, 0] += 1e-3  # no all-zero row
    alphas = [0.0, 0.2, 0.5, 0.9, 1.0, 1.1, 2.0, 3.0, 5.0, 20.0, math.inf]
    h = np.stack([renyi_entropy(p, a, axis=1) for a in alphas])
    assert h.shape == (len(alphas), 50)
    assert np.all(np.diff(h, axis=0) <= 1e-12)
    assert np.all(h >= 0)


def test_renyi_along_an_axis_and_of_zero_weights() -> None:
    p = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    h = renyi_entropy(p, 2.0, axis=1)
    assert h[0] == pytest.approx(math.log(2))
    assert math.isnan(h[1])
    assert h[2] == pytest.approx(math.log(4))
    assert renyi_entropy(p.T, 2.0, axis=0) == pytest.approx(h, nan_ok=True)
    assert math.isnan(renyi_entropy(np.zeros(3), 1.0))
    assert math.isnan(renyi_entropy(np.zeros(0), 2.0))


def test_renyi_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="non-negative"):
        renyi_entropy(np.array([0.5, -0.1]), 2.0)
    with pytest.raises(ValueError, match="alpha"):
        renyi_entropy(np.ones(3), -1.0)


# -- voxels and profiles ---------------------------------------------------------------------


def test_voxel_energy_on_a_hand_example() -> None:
    x = np.array([0.5, 0.2, 1.5, 1.99])
    y = np.array([0.5, 0.7, 0.5, 1.2])
    d = np.array([0.5, 0.1, 1.5, 0.0])
    a = np.array([1.0, 2.0, 3.0, 0.5])
    grid, idx = voxel_energy(x, y, d, a, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (2, 2, 2))
    assert grid.dtype == np.float64
    assert grid.shape == (2, 2, 2)
    np.testing.assert_array_equal(idx, [[0, 0, 0], [0, 0, 0], [1, 0, 1], [1, 1, 0]])
    expected = np.zeros((2, 2, 2))
    expected[0, 0, 0] = 1.0 + 4.0
    expected[1, 0, 1] = 9.0
    expected[1, 1, 0] = 0.25
    np.testing.assert_array_equal(grid, expected)


def test_voxel_index_clips_points_outside_the_grid() -> None:
    idx = voxel_index(
        np.array([-1.0, 5.0]),
        np.array([0.0, 0.0]),
        np.array([0.0, 9.0]),
        (0, 0, 0),
        (1, 1, 1),
        (3, 2, 4),
    )
    np.testing.assert_array_equal(idx, [[0, 0, 0], [2, 0, 3]])


def test_voxel_energy_conserves_energy_and_covers_the_points() -> None:
    rng = np.random.default_rng(3)
    n = 5000
    x, y = rng.uniform(-3, 2, n), rng.uniform(10, 11, n)
    d = rng.uniform(0, 1.5, n)
    a = rng.uniform(0.01, 1, n)
    origin, voxel, shape = grid_geometry(x, y, d, (0.05, 0.05, 0.025))
    assert voxel == (0.05, 0.05, 0.025)
    grid, idx = voxel_energy(x, y, d, a, origin, voxel, shape)
    assert grid.sum() == pytest.approx(np.sum(a**2), rel=1e-12)
    raw = np.floor((np.column_stack([x, y, d]) - origin) / voxel)
    np.testing.assert_array_equal(idx, raw)  # no point needed clipping
    assert np.all(idx.max(axis=0) < shape)
    cells, energy, inverse = occupied_voxels(idx, shape, a**2)
    np.testing.assert_array_equal(cells, np.argwhere(grid > 0))
    np.testing.assert_allclose(energy, grid[grid > 0], rtol=1e-12)
    np.testing.assert_array_equal(cells[inverse], idx)


def test_grid_geometry_coarsens_to_max_voxels() -> None:
    x = np.array([0.0, 10.0])
    origin, voxel, shape = grid_geometry(x, x, x, (0.1, 0.1, 0.05), max_voxels=1000)
    assert origin == (0.0, 0.0, 0.0)
    assert math.prod(shape) <= 1000
    assert voxel[0] == pytest.approx(voxel[1]) == pytest.approx(2 * voxel[2])
    assert voxel[0] > 0.1


def test_entropy_profiles_match_renyi_per_slice() -> None:
    rng = np.random.default_rng(4)
    grid = rng.random((6, 5, 7)) ** 4
    grid[rng.random(grid.shape) < 0.4] = 0.0
    for alpha in ALPHAS:
        profiles = entropy_profiles(grid, alpha, 0.0)
        for axis, prof in enumerate(profiles):
            assert prof.dtype == np.float64
            assert prof.shape == (grid.shape[axis],)
            slices = np.moveaxis(grid, axis, 0)
            ref = [renyi_entropy(s.ravel(), alpha) for s in slices]
            np.testing.assert_allclose(prof, ref, rtol=1e-12, atol=1e-13)
        cells = np.argwhere(grid > 0)
        sparse = slice_entropy_profiles(cells, grid[grid > 0], grid.shape, alpha, 0.0)
        for p, q in zip(profiles, sparse, strict=True):
            np.testing.assert_array_equal(p, q)


def test_entropy_profiles_exclude_weak_and_empty_slices() -> None:
    grid = np.zeros((4, 2, 2))
    grid[0] = 1.0  # energy 4, uniform over 4 voxels
    grid[1, 0, 0] = 1.0  # energy 1, a delta
    grid[2, 0, 0] = 0.01  # energy 0.01: below 5 % of the mean 1.67
    hx, hy, hz = entropy_profiles(grid, 2.0, 0.05)
    assert hx[0] == pytest.approx(math.log(4))
    assert hx[1] == 0.0
    assert math.isnan(hx[2])  # too weak
    assert math.isnan(hx[3])  # empty
    assert np.all(np.isfinite(hy)) and np.all(np.isfinite(hz))
    hx0, _, _ = entropy_profiles(grid, 2.0, 0.0)
    assert hx0[2] == 0.0 and math.isnan(hx0[3])
    empty = entropy_profiles(np.zeros((3, 1, 2)), 2.0, 0.05)
    assert [p.shape for p in empty] == [(3,), (1,), (2,)]
    assert all(np.isnan(p).all() for p in empty)


# -- Otsu and index sets ---------------------------------------------------------------------


def test_otsu_separates_three_clusters() -> None:
    rng = np.random.default_rng(5)
    a, b, c = rng.normal(1.0, 0.05, 6), rng.normal(3.0, 0.05, 10), rng.normal(6.0, 0.05, 60)
    profile = rng.permutation(np.concatenate([a, b, c, [np.nan, np.nan]]))
    t_low, t_high = otsu_thresholds(profile)
    assert a.max() < t_low < b.min()
    assert b.max() < t_high < c.min()


def test_otsu_puts_a_threshold_between_two_clusters() -> None:
    rng = np.random.default_rng(6)
    low, high = rng.normal(2.0, 0.3, 5), rng.normal(6.4, 0.05, 75)
    t_low, t_high = otsu_thresholds(np.concatenate([high, low]))
    assert t_low <= t_high
    gap = (low.max(), high.min())
    assert any(gap[0] < t < gap[1] for t in (t_low, t_high))
    # with the transition grown from the singular seeds, the low cluster is whole
    members = singular_slices(np.concatenate([high[:40], low, high[40:]]), t_low, t_high)
    np.testing.assert_array_equal(np.flatnonzero(members), np.arange(40, 45))


def test_otsu_thresholds_fall_between_values() -> None:
    t_low, t_high = otsu_thresholds(np.array([1.0, 2.0, 3.0]))
    assert (t_low, t_high) == (1.5, 2.5)


@pytest.mark.parametrize(
    ("profile", "expected"),
    [
        (np.array([]), (math.nan, math.nan)),
        (np.array([np.nan, np.inf, np.nan]), (math.nan, math.nan)),
        (np.array([2.5, 2.5, np.nan, 2.5]), (2.5, 2.5)),
        (np.array([1.0, 3.0, 1.0, np.nan, 3.0]), (2.0, 2.0)),
        (np.array([0.0, 1e-15, 1.0, 1.0]), (0.5, 0.5)),  # 3 values in 2 of 256 bins
    ],
)
def test_otsu_fallback_for_degenerate_profiles(
    profile: np.ndarray, expected: tuple[float, float]
) -> None:
    t = otsu_thresholds(profile)
    assert t == pytest.approx(expected, nan_ok=True)


def test_singular_slices_hysteresis() -> None:
    p = np.array([5.0, 3.0, 1.0, 3.0, 5.0, 3.0, 1.0, np.nan, 3.0])
    np.testing.assert_array_equal(
        singular_slices(p, 2.0, 4.0), [0, 1, 1, 1, 0, 1, 1, 0, 0]
    )  # the NaN slice breaks the run: slice 8 has no seed
    np.testing.assert_array_equal(singular_slices(p, 2.0, 2.0), p <= 2.0)
    assert singular_slices(p, math.nan, math.nan).sum() == 0
    assert singular_slices(np.array([]), 1.0, 2.0).shape == (0,)


# -- alpha shape -----------------------------------------------------------------------------

CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)


def test_alpha_shape_of_the_unit_corner_tetrahedron() -> None:
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    assert alpha_shape_volume(tet, math.inf) == pytest.approx(1 / 6, rel=1e-14)
    # its circumradius is sqrt(3) / 2
    assert alpha_shape_volume(tet, 0.87) == pytest.approx(1 / 6, rel=1e-14)
    assert alpha_shape_volume(tet, 0.86) == 0.0


def test_alpha_shape_of_the_unit_cube() -> None:
    assert alpha_shape_volume(CUBE, math.inf) == pytest.approx(1.0, rel=1e-12)
    assert alpha_shape_volume(CUBE + np.array([5.0, -2.0, 0.3]), 1.0) == pytest.approx(
        1.0, rel=1e-12
    )


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_alpha_shape_with_infinite_alpha_is_the_convex_hull(seed: int) -> None:
    pts = np.random.default_rng(seed).normal(size=(300, 3)) * [1.0, 0.5, 0.2]
    assert alpha_shape_volume(pts, math.inf) == pytest.approx(ConvexHull(pts).volume, rel=1e-10)


def test_small_alpha_removes_big_tetrahedra() -> None:
    two = np.vstack([CUBE, CUBE + np.array([10.0, 0.0, 0.0])])
    hull = ConvexHull(two).volume
    assert alpha_shape_volume(two, math.inf) == pytest.approx(hull, rel=1e-12)
    assert hull == pytest.approx(11.0)
    assert alpha_shape_volume(two, 1.0) == pytest.approx(2.0, rel=1e-12)
    rng = np.random.default_rng(10)
    pts = rng.random((400, 3))
    volumes = [alpha_shape_volume(pts, a) for a in (0.05, 0.1, 0.2, 0.5, math.inf)]
    assert np.all(np.diff(volumes) >= 0)
    assert volumes[0] < volumes[-1]


def test_alpha_shape_of_degenerate_input_is_zero() -> None:
    assert alpha_shape_volume(np.zeros((0, 3)), math.inf) == 0.0
    assert alpha_shape_volume(CUBE[:3], math.inf) == 0.0
    flat = np.random.default_rng(11).random((50, 3))
    flat[:, 2] = 0.7
    assert alpha_shape_volume(flat, math.inf) == 0.0
    assert alpha_shape_volume(np.ones((10, 3)), math.inf) == 0.0
    with pytest.raises(ValueError, match="shape"):
        alpha_shape_volume(np.zeros((4, 2)), 1.0)


NEARLY_FLAT = np.array(
    [
        [1.9930389165878302, 2.050077497784046, 0.7489044620849817],
        [1.9930389165878295, 2.0672108182319477, 0.7718437939646761],
        [1.9930389165878295, 2.0311050828637507, 0.9451393906291714],
        [1.9930389165878322, 2.031747694824757, 0.9745899632591012],
        [1.9930389165878297, 2.0267795455061037, 1.0086463318408014],
        [1.9930389165878295, 2.078378307798917, 1.1387078279819876],
        [1.99303891658783, 2.2304934745171465, 0.753731493647414],
        [1.9930389165878348, 2.2177630523567986, 0.7849724896791936],
        [1.99303891658783, 2.2302293732998053, 0.8165683535733499],
        [1.9930389165878302, 2.18787919182406, 0.8983949260445137],
        [1.9930389165878375, 2.1504919428376303, 0.9362323657497289],
        [1.9930389165878322, 2.151118087931089, 0.969997728900741],
        [1.99303891658783, 2.229657343938356, 1.0913095714000105],
        [1.9930389165878297, 2.191472278189976, 1.1124840716557403],
    ]
)
"""A B-scan's points from one survey line (x equal to 1e-15), recorded by an environment
episode: Qhull's triangulation of them keeps simplices on its point at infinity."""


def test_alpha_shape_of_nearly_flat_points_ignores_qhulls_point_at_infinity() -> None:
    # SciPy 1.17's Qhull returns 3 of its 18 tetrahedra on index 14, out of the points' range
    assert alpha_shape_volume(NEARLY_FLAT, 0.15) == pytest.approx(0.0, abs=1e-12)
    assert alpha_shape_volume(NEARLY_FLAT, math.inf) == pytest.approx(0.0, abs=1e-12)


# -- r_roi -----------------------------------------------------------------------------------


def test_r_roi() -> None:
    assert r_roi(0.0, 2.0, 0.02) == 0.0
    assert r_roi(0.02, 2.0, 0.02) == pytest.approx(1.0)
    assert r_roi(math.inf, 2.0, 0.02) == 2.0
    v = np.logspace(-8, 4, 200)
    r = np.array([r_roi(float(vi), 1.5, 0.02) for vi in v])
    assert np.all(np.diff(r) > 0)
    assert np.all((r > 0) & (r < 1.5))
    # the paper's sigmoid on ln(V / V_ref)
    assert r_roi(0.005, 1.0, 0.02) == pytest.approx(1 / (1 + math.exp(-math.log(0.25))))
    with pytest.raises(ValueError):
        r_roi(-1.0, 1.0, 0.02)


# -- find_roi --------------------------------------------------------------------------------


def _blob_in_clutter(
    n_clutter: int, n_blob: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weak uniform clutter over 4 x 4 x 2 m and a bright ball of radius 0.08 m.

    From about 3000 clutter points on, every slice holds more clutter voxels than the ball
    crosses, the regime in which the entropy profiles can tell the ball from the clutter.
    """
    rng = np.random.default_rng(seed)
    clutter = rng.uniform(0, 1, (n_clutter, 3)) * [4.0, 4.0, 2.0]
    direction = rng.normal(size=(n_blob, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    centre = np.array([2.3, 1.7, 0.8])
    blob = centre + direction * 0.08 * rng.uniform(0, 1, (n_blob, 1)) ** (1 / 3)
    xyz = np.vstack([clutter, blob])
    amp = np.concatenate([rng.uniform(0.02, 0.2, n_clutter), rng.uniform(0.6, 1.0, n_blob)])
    truth = np.r_[np.zeros(n_clutter, bool), np.ones(n_blob, bool)]
    order = rng.permutation(xyz.shape[0])
    return xyz[order], amp[order], truth[order], centre


@pytest.mark.parametrize(("n_clutter", "n_blob"), [(3000, 300), (9000, 1000), (20000, 500)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_find_roi_finds_a_bright_blob_in_clutter(n_clutter: int, n_blob: int, seed: int) -> None:
    xyz, amp, truth, centre = _blob_in_clutter(n_clutter, n_blob, seed)
    res = find_roi(xyz[:, 0], xyz[:, 1], xyz[:, 2], amp)
    mask = res.point_mask
    assert mask.shape == truth.shape and mask.dtype == bool
    hits = np.count_nonzero(mask & truth)
    assert hits / truth.sum() >= 0.9  # recall
    assert hits / mask.sum() >= 0.7  # precision
    assert res.box is not None
    lo, hi = np.array(res.box[0]), np.array(res.box[1])
    assert np.all(lo <= centre) and np.all(centre <= hi)
    blob = xyz[truth]
    inside = np.all((blob >= lo) & (blob <= hi), axis=1)
    assert inside.mean() >= 0.9
    assert res.n_points == xyz.shape[0] and res.n_roi_points == mask.sum()
    assert 0 < res.volume_m3 < 4 * 4 * 2
    assert res.r_roi == pytest.approx(r_roi(res.volume_m3, 1.0, 0.02))
    # the RoI voxels are the occupied voxels of the RoI points, all inside Eq. 8's set
    idx = voxel_index(*xyz.T, res.origin_m, res.voxel_m, res.shape)
    np.testing.assert_array_equal(np.unique(idx[mask], axis=0), res.roi_voxels)
    assert res.voxel_mask()[tuple(res.roi_voxels.T)].all()
    for axis, s in enumerate(res.index_sets):
        assert np.isin(res.roi_voxels[:, axis], s).all()


def test_find_roi_to_dict_is_json_ready() -> None:
    xyz, amp, _, _ = _blob_in_clutter(3000, 300, 12)
    res = find_roi(xyz[:, 0], xyz[:, 1], xyz[:, 2], amp)
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["n_points"] == 3300
    assert d["n_roi_points"] == res.n_roi_points
    assert d["box"]["min"] == pytest.approx(list(res.box[0]))
    assert set(d["entropies"]) == {"x", "y", "depth"}
    assert len(d["entropies"]["depth"]) == res.shape[2]
    assert None in d["entropies"]["x"] or np.isfinite(res.profiles[0]).all()
    assert d["thresholds"]["y"] == pytest.approx(list(res.thresholds[1]))
    assert d["volume_m3"] == res.volume_m3 and d["r_roi"] == res.r_roi


def test_strict_singular_class_is_a_subset_of_the_grown_one() -> None:
    xyz, amp, _, _ = _blob_in_clutter(9000, 1000, 13)
    grown = find_roi(*xyz.T, amp)
    strict = find_roi(*xyz.T, amp, RoiConfig(grow_transition=False))
    assert np.all(strict.point_mask <= grown.point_mask)
    for s, g in zip(strict.index_sets, grown.index_sets, strict=True):
        assert np.isin(s, g).all()


def test_find_roi_thins_large_rois_to_max_hull_points() -> None:
    xyz, amp, _, _ = _blob_in_clutter(5000, 2000, 14)
    fine = (0.05, 0.05, 0.025)  # many RoI voxels, so the cap bites
    full = find_roi(*xyz.T, amp, RoiConfig(voxel_m=fine))
    capped = find_roi(*xyz.T, amp, RoiConfig(voxel_m=fine, max_hull_points=16))
    np.testing.assert_array_equal(full.point_mask, capped.point_mask)
    assert full.roi_voxels.shape[0] > 16
    assert 0 < capped.volume_m3 < 10 * full.volume_m3


def _assert_valid(res: RoiResult, n: int) -> None:
    assert res.n_points == n
    assert res.point_mask.shape == (n,)
    assert (res.box is None) == (res.n_roi_points == 0)
    assert res.volume_m3 >= 0 and 0 <= res.r_roi < 1
    json.dumps(res.to_dict(), allow_nan=False)


def test_find_roi_of_an_empty_cloud() -> None:
    empty = np.empty(0)
    res = find_roi(empty, empty, empty, empty)
    _assert_valid(res, 0)
    assert res.box is None and res.empty
    assert res.volume_m3 == 0.0 and res.r_roi == 0.0
    assert res.to_dict()["box"] is None
    assert res.to_dict()["thresholds"]["x"] == [None, None]


@pytest.mark.parametrize("n", [1, 2, 4, 50, 20000])
def test_find_roi_of_clutter_alone_is_valid(n: int) -> None:
    rng = np.random.default_rng(15 + n)
    xyz = rng.uniform(0, 1, (n, 3)) * [3.0, 3.0, 1.5]
    _assert_valid(find_roi(*xyz.T, rng.uniform(0.02, 0.2, n)), n)


def test_find_roi_of_degenerate_clouds_is_valid() -> None:
    ones = np.ones(30)
    res = find_roi(ones, ones, ones, ones)  # one voxel
    _assert_valid(res, 30)
    assert res.box == ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert res.volume_m3 == 0.0
    t = np.linspace(0, 2, 40)
    _assert_valid(find_roi(t, 2 * t, 0.5 * t, ones[:1].repeat(40)), 40)  # a line
    _assert_valid(find_roi(t, 0 * t, 0 * t, np.zeros(40)), 40)  # no energy at all


def test_find_roi_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="length"):
        find_roi(np.zeros(3), np.zeros(3), np.zeros(2), np.ones(3))
    with pytest.raises(ValueError, match="finite"):
        find_roi(np.array([np.nan]), np.zeros(1), np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match="amplitude"):
        find_roi(np.zeros(1), np.zeros(1), np.zeros(1), -np.ones(1))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"voxel_m": (0.05, 0.0, 0.025)},
        {"voxel_m": (0.05, 0.05)},
        {"alpha_renyi": -1.0},
        {"min_slice_energy": 1.0},
        {"alpha_shape_m": 0.0},
        {"volume_ref_m3": 0.0},
        {"kappa": -1.0},
        {"max_hull_points": 3},
        {"max_voxels": 0},
    ],
)
def test_roi_config_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        RoiConfig(**kwargs)
