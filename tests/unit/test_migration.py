"""Tests of scancloud.migration: hyperbolas of exact point and line reflectors focus back."""

import numpy as np
import pytest

from scancloud.migration import MigrationConfig, focus_points, migrate


def _grid(x_lines: np.ndarray, y_lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    gx, gy = np.meshgrid(x_lines, y_lines, indexing="ij")
    return gx.ravel(), gy.ravel()


def test_point_reflector_focuses_at_its_position_and_depth() -> None:
    # zero-offset picks of a point at (1.0, 1.0, 0.5) on a 5 cm x 25 cm lawnmower
    x, y = _grid(np.arange(0.2, 1.81, 0.05), np.arange(0.25, 1.76, 0.25))
    d = np.sqrt(0.5**2 + (x - 1.0) ** 2 + (y - 1.0) ** 2)
    img = migrate(x, y, d, np.ones_like(x))
    assert img is not None
    ix, iy, iz = np.unravel_index(np.argmax(img.image), img.image.shape)
    assert img.origin_m[0] + ix * img.cell_m == pytest.approx(1.0, abs=1e-9)
    assert img.origin_m[1] + iy * img.cell_m == pytest.approx(1.0, abs=1e-9)
    assert iz * img.dz_m == pytest.approx(0.5, abs=img.dz_m)


def test_total_weight_is_the_amplitude_times_the_cells_each_pick_reaches() -> None:
    # one pick deeper than the aperture reaches every aperture cell inside the grid
    cfg = MigrationConfig(cell_m=0.1, aperture_m=0.2, pad_m=0.5)
    img = migrate([0.0], [0.0], [1.0], [2.5], cfg)
    assert img is not None
    # cells with |offset| <= 0.2 m on a 0.1 m grid: 13 (a digital disc of radius 2)
    assert img.image.sum() == pytest.approx(2.5 * 13)
    # a pick shallower than a cell's distance does not reach it: depth 0.1 m reaches 5 cells
    img = migrate([0.0], [0.0], [0.1 + 1e-9], [1.0], cfg)
    assert img is not None and img.image.sum() == pytest.approx(5.0)


def test_pipe_focuses_to_a_line_along_its_axis() -> None:
    # a pipe along y at x = 1.0, depth 0.4: the pick depth depends on the distance to the axis
    x, y = _grid(np.arange(0.2, 1.81, 0.05), np.arange(0.25, 2.76, 0.25))
    d = np.sqrt(0.4**2 + (x - 1.0) ** 2)
    pts, w = focus_points(x, y, d, np.ones_like(x), MigrationConfig(focus_share=0.6))
    assert pts.shape[1] == 3 and w.shape == (pts.shape[0],)
    assert np.all((w >= 0.6) & (w <= 1.0)) and w.max() == pytest.approx(1.0)
    assert np.all(np.abs(pts[:, 0] - 1.0) <= 0.05 + 1e-9)  # on the axis, within a cell
    assert np.ptp(pts[:, 1]) >= 1.5  # and along it
    # point-reflector isochrons of a line meet at its depth and also just above it, so the
    # depth of the plan maximum may sit one bin shallow
    assert 0.4 - 0.03 <= np.median(pts[:, 2]) <= 0.4 + 0.01


def test_empty_input_and_invariance_to_order() -> None:
    assert migrate([], [], [], []) is None
    pts, w = focus_points([], [], [], [])
    assert pts.shape == (0, 3) and w.shape == (0,)
    rng = np.random.default_rng(0)
    x, y, d, a = (
        rng.uniform(0, 1, 40),
        rng.uniform(0, 1, 40),
        rng.uniform(0.3, 1, 40),
        rng.random(40),
    )
    p = rng.permutation(40)
    one, two = migrate(x, y, d, a), migrate(x[p], y[p], d[p], a[p])
    assert one is not None and two is not None
    np.testing.assert_allclose(one.image, two.image, rtol=1e-12, atol=1e-12)


def test_max_points_keeps_the_strongest() -> None:
    cfg = MigrationConfig(max_points=1, aperture_m=0.05)
    img = migrate([0.0, 5.0], [0.0, 0.0], [0.5, 0.5], [1.0, 3.0], cfg)
    assert img is not None and img.image.sum() == pytest.approx(3.0 * 5)


@pytest.mark.parametrize(
    "kw",
    [
        {"cell_m": 0.0},
        {"dz_m": -1.0},
        {"aperture_m": 0.0},
        {"focus_share": 0.0},
        {"focus_share": 1.5},
        {"max_points": 0},
    ],
)
def test_config_rejects_bad_values(kw: dict) -> None:
    with pytest.raises(ValueError, match=next(iter(kw))):
        MigrationConfig(**kw)
