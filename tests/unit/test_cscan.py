"""Depth slices: max |amplitude| per plan cell over a half-open depth window."""

from __future__ import annotations

import numpy as np
import pytest

from scancloud.cscan import depth_slice


def test_max_abs_amplitude_per_cell_on_tiny_exact_input() -> None:
    # cell 1 m from (0, 0); the window [1, 2) m keeps all but the last two points
    x = [0.2, 0.7, 1.5, 0.5, 1.9, 0.1]
    y = [0.1, 0.9, 0.5, 2.5, 0.0, 0.1]
    depth = [1.0, 1.9, 1.0, 1.5, 2.0, 0.99]
    amp = [1.0, -3.0, 2.0, 0.5, 9.0, 9.0]
    s = depth_slice(x, y, depth, amp, depth_from_m=1.0, depth_to_m=2.0, cell_m=1.0)
    assert s.origin_m == (0.0, 0.0) and s.cell_m == 1.0
    np.testing.assert_array_equal(s.amplitude_max, [[3.0, np.nan, 0.5], [2.0, np.nan, np.nan]])
    np.testing.assert_array_equal(s.counts, [[2, 0, 1], [1, 0, 0]])
    assert s.n_points == 4


def test_default_origin_snaps_to_cells_and_a_given_grid_drops_outside_points() -> None:
    x, y = np.array([10.26, 10.74]), np.array([-3.31, -3.05])
    s = depth_slice(x, y, [0.5, 0.5], [1.0, 2.0], 0.0, 1.0, cell_m=0.25)
    assert s.origin_m == pytest.approx((10.25, -3.5))
    np.testing.assert_array_equal(s.amplitude_max, [[1.0, np.nan], [np.nan, 2.0]])
    given = depth_slice(x, y, [0.5, 0.5], [1.0, 2.0], 0.0, 1.0, 0.25, (10.5, -3.5), (2, 2))
    assert given.amplitude_max.shape == (2, 2) and given.n_points == 1
    assert given.amplitude_max[0, 1] == 2.0


def test_every_point_of_the_window_is_on_the_default_grid() -> None:
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-5, 5, 500), rng.uniform(0.3, 0.9, 500)
    d, a = rng.uniform(0, 2, 500), rng.normal(size=500)
    s = depth_slice(x, y, d, a, 0.5, 1.5, cell_m=0.1)
    inside = (d >= 0.5) & (d < 1.5)
    assert s.n_points == inside.sum()
    assert np.nanmax(s.amplitude_max) == np.abs(a[inside]).max()


def test_empty_window_and_bad_arguments() -> None:
    s = depth_slice([1.0], [1.0], [5.0], [1.0], 0.0, 1.0, cell_m=0.5)
    assert s.amplitude_max.shape == (0, 0) and s.n_points == 0
    with pytest.raises(ValueError, match="cell_m"):
        depth_slice([1.0], [1.0], [0.5], [1.0], 0.0, 1.0, cell_m=0.0)
    with pytest.raises(ValueError, match="depth_to_m"):
        depth_slice([1.0], [1.0], [0.5], [1.0], 1.0, 1.0, cell_m=0.5)
    with pytest.raises(ValueError, match="length"):
        depth_slice([1.0, 2.0], [1.0], [0.5], [1.0], 0.0, 1.0, cell_m=0.5)
