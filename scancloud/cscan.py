"""Depth slices (C-scans) of a ScanCloud: point amplitudes gridded in plan over a depth window."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DepthSlice:
    """Max |amplitude| per plan cell of the points in a depth window.

    Attributes
    ----------
    amplitude_max : numpy.ndarray
        float64 (nx, ny): the largest ``|amplitude|`` of the points in each cell; NaN for a
        cell without a point. Index ``[i, j]`` is the cell ``[x0 + i cell, x0 + (i + 1) cell)
        x [y0 + j cell, y0 + (j + 1) cell)``.
    counts : numpy.ndarray
        int64 (nx, ny), points in each cell.
    origin_m : tuple of float
        ``(x0, y0)``, the lower-left corner of cell ``[0, 0]``, m.
    cell_m : float
        Side of a square cell, m.
    depth_from_m, depth_to_m : float
        The depth window ``[depth_from_m, depth_to_m)``, m (positive down).
    """

    amplitude_max: np.ndarray
    counts: np.ndarray
    origin_m: tuple[float, float]
    cell_m: float
    depth_from_m: float
    depth_to_m: float

    @property
    def n_points(self) -> int:
        """Points gridded (in the window and on the grid)."""
        return int(self.counts.sum())


def depth_slice(
    x_m: np.ndarray,
    y_m: np.ndarray,
    depth_m: np.ndarray,
    amplitude: np.ndarray,
    depth_from_m: float,
    depth_to_m: float,
    cell_m: float,
    origin_m: tuple[float, float] | None = None,
    shape: tuple[int, int] | None = None,
) -> DepthSlice:
    r"""Grid the points of a depth window in plan: max ``|amplitude|`` per square cell.

    Parameters
    ----------
    x_m, y_m : numpy.ndarray
        float (n,), surface position of each point, m.
    depth_m : numpy.ndarray
        float (n,), depth of each point, m (positive down).
    amplitude : numpy.ndarray
        float (n,), amplitude of each point (its sign is dropped).
    depth_from_m, depth_to_m : float
        The window ``depth_from_m <= depth < depth_to_m``, m; ``depth_to_m > depth_from_m``.
    cell_m : float
        Side of a cell, m (> 0).
    origin_m : tuple of float, optional
        ``(x0, y0)`` of the grid, m. By default the largest multiple of ``cell_m`` at or below
        the smallest x and y of the window's points, so that cells line up across windows
        (the smallest value itself where rounding puts that multiple above it).
    shape : tuple of int, optional
        ``(nx, ny)``; points beyond the grid are left out. By default just large enough to
        hold every point of the window.

    Returns
    -------
    DepthSlice
        ``amplitude_max`` (NaN where a cell holds no point) and ``counts``, both (nx, ny);
        (0, 0) when no point is in the window and neither ``origin_m`` nor ``shape`` is given.

    Raises
    ------
    ValueError
        A non-positive cell or empty window, arrays of different lengths, or non-finite
        coordinates.

    Notes
    -----
    A point at ``(x, y)`` falls in the cell ``i = floor((x - x0) / c)``,
    ``j = floor((y - y0) / c)``, and

    .. math:: A_{ij} = \max_{p \in \text{cell}(i, j),\; d_0 \le d_p < d_1} |a_p|

    The window is half open so that consecutive windows split the points without overlap.

    Examples
    --------
    >>> s = depth_slice([0.2, 0.7, 1.5], [0.1, 0.1, 0.1], [1.0, 1.0, 1.0], [1.0, -3.0, 2.0],
    ...                 0.5, 1.5, cell_m=1.0)
    >>> s.amplitude_max
    array([[3.],
           [2.]])
    """
    if not cell_m > 0:
        raise ValueError(f"cell_m must be > 0, got {cell_m}")
    if not depth_to_m > depth_from_m:
        raise ValueError(f"depth_to_m ({depth_to_m}) must be > depth_from_m ({depth_from_m})")
    cols = [np.asarray(c, dtype=np.float64).ravel() for c in (x_m, y_m, depth_m, amplitude)]
    if len({c.size for c in cols}) != 1:
        raise ValueError(f"x, y, depth and amplitude differ in length: {[c.size for c in cols]}")
    xs, ys, ds, amp = cols
    inside = (ds >= depth_from_m) & (ds < depth_to_m)
    xs, ys, amp = xs[inside], ys[inside], np.abs(amp[inside])
    if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
        raise ValueError("x and y of the window's points must be finite")
    if origin_m is None:
        origin_m = (_grid_floor(xs, cell_m), _grid_floor(ys, cell_m))
    i = np.floor((xs - origin_m[0]) / cell_m).astype(np.int64)
    j = np.floor((ys - origin_m[1]) / cell_m).astype(np.int64)
    if shape is None:
        shape = (int(i.max()) + 1, int(j.max()) + 1) if i.size else (0, 0)
    nx, ny = shape
    on_grid = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    flat = i[on_grid] * ny + j[on_grid]
    best = np.full(nx * ny, np.nan)
    np.fmax.at(best, flat, amp[on_grid])
    counts = np.bincount(flat, minlength=nx * ny).astype(np.int64)
    return DepthSlice(
        amplitude_max=best.reshape(nx, ny),
        counts=counts.reshape(nx, ny),
        origin_m=(float(origin_m[0]), float(origin_m[1])),
        cell_m=float(cell_m),
        depth_from_m=float(depth_from_m),
        depth_to_m=float(depth_to_m),
    )


def _grid_floor(values: np.ndarray, cell_m: float) -> float:
    """The largest multiple of ``cell_m`` at or below ``values.min()`` (0 when empty)."""
    if values.size == 0:
        return 0.0
    low = float(values.min())
    return min(float(np.floor(low / cell_m)) * cell_m, low)  # min: rounding of the product
