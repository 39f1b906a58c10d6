"""Region of interest of a ScanCloud (paper Sec. IV-A-2, Eqs. 5-13).

The chain, all vectorised (no Python loop over points or voxels):

1. grid the cloud into voxels of amplitude energy ``sum(amplitude**2)``
   (:func:`grid_geometry`, :func:`voxel_energy`; :func:`find_roi` keeps only the occupied
   voxels, :func:`occupied_voxels`, so its cost follows the points, not the bounds);
2. for every slice along each axis (every x index, every y index, every depth index)
   normalise the slice's energy to a distribution and take its Renyi entropy of order
   ``alpha`` (Eqs. 5-7, :func:`renyi_entropy`, :func:`entropy_profiles`). Concentrated
   energy (a target) gives low entropy, diffuse clutter high entropy. Slices with too little
   energy are excluded (NaN), not taken as "perfectly singular";
3. "3D OTSU": three-class Otsu (singular, transition, background) of each profile
   (:func:`otsu_thresholds`);
4. the index set of an axis is its singular class, by default grown through the adjoining
   transition slices (hysteresis, :func:`singular_slices`; deviation: the paper keeps the
   singular class alone, which loses a target's flanks); the RoI is the set of voxels whose
   three indices are all in the index set of their axis: Eq. 8 is an intersection (the
   paper's prose says "concatenated"; we follow the equation);
5. the RoI volume (Eq. 13) is the volume of an alpha shape, the Delaunay tetrahedra of the
   RoI points kept when their circumradius is below ``alpha`` (:func:`alpha_shape_volume`),
   computed on the RoI thinned to one point per occupied voxel;
6. ``r_roi`` (Eq. 12) is the paper's sigmoid applied to the log of the volume relative to a
   reference volume (:func:`r_roi`; deviation: on the raw volume in cubic metres it would
   stay at ``kappa / 2``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import Delaunay, QhullError
from scipy.special import xlogy
from skimage.filters import threshold_multiotsu

_AXES = ("x", "y", "depth")
_OTSU_BINS = 256


@dataclass(frozen=True)
class RoiConfig:
    """Parameters of the RoI analysis.

    Attributes
    ----------
    voxel_m : tuple of float
        Voxel edge along x, y and depth, m. The defaults (0.25, 0.25, 0.05): lateral voxels no
        finer than the survey's line spacing (0.25 m lines; finer voxels leave every other
        slice empty across the lines) and about half the pulse length of the 500 MHz antenna in
        depth. Chosen on simulated dry-sand clouds (48 objects, ``scancloud train-classifier``'s
        scenes) against (0.05, 0.05, 0.025), (0.1, 0.1, 0.05), (0.2, 0.2, 0.1) and
        (0.25, 0.25, 0.1): median recall of the object's points 0.98 and precision 0.88,
        against 0.21 / 1.00 with the finest voxels.
    alpha_renyi : float
        Order of the Renyi entropy, >= 0 (``math.inf`` allowed); 1 means Shannon. The default
        2 (collision entropy) is dominated by the strongest voxels of a slice, so a compact
        bright target lowers it even in diffuse clutter.
    min_slice_energy : float
        Fraction in [0, 1): a slice whose energy is below this fraction of the mean energy of
        the non-empty slices of its axis is excluded (NaN entropy); empty slices always are.
        A slice holding a stray point or two has a low entropy only because it is nearly
        empty; 0.05 removes those without touching slices that cross the target. Ignored when
        ``floor_energy > 0``.
    floor_energy : float
        Energy added to every voxel of the grid, occupied or not, before the entropies: the
        energy a voxel can hold without yielding a point, ``(h / 2)**2`` for the ingest's
        threshold ``h`` (0.002 by default; ``h**2`` kept only the object's core, recall 0.4,
        ``(h / 4)**2`` let sparse tails reach the background class). With it an empty slice
        is uniform, the highest entropy, so it counts as background instead of being left
        out, and a cloud made only of an object's echoes still has background slices around
        the object for Otsu to separate;
        a slice crossing the object's bright core stays far below ``log n``. 0 disables it
        (then ``min_slice_energy`` applies).
    alpha_shape_m : float
        Circumradius limit of the kept Delaunay tetrahedra, m (> 0, ``math.inf`` gives the
        convex hull). The default 0.15 m, three lateral voxels, bridges the spacing of the
        thinned RoI points (one per voxel, at most a voxel diagonal of ~0.075 m apart) and
        cuts out concavities and gaps wider than ~0.3 m.
    volume_ref_m3 : float
        Reference volume ``V_ref`` of :func:`r_roi`, m^3 (> 0): the RoI volume at which
        ``r_roi = kappa / 2``. 0.02 m^3 is the middle, on a log scale, of buried utilities as
        a GPR patch sees them (0.002 m^3 for a 1 m run of a 50 mm pipe up to ~0.1 m^3 for a
        0.3 m duct or a chamber), so ``r_roi`` moves over the whole range of real objects.
    kappa : float
        Scale of ``r_roi`` (its supremum), > 0.
    max_voxels : int
        Most voxels of the grid over the cloud's bounds: a cloud that needs more gets all
        three voxel edges scaled up by one factor until it fits. :func:`find_roi` only ever
        stores the occupied voxels, so the grid may be far larger than memory; the default
        1e11 (1.6 km x 1.6 km x 2.5 m at the default voxels) only keeps the profile lengths
        and the flat voxel index bounded when a stray coordinate inflates the bounds.
    grow_transition : bool
        How the index set of an axis is read from its three Otsu classes. True (default):
        the singular slices (entropy ``<= t_low``) plus the transition slices
        (``<= t_high``) that join them without a break, a hysteresis threshold
        (:func:`singular_slices`). False: the singular class alone, the paper's literal
        reading, which drops the flanks of a target: a target's central slices and its
        flanks have entropies of their own (the centre crosses more target voxels, the
        flanks carry more clutter), and three-class Otsu on a profile of many clutter
        slices and a few target slices then often puts the flanks in the transition class.
    max_hull_points : int
        Most points given to the Delaunay tetrahedralisation (it costs ~15 us a point here,
        so 1024 points take ~15 ms): when the RoI occupies more voxels, it is thinned on
        voxels 2, 4, ... times larger per axis until it fits. 1024 voxels at the defaults are
        0.064 m^3, more than the reflections of one utility in a survey patch fill.
    """

    voxel_m: tuple[float, float, float] = (0.25, 0.25, 0.05)
    alpha_renyi: float = 2.0
    min_slice_energy: float = 0.05
    floor_energy: float = 0.001**2
    alpha_shape_m: float = 0.15
    volume_ref_m3: float = 0.02
    kappa: float = 1.0
    max_voxels: int = 10**11
    grow_transition: bool = True
    max_hull_points: int = 1024

    def __post_init__(self) -> None:
        if len(self.voxel_m) != 3 or not all(math.isfinite(v) and v > 0 for v in self.voxel_m):
            raise ValueError(f"voxel_m must be three finite sizes > 0, got {self.voxel_m}")
        if not self.alpha_renyi >= 0:
            raise ValueError(f"alpha_renyi must be >= 0, got {self.alpha_renyi}")
        if not (math.isfinite(self.floor_energy) and self.floor_energy >= 0):
            raise ValueError(f"floor_energy must be finite and >= 0, got {self.floor_energy}")
        if not 0 <= self.min_slice_energy < 1:
            raise ValueError(f"min_slice_energy must be in [0, 1), got {self.min_slice_energy}")
        if not self.alpha_shape_m > 0:
            raise ValueError(f"alpha_shape_m must be > 0, got {self.alpha_shape_m}")
        if not (self.volume_ref_m3 > 0 and math.isfinite(self.volume_ref_m3)):
            raise ValueError(f"volume_ref_m3 must be finite and > 0, got {self.volume_ref_m3}")
        if not (self.kappa > 0 and math.isfinite(self.kappa)):
            raise ValueError(f"kappa must be finite and > 0, got {self.kappa}")
        if self.max_voxels < 1:
            raise ValueError(f"max_voxels must be >= 1, got {self.max_voxels}")
        if self.max_hull_points < 4:
            raise ValueError(f"max_hull_points must be >= 4, got {self.max_hull_points}")


def _nan_to_none(values: np.ndarray) -> list[float | None]:
    """A float array as a JSON-ready list, NaN (and inf) as None."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, np.float64)]


@dataclass(frozen=True, eq=False)
class RoiResult:
    """Region of interest of one ScanCloud (``eq=False``: it holds arrays).

    Attributes
    ----------
    origin_m : tuple of float
        Corner (x, y, depth) of voxel (0, 0, 0), m.
    voxel_m : tuple of float
        Voxel edges used, m (the configured ones, scaled up when the grid would exceed
        ``RoiConfig.max_voxels``).
    shape : tuple of int
        Voxels per axis (nx, ny, nz); (0, 0, 0) for an empty cloud.
    profiles : tuple of numpy.ndarray
        float64 (nx,), (ny,), (nz,): Renyi entropy of every slice along x, y and depth, nats;
        NaN for excluded slices.
    thresholds : tuple of (float, float)
        ``(t_low, t_high)`` of each profile (:func:`otsu_thresholds`); NaN when the profile
        has no finite value.
    index_sets : tuple of numpy.ndarray
        int64, the RoI slice indices per axis (:func:`singular_slices`: finite entropy
        ``<= t_low``, grown through contiguous slices ``<= t_high`` when
        ``RoiConfig.grow_transition``).
    roi_voxels : numpy.ndarray
        int64 (m, 3), the occupied voxels in the intersection of the three index sets, in
        flat-index order.
    point_mask : numpy.ndarray
        bool (n,), the points whose voxel is in the RoI.
    box : tuple of tuple of float or None
        ``((x_min, y_min, depth_min), (x_max, y_max, depth_max))`` of the RoI points, m;
        None when the RoI holds no point.
    volume_m3 : float
        Alpha-shape volume of the RoI, m^3.
    r_roi : float
        Reward of the RoI volume (:func:`r_roi`).
    n_points : int
        Points in the cloud.
    """

    origin_m: tuple[float, float, float]
    voxel_m: tuple[float, float, float]
    shape: tuple[int, int, int]
    profiles: tuple[np.ndarray, np.ndarray, np.ndarray]
    thresholds: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    index_sets: tuple[np.ndarray, np.ndarray, np.ndarray]
    roi_voxels: np.ndarray
    point_mask: np.ndarray
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None
    volume_m3: float
    r_roi: float
    n_points: int

    @property
    def n_roi_points(self) -> int:
        """Points inside the RoI."""
        return int(np.count_nonzero(self.point_mask))

    @property
    def empty(self) -> bool:
        """True when the RoI holds no point."""
        return self.box is None

    def voxel_mask(self) -> np.ndarray:
        """The RoI as a dense voxel set, occupied or not.

        Returns
        -------
        numpy.ndarray
            bool (nx, ny, nz), ``in_x[i] & in_y[j] & in_z[k]`` (Eq. 8).
        """
        sets = []
        for n, idx in zip(self.shape, self.index_sets, strict=True):
            s = np.zeros(n, bool)
            s[idx] = True
            sets.append(s)
        return sets[0][:, None, None] & sets[1][None, :, None] & sets[2][None, None, :]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (what the RoI worker posts as an analysis).

        Returns
        -------
        dict
            ``box`` (``{"min": [x, y, depth], "max": [...]}`` or None), ``thresholds`` and
            ``entropies`` (per axis name ``x``, ``y``, ``depth``; lists with None for NaN),
            ``index_sets`` (lists of int), ``n_points``, ``n_roi_points``, ``n_roi_voxels``,
            ``volume_m3``, ``r_roi``, ``origin_m``, ``voxel_m`` and ``shape``.
        """
        box = None
        if self.box is not None:
            box = {"min": [float(v) for v in self.box[0]], "max": [float(v) for v in self.box[1]]}
        return {
            "box": box,
            "thresholds": {
                a: _nan_to_none(np.asarray(t)) for a, t in zip(_AXES, self.thresholds, strict=True)
            },
            "entropies": {a: _nan_to_none(p) for a, p in zip(_AXES, self.profiles, strict=True)},
            "index_sets": {
                a: [int(i) for i in s] for a, s in zip(_AXES, self.index_sets, strict=True)
            },
            "n_points": int(self.n_points),
            "n_roi_points": self.n_roi_points,
            "n_roi_voxels": int(self.roi_voxels.shape[0]),
            "volume_m3": float(self.volume_m3),
            "r_roi": float(self.r_roi),
            "origin_m": [float(v) for v in self.origin_m],
            "voxel_m": [float(v) for v in self.voxel_m],
            "shape": [int(v) for v in self.shape],
        }


def grid_geometry(
    x: np.ndarray,
    y: np.ndarray,
    depth: np.ndarray,
    voxel_m: tuple[float, float, float],
    max_voxels: int | None = None,
) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[int, int, int]]:
    """Origin, voxel size and shape of a grid that covers the points' bounds.

    Parameters
    ----------
    x, y, depth : numpy.ndarray
        float (n,), point coordinates, m (n >= 1, finite).
    voxel_m : tuple of float
        Wanted voxel edges along x, y and depth, m.
    max_voxels : int, optional
        Most voxels; when the bounds need more, all three edges are scaled up by one factor
        until the grid fits. None for no limit.

    Returns
    -------
    origin_m : tuple of float
        The minimum of each coordinate (corner of voxel (0, 0, 0)).
    voxel_m : tuple of float
        The voxel edges used.
    shape : tuple of int
        ``floor((max - min) / voxel) + 1`` per axis, so every point falls in the grid.
    """
    pts = (np.asarray(x), np.asarray(y), np.asarray(depth))
    if pts[0].size == 0:
        raise ValueError("grid_geometry needs at least one point")
    lo = np.array([float(p.min()) for p in pts])
    extent = np.array([float(p.max()) for p in pts]) - lo
    vox = np.asarray(voxel_m, dtype=np.float64)
    shape = np.floor(extent / vox).astype(np.int64) + 1
    if max_voxels is not None:
        while float(np.prod(shape.astype(np.float64))) > max_voxels:
            ratio = float(np.prod(shape.astype(np.float64))) / max_voxels
            vox = vox * max(ratio ** (1 / 3), 1.01)
            shape = np.floor(extent / vox).astype(np.int64) + 1
    return (
        (float(lo[0]), float(lo[1]), float(lo[2])),
        (float(vox[0]), float(vox[1]), float(vox[2])),
        (int(shape[0]), int(shape[1]), int(shape[2])),
    )


def voxel_index(
    x: np.ndarray,
    y: np.ndarray,
    depth: np.ndarray,
    origin: tuple[float, float, float],
    voxel_m: tuple[float, float, float],
    shape: tuple[int, int, int],
) -> np.ndarray:
    """Voxel of every point.

    Parameters
    ----------
    x, y, depth : numpy.ndarray
        float (n,), point coordinates, m.
    origin : tuple of float
        Corner (x, y, depth) of voxel (0, 0, 0), m.
    voxel_m : tuple of float
        Voxel edges, m.
    shape : tuple of int
        Voxels per axis.

    Returns
    -------
    numpy.ndarray
        int64 (n, 3), ``floor((coord - origin) / voxel)`` clipped to the grid (points
        outside it land in its border voxels).
    """
    idx = np.empty((np.asarray(x).shape[0], 3), np.int64)
    for k, coord in enumerate((x, y, depth)):
        c = np.floor((np.asarray(coord, np.float64) - origin[k]) / voxel_m[k])
        np.clip(c, 0, shape[k] - 1, out=c)
        idx[:, k] = c
    return idx


def voxel_energy(
    x: np.ndarray,
    y: np.ndarray,
    depth: np.ndarray,
    amplitude: np.ndarray,
    origin: tuple[float, float, float],
    voxel_m: tuple[float, float, float],
    shape: tuple[int, int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude energy per voxel.

    Parameters
    ----------
    x, y, depth : numpy.ndarray
        float (n,), point coordinates, m.
    amplitude : numpy.ndarray
        float (n,), normalised envelope of each point.
    origin : tuple of float
        Corner (x, y, depth) of voxel (0, 0, 0), m.
    voxel_m : tuple of float
        Voxel edges, m.
    shape : tuple of int
        Voxels per axis (nx, ny, nz).

    Returns
    -------
    grid : numpy.ndarray
        float64 (nx, ny, nz), ``sum(amplitude**2)`` of the points in each voxel.
    index : numpy.ndarray
        int64 (n, 3), the voxel of each point (:func:`voxel_index`).

    Notes
    -----
    The dense grid costs memory and time in proportion to the bounds, not to the points;
    :func:`find_roi` works on :func:`occupied_voxels` instead, the same energies for the
    voxels that hold a point.
    """
    idx = voxel_index(x, y, depth, origin, voxel_m, shape)
    a = np.asarray(amplitude, np.float64)
    nx, ny, nz = shape
    flat = (idx[:, 0] * ny + idx[:, 1]) * nz + idx[:, 2]
    grid = np.bincount(flat, weights=a * a, minlength=nx * ny * nz).reshape(shape)
    return grid, idx


def occupied_voxels(
    index: np.ndarray, shape: tuple[int, int, int], energy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The voxels that hold at least one point, with their energy.

    Parameters
    ----------
    index : numpy.ndarray
        int (n, 3), voxel of each point (:func:`voxel_index`).
    shape : tuple of int
        Voxels per axis (nx, ny, nz).
    energy : numpy.ndarray
        float (n,), energy of each point (``amplitude**2``).

    Returns
    -------
    cells : numpy.ndarray
        int64 (m, 3), the occupied voxels in flat-index (C) order.
    cell_energy : numpy.ndarray
        float64 (m,), the summed energy of each (``voxel_energy(...)[0][tuple(cells.T)]``).
    inverse : numpy.ndarray
        int64 (n,), the row of ``cells`` that holds each point.
    """
    idx = np.asarray(index, dtype=np.int64)
    _, ny, nz = shape
    flat = (idx[:, 0] * ny + idx[:, 1]) * nz + idx[:, 2]
    uniq, inverse = np.unique(flat, return_inverse=True)
    inverse = inverse.reshape(-1)
    cell_energy = np.bincount(inverse, weights=np.asarray(energy, np.float64), minlength=uniq.size)
    cells = np.column_stack([uniq // (ny * nz), (uniq // nz) % ny, uniq % nz])
    return cells.astype(np.int64, copy=False), cell_energy, inverse.astype(np.int64, copy=False)


def renyi_entropy(
    p: np.ndarray, alpha: float, axis: int | tuple[int, ...] = -1
) -> np.ndarray | float:
    """Renyi entropy of order ``alpha`` of non-negative weights along an axis (nats).

    Parameters
    ----------
    p : numpy.ndarray
        float, >= 0; normalised along ``axis`` here, so any non-negative weights will do.
    alpha : float
        Order, >= 0 (``math.inf`` allowed); 1 is the Shannon entropy.
    axis : int or tuple of int
        The axis (or axes) that hold each distribution.

    Returns
    -------
    numpy.ndarray or float
        ``log(sum(p**alpha)) / (1 - alpha)`` of each distribution, ``-sum(p log p)`` for
        ``alpha == 1``, ``log(#{p > 0})`` for 0 and ``-log(max p)`` for inf; NaN where the
        weights sum to 0. A float for a single distribution.

    Notes
    -----
    Each distribution is first divided by its largest weight, so that ``p**alpha`` neither
    overflows nor underflows for large orders, and with ``q = p / max p`` and
    ``T = sum q``: ``H = (alpha log T - log sum q**alpha) / (alpha - 1)``. A uniform
    distribution over ``n`` gives ``q = 1`` and ``log n`` to rounding; a delta gives 0
    exactly. Zero weights add nothing (``0 log 0 = 0``).

    Examples
    --------
    >>> round(float(renyi_entropy(np.ones(4), 2.0)), 12) == round(float(np.log(4)), 12)
    True
    """
    q = np.asarray(p, dtype=np.float64)
    if not alpha >= 0:
        raise ValueError(f"alpha must be >= 0, got {alpha}")
    if np.any(q < 0):
        raise ValueError("renyi_entropy needs non-negative weights")
    peak = q.max(axis=axis, keepdims=True, initial=0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / peak  # NaN where a distribution is all zero
        log_t = np.log(q.sum(axis=axis))
        if alpha == 1:
            h = log_t - xlogy(q, q).sum(axis=axis) / np.exp(log_t)
        elif alpha == 0:
            h = np.log(np.count_nonzero(q > 0, axis=axis)).astype(np.float64)
            h = np.where(np.isnan(log_t), np.nan, h)
        elif math.isinf(alpha):
            h = log_t
        else:
            s = np.square(q) if alpha == 2 else q**alpha
            h = (alpha * log_t - np.log(s.sum(axis=axis))) / (alpha - 1)
    h = np.asarray(h, dtype=np.float64)
    return float(h) if h.ndim == 0 else h


def entropy_profiles(
    grid: np.ndarray, alpha: float, min_slice_energy: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Renyi entropy of every slice of an energy grid along each axis (Eqs. 5-7).

    Parameters
    ----------
    grid : numpy.ndarray
        float (nx, ny, nz), non-negative voxel energy (:func:`voxel_energy`).
    alpha : float
        Renyi order, >= 0 (1 is Shannon).
    min_slice_energy : float
        A slice whose energy is below this fraction of the mean energy of the non-empty
        slices of its axis is excluded; empty slices always are.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        float64 (nx,), (ny,), (nz,): the entropy of the energy distribution over each slice
        (over (y, depth) for an x slice, and so on), nats; NaN for excluded slices.

    Notes
    -----
    Empty voxels add nothing to any Renyi entropy, so this is
    :func:`slice_entropy_profiles` of the grid's non-zero voxels.
    """
    g = np.asarray(grid, dtype=np.float64)
    if g.ndim != 3:
        raise ValueError(f"grid must be 3-D, got shape {g.shape}")
    if np.any(g < 0):
        raise ValueError("grid energy must be non-negative")
    cells = np.argwhere(g > 0)
    return slice_entropy_profiles(cells, g[g > 0], g.shape, alpha, min_slice_energy)


def slice_entropy_profiles(
    cells: np.ndarray,
    energy: np.ndarray,
    shape: tuple[int, ...],
    alpha: float,
    min_slice_energy: float,
    floor_energy: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`entropy_profiles` from the occupied voxels alone (cost in voxels, not bounds).

    Parameters
    ----------
    cells : numpy.ndarray
        int (m, 3), distinct voxels (:func:`occupied_voxels`).
    energy : numpy.ndarray
        float (m,), their energy, >= 0.
    shape : tuple of int
        Voxels per axis (nx, ny, nz).
    alpha : float
        Renyi order, >= 0 (1 is Shannon, ``math.inf`` the min-entropy).
    min_slice_energy : float
        Exclusion fraction, as in :func:`entropy_profiles` (unused with a floor).
    floor_energy : float
        Energy added to every voxel of the grid (see :class:`RoiConfig`); the empty voxels of
        a slice enter the sums in closed form, ``(n_slice - occupied) * (f / peak) ** alpha``.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        float64 (nx,), (ny,), (nz,), NaN for excluded slices.

    Notes
    -----
    Per slice, each voxel energy is divided by the slice's largest (as in
    :func:`renyi_entropy`), so ``q <= 1``, ``max q = 1``, and a uniform slice gives
    ``log n`` to rounding; the sums over a slice are ``np.bincount`` on the slice index.
    """
    if not alpha >= 0:
        raise ValueError(f"alpha must be >= 0, got {alpha}")
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 3)
    e = np.asarray(energy, dtype=np.float64).ravel()
    if np.any(e < 0):
        raise ValueError("energy must be non-negative")
    if floor_energy > 0:
        return _floored_profiles(c, e, shape, alpha, floor_energy)
    pos = e > 0
    c, e = c[pos], e[pos]
    out = []
    for axis in range(3):
        n = int(shape[axis])
        sl = c[:, axis]
        total = np.bincount(sl, weights=e, minlength=n)
        nonempty = total > 0
        keep = nonempty.copy()
        if min_slice_energy > 0 and nonempty.any():
            keep &= total >= min_slice_energy * total[nonempty].mean()
        peak = np.zeros(n)
        np.maximum.at(peak, sl, e)
        q = e / peak[sl]
        with np.errstate(invalid="ignore", divide="ignore"):
            log_t = np.log(np.bincount(sl, weights=q, minlength=n))
            if alpha == 1:
                h = log_t - np.bincount(sl, weights=xlogy(q, q), minlength=n) / np.exp(log_t)
            elif alpha == 0:
                h = np.log(np.bincount(sl, minlength=n).astype(np.float64))
            elif math.isinf(alpha):
                h = log_t
            else:
                s = np.square(q) if alpha == 2 else q**alpha
                h = (alpha * log_t - np.log(np.bincount(sl, weights=s, minlength=n))) / (alpha - 1)
        out.append(np.where(keep, h, np.nan))
    return out[0], out[1], out[2]


def _floored_profiles(
    c: np.ndarray, e: np.ndarray, shape: tuple[int, ...], alpha: float, f: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slice entropies of ``energy + f`` on every voxel; the empty voxels in closed form."""
    out = []
    n_voxels = int(np.prod(shape))
    for axis in range(3):
        n = int(shape[axis])
        per_slice = n_voxels // max(n, 1)  # voxels in one slice
        sl = c[:, axis]
        k = np.bincount(sl, minlength=n).astype(np.float64)  # occupied voxels per slice
        peak = np.full(n, f)
        np.maximum.at(peak, sl, e + f)
        q = (e + f) / peak[sl]
        q0 = f / peak  # an empty voxel of each slice
        rest = per_slice - k
        t = np.bincount(sl, weights=q, minlength=n) + rest * q0
        log_t = np.log(t)
        if alpha == 1:
            h = (
                log_t
                - (np.bincount(sl, weights=xlogy(q, q), minlength=n) + rest * xlogy(q0, q0)) / t
            )
        elif alpha == 0:
            h = np.full(n, math.log(per_slice))
        elif math.isinf(alpha):
            h = log_t
        else:
            s = np.bincount(sl, weights=q**alpha, minlength=n) + rest * q0**alpha
            h = (alpha * log_t - np.log(s)) / (alpha - 1)
        out.append(h)
    return out[0], out[1], out[2]


def otsu_thresholds(profile: np.ndarray) -> tuple[float, float]:
    """Two thresholds that split an entropy profile into three classes (multi-level Otsu).

    Parameters
    ----------
    profile : numpy.ndarray
        float (n,), NaN (or inf) entries are ignored.

    Returns
    -------
    (float, float)
        ``(t_low, t_high)``: the singular class is ``profile <= t_low``, the transition class
        ``t_low < profile <= t_high``, the background ``profile > t_high``.

    Notes
    -----
    The finite values are histogrammed into 256 equal bins over their range and given to
    ``skimage.filters.threshold_multiotsu(classes=3)`` (whose criterion assumes equally
    spaced bins). Each threshold is then reported half-way between the largest value of a
    class and the smallest of the next, so ``<=`` and ``<`` select the same slices and a
    value is never split from its bin.

    Degenerate profiles do not raise. With no finite value the thresholds are NaN (no slice
    is singular). With one distinct value ``v`` they are ``(v, v)``: every slice is singular,
    since an axis without contrast gives no reason to restrict the RoI. With two distinct
    values, or when the values fill fewer than three bins, both thresholds sit in the middle
    of the largest gap between consecutive distinct values: a two-class split with an empty
    transition class.
    """
    v = np.asarray(profile, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    values = np.unique(v)
    if values.size == 0:
        return math.nan, math.nan
    if values.size == 1:
        return float(values[0]), float(values[0])
    gap = int(np.argmax(np.diff(values)))
    fallback = float(0.5 * (values[gap] + values[gap + 1]))
    counts, edges = np.histogram(v, bins=_OTSU_BINS)
    if values.size == 2 or np.count_nonzero(counts) < 3:
        return fallback, fallback
    centres = 0.5 * (edges[:-1] + edges[1:])
    t = threshold_multiotsu(hist=(counts, centres), classes=3)
    last_bin = np.searchsorted(centres, t)  # the last bin of the lower class
    value_bin = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, _OTSU_BINS - 1)
    out = []
    for b in last_bin:
        below, above = values[value_bin <= b], values[value_bin > b]
        if below.size == 0 or above.size == 0:
            return fallback, fallback
        out.append(float(0.5 * (below[-1] + above[0])))
    return out[0], out[1]


def singular_slices(profile: np.ndarray, t_low: float, t_high: float) -> np.ndarray:
    """Slices of the RoI along one axis: the singular class, grown through the transition.

    Parameters
    ----------
    profile : numpy.ndarray
        float (n,), entropy per slice, NaN for excluded slices.
    t_low, t_high : float
        Thresholds of :func:`otsu_thresholds`; ``t_high = t_low`` gives the singular class
        alone.

    Returns
    -------
    numpy.ndarray
        bool (n,): the slices with ``profile <= t_low`` (seeds), and every slice with
        ``profile <= t_high`` in an unbroken run of such slices that holds a seed
        (hysteresis thresholding, as in Canny's edge detector). Excluded slices break runs.

    Examples
    --------
    >>> singular_slices(np.array([5.0, 3.0, 1.0, 3.0, 5.0, 3.0]), 2.0, 4.0).astype(int)
    array([0, 1, 1, 1, 0, 0])
    """
    p = np.asarray(profile, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        seed = np.isfinite(p) & (p <= t_low)
        low = np.isfinite(p) & (p <= t_high)
    low |= seed
    run = np.cumsum(~low)  # constant along each run of low slices
    has_seed = np.bincount(run[seed], minlength=int(run[-1]) + 1 if p.size else 0) > 0
    return low & has_seed[run] if p.size else seed


def alpha_shape_volume(points_m: np.ndarray, alpha_m: float) -> float:
    """Volume of the alpha shape of 3-D points (Eq. 13).

    Parameters
    ----------
    points_m : numpy.ndarray
        float (n, 3), points in metres.
    alpha_m : float
        Circumradius limit, m: a Delaunay tetrahedron is kept when its circumradius is below
        it (``math.inf`` keeps all of them: the convex hull).

    Returns
    -------
    float
        Sum of the kept tetrahedra's volumes ``|det| / 6``, m^3; 0.0 for fewer than 4
        points or coplanar (degenerate) input.

    Notes
    -----
    With ``u, v, w`` the edges from the first vertex and ``D = u . (v x w)``, the
    circumcentre relative to it is
    ``(|u|^2 (v x w) + |v|^2 (w x u) + |w|^2 (u x v)) / (2 D)``, for all tetrahedra at once.
    """
    pts = np.asarray(points_m, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points_m must have shape (n, 3), got {pts.shape}")
    if not alpha_m > 0:
        raise ValueError(f"alpha_m must be > 0, got {alpha_m}")
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] < 4:
        return 0.0
    pts = pts - pts.mean(axis=0)  # survey coordinates can be far from 0: keep Qhull exact
    try:
        tri = Delaunay(pts)
    except (QhullError, ValueError):
        return 0.0
    # on (nearly) flat input Qhull can leave simplices on its point at infinity (index n)
    simplices = tri.simplices[(tri.simplices < pts.shape[0]).all(axis=1)]
    t = pts[simplices]  # (m, 4, 3)
    a = t[:, 0]
    u, v, w = t[:, 1] - a, t[:, 2] - a, t[:, 3] - a
    vxw, wxu, uxv = np.cross(v, w), np.cross(w, u), np.cross(u, v)
    det = np.einsum("ij,ij->i", u, vxw)
    vol = np.abs(det) / 6.0
    if math.isinf(alpha_m):
        return float(vol.sum())
    num = (
        np.einsum("ij,ij->i", u, u)[:, None] * vxw
        + np.einsum("ij,ij->i", v, v)[:, None] * wxu
        + np.einsum("ij,ij->i", w, w)[:, None] * uxv
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.linalg.norm(num, axis=1) / (2.0 * np.abs(det))
    keep = radius < alpha_m  # NaN / inf radius (flat tetrahedra) is never kept
    return float(vol[keep].sum())


def r_roi(volume_m3: float, kappa: float, volume_ref_m3: float) -> float:
    """Reward of a RoI volume (Eq. 12 on the log of the volume relative to a reference).

    Parameters
    ----------
    volume_m3 : float
        RoI volume ``V``, m^3 (>= 0).
    kappa : float
        Scale (the supremum of the reward).
    volume_ref_m3 : float
        Reference volume ``V_ref``, m^3 (> 0), where the reward is ``kappa / 2``
        (``RoiConfig.volume_ref_m3``: 0.02 m^3, the log-middle of buried utilities).

    Returns
    -------
    float
        ``kappa / (1 + exp(-ln(V / V_ref))) = kappa V / (V + V_ref)``: 0 at ``V = 0``,
        increasing, ``kappa`` as ``V`` grows without bound.

    Notes
    -----
    The paper's ``kappa / (1 + exp(-V))`` with ``V`` in cubic metres is ``kappa / 2`` to
    within 1 % for any object smaller than 0.04 m^3, so it would not reward anything; the
    same sigmoid on ``ln(V / V_ref)`` moves from 0.09 kappa to 0.83 kappa between a tenth
    of ``V_ref`` and five times it.
    """
    v = float(volume_m3)
    if not v >= 0:
        raise ValueError(f"volume_m3 must be >= 0, got {volume_m3}")
    if not volume_ref_m3 > 0:
        raise ValueError(f"volume_ref_m3 must be > 0, got {volume_ref_m3}")
    if math.isinf(v):
        return float(kappa)
    return float(kappa) * v / (v + float(volume_ref_m3))


def _thin(
    xyz: np.ndarray, weight: np.ndarray, idx: np.ndarray, max_points: int
) -> tuple[np.ndarray, int]:
    """Energy-weighted centroid per occupied voxel, on voxels ``f`` times larger if needed.

    Returns the centroids (m, 3) and the factor ``f`` (1, 2, 4, ...) such that m is at most
    ``max_points``.
    """
    factor = 1
    while True:
        cell = idx // factor
        span = cell.max(axis=0) + 1
        flat = (cell[:, 0] * span[1] + cell[:, 1]) * span[2] + cell[:, 2]
        _, inv = np.unique(flat, return_inverse=True)
        m = int(inv.max()) + 1
        if m <= max_points:
            break
        # the count falls about as f**3 for a solid RoI: jump there, then double if short
        factor *= 2 ** max(1, math.ceil(math.log2(m / max_points) / 3))
    wsum = np.bincount(inv, weights=weight, minlength=m)
    cnt = np.bincount(inv, minlength=m)
    out = np.empty((m, 3))
    for k in range(3):
        ws = np.bincount(inv, weights=weight * xyz[:, k], minlength=m)
        plain = np.bincount(inv, weights=xyz[:, k], minlength=m) / cnt
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, k] = np.where(wsum > 0, ws / wsum, plain)
    return out, factor


def find_roi(
    x: np.ndarray,
    y: np.ndarray,
    depth: np.ndarray,
    amplitude: np.ndarray,
    config: RoiConfig | None = None,
) -> RoiResult:
    """Region of interest of a ScanCloud: entropy profiles, 3-class Otsu, intersection.

    Parameters
    ----------
    x, y : numpy.ndarray
        float (n,), surface position of each point, m.
    depth : numpy.ndarray
        float (n,), depth of each point, m (positive down).
    amplitude : numpy.ndarray
        float (n,), normalised envelope of each point (>= 0).
    config : RoiConfig, optional
        Parameters; the defaults when None.

    Returns
    -------
    RoiResult
        Profiles, thresholds, singular index sets, RoI voxels and points, box, alpha-shape
        volume and ``r_roi``. An empty cloud, or one whose RoI holds no point, gives a valid
        result with ``box = None`` and zero volume.

    Notes
    -----
    The index set of an axis starts from its singular class, the slices with a finite
    entropy ``<= t_low`` (the lowest of the three Otsu classes), where energy is
    concentrated. With ``config.grow_transition`` (the default) the transition slices
    (``<= t_high``) that adjoin a singular slice without a break join it (hysteresis): they
    are the flanks of the same target, while an isolated transition slice is a clutter
    fluctuation and stays out. The RoI is the intersection over the three axes (Eq. 8).

    For the volume the RoI points are thinned to one point per occupied voxel, the
    energy-weighted (``amplitude**2``) centroid of the voxel's points, which keeps the
    sub-voxel geometry of the reflections (a voxel centre would not) and bounds the
    Delaunay input by the number of RoI voxels. When that exceeds
    ``config.max_hull_points`` the thinning voxels grow by a factor ``f = 2, 4, ...`` per
    axis and the circumradius limit becomes at least the thinning voxel's diagonal. The
    alpha shape spans the centroids, so the volume leaves out a skin of about half a voxel.

    The entropy of a slice measures over how many voxels its energy spreads, so the method
    needs clutter dense enough that a clutter-only slice spreads over more voxels than the
    target crosses in a slice. Below that (on a 4 x 4 x 2 m cloud at the default voxels, a
    ball of 0.16 m in fewer than ~2500 clutter points) the target's slices do not stand out
    and the RoI lands on clutter fluctuations: an early, sparse ScanCloud gives an unreliable
    RoI.
    """
    cfg = RoiConfig() if config is None else config
    cols = [np.asarray(c, dtype=np.float64).ravel() for c in (x, y, depth, amplitude)]
    n = cols[0].shape[0]
    if any(c.shape[0] != n for c in cols):
        raise ValueError(f"x, y, depth and amplitude differ in length: {[c.size for c in cols]}")
    if not all(np.isfinite(c).all() for c in cols):
        raise ValueError("x, y, depth and amplitude must be finite")
    xs, ys, ds, amp = cols
    if np.any(amp < 0):
        raise ValueError("amplitude must be >= 0")
    if n == 0:
        empty_f = np.empty(0, np.float64)
        empty_i = np.empty(0, np.int64)
        nan2 = (math.nan, math.nan)
        return RoiResult(
            origin_m=(0.0, 0.0, 0.0),
            voxel_m=(float(cfg.voxel_m[0]), float(cfg.voxel_m[1]), float(cfg.voxel_m[2])),
            shape=(0, 0, 0),
            profiles=(empty_f, empty_f.copy(), empty_f.copy()),
            thresholds=(nan2, nan2, nan2),
            index_sets=(empty_i, empty_i.copy(), empty_i.copy()),
            roi_voxels=np.empty((0, 3), np.int64),
            point_mask=np.zeros(0, bool),
            box=None,
            volume_m3=0.0,
            r_roi=0.0,
            n_points=0,
        )

    origin, voxel, shape = grid_geometry(xs, ys, ds, cfg.voxel_m, cfg.max_voxels)
    idx = voxel_index(xs, ys, ds, origin, voxel, shape)
    energy = amp * amp
    cells, cell_energy, inverse = occupied_voxels(idx, shape, energy)
    profiles = slice_entropy_profiles(
        cells, cell_energy, shape, cfg.alpha_renyi, cfg.min_slice_energy, cfg.floor_energy
    )
    t_x, t_y, t_z = (otsu_thresholds(p) for p in profiles)
    thresholds = (t_x, t_y, t_z)
    members = [
        singular_slices(prof, t_low, t_high if cfg.grow_transition else t_low)
        for prof, (t_low, t_high) in zip(profiles, thresholds, strict=True)
    ]
    index_sets = [np.flatnonzero(s).astype(np.int64) for s in members]
    cell_in = members[0][cells[:, 0]] & members[1][cells[:, 1]] & members[2][cells[:, 2]]
    mask = cell_in[inverse]
    roi_voxels = cells[cell_in]

    box = None
    volume = 0.0
    if roi_voxels.shape[0]:
        xyz = np.column_stack([xs[mask], ys[mask], ds[mask]])
        box = (
            (float(xyz[:, 0].min()), float(xyz[:, 1].min()), float(xyz[:, 2].min())),
            (float(xyz[:, 0].max()), float(xyz[:, 1].max()), float(xyz[:, 2].max())),
        )
        centroids, factor = _thin(xyz, energy[mask], idx[mask], cfg.max_hull_points)
        alpha = cfg.alpha_shape_m
        if factor > 1:
            alpha = max(alpha, factor * float(np.linalg.norm(voxel)))
        volume = alpha_shape_volume(centroids, alpha)

    return RoiResult(
        origin_m=origin,
        voxel_m=voxel,
        shape=shape,
        profiles=profiles,
        thresholds=thresholds,
        index_sets=(index_sets[0], index_sets[1], index_sets[2]),
        roi_voxels=roi_voxels,
        point_mask=mask,
        box=box,
        volume_m3=volume,
        r_roi=r_roi(volume, cfg.kappa, cfg.volume_ref_m3),
        n_points=n,
    )
