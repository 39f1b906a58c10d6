"""Diffraction-stack migration of ScanCloud points: hyperbolas focused back onto the object.

A point reflector at depth ``z`` under ``(xs, ys)`` puts a pick at depth
``d = sqrt(z^2 + r^2)`` into every trace at horizontal distance ``r`` (zero offset, depth from
two-way time and the survey's velocity). Spreading each pick over that locus (its isochron:
for every plan cell within the aperture, the depth ``sqrt(d^2 - r^2)``) and summing the
amplitudes makes the picks of one reflector meet where it is: a sphere focuses to a spot, a
pipe to a line along its axis, a T, L or X to their arms, while flat or incoherent events spread
thin. :func:`focus_points` keeps the focused plan cells as weighted points, which is what the
shape signature describes (``AnalysisConfig.signature_scope="focus"``).

This is Kirchhoff migration without the obliquity and spreading factors, evaluated by
scattering each input point (not gathering per output voxel), so its cost is
``points x aperture cells`` and independent of the grid's depth extent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class MigrationConfig:
    """Grid and aperture of :func:`migrate`, and the focus threshold of :func:`focus_points`.

    Attributes
    ----------
    cell_m : float
        Plan cell side, m (the trace spacing along a line is 0.05 m by default).
    dz_m : float
        Depth bin, m.
    aperture_m : float
        Largest horizontal distance a pick is spread to, m. A wider aperture focuses deeper
        objects more sharply and costs its square.
    pad_m : float
        Margin of the grid around the points, m.
    focus_share : float
        Plan cells whose focused amplitude is at least this share of the maximum are kept by
        :func:`focus_points`.
    max_points : int
        Points migrated at most: the strongest, when there are more.
    """

    cell_m: float = 0.05
    dz_m: float = 0.02
    aperture_m: float = 0.6
    pad_m: float = 0.3
    focus_share: float = 0.3
    max_points: int = 6000

    def __post_init__(self) -> None:
        for name in ("cell_m", "dz_m", "aperture_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, not {getattr(self, name)}")
        if not 0.0 < self.focus_share <= 1.0:
            raise ValueError(f"focus_share must be in (0, 1], not {self.focus_share}")
        if self.max_points < 1:
            raise ValueError(f"max_points must be >= 1, not {self.max_points}")


@dataclass(frozen=True, eq=False)
class MigratedImage:
    """A migrated volume on a regular grid.

    Attributes
    ----------
    image : numpy.ndarray
        float64 ``(nx, ny, nz)``: summed amplitude per voxel.
    origin_m : tuple of 2 floats
        ``(x, y)`` of cell ``(0, 0)``'s centre, m; depth bin ``k`` is centred at ``k dz_m``.
    cell_m, dz_m : float
        Grid steps, m.
    """

    image: np.ndarray
    origin_m: tuple[float, float]
    cell_m: float
    dz_m: float

    def plan(self) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """Largest value over depth per plan cell, and the depth bin where it lies."""
        return self.image.max(axis=2), self.image.argmax(axis=2)


def _aperture_offsets(cfg: MigrationConfig) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    k = int(np.ceil(cfg.aperture_m / cfg.cell_m))
    ox, oy = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    ox, oy = ox.ravel(), oy.ravel()
    r2 = (ox * cfg.cell_m) ** 2 + (oy * cfg.cell_m) ** 2
    keep = r2 <= cfg.aperture_m**2 + 1e-12
    return ox[keep], oy[keep], r2[keep]


def migrate(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    depth: npt.ArrayLike,
    amplitude: npt.ArrayLike,
    config: MigrationConfig | None = None,
) -> MigratedImage | None:
    """Spread every pick over its isochron and sum: the diffraction-stack migrated volume.

    Parameters
    ----------
    x, y, depth : array_like of float, shape (n,)
        Pick positions and depths, m.
    amplitude : array_like of float, shape (n,)
        Pick amplitudes (weights), ``>= 0``.
    config : MigrationConfig, optional
        Grid and aperture.

    Returns
    -------
    MigratedImage or None
        None without points. Only the ``config.max_points`` strongest picks are spread.

    Notes
    -----
    A pick at depth ``d`` adds its amplitude to voxel ``(cell, sqrt(d^2 - r^2))`` of every
    cell at distance ``r < d`` within the aperture, rounded to the nearest bin. Deterministic.
    """
    cfg = config or MigrationConfig()
    x, y, d, a = (np.asarray(v, np.float64).ravel() for v in (x, y, depth, amplitude))
    if x.size == 0:
        return None
    if x.size > cfg.max_points:
        top = np.argsort(-a, kind="stable")[: cfg.max_points]
        x, y, d, a = x[top], y[top], d[top], a[top]
    x0, y0 = float(x.min()) - cfg.pad_m, float(y.min()) - cfg.pad_m
    nx = int(np.ceil((x.max() + cfg.pad_m - x0) / cfg.cell_m)) + 1
    ny = int(np.ceil((y.max() + cfg.pad_m - y0) / cfg.cell_m)) + 1
    nz = int(np.ceil(max(float(d.max()), 0.0) / cfg.dz_m)) + 2
    ox, oy, r2 = _aperture_offsets(cfg)
    cx = np.rint((x - x0) / cfg.cell_m).astype(np.int64)[:, None] + ox[None]
    cy = np.rint((y - y0) / cfg.cell_m).astype(np.int64)[:, None] + oy[None]
    z2 = d[:, None] ** 2 - r2[None]
    ok = (z2 > 0) & (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
    iz = np.rint(np.sqrt(z2[ok]) / cfg.dz_m).astype(np.int64)
    flat = (cx[ok] * ny + cy[ok]) * nz + iz
    w = np.broadcast_to(a[:, None], ok.shape)[ok]
    image = np.bincount(flat, weights=w, minlength=nx * ny * nz).reshape(nx, ny, nz)
    return MigratedImage(image, (x0, y0), cfg.cell_m, cfg.dz_m)


def focus_points(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    depth: npt.ArrayLike,
    amplitude: npt.ArrayLike,
    config: MigrationConfig | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The focused plan cells of :func:`migrate` as weighted points.

    Parameters
    ----------
    x, y, depth, amplitude : array_like of float, shape (n,)
        The picks (see :func:`migrate`).
    config : MigrationConfig, optional
        Grid, aperture and ``focus_share``.

    Returns
    -------
    points : ndarray of float64, shape (k, 3)
        ``(x, y, depth)`` of each kept plan cell, at the depth of its largest voxel.
    weights : ndarray of float64, shape (k,)
        That voxel's value over the image's maximum, in ``[focus_share, 1]``.
        ``(0, 3)`` and ``(0,)`` without points.
    """
    cfg = config or MigrationConfig()
    img = migrate(x, y, depth, amplitude, cfg)
    if img is None or not img.image.max() > 0:
        return np.zeros((0, 3)), np.zeros(0)
    plan, kz = img.plan()
    peak = plan.max()
    ix, iy = np.nonzero(plan >= cfg.focus_share * peak)
    pts = np.stack(
        [
            img.origin_m[0] + ix * img.cell_m,
            img.origin_m[1] + iy * img.cell_m,
            kz[ix, iy] * img.dz_m,
        ],
        axis=1,
    )
    return pts, plan[ix, iy] / peak
