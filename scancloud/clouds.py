"""ScanClouds made offline: a scene surveyed along a path, analysed as the ingest does.

:func:`survey_cloud` runs the fast forward engine along a trajectory in frames and the same
amplitude analysis as the service's ingest (:func:`scancloud.amplitude.analyse`, one cart
state), so a cloud made here is the cloud the service would store for that survey. With
``truth=True`` every point is also labelled with whether the scene's objects made it, from the
noise-free difference of the scene with and without its objects (the forward engine is linear
in its arrivals, so that difference is exactly the objects' echoes).

These clouds are the training and evaluation data of the RoI, the signature and the
classifier, and the observations of the learning environment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from scancloud.amplitude import Acquisition, AmplitudeConfig, CartState, analyse, envelope
from scancloud.forward import simulate_ascans
from scancloud.scene import Area, Scene
from scancloud.shapes import with_objects
from scancloud.trajectory import Trajectory, lawnmower

FloatArray = npt.NDArray[np.float64]

FRAME_TRACES = 512
"""Traces simulated and analysed per call (bounded memory, the ingest's batching)."""
OBJECT_SHARE = 0.5
"""A point is the object's when the objects' own envelope there is at least this share of it."""


@dataclass(frozen=True, eq=False)
class ScanCloud:
    """Points of a ScanCloud, one row per picked envelope peak.

    Attributes
    ----------
    x_m, y_m : ndarray of float64, shape (n,), m
        Antenna midpoint of the point's trace.
    depth_m : ndarray of float64, shape (n,), m
        Depth below the surface (from the survey's velocity).
    twt_ns : ndarray of float64, shape (n,), ns
        Two-way travel time.
    amplitude : ndarray of float64, shape (n,)
        Envelope over the cart's direct-wave reference (``r_amp``).
    trace : ndarray of int64, shape (n,)
        Index of the point's trace in the trajectory (the cart's ``seq``).
    polarity : ndarray of int8, shape (n,)
        Sign of the reflection at the point (:attr:`scancloud.amplitude.Picks.polarity`).
    is_object : ndarray of bool, shape (n,) or None
        Ground truth: the scene's objects made the point (None when not computed).
    """

    x_m: FloatArray
    y_m: FloatArray
    depth_m: FloatArray
    twt_ns: FloatArray
    amplitude: FloatArray
    trace: npt.NDArray[np.int64]
    polarity: npt.NDArray[np.int8]
    is_object: npt.NDArray[np.bool_] | None = None

    def __len__(self) -> int:
        return int(self.x_m.shape[0])

    @property
    def xyz(self) -> FloatArray:
        """``(x, y, depth)`` per point, shape (n, 3), m."""
        return np.stack([self.x_m, self.y_m, self.depth_m], axis=1)

    def subset(self, keep: npt.ArrayLike) -> ScanCloud:
        """The points selected by a boolean mask or an index array."""
        k = np.asarray(keep)
        return ScanCloud(
            self.x_m[k],
            self.y_m[k],
            self.depth_m[k],
            self.twt_ns[k],
            self.amplitude[k],
            self.trace[k],
            self.polarity[k],
            None if self.is_object is None else self.is_object[k],
        )

    @classmethod
    def empty(cls) -> ScanCloud:
        """A cloud without points."""
        f = np.empty(0)
        return cls(f, f, f, f, f, np.empty(0, np.int64), np.empty(0, np.int8), np.empty(0, bool))


def acquisition(scene: Scene) -> Acquisition:
    """The ingest's :class:`~scancloud.amplitude.Acquisition` for traces of ``scene``."""
    a = scene.antenna
    return Acquisition(
        dt_ns=a.dt_ns,
        time_zero_sample=float(a.time_zero_sample),
        antenna_freq_hz=a.freq_hz,
        antenna_offset_m=a.offset_m,
        velocity_m_per_ns=scene.medium.velocity_m_per_ns,
    )


def object_envelope(scene: Scene, path: Trajectory) -> npt.NDArray[np.float32]:
    """Envelope of the objects' own echoes along ``path``, noise free, shape (n, n_samples).

    The difference of the scene simulated with and without its objects (same medium, surface
    and clutter, no noise, so the generator below draws only zeros' worth of noise).
    """
    quiet = replace(scene, antenna=replace(scene.antenna, noise_std=0.0))
    rng = np.random.default_rng(0)
    kw = {"heading_rad": path.heading_rad}
    full = simulate_ascans(quiet, path.x_m, path.y_m, rng, **kw)
    bare = simulate_ascans(with_objects(quiet, ()), path.x_m, path.y_m, rng, **kw)
    return envelope(full - bare)


def survey_cloud(
    scene: Scene,
    path: Trajectory,
    rng: np.random.Generator,
    config: AmplitudeConfig | None = None,
    *,
    stacks: int | npt.ArrayLike = 1,
    truth: bool = True,
    frame_traces: int = FRAME_TRACES,
) -> ScanCloud:
    """Survey ``scene`` along ``path`` and pick its ScanCloud as the ingest would.

    Parameters
    ----------
    scene : Scene
        What is surveyed.
    path : Trajectory
        Trace positions and headings, in recording order (one cart).
    rng : numpy.random.Generator
        Receiver noise.
    config : AmplitudeConfig, optional
        The ingest's analysis parameters (its defaults when None).
    stacks : int or array_like of int, keyword only
        Shots per trace (scalar or one per trace): the receiver noise of a trace of ``beta``
        is ``1 / sqrt(beta)`` of one shot's, and the ingest picks it against its threshold
        for ``beta`` (:meth:`scancloud.amplitude.AmplitudeConfig.trace_thresholds`).
    truth : bool, keyword only
        Label every point with :attr:`ScanCloud.is_object`.
    frame_traces : int, keyword only
        Traces per simulated and analysed batch.

    Returns
    -------
    ScanCloud
        The picked points; ``trace`` indexes ``path``.

    Notes
    -----
    A point is the object's when the objects' noise-free envelope at its sample, over the
    cart's direct-wave reference, is at least :data:`OBJECT_SHARE` of the point's amplitude:
    the object made most of that peak.
    """
    config = config or AmplitudeConfig()
    acq = acquisition(scene)
    state = CartState()
    n = len(path)
    stack = np.broadcast_to(np.asarray(stacks), (n,))
    parts: list[tuple[np.ndarray, ...]] = []
    for lo in range(0, n, frame_traces):
        hi = min(lo + frame_traces, n)
        sub = Trajectory(path.x_m[lo:hi], path.y_m[lo:hi], path.heading_rad[lo:hi])
        traces = simulate_ascans(
            scene, sub.x_m, sub.y_m, rng, stack[lo:hi], heading_rad=sub.heading_rad
        )
        picks = analyse(traces, acq, config, state, stack[lo:hi])
        trace = picks.trace + lo
        is_obj = np.zeros(len(picks), bool)
        if truth and scene.objects and len(picks):
            env = object_envelope(scene, sub)
            sample = np.rint(picks.twt_ns / acq.dt_ns + acq.time_zero_sample).astype(np.int64)
            sample = np.clip(sample, 0, env.shape[1] - 1)
            own = env[picks.trace, sample] / state.reference
            is_obj = own >= OBJECT_SHARE * picks.amplitude
        parts.append(
            (
                path.x_m[trace],
                path.y_m[trace],
                picks.depth_m.astype(np.float64),
                picks.twt_ns.astype(np.float64),
                picks.amplitude.astype(np.float64),
                trace,
                picks.polarity,
                is_obj,
            )
        )
    if not parts:
        return ScanCloud.empty()
    cols = [np.concatenate(c) for c in zip(*parts, strict=True)]
    return ScanCloud(*cols[:7], is_object=cols[7] if truth else None)


def partial_path(path: Trajectory, fraction: float, rng: np.random.Generator) -> Trajectory:
    """A contiguous stretch of ``path`` holding ``fraction`` of its traces (a short survey).

    Parameters
    ----------
    path : Trajectory
        The full survey path.
    fraction : float
        Share of the traces kept, in (0, 1].
    rng : numpy.random.Generator
        Draws where the stretch starts.

    Returns
    -------
    Trajectory
        ``max(1, round(fraction * len(path)))`` consecutive traces.
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    n = len(path)
    k = max(1, round(fraction * n))
    start = int(rng.integers(0, n - k + 1))
    sl = slice(start, start + k)
    return Trajectory(path.x_m[sl], path.y_m[sl], path.heading_rad[sl])


def block_path(
    area: Area,
    centre_m: tuple[float, float],
    cells: tuple[int, int],
    rng: np.random.Generator,
    cell_m: float = 0.5,
    line_spacing_m: float = 0.25,
    trace_spacing_m: float = 0.05,
) -> Trajectory:
    """A lawnmower over a random block of map cells holding ``centre_m`` (an adaptive survey).

    What an echo-seeking survey such as :mod:`scancloud.frontier` leaves once it has found an
    object: a few cells of the area around the echoes surveyed densely in lawnmower lines, the
    rest not at all. The block is ``nx`` by ``ny`` cells (each drawn uniformly from
    ``cells``), placed uniformly among the positions that hold the cell of ``centre_m`` and
    clipped to the area.

    Parameters
    ----------
    area : Area
        The survey area, whose corner the cells start from.
    centre_m : tuple of 2 floats
        A point the block holds (the object's plan centre), m.
    cells : tuple of 2 ints
        Smallest and largest side of the block, in cells (``1 <= low <= high``).
    rng : numpy.random.Generator
        Draws the block's sides and position.
    cell_m : float
        Side of a cell, m (the observation's coarse map: 4 m / 8).
    line_spacing_m, trace_spacing_m : float
        The lawnmower's spacings, m.

    Returns
    -------
    Trajectory
        The lawnmower over the block (see :func:`scancloud.trajectory.lawnmower`).
    """
    lo, hi = cells
    if not 1 <= lo <= hi:
        raise ValueError(f"cells must satisfy 1 <= low <= high, got {cells}")
    if cell_m <= 0:
        raise ValueError(f"cell_m must be > 0, got {cell_m}")
    bounds = []
    for origin, end, c in (
        (area.x_min_m, area.x_max_m, centre_m[0]),
        (area.y_min_m, area.y_max_m, centre_m[1]),
    ):
        n_cells = max(1, math.ceil((end - origin) / cell_m - 1e-9))
        home = min(max(int((c - origin) // cell_m), 0), n_cells - 1)
        side = int(rng.integers(lo, hi + 1))
        first = int(rng.integers(home - side + 1, home + 1))
        first, last = max(first, 0), min(first + side, n_cells)
        bounds.append((origin + first * cell_m, min(origin + last * cell_m, end)))
    (x0, x1), (y0, y1) = bounds
    return lawnmower(Area(x0, x1, y0, y1), line_spacing_m, trace_spacing_m)
