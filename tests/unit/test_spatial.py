"""Tests of scancloud.spatial: the Z-order (Morton) key of ScanCloud points."""

from __future__ import annotations

import numpy as np
import pytest

from scancloud.spatial import morton_key

MAX_CELL = 2**21 - 1


def _reference_key(ix: int, iy: int, iz: int) -> int:
    """Bit-by-bit interleave, x lowest: the definition, one bit at a time."""
    key = 0
    for bit in range(21):
        key |= ((ix >> bit) & 1) << (3 * bit)
        key |= ((iy >> bit) & 1) << (3 * bit + 1)
        key |= ((iz >> bit) & 1) << (3 * bit + 2)
    return key


def _keys(cells: np.ndarray, cell_m: float = 1.0) -> np.ndarray:
    return morton_key((np.asarray(cells, np.float64) + 0.5) * cell_m, (0.0, 0.0, 0.0), cell_m)


def test_doctest_values() -> None:
    xyz = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    got = morton_key(xyz, (0, 0, 0), 1.0)
    assert got.dtype == np.uint64
    np.testing.assert_array_equal(got, [1, 2, 7])


def test_the_first_octants_in_z_order() -> None:
    cells = [[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)]
    np.testing.assert_array_equal(_keys(cells), np.arange(8))
    # next level: cell (2, 0, 0) starts the second block of eight
    np.testing.assert_array_equal(
        _keys([[2, 0, 0], [0, 2, 0], [0, 0, 2], [3, 3, 3]]), [8, 16, 32, 63]
    )


def test_key_matches_bitwise_interleave() -> None:
    rng = np.random.default_rng(0)
    cells = rng.integers(0, MAX_CELL + 1, (200, 3))
    cells[0] = [MAX_CELL, MAX_CELL, MAX_CELL]
    cells[1] = [MAX_CELL, 0, 0]
    cells[2] = [0, 0, MAX_CELL]
    want = [_reference_key(*map(int, c)) for c in cells]
    np.testing.assert_array_equal(_keys(cells), np.array(want, np.uint64))
    assert int(_keys(cells[:1])[0]) == 2**63 - 1


def test_origin_and_cell_size_scale_the_grid() -> None:
    xyz = np.array([[10.25, -4.75, 0.3]])
    # cells: x (10.25 - 10) / 0.25 = 1, y (-4.75 + 5) / 0.25 = 1, depth 0.3 / 0.25 -> 1
    assert morton_key(xyz, (10.0, -5.0, 0.0), 0.25)[0] == 7
    assert morton_key(xyz, (10.0, -5.0, 0.0), 0.5)[0] == 0  # every offset is under one cell
    assert morton_key(xyz, (9.0, -5.0, 0.0), 0.5)[0] == 8  # x 1.25 / 0.5 -> cell 2


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_key_is_monotone_along_each_axis(axis: int) -> None:
    rng = np.random.default_rng(axis)
    for _ in range(5):
        base = rng.integers(0, 1000, 3)
        cells = np.repeat(base[None, :], 300, axis=0)
        cells[:, axis] = np.arange(300)
        keys = _keys(cells)
        assert np.all(keys[1:] > keys[:-1])


def test_points_in_one_cell_share_a_key() -> None:
    xyz = np.array([[0.51, 0.52, 0.53], [0.99, 0.5, 0.999], [0.5, 0.5, 0.5]])
    keys = morton_key(xyz, (0.0, 0.0, 0.0), 0.5)
    assert len(set(keys.tolist())) == 1
    assert keys[0] == 7


def test_coordinates_below_origin_clip_to_cell_zero() -> None:
    xyz = np.array([[-5.0, 1.0, 0.0], [1.0, -0.001, 0.0], [-1.0, -1.0, -1.0], [0.0, 1.0, 0.0]])
    keys = morton_key(xyz, (0.0, 0.0, 0.0), 1.0)
    np.testing.assert_array_equal(keys, [2, 1, 0, 2])


def test_coordinates_beyond_the_grid_clip_to_the_last_cell() -> None:
    xyz = np.array([[1e12, 0.0, 0.0], [float(MAX_CELL) + 0.5, 0.0, 0.0]])
    keys = morton_key(xyz, (0.0, 0.0, 0.0), 1.0)
    want = _reference_key(MAX_CELL, 0, 0)
    np.testing.assert_array_equal(keys, [want, want])


def test_empty_input_gives_empty_keys() -> None:
    keys = morton_key(np.empty((0, 3)), (0.0, 0.0, 0.0), 1.0)
    assert keys.shape == (0,)
    assert keys.dtype == np.uint64


@pytest.mark.parametrize("shape", [(3,), (3, 2), (2, 4), (1, 3, 1)])
def test_wrong_shape_is_refused(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        morton_key(np.zeros(shape), (0.0, 0.0, 0.0), 1.0)


@pytest.mark.parametrize("cell_m", [0.0, -1.0, float("nan")])
def test_non_positive_cell_is_refused(cell_m: float) -> None:
    with pytest.raises(ValueError, match="cell_m"):
        morton_key(np.zeros((1, 3)), (0.0, 0.0, 0.0), cell_m)
