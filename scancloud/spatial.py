"""Spatial keys that keep nearby ScanCloud points near each other in storage."""

from __future__ import annotations

import numpy as np

_BITS = 21  # 3 x 21 bits fit one uint64


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """Insert two zero bits between the low 21 bits of each value (uint64)."""
    v = v & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    return (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)


def morton_key(
    xyz_m: np.ndarray, origin_m: tuple[float, float, float], cell_m: float
) -> np.ndarray:
    """Z-order (Morton) key of points on a cubic grid.

    Parameters
    ----------
    xyz_m : numpy.ndarray
        float (n, 3), x, y and depth in metres.
    origin_m : tuple of float
        Grid origin (x, y, depth), metres; coordinates below it clip to cell 0.
    cell_m : float
        Edge of a grid cell, metres (> 0).

    Returns
    -------
    numpy.ndarray
        uint64 (n,), the bits of the three cell indices interleaved (x lowest); cell indices
        clip to ``[0, 2**21 - 1]``.

    Notes
    -----
    Sorting by this key orders points along a Z-shaped space-filling curve, so a box query
    touches few storage blocks.

    Examples
    --------
    >>> morton_key(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]]), (0, 0, 0), 1.0)
    array([1, 2, 7], dtype=uint64)
    """
    xyz = np.asarray(xyz_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"xyz_m must have shape (n, 3), got {xyz.shape}")
    if not cell_m > 0:
        raise ValueError(f"cell_m must be > 0, got {cell_m}")
    cells = np.floor((xyz - np.asarray(origin_m, dtype=np.float64)) / cell_m)
    cells = np.clip(cells, 0, 2**_BITS - 1).astype(np.uint64)
    return (
        _spread_bits(cells[:, 0])
        | (_spread_bits(cells[:, 1]) << np.uint64(1))
        | (_spread_bits(cells[:, 2]) << np.uint64(2))
    )
