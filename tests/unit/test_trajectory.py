"""Tests of scancloud.trajectory: the boustrophedon (lawnmower) survey."""

import numpy as np
import pytest

from scancloud.scene import Area
from scancloud.trajectory import Trajectory, lawnmower

AREA = Area(0.0, 4.0, 0.0, 4.0)


def test_lawnmower_grid_and_length() -> None:
    traj = lawnmower(AREA, line_spacing_m=0.5, trace_spacing_m=0.1)
    assert len(traj) == 9 * 41
    assert traj.x_m.dtype == traj.y_m.dtype == traj.heading_rad.dtype == np.float64
    np.testing.assert_allclose(np.unique(traj.y_m), np.arange(9) * 0.5, atol=1e-12)


def test_lawnmower_covers_the_area() -> None:
    traj = lawnmower(AREA, line_spacing_m=0.5, trace_spacing_m=0.1)
    assert traj.x_m.min() == pytest.approx(0.0)
    assert traj.x_m.max() == pytest.approx(4.0)
    assert traj.y_m.min() == pytest.approx(0.0)
    assert traj.y_m.max() == pytest.approx(4.0)


def test_lines_run_along_x_with_exact_spacing_and_alternate() -> None:
    traj = lawnmower(AREA, line_spacing_m=1.0, trace_spacing_m=0.25)
    x = traj.x_m.reshape(5, 17)
    y = traj.y_m.reshape(5, 17)
    heading = traj.heading_rad.reshape(5, 17)
    assert np.all(y == y[:, :1])
    np.testing.assert_allclose(np.diff(x, axis=1), 0.25 * np.cos(heading[:, 1:]), atol=1e-12)
    np.testing.assert_array_equal(heading[:, 0], [0.0, np.pi, 0.0, np.pi, 0.0])
    assert np.all(heading == heading[:, :1])
    # the cart turns at the end of a line: next line starts where the last one ended
    np.testing.assert_allclose(x[1:, 0], x[:-1, -1], atol=1e-12)


def test_spacing_that_does_not_divide_the_area() -> None:
    traj = lawnmower(Area(0.0, 1.0, 0.0, 1.0), line_spacing_m=0.6, trace_spacing_m=0.3)
    np.testing.assert_allclose(traj.x_m, [0.0, 0.3, 0.6, 0.9, 0.9, 0.6, 0.3, 0.0])
    np.testing.assert_allclose(traj.y_m, [0.0] * 4 + [0.6] * 4)


def test_margin_keeps_the_cart_inside() -> None:
    traj = lawnmower(AREA, line_spacing_m=0.5, trace_spacing_m=0.1, margin_m=0.25)
    for v in (traj.x_m, traj.y_m):
        assert v.min() == pytest.approx(0.25)
        assert v.max() <= 3.75 + 1e-12


def test_single_line_when_spacing_exceeds_the_area() -> None:
    traj = lawnmower(AREA, line_spacing_m=10.0, trace_spacing_m=1.0)
    np.testing.assert_array_equal(traj.y_m, np.zeros(5))
    np.testing.assert_array_equal(traj.heading_rad, np.zeros(5))


@pytest.mark.parametrize(
    ("line", "trace", "margin"), [(0.0, 0.1, 0.0), (0.5, -0.1, 0.0), (0.5, 0.1, 2.5)]
)
def test_invalid_arguments_are_rejected(line: float, trace: float, margin: float) -> None:
    with pytest.raises(ValueError):
        lawnmower(AREA, line, trace, margin)


def test_trajectory_rejects_mismatched_arrays() -> None:
    with pytest.raises(ValueError, match="same length"):
        Trajectory(np.zeros(3), np.zeros(2), np.zeros(3))
