"""Survey trajectories: where the cart records its traces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scancloud.scene import Area

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Trace positions and headings, in recording order.

    Attributes
    ----------
    x_m, y_m : ndarray of float64, shape (n,), m
        Antenna midpoint on the surface.
    heading_rad : ndarray of float64, shape (n,), rad
        Direction of travel, counter-clockwise from +x (0 = +x, pi = -x).
    """

    x_m: FloatArray
    y_m: FloatArray
    heading_rad: FloatArray

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "heading_rad"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        if not (self.x_m.ndim == 1 and self.x_m.shape == self.y_m.shape == self.heading_rad.shape):
            raise ValueError("x_m, y_m and heading_rad must be 1-D arrays of the same length")

    def __len__(self) -> int:
        return self.x_m.shape[0]


def _n_points(length_m: float, spacing_m: float) -> int:
    """Points ``0, spacing, 2 spacing, ...`` that fit in ``[0, length]`` (1e-9 tolerance)."""
    return int(np.floor(length_m / spacing_m * (1.0 + 1e-9) + 1e-9)) + 1


def lawnmower(
    area: Area, line_spacing_m: float, trace_spacing_m: float, margin_m: float = 0.0
) -> Trajectory:
    """Boustrophedon survey: lines along x, stepped in y, alternating direction.

    Parameters
    ----------
    area : Area
        Survey area.
    line_spacing_m : float
        Distance between survey lines (in y), m; > 0.
    trace_spacing_m : float
        Distance between traces along a line (in x), m; > 0.
    margin_m : float
        Keep-out band inside every edge of the area, m; >= 0.

    Returns
    -------
    Trajectory
        ``n_lines * n_per_line`` traces. Line ``i`` is at ``y = y_min + margin + i * line_spacing``;
        every line holds the same x positions ``x_min + margin + k * trace_spacing`` (the last
        within ``trace_spacing`` of the far edge), even lines run +x (heading 0), odd lines -x
        (heading pi). Turns between lines record nothing.
    """
    if not (line_spacing_m > 0 and trace_spacing_m > 0 and margin_m >= 0):
        raise ValueError("spacings must be > 0 and margin_m >= 0")
    x0, x1 = area.x_min_m + margin_m, area.x_max_m - margin_m
    y0, y1 = area.y_min_m + margin_m, area.y_max_m - margin_m
    if x1 < x0 or y1 < y0:
        raise ValueError(f"margin_m {margin_m} leaves nothing of {area}")
    xs = x0 + trace_spacing_m * np.arange(_n_points(x1 - x0, trace_spacing_m))
    ys = y0 + line_spacing_m * np.arange(_n_points(y1 - y0, line_spacing_m))
    backwards = (np.arange(ys.size) % 2 == 1)[:, None]
    x_grid = np.where(backwards, xs[::-1], xs)
    y_grid = np.broadcast_to(ys[:, None], x_grid.shape)
    heading = np.broadcast_to(np.where(backwards, np.pi, 0.0), x_grid.shape)
    return Trajectory(x_grid.ravel(), y_grid.ravel(), heading.ravel())
