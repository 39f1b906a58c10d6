"""Our :class:`~scancloud.scene.Scene` as a gprMax 2-D slice along a cart line.

:func:`slice_from_scene` cuts a scene along the cart line ``y = y_m`` into a
:class:`~scancloud.gprmax_engine.Slice2D` (gprMax 2-D TMz: whatever the plane cuts becomes
infinite across the line): spheres, pipes and boxes by :func:`cut_sphere`, :func:`cut_pipe`
and :func:`cut_box` (:func:`cut_object`), the clutter bodies of
:func:`scancloud.gprmax_scene.clutter_bodies` likewise. :func:`direct_wave_peak_2d` measures
the direct wave of a slice, and :func:`run_scene_2d` runs it and returns the traces in our
layout and on our time axis. The conventions (time, amplitude, polarisation, ground, objects,
extent) are those of :mod:`scancloud.gprmax_scene`, shared with the 3-D models of
:mod:`scancloud.gprmax_scene3d`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scancloud.gprmax_engine import (
    Cylinder2D,
    Ellipse2D,
    Invocation,
    Rect2D,
    Slice2D,
    run_gprmax,
)
from scancloud.gprmax_scene import (
    ClutterSphere,
    FloatArray,
    _cells_up,
    _direct_window_ns,
    _fractal_soil,
    _ground_depth_m,
    _on_grid,
    _pad_m,
    clutter_bodies,
    object_material,
    reach_m,
    signed_envelope_peak,
    time_window_ns,
    to_antenna_axis,
)
from scancloud.scene import Box, BuriedObject, Pipe, Scene, Sphere

log = logging.getLogger(__name__)

Shape2D = Cylinder2D | Ellipse2D | Rect2D
"""What a body becomes in a slice."""
MAX_STRETCH = 8.0
"""A pipe crossing the line at less than ``asin(1 / MAX_STRETCH)`` (7.2 deg) is a band along it."""


# --- cutting bodies with the plane y = y_m ----------------------------------------------------


def cut_sphere(sphere: Sphere, y_m: float, cell_m: float) -> list[Shape2D]:
    """A sphere cut by the plane ``y = y_m``: a circle of radius ``sqrt(a^2 - dy^2)``.

    Parameters
    ----------
    sphere : Sphere
        The body.
    y_m : float
        The plane, m.
    cell_m : float
        Cell size, m: cuts of radius below one cell are left out.

    Returns
    -------
    list of Shape2D
        One :class:`Cylinder2D` (x in scene coordinates), or none.
    """
    x, y, z = sphere.centre_m
    r2 = sphere.radius_m**2 - (y_m - y) ** 2
    if r2 < cell_m**2:
        return []
    eps, sigma = object_material(sphere.material)
    return [Cylinder2D(x, z, math.sqrt(r2), eps, sigma)]


def _slab_interval(y0: float, dy: float, lo: float, hi: float) -> tuple[float, float] | None:
    """The ``t`` in [0, 1] where ``lo <= y0 + t dy <= hi``, or None."""
    if abs(dy) < 1e-12:
        return (0.0, 1.0) if lo <= y0 <= hi else None
    t1, t2 = sorted(((lo - y0) / dy, (hi - y0) / dy))
    t1, t2 = max(t1, 0.0), min(t2, 1.0)
    return (t1, t2) if t1 < t2 else None


def cut_pipe(pipe: Pipe, y_m: float, cell_m: float) -> list[Shape2D]:
    """A pipe cut by the plane ``y = y_m``.

    Parameters
    ----------
    pipe : Pipe
        The body.
    y_m : float
        The plane, m.
    cell_m : float
        Cell size, m: cuts thinner than one cell are left out.

    Returns
    -------
    list of Shape2D
        x in scene coordinates: a :class:`Cylinder2D` (a pipe across the line), an
        :class:`Ellipse2D` (crossing at an angle), a :class:`Rect2D` or a chain of
        :class:`Cylinder2D` (a pipe along the line), or nothing.

    Notes
    -----
    With ``u`` the unit vector of the axis, a pipe whose axis crosses the plane with
    ``|u_y| >= 1 / MAX_STRETCH`` is cut in an ellipse centred on the crossing point, of
    semi-axes ``a / |u_y|`` along the axis' direction in the plane and ``a`` across it: exact
    for a horizontal pipe (the cut of a cylinder by a plane), drawn axis-aligned with the same
    extents for an inclined one (approximation). A perpendicular pipe gives a circle of radius
    ``a``. A pipe nearer to the line's direction (a grazing crossing, or one running along the
    line within ``a`` of the plane) is cut in a band along the part of its axis within ``a`` of
    the plane, of half-height ``sqrt(a^2 - dy^2)`` at the axis' closest approach ``dy``: a
    rectangle when level, else circles of that radius every ``max(cell, h / 2)`` along the
    axis (approximation; it overstates a grazing crossing's ends). The pipe's end faces are
    not modelled; gprMax's 2-D TMz makes every cut infinite across the line.
    """
    p0, p1 = np.asarray(pipe.start_m), np.asarray(pipe.end_m)
    d = p1 - p0
    u = d / np.linalg.norm(d)
    a = pipe.radius_m
    eps, sigma = object_material(pipe.material)
    if abs(u[1]) * MAX_STRETCH >= 1.0:
        t = (y_m - p0[1]) / d[1]
        if not 0.0 <= t <= 1.0 or a < cell_m:
            return []
        x, _, z = p0 + t * d
        w = np.array([u[0], u[2]])
        if np.linalg.norm(w) < 1e-9:
            return [Cylinder2D(float(x), float(z), a, eps, sigma)]
        wx, wz = w / np.linalg.norm(w)
        stretch = a / abs(u[1])
        half_w, half_h = math.hypot(stretch * wx, a * wz), math.hypot(stretch * wz, a * wx)
        return [Ellipse2D(float(x), float(z), half_w, half_h, eps, sigma)]
    span = _slab_interval(p0[1], d[1], y_m - a, y_m + a)
    if span is None:
        return []
    q1, q2 = p0 + span[0] * d, p0 + span[1] * d
    crosses = (q1[1] - y_m) * (q2[1] - y_m) <= 0
    dy = 0.0 if crosses else min(abs(q1[1] - y_m), abs(q2[1] - y_m))
    h = math.sqrt(max(a**2 - dy**2, 0.0))
    if h < cell_m:
        return []
    if abs(q2[2] - q1[2]) < 0.5 * cell_m:
        x_lo, x_hi = sorted((float(q1[0]), float(q2[0])))
        z = 0.5 * float(q1[2] + q2[2])
        return [Rect2D(x_lo, max(x_hi, x_lo + cell_m), z - h, z + h, eps, sigma)]
    length = math.hypot(q2[0] - q1[0], q2[2] - q1[2])
    n = max(2, math.ceil(length / max(cell_m, 0.5 * h)) + 1)
    points = q1[None, :] + np.linspace(0.0, 1.0, n)[:, None] * (q2 - q1)[None, :]
    return [Cylinder2D(float(p[0]), float(p[2]), h, eps, sigma) for p in points]


def box_interval(box: Box, y_m: float) -> tuple[float, float] | None:
    """The x interval where the line ``y = y_m`` crosses a box's footprint, or None.

    The footprint is the rectangle ``|u| <= sx / 2``, ``|v| <= sy / 2`` in the box's own axes
    (``u`` along ``azimuth_rad`` from +x); along the line ``u`` and ``v`` are linear in x, so the
    crossing is the intersection of two intervals.
    """
    cx, cy, _ = box.centre_m
    c, s = math.cos(box.azimuth_rad), math.sin(box.azimuth_rad)
    dy = y_m - cy
    lo, hi = -math.inf, math.inf
    # u = c (x - cx) + s dy,  v = -s (x - cx) + c dy
    for slope, offset, half in (
        (c, s * dy, 0.5 * box.size_m[0]),
        (-s, c * dy, 0.5 * box.size_m[1]),
    ):
        if abs(slope) < 1e-12:
            if abs(offset) > half:
                return None
            continue
        a, b = sorted(((-half - offset) / slope, (half - offset) / slope))
        lo, hi = max(lo, a), min(hi, b)
    return (cx + lo, cx + hi) if lo < hi else None


def cut_box(box: Box, y_m: float, cell_m: float) -> list[Shape2D]:
    """A box cut by the plane ``y = y_m``: the rectangle of :func:`box_interval` x its depths.

    Returns a :class:`Rect2D` (x in scene coordinates), or nothing when the line misses the
    footprint or crosses less than one cell of it. Exact: the box's sides are vertical.
    """
    interval = box_interval(box, y_m)
    if interval is None or interval[1] - interval[0] < cell_m or box.size_m[2] < cell_m:
        return []
    eps, sigma = object_material(box.material)
    bottom = box.centre_m[2] + 0.5 * box.size_m[2]
    return [Rect2D(interval[0], interval[1], box.top_m, bottom, eps, sigma)]


def cut_object(obj: BuriedObject, y_m: float, cell_m: float) -> list[Shape2D]:
    """:func:`cut_sphere`, :func:`cut_pipe` or :func:`cut_box` of a body."""
    if isinstance(obj, Sphere):
        return cut_sphere(obj, y_m, cell_m)
    if isinstance(obj, Pipe):
        return cut_pipe(obj, y_m, cell_m)
    return cut_box(obj, y_m, cell_m)


def _cut_clutter(body: ClutterSphere, y_m: float, cell_m: float, sigma: float) -> list[Cylinder2D]:
    x, y, z = body.centre_m
    r2 = body.radius_m**2 - (y_m - y) ** 2
    if r2 < cell_m**2 or z <= math.sqrt(r2):
        return []
    return [Cylinder2D(x, z, math.sqrt(r2), body.eps_r, sigma)]


def _extent(shape: Shape2D) -> tuple[float, float, float, float]:
    """``(x_min, x_max, top, bottom)`` of a shape, m."""
    if isinstance(shape, Rect2D):
        return shape.x_min_m, shape.x_max_m, shape.top_m, shape.bottom_m
    if isinstance(shape, Ellipse2D):
        hw, hh = shape.half_width_m, shape.half_height_m
    else:
        hw = hh = shape.radius_m
    return shape.x_m - hw, shape.x_m + hw, shape.depth_m - hh, shape.depth_m + hh


def _place(shape: Shape2D, lo: float, hi: float, x0: float) -> Shape2D | None:
    """The shape shifted by ``-x0`` if its centre lies in [lo, hi] (a rectangle: clipped)."""
    if isinstance(shape, Rect2D):
        a, b = max(shape.x_min_m, lo), min(shape.x_max_m, hi)
        if a >= b:
            return None
        return dataclasses.replace(shape, x_min_m=a - x0, x_max_m=b - x0)
    if not lo <= shape.x_m <= hi:
        return None
    return dataclasses.replace(shape, x_m=shape.x_m - x0)


# --- the 2-D slice ----------------------------------------------------------------------------


def _line(x_m: npt.ArrayLike, heading_rad: float | None) -> tuple[FloatArray, float, bool]:
    """Midpoints in increasing order, the direction of travel (+1: +x) and whether reversed."""
    x = np.atleast_1d(np.asarray(x_m, dtype=np.float64))
    if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
        raise ValueError(f"x_m must be a non-empty 1-D array of finite floats, got {x_m!r}")
    reverse = x.size > 1 and x[1] < x[0]
    xs = x[::-1] if reverse else x
    if x.size > 1:
        step = np.diff(xs)
        if not (step[0] > 0 and np.allclose(step, step[0], rtol=0, atol=1e-9)):
            raise ValueError("x_m must be equally spaced and strictly monotonic along the line")
    if heading_rad is None:
        return xs, -1.0 if reverse else 1.0, reverse
    if abs(math.sin(heading_rad)) > 1e-6:
        raise ValueError(f"a slice runs along x: heading_rad must be 0 or pi, got {heading_rad}")
    return xs, math.copysign(1.0, math.cos(heading_rad)), reverse


def slice_from_scene(
    scene: Scene,
    y_m: float,
    x_m: npt.ArrayLike,
    cell_m: float = 0.005,
    *,
    heading_rad: float | None = None,
    depth_m: float | None = None,
    clutter: bool = True,
    omp_threads: int | None = None,
) -> Slice2D:
    """The 2-D gprMax slice of a scene along the cart line ``y = y_m``.

    Parameters
    ----------
    scene : Scene
        Medium, antenna, objects and clutter seed.
    y_m : float
        The line, m.
    x_m : array_like of float, shape (n_traces,), m
        Tx-Rx midpoints along the line, equally spaced (increasing or decreasing); their step
        and ``antenna.offset_m`` must be whole numbers of cells.
    cell_m : float
        FDTD cell size, m; 5 mm gives about 9 cells per shortest wavelength of a 500 MHz
        Ricker (up to ~2.9 f) in eps 20 (wet sand).
    heading_rad : float or None, keyword only
        Direction of travel, 0 (+x) or pi (-x): the Tx trails and the Rx leads. None: the
        order of ``x_m`` (+x for a single trace).
    depth_m : float or None, keyword only
        Ground modelled below the surface (before the padding), m; None: the deepest object,
        layer or (with a soil) the depth the time window sees. Bodies below it are left out.
    clutter : bool, keyword only
        Put the scene's clutter field in (ignored with a soil).
    omp_threads : int or None, keyword only
        OpenMP threads of gprMax (None: gprMax's default).

    Returns
    -------
    Slice2D
        Slice x ``= scene x - x0`` for a grid-aligned ``x0``; its midpoints, in increasing
        order, are the sorted ``x_m - x0``.

    Raises
    ------
    ValueError
        When the midpoints are not equally spaced, their step or the antenna offset is not a
        whole number of cells, or the heading is not along x.

    Notes
    -----
    See :mod:`scancloud.gprmax_scene` for the ground, the objects and the extent. A sphere
    whose centre is within its radius of the plane becomes the circle ``sqrt(a^2 - dy^2)``; a
    pipe becomes its cut (:func:`cut_pipe`); a box its rectangle (:func:`cut_box`). Bodies the
    plane misses are not in the slice at all, and bodies it cuts become infinite across the
    line (2-D TMz): a sphere answers like a pipe there. The time window covers
    ``antenna.t_ns``, the source is a Ricker of ``antenna.freq_hz``.
    """
    ant, medium = scene.antenna, scene.medium
    xs, direction, _ = _line(x_m, heading_rad)
    step = float(xs[1] - xs[0]) if xs.size > 1 else 0.0
    for what, value in (("antenna offset_m", ant.offset_m), ("the trace step", step)):
        if not _on_grid(value, cell_m):
            raise ValueError(
                f"{what} = {value:.6g} m is not a whole number of {cell_m} m cells: choose "
                "a cell size that divides both the trace step and the antenna offset"
            )
    step = round(step / cell_m) * cell_m
    offset = direction * round(ant.offset_m / cell_m) * cell_m
    tx = xs - 0.5 * offset
    ends = np.concatenate([tx, tx + offset])
    lo = min(scene.area.x_min_m, float(ends.min()))
    hi = max(scene.area.x_max_m, float(ends.max()))
    pad = _pad_m(cell_m)
    first_cells = _cells_up(float(tx[0]) - (lo - pad), cell_m)
    x0 = float(tx[0]) - first_cells * cell_m
    length = _cells_up(hi + pad - x0, cell_m) * cell_m

    visible = reach_m(scene) if depth_m is None else depth_m
    shapes = [s for obj in scene.objects for s in cut_object(obj, y_m, cell_m)]
    placed = _placed(shapes, lo, hi, x0, visible, depth_m)
    ground = (
        _ground_depth_m(scene, [_extent(s)[3] for s in placed], cell_m)
        if depth_m is None
        else _cells_up(depth_m + pad, cell_m) * cell_m
    )
    cut_clutter = [
        c
        for b in (clutter_bodies(scene) if clutter else [])
        for c in _cut_clutter(b, y_m, cell_m, medium.sigma_s_per_m)
    ]
    ground_bodies = _placed(cut_clutter, lo, hi, x0, visible, ground - pad)
    return Slice2D(
        title=f"scancloud scene slice y = {y_m:.4f} m, x0 = {x0:.4f} m",
        length_m=length,
        ground_depth_m=ground,
        air_m=_cells_up(pad, cell_m) * cell_m,
        cell_m=cell_m,
        time_window_ns=time_window_ns(ant),
        freq_hz=ant.freq_hz,
        offset_m=offset,
        first_tx_x_m=first_cells * cell_m,
        step_m=step,
        n_traces=int(xs.size),
        eps_r=medium.eps_r,
        sigma_s_per_m=medium.sigma_s_per_m,
        soil=_fractal_soil(scene),
        cylinders=tuple(s for s in placed if isinstance(s, Cylinder2D)),
        ellipses=tuple(s for s in placed if isinstance(s, Ellipse2D)),
        rects=tuple(s for s in placed if isinstance(s, Rect2D)),
        layers=medium.layers,
        clutter=tuple(s for s in ground_bodies if isinstance(s, Cylinder2D)),
        omp_threads=omp_threads,
    )


def _placed(
    shapes: Sequence[Shape2D],
    lo: float,
    hi: float,
    x0: float,
    visible_m: float,
    depth_m: float | None,
) -> list[Shape2D]:
    """The shapes inside [lo, hi] whose top the window sees (and above ``depth_m``), shifted."""
    placed = []
    for shape in shapes:
        _, _, top, bottom = _extent(shape)
        kept = _place(shape, lo, hi, x0) if top < visible_m else None
        if kept is None or (depth_m is not None and bottom > depth_m):
            log.debug("left out of the slice: %s", shape)
        else:
            placed.append(kept)
    return placed


def direct_wave_peak_2d(
    sl: Slice2D, workdir: Path, invocation: Invocation = Invocation.IN_PROCESS
) -> float:
    """Signed envelope peak of the direct wave of a slice, V/m.

    Parameters
    ----------
    sl : Slice2D
        The slice; its first trace's position is used.
    workdir : pathlib.Path
        Folder of the run (``background.in`` and its output there are overwritten).
    invocation : Invocation
        How gprMax is started.

    Returns
    -------
    float
        :func:`~scancloud.gprmax_scene.signed_envelope_peak` of one trace of the slice
        without its objects (ground, layers and soil kept), run for ``sqrt(2)/f + |offset|
        sqrt(eps_max) / c0 + DIRECT_WINDOW_PERIODS / f``: the direct air wave and the ground
        wave, which overlap at GPR offsets, and nothing from deeper down.
    """
    eps_max = max([sl.eps_r, *(layer.eps_r for layer in sl.layers)])
    window = _direct_window_ns(sl.freq_hz, sl.offset_m, eps_max, sl.time_window_ns)
    probe = dataclasses.replace(
        sl, n_traces=1, step_m=0.0, time_window_ns=window, cylinders=(), ellipses=(), rects=()
    )
    run = run_gprmax(probe, workdir, without_objects=True, invocation=invocation)
    return signed_envelope_peak(run.traces[0])


def run_scene_2d(
    scene: Scene,
    y_m: float,
    x_m: npt.ArrayLike,
    workdir: Path,
    *,
    cell_m: float = 0.005,
    heading_rad: float | None = None,
    without_objects: bool = False,
    direct_peak: float | None = None,
    invocation: Invocation = Invocation.IN_PROCESS,
    omp_threads: int | None = None,
) -> npt.NDArray[np.float32]:
    """Traces of a cart line through gprMax's 2-D slice, on our time axis.

    Parameters
    ----------
    scene : Scene
        The scene.
    y_m : float
        The line, m.
    x_m : array_like of float, shape (n_traces,), m
        Midpoints along it, equally spaced (see :func:`slice_from_scene`).
    workdir : pathlib.Path
        Folder for gprMax's input and output files (created; overwritten).
    cell_m : float, keyword only
        FDTD cell size, m.
    heading_rad : float or None, keyword only
        0 or pi; None follows the order of ``x_m``.
    without_objects : bool, keyword only
        Run the ground alone (layers, soil and clutter kept): the background run.
    direct_peak : float or None, keyword only
        Signed direct-wave peak to divide by (:func:`direct_wave_peak_2d`); None measures it.
    invocation : Invocation, keyword only
        How gprMax is started.
    omp_threads : int or None, keyword only
        OpenMP threads of gprMax.

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, scene.antenna.n_samples), in the order of ``x_m``, on
        ``scene.antenna.t_ns``; the direct wave's envelope peak is 1.0 (positive extremum).

    Notes
    -----
    gprMax runs ``n_traces`` models (``#src_steps``), plus a short one for the direct wave
    unless ``direct_peak`` is given. No receiver noise is added.
    """
    workdir = Path(workdir)
    x = np.atleast_1d(np.asarray(x_m, dtype=np.float64))
    sl = slice_from_scene(scene, y_m, x, cell_m, heading_rad=heading_rad, omp_threads=omp_threads)
    run = run_gprmax(sl, workdir, without_objects=without_objects, invocation=invocation)
    if direct_peak is None:
        direct_peak = direct_wave_peak_2d(sl, workdir / "direct", invocation)
    traces = to_antenna_axis(run.traces, run.dt_ns, run.delay_ns, scene.antenna)
    traces /= np.float32(direct_peak)
    log.debug("gprMax 2-D: %.3f s per trace", run.seconds_per_trace)
    return traces[::-1] if x.size > 1 and x[1] < x[0] else traces
