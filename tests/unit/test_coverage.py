"""Tests of scancloud.coverage: the A-scans that first covered their ground."""

import numpy as np
import pytest

from scancloud.coverage import first_coverage, revisit_radius


def lawnmower_positions(nx: int = 21, ny: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """A-scan positions of a lawnmower: lines along x, traces 0.05 m and lines 0.25 m apart."""
    xs, ys = [], []
    for j in range(ny):
        line = np.arange(nx) * 0.05
        xs.append(line if j % 2 == 0 else line[::-1])
        ys.append(np.full(nx, 0.25 * j))
    return np.concatenate(xs), np.concatenate(ys)


def test_a_survey_that_covers_its_ground_once_keeps_every_point() -> None:
    x, y = lawnmower_positions()
    # three picks per A-scan: the points of one A-scan share its position
    px, py = np.repeat(x, 3), np.repeat(y, 3)
    assert first_coverage(px, py, 0.025).all()


def test_a_second_pass_beside_the_first_is_dropped_whole() -> None:
    x, y = lawnmower_positions(nx=11, ny=1)
    again_x, again_y = x[::-1] + 0.01, y + 0.012  # 1.6 cm from the first pass's A-scans
    px = np.concatenate([np.repeat(x, 2), again_x])
    py = np.concatenate([np.repeat(y, 2), again_y])
    keep = first_coverage(px, py, 0.025)
    np.testing.assert_array_equal(keep, np.r_[np.ones(22, bool), np.zeros(11, bool)])
    # a pass 3 cm away covers other ground
    farther = first_coverage(np.r_[x, x], np.r_[y, y + 0.03], 0.025)
    assert farther.all()


def test_the_first_a_scan_over_a_spot_is_kept_not_the_later_one() -> None:
    # the same two A-scans in the other order: the one recorded first stays
    a, b = (0.0, 0.0), (0.01, 0.0)
    far = [(1.0, 0.0), (1.05, 0.0), (1.1, 0.0)]  # sets the spacing: 0.05 m
    for first, second in ((a, b), (b, a)):
        x, y = np.array([first, *far, second]).T
        keep = first_coverage(x, y, 0.025)
        assert keep.tolist() == [True, True, True, True, False]


def test_the_greedy_pass_keeps_an_a_scan_near_a_dropped_one_only() -> None:
    # B is within 2.5 cm of A and dropped; C is within it of B but not of A: kept
    x = np.array([0.0, 0.02, 0.04, 1.0, 1.05, 1.1, 1.15])
    y = np.zeros(7)
    assert first_coverage(x, y, 0.025).tolist() == [True, False, True, True, True, True, True]


def test_a_densely_sampled_line_keeps_its_consecutive_traces() -> None:
    # a field recording at 1 cm: the radius shrinks to half its spacing
    x = np.arange(200) * 0.01
    y = np.zeros(200)
    assert revisit_radius(np.stack([x, y], 1), 0.025) == pytest.approx(0.005)
    assert first_coverage(x, y, 0.025).all()
    # driven back along itself 2 mm to the side, the second pass is dropped
    keep = first_coverage(np.r_[x, x[::-1]], np.r_[y, y + 0.002], 0.025)
    np.testing.assert_array_equal(keep, np.r_[np.ones(200, bool), np.zeros(200, bool)])


def test_tiny_clouds_and_bad_input() -> None:
    assert first_coverage([], [], 0.025).shape == (0,)
    assert first_coverage([0.3], [0.2], 0.025).tolist() == [True]
    assert revisit_radius(np.zeros((1, 2)), 0.025) == 0.025
    with pytest.raises(ValueError, match="one shape"):
        first_coverage([0.0, 1.0], [0.0], 0.025)
    with pytest.raises(ValueError, match="radius_m must be > 0"):
        first_coverage([0.0], [0.0], 0.0)
