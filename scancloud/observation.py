"""The adaptive cart's observation: one function for the learning environment and the live cart.

Per ``PAPER_NOTES.md`` (MDP and DDPG) the state holds the cart's operating state and what the
ScanCloud holds so far, enough for a policy to generalise to unseen scenes (Algorithm 1's
``(x, y)`` alone can only learn one fixed path). :func:`build_observation` assembles, as one
float32 vector laid out by :func:`observation_layout`:

* the cart: position in the area scaled to ``[-1, 1]``, heading ``(cos, sin)``, battery and
  elapsed steps as shares, steps since the last analysis over the period ``I``;
* the latest envelope: the strongest pick of the last step's traces in each of
  :attr:`ObservationConfig.envelope_bins` depth bins (log scale, :func:`amplitude_level`);
* a coarse map of the area (:attr:`ObservationConfig.map_cells` squared cells, world
  aligned): the share of each cell the cart's traces covered, and the strongest pick in it;
* the last analysis: the shape class probabilities, ``r_sc`` and ``r_roi``.

The environment (:mod:`scancloud.env`) passes its own cloud; the live cart passes the points
the service returned for its survey and the service's latest analysis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scancloud.labels import SHAPES
from scancloud.scene import Area

FloatArray = npt.NDArray[np.float64]

LEVEL_FLOOR = 1e-4
"""Amplitudes at or below this (over the direct wave) read 0 in :func:`amplitude_level`."""


@dataclass(frozen=True)
class ObservationConfig:
    """Resolution of the observation.

    Attributes
    ----------
    envelope_bins : int
        Depth bins of the latest envelope's summary.
    max_depth_m : float
        Depth the envelope bins span, m.
    map_cells : int
        Cells per side of the coarse map of the area.
    coverage_traces : int
        Traces in one map cell that count as full coverage of it.
    """

    envelope_bins: int = 16
    max_depth_m: float = 2.0
    map_cells: int = 8
    coverage_traces: int = 20

    def __post_init__(self) -> None:
        if self.envelope_bins < 1 or self.map_cells < 1 or self.coverage_traces < 1:
            raise ValueError("envelope_bins, map_cells and coverage_traces must be >= 1")
        if self.max_depth_m <= 0:
            raise ValueError(f"max_depth_m must be > 0, got {self.max_depth_m}")


CART_FEATURES = ("x", "y", "cos_heading", "sin_heading", "battery", "elapsed", "since_analysis")
"""The cart part of the observation, in order."""


def observation_layout(cfg: ObservationConfig) -> dict[str, slice]:
    """Where each part lies in the observation vector (``cart``, ``envelope``, ``coverage``,
    ``map_amplitude``, ``probabilities``, ``r_sc``, ``r_roi``)."""
    sizes = {
        "cart": len(CART_FEATURES),
        "envelope": cfg.envelope_bins,
        "coverage": cfg.map_cells**2,
        "map_amplitude": cfg.map_cells**2,
        "probabilities": len(SHAPES),
        "r_sc": 1,
        "r_roi": 1,
    }
    out, lo = {}, 0
    for name, size in sizes.items():
        out[name] = slice(lo, lo + size)
        lo += size
    return out


def observation_size(cfg: ObservationConfig) -> int:
    """Length of the observation vector."""
    return max(s.stop for s in observation_layout(cfg).values())


def observation_bounds(cfg: ObservationConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of every entry (float32), for a ``gymnasium.spaces.Box``."""
    lay = observation_layout(cfg)
    low = np.zeros(observation_size(cfg), np.float32)
    high = np.ones_like(low)
    low[lay["cart"].start : lay["cart"].start + 4] = -1.0
    return low, high


def amplitude_level(amplitude: npt.ArrayLike) -> FloatArray:
    """Amplitude over the direct wave on a log scale in ``[0, 1]``: 0 at :data:`LEVEL_FLOOR`
    and below, 1 at 1 and above.

    Parameters
    ----------
    amplitude : array_like of float
        Normalised envelope amplitudes (``r_amp`` units).

    Returns
    -------
    ndarray of float64
        ``clip(log10(a / floor) / -log10(floor), 0, 1)``.

    Examples
    --------
    >>> amplitude_level([1e-5, 1e-4, 1e-2, 1.0, 3.0]).tolist()
    [0.0, 0.0, 0.5, 1.0, 1.0]
    """
    a = np.maximum(np.asarray(amplitude, np.float64), LEVEL_FLOOR)
    return np.clip(np.log10(a / LEVEL_FLOOR) / -math.log10(LEVEL_FLOOR), 0.0, 1.0)


def _cells(area: Area, n: int, x: FloatArray, y: FloatArray) -> np.ndarray:
    """Flat map-cell index of each plan position (clipped into the area)."""
    fx = (x - area.x_min_m) / (area.x_max_m - area.x_min_m)
    fy = (y - area.y_min_m) / (area.y_max_m - area.y_min_m)
    ix = np.clip((fx * n).astype(np.int64), 0, n - 1)
    iy = np.clip((fy * n).astype(np.int64), 0, n - 1)
    return iy * n + ix


def build_observation(
    cfg: ObservationConfig,
    area: Area,
    cart_xy_m: tuple[float, float],
    heading_rad: float,
    battery_share: float,
    elapsed_share: float,
    since_analysis_share: float,
    trace_xy_m: npt.ArrayLike,
    points: npt.ArrayLike,
    latest_points: npt.ArrayLike,
    probabilities: npt.ArrayLike | None,
    r_sc: float,
    r_roi: float,
) -> np.ndarray:
    """The observation vector of :mod:`scancloud.observation`'s layout.

    Parameters
    ----------
    cfg : ObservationConfig
        Resolution.
    area : Area
        The survey area (positions outside it are clipped to its edge cells).
    cart_xy_m : tuple of 2 floats
        The cart's position, m.
    heading_rad : float
        The cart's heading, rad from +x.
    battery_share, elapsed_share, since_analysis_share : float
        Battery left over capacity, steps taken over the episode's limit, steps since the last
        analysis over the analysis period; each clipped to ``[0, 1]``.
    trace_xy_m : array_like of float, shape (k, 2)
        Every trace position recorded so far (the coverage map).
    points : array_like of float, shape (n, 3)
        The ScanCloud so far: ``(x, y, amplitude)`` of every point (the amplitude map).
    latest_points : array_like of float, shape (j, 2)
        ``(depth, amplitude)`` of the points of the last step's traces (the envelope summary).
    probabilities : array_like of float, shape (len(SHAPES),), optional
        The last analysis' shape probabilities; None before the first (zeros).
    r_sc, r_roi : float
        The last analysis' confidence and RoI reward (0 before the first).

    Returns
    -------
    ndarray of float32, shape (observation_size(cfg),)
        Within :func:`observation_bounds`.
    """
    lay = observation_layout(cfg)
    obs = np.zeros(observation_size(cfg), np.float32)
    w = area.x_max_m - area.x_min_m
    h = area.y_max_m - area.y_min_m
    x, y = cart_xy_m
    obs[lay["cart"]] = np.clip(
        [
            2.0 * (x - area.x_min_m) / w - 1.0,
            2.0 * (y - area.y_min_m) / h - 1.0,
            math.cos(heading_rad),
            math.sin(heading_rad),
            battery_share,
            elapsed_share,
            since_analysis_share,
        ],
        [-1, -1, -1, -1, 0, 0, 0],
        1.0,
    )
    n = cfg.map_cells
    traces = np.asarray(trace_xy_m, np.float64).reshape(-1, 2)
    if traces.shape[0]:
        count = np.bincount(_cells(area, n, traces[:, 0], traces[:, 1]), minlength=n * n)
        obs[lay["coverage"]] = np.minimum(count / cfg.coverage_traces, 1.0)
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    if pts.shape[0]:
        strongest = np.zeros(n * n)
        np.maximum.at(strongest, _cells(area, n, pts[:, 0], pts[:, 1]), pts[:, 2])
        obs[lay["map_amplitude"]] = amplitude_level(strongest) * (strongest > 0)
    latest = np.asarray(latest_points, np.float64).reshape(-1, 2)
    if latest.shape[0]:
        k = cfg.envelope_bins
        b = np.clip((latest[:, 0] / cfg.max_depth_m * k).astype(np.int64), 0, k - 1)
        strongest = np.zeros(k)
        np.maximum.at(strongest, b, latest[:, 1])
        obs[lay["envelope"]] = amplitude_level(strongest) * (strongest > 0)
    if probabilities is not None:
        p = np.asarray(probabilities, np.float64)
        if p.shape != (len(SHAPES),):
            raise ValueError(f"probabilities must have shape ({len(SHAPES)},), got {p.shape}")
        obs[lay["probabilities"]] = np.clip(p, 0.0, 1.0)
    obs[lay["r_sc"]] = np.clip(r_sc, 0.0, 1.0)
    obs[lay["r_roi"]] = np.clip(r_roi, 0.0, 1.0)
    return obs
