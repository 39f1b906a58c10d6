"""Our :class:`~scancloud.scene.Scene` as gprMax models: 2-D slices along cart lines, small 3-D.

:func:`slice_from_scene` cuts a scene along the cart line ``y = y_m`` into a
:class:`~scancloud.gprmax_engine.Slice2D` (gprMax 2-D TMz: whatever the plane cuts becomes
infinite across the line), :func:`run_scene_2d` runs it and returns the traces in our layout
and on our time axis. :func:`to_gprmax_input_3d` and :func:`run_scene_3d` do the same with a
full 3-D model of a small scene.

Conventions shared by both:

* **Time**: our sample ``i`` is at ``t_ns[i] = (i - time_zero_sample) * dt_ns`` after the peak
  of the emitted pulse (:attr:`scancloud.scene.Antenna.t_ns`); gprMax's Ricker peaks
  ``sqrt(2) / f`` after its ``t = 0``. Each gprMax trace is read at ``t_ns + sqrt(2) / f`` by
  linear interpolation (:func:`to_antenna_axis`); times before gprMax's start read 0.
* **Amplitude**: divided by the signed envelope peak of the direct wave, measured on a short
  run of the same model without its objects (:func:`direct_wave_peak_2d`,
  :func:`direct_wave_peak_3d`), so the direct wave has envelope peak 1.0 and its largest
  extremum is positive, like the fast engine's direct wave (amplitude 1, a positive Ricker).
* **Polarisation**: a Hertzian dipole Tx and a receiver on the surface, both horizontal and
  perpendicular to the line (broadside, the usual GPR antenna orientation), the Tx trailing
  and the Rx leading by ``antenna.offset_m`` along the heading, as in
  :func:`scancloud.forward.antenna_positions`.
* **Ground**: the host medium's ``eps_r`` / ``sigma_s_per_m``, or, when ``medium.soil`` is set,
  gprMax's ``#soil_peplinski`` on a ``#fractal_box`` seeded with ``scene.clutter_seed``; the
  medium's layers as boxes over it; the clutter field of the fast engine
  (:func:`scancloud.forward.clutter_scatterers`) as small dielectric bodies when there is no
  soil (the fractal soil is the clutter otherwise). The surface kind (rough, grass, water) is
  not modelled: the surface is flat.
* **Objects**: PEC as gprMax's ``pec``; the others by :attr:`ObjectMaterial.eps_r` and the
  conductivity :data:`OBJECT_SIGMA_S_PER_M`. Bodies smaller than one cell are left out (gprMax
  refuses shapes that occupy no cell).
* **Extent**: along the line the model spans the scene's area and the antennas; it reaches down
  to the deepest object, layer or (with soil) the deepest point an echo can return from within
  the time window (``depth_m`` overrides it); :data:`PML_CELLS` + :data:`MARGIN_CELLS` cells of
  padding (gprMax's default PML inside) surround it all, air included. Objects whose top lies
  deeper than the window can see are left out, and so is the clutter below the modelled ground
  (it does not deepen the model: pass ``depth_m = reach_m(scene)`` for all of it).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scancloud.amplitude import envelope
from scancloud.forward import antenna_positions, clutter_scatterers
from scancloud.gprmax_engine import (
    Cylinder2D,
    Ellipse2D,
    FractalSoil2D,
    GprMaxError,
    Invocation,
    Rect2D,
    Slice2D,
    run_gprmax,
    run_gprmax_input,
)
from scancloud.medium import C0_M_PER_NS, velocity_m_per_ns
from scancloud.scene import Antenna, Box, BuriedObject, ObjectMaterial, Pipe, Scene, Sphere
from scancloud.wavelet import ricker_delay_ns

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]
Shape2D = Cylinder2D | Ellipse2D | Rect2D
"""What a body becomes in a slice."""

PML_CELLS = 10
"""Thickness of gprMax's default PML, cells (it lies inside the domain)."""
MARGIN_CELLS = 10
"""Cells between the PML and anything modelled (antennas, area, bodies)."""
CELL_BUDGET_3D = 4_000_000
"""Largest 3-D domain :func:`to_gprmax_input_3d` builds, cells."""
MAX_STRETCH = 8.0
"""A pipe crossing the line at less than ``asin(1 / MAX_STRETCH)`` (7.2 deg) is a band along it."""
DIRECT_WINDOW_PERIODS = 2.0
"""Periods of the centre frequency after the ground wave that the direct-wave run lasts."""
CLUTTER_MAX_EPS_R = 81.0
"""Largest permittivity given to a clutter body (that of water)."""
OBJECT_SIGMA_S_PER_M: dict[ObjectMaterial, float] = {
    ObjectMaterial.PEC: 0.0,
    ObjectMaterial.PVC: 0.0,
    ObjectMaterial.WATER: 0.01,
    ObjectMaterial.CONCRETE: 0.01,
    ObjectMaterial.AIR: 0.0,
}
"""Conductivity of each object material in gprMax, S/m: PVC and air lossless; fresh water
(0.005-0.05 S/m) and moist concrete (0.001-0.1 S/m) at 0.01 S/m; ignored for PEC."""


def object_material(material: ObjectMaterial) -> tuple[float | None, float]:
    """``(eps_r, sigma_s_per_m)`` of an object material in gprMax; eps_r None is ``pec``."""
    return material.eps_r, OBJECT_SIGMA_S_PER_M[material]


def _pad_m(cell_m: float) -> float:
    return (PML_CELLS + MARGIN_CELLS) * cell_m


def _cells_up(length_m: float, cell_m: float) -> int:
    """Whole cells covering ``length_m`` (1e-6 cell tolerance)."""
    return math.ceil(length_m / cell_m - 1e-6)


def _on_grid(length_m: float, cell_m: float) -> bool:
    cells = length_m / cell_m
    return abs(cells - round(cells)) <= 1e-6


def time_window_ns(antenna: Antenna) -> float:
    """gprMax time window covering ``antenna.t_ns`` (plus two samples), ns."""
    return ricker_delay_ns(antenna.freq_hz) + float(antenna.t_ns[-1]) + 2.0 * antenna.dt_ns


def reach_m(scene: Scene) -> float:
    """Farthest distance from the antennas an echo can return from within the window, m.

    ``v_max * t_max / 2`` with ``v_max`` the fastest of the host and its layers and ``t_max``
    the last time of ``scene.antenna.t_ns``.
    """
    eps_min = min([scene.medium.eps_r, *(layer.eps_r for layer in scene.medium.layers)])
    return float(velocity_m_per_ns(eps_min)) * max(float(scene.antenna.t_ns[-1]), 0.0) / 2.0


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


def clutter_eps_r(reflection: FloatArray, host_eps_r: float) -> FloatArray:
    """Permittivity of a clutter body reflecting with ``R`` from the host, float64 like ``R``.

    Inverts :func:`scancloud.medium.reflection_coefficient`:
    ``sqrt(eps) = sqrt(eps_host) (1 - R) / (1 + R)``, clipped to [1, CLUTTER_MAX_EPS_R].
    """
    r = np.clip(np.asarray(reflection, dtype=np.float64), -0.999, 0.999)
    eps = host_eps_r * ((1.0 - r) / (1.0 + r)) ** 2
    return np.clip(eps, 1.0, CLUTTER_MAX_EPS_R)


@dataclass(frozen=True)
class ClutterSphere:
    """A clutter body of the ground: a sphere of its own permittivity, the host's conductivity.

    Attributes
    ----------
    centre_m : tuple of 3 floats, m
        ``(x, y, depth)``.
    radius_m : float
        Radius, m.
    eps_r : float
        Relative permittivity, in [1, CLUTTER_MAX_EPS_R].
    """

    centre_m: tuple[float, float, float]
    radius_m: float
    eps_r: float


def clutter_bodies(scene: Scene) -> list[ClutterSphere]:
    """The fast engine's clutter field as dielectric spheres.

    Returns
    -------
    list of ClutterSphere
        One per scatterer of :func:`scancloud.forward.clutter_scatterers`, of permittivity
        :func:`clutter_eps_r`; none when the medium has a soil (its fractal field is the
        clutter) or no clutter.
    """
    medium = scene.medium
    if medium.soil is not None or medium.clutter == 0:
        return []
    field = clutter_scatterers(scene)
    eps = clutter_eps_r(field.reflection, medium.eps_r)
    return [
        ClutterSphere((float(c[0]), float(c[1]), float(c[2])), float(r), float(e))
        for c, r, e in zip(field.centre_m, field.radius_m, eps, strict=True)
    ]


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


def _ground_depth_m(scene: Scene, shapes_bottom_m: Sequence[float], cell_m: float) -> float:
    """Ground thickness: deepest body, layer or (soil) visible depth, plus the padding."""
    deepest = [0.0, *shapes_bottom_m, sum(layer.thickness_m for layer in scene.medium.layers)]
    if scene.medium.soil is not None:
        deepest.append(reach_m(scene))
    return _cells_up(max(deepest) + _pad_m(cell_m), cell_m) * cell_m


def _fractal_soil(scene: Scene) -> FractalSoil2D | None:
    s = scene.medium.soil
    if s is None:
        return None
    return FractalSoil2D(
        s.sand_fraction,
        s.clay_fraction,
        s.bulk_density_g_cm3,
        s.sand_density_g_cm3,
        s.water_fraction_low,
        s.water_fraction_high,
        n_materials=s.n_materials,
        seed=scene.clutter_seed,
    )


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
    See the module docstring for the ground, the objects and the extent. A sphere whose centre
    is within its radius of the plane becomes the circle ``sqrt(a^2 - dy^2)``; a pipe becomes
    its cut (:func:`cut_pipe`); a box its rectangle (:func:`cut_box`). Bodies the plane misses
    are not in the slice at all, and bodies it cuts become infinite across the line (2-D TMz):
    a sphere answers like a pipe there. The time window covers ``antenna.t_ns``, the source is
    a Ricker of ``antenna.freq_hz``.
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


def to_antenna_axis(
    traces: np.ndarray, dt_ns: float, delay_ns: float, antenna: Antenna
) -> npt.NDArray[np.float32]:
    """gprMax traces resampled onto our time axis ``antenna.t_ns``.

    Parameters
    ----------
    traces : numpy.ndarray
        float (n_traces, n_gprmax_samples), gprMax's sample ``k`` at ``k * dt_ns``.
    dt_ns : float
        gprMax's time step, ns.
    delay_ns : float
        Time of the source pulse's peak in gprMax's time, ns (``sqrt(2) / f``).
    antenna : Antenna
        Our time axis (``t_ns``, relative to the pulse peak).

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, antenna.n_samples): linear interpolation at ``t_ns + delay_ns``,
        0 outside gprMax's window.
    """
    traces = np.asarray(traces, dtype=np.float64)
    pos = (antenna.t_ns + delay_ns) / dt_ns
    n = traces.shape[1]
    inside = (pos >= 0) & (pos <= n - 1)
    i0 = np.clip(np.floor(pos).astype(np.int64), 0, max(n - 2, 0))
    w = np.clip(pos - i0, 0.0, 1.0)
    i1 = np.minimum(i0 + 1, n - 1)
    out = traces[:, i0] * (1.0 - w) + traces[:, i1] * w
    out[:, ~inside] = 0.0
    return out.astype(np.float32)


def signed_envelope_peak(trace: np.ndarray) -> float:
    """Envelope maximum of a trace, signed like its largest extremum.

    Parameters
    ----------
    trace : numpy.ndarray
        float (n_samples,).

    Returns
    -------
    float
        ``max(envelope) * sign(trace[argmax |trace|])``.

    Raises
    ------
    GprMaxError
        When the trace is all zero (no direct wave reached the receiver).
    """
    x = np.asarray(trace, dtype=np.float64)
    peak = float(envelope(x[None, :])[0].max())
    if not peak > 0:
        raise GprMaxError("the direct-wave run recorded nothing at the receiver")
    return math.copysign(peak, float(x[np.argmax(np.abs(x))]))


def _direct_window_ns(freq_hz: float, offset_m: float, eps_max: float, full_ns: float) -> float:
    delay = ricker_delay_ns(freq_hz)
    ground_wave = abs(offset_m) * math.sqrt(eps_max) / C0_M_PER_NS
    return min(full_ns, delay + ground_wave + DIRECT_WINDOW_PERIODS * 1e9 / freq_hz)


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
        :func:`signed_envelope_peak` of one trace of the slice without its objects (ground,
        layers and soil kept), run for ``sqrt(2)/f + |offset| sqrt(eps_max) / c0 +
        DIRECT_WINDOW_PERIODS / f``: the direct air wave and the ground wave, which overlap
        at GPR offsets, and nothing from deeper down.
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


# --- small 3-D models -------------------------------------------------------------------------

Body3D = Sphere | Pipe | Box | ClutterSphere
"""What a 3-D model holds."""


@dataclass(frozen=True)
class _Domain3D:
    """A 3-D domain: gprMax ``(X, Y, Z) = (x - x0_m, ground_m - depth, y - y0_m)``, Y up."""

    x0_m: float
    y0_m: float
    size_x_m: float
    size_y_m: float
    ground_m: float
    air_m: float
    cell_m: float

    @property
    def cells(self) -> int:
        height = self.ground_m + self.air_m
        return math.prod(round(v / self.cell_m) for v in (self.size_x_m, height, self.size_y_m))

    @property
    def footprint(self) -> tuple[FloatArray, FloatArray]:
        """``(lo, hi)`` corners of the domain on the surface, scene ``(x, y)``, m."""
        lo = np.array([self.x0_m, self.y0_m])
        return lo, lo + np.array([self.size_x_m, self.size_y_m])

    def point(self, x: float, y: float, depth: float) -> str:
        return f"{_num(x - self.x0_m)} {_num(self.ground_m - depth)} {_num(y - self.y0_m)}"


@dataclass(frozen=True, eq=False)
class _Model3D:
    """A 3-D model: domain, bodies (objects, then ground clutter), antennas, polarisation."""

    domain: _Domain3D
    objects: tuple[Body3D, ...]
    clutter: tuple[Body3D, ...]
    tx_m: FloatArray
    rx_m: FloatArray
    polarisation: str


def _num(value: float) -> str:
    return format(float(value), ".10g")


def _polarisation(heading_rad: float) -> str:
    """gprMax axis of a horizontal dipole perpendicular to the heading (x -> Z, y -> X)."""
    if abs(math.sin(heading_rad)) < 1e-6:
        return "z"
    if abs(math.cos(heading_rad)) < 1e-6:
        return "x"
    raise ValueError(
        f"3-D lines run along x or y: heading_rad must be a multiple of pi/2, got {heading_rad}"
    )


def _depths_3d(body: Body3D) -> tuple[float, float]:
    """``(top, bottom)`` depth of a body, m."""
    if isinstance(body, Pipe):
        z = (body.start_m[2], body.end_m[2])
        return min(z) - body.radius_m, max(z) + body.radius_m
    if isinstance(body, Box):
        return body.top_m, body.centre_m[2] + 0.5 * body.size_m[2]
    return body.centre_m[2] - body.radius_m, body.centre_m[2] + body.radius_m


def _positions_3d(
    x_m: npt.ArrayLike, y_m: npt.ArrayLike, heading_rad: float, offset_m: float
) -> tuple[FloatArray, FloatArray]:
    """Tx and Rx ``(x, y)`` of each trace, both (n, 2), m."""
    x, y = np.broadcast_arrays(
        np.atleast_1d(np.asarray(x_m, dtype=np.float64)),
        np.atleast_1d(np.asarray(y_m, dtype=np.float64)),
    )
    if x.ndim != 1 or not np.all(np.isfinite(x) & np.isfinite(y)):
        raise ValueError("x_m and y_m must be finite 1-D arrays of one length")
    tx, rx = antenna_positions(x, y, np.full(x.shape, float(heading_rad)), offset_m)
    return tx[:, :2], rx[:, :2]


def _model_3d(
    scene: Scene,
    x_m: npt.ArrayLike,
    y_m: npt.ArrayLike,
    heading_rad: float,
    cell_m: float,
    depth_m: float | None,
    clutter: bool = True,
) -> _Model3D:
    """The 3-D model of a scene for the given midpoints, the grid and cell budget checked."""
    polarisation = _polarisation(heading_rad)
    tx, rx = _positions_3d(x_m, y_m, heading_rad, scene.antenna.offset_m)
    ends = np.concatenate([tx, rx])
    area, pad = scene.area, _pad_m(cell_m)
    lo = np.minimum([area.x_min_m, area.y_min_m], ends.min(axis=0)) - pad
    hi = np.maximum([area.x_max_m, area.y_max_m], ends.max(axis=0)) + pad
    cells_before = np.array([_cells_up(float(tx[0, k] - lo[k]), cell_m) for k in (0, 1)])
    origin = tx[0] - cells_before * cell_m
    for p in ends:
        if not (_on_grid(p[0] - origin[0], cell_m) and _on_grid(p[1] - origin[1], cell_m)):
            raise ValueError(
                f"antenna position ({p[0]:.6g}, {p[1]:.6g}) m is not on the {cell_m} m grid of "
                "the first transmitter: steps and the offset must be whole numbers of cells"
            )
    size = [_cells_up(float(hi[k] - origin[k]), cell_m) * cell_m for k in (0, 1)]
    visible = reach_m(scene) if depth_m is None else depth_m

    def seen(body: Body3D) -> bool:
        top, bottom = _depths_3d(body)
        return top < visible and (depth_m is None or bottom <= depth_m)

    objects = tuple(b for b in scene.objects if seen(b))
    pad_cells = _cells_up(pad, cell_m) * cell_m
    ground = (
        _ground_depth_m(scene, [_depths_3d(b)[1] for b in objects], cell_m)
        if depth_m is None
        else _cells_up(depth_m + pad, cell_m) * cell_m
    )
    ground_clutter = tuple(
        b for b in (clutter_bodies(scene) if clutter else []) if _depths_3d(b)[1] <= ground - pad
    )
    dom = _Domain3D(float(origin[0]), float(origin[1]), size[0], size[1], ground, pad_cells, cell_m)
    if dom.cells > CELL_BUDGET_3D:
        raise ValueError(
            f"the 3-D domain has {dom.cells:,} cells, over the budget of {CELL_BUDGET_3D:,}: "
            "3-D runs are for small scenes; shrink the area, coarsen cell_m or use run_scene_2d"
        )
    return _Model3D(dom, objects, ground_clutter, tx, rx, polarisation)


def _clip_segment(
    p0: FloatArray, p1: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    """The part of the segment p0-p1 whose first coordinates lie in [lo, hi] (Liang-Barsky)."""
    t0, t1 = 0.0, 1.0
    d = p1 - p0
    for k in range(lo.size):
        if abs(d[k]) < 1e-15:
            if not lo[k] <= p0[k] <= hi[k]:
                return None
            continue
        a, b = sorted(((lo[k] - p0[k]) / d[k], (hi[k] - p0[k]) / d[k]))
        t0, t1 = max(t0, a), min(t1, b)
    return None if t0 >= t1 else (p0 + t0 * d, p0 + t1 * d)


def _clip_polygon(
    points: list[tuple[float, float]], lo: FloatArray, hi: FloatArray
) -> list[tuple[float, float]]:
    """A convex polygon clipped to the rectangle [lo, hi] (Sutherland-Hodgman)."""
    for k in (0, 1):
        for bound, sign in ((lo[k], 1.0), (hi[k], -1.0)):
            out: list[tuple[float, float]] = []
            for i, p in enumerate(points):
                q = points[i - 1]
                p_in, q_in = sign * (p[k] - bound) >= 0, sign * (q[k] - bound) >= 0
                if p_in != q_in:
                    t = (bound - q[k]) / (p[k] - q[k])
                    out.append((q[0] + t * (p[0] - q[0]), q[1] + t * (p[1] - q[1])))
                if p_in:
                    out.append(p)
            points = out
            if not points:
                return []
    return points


def _body_commands_3d(body: Body3D, name: str, dom: _Domain3D, sigma_host: float) -> list[str]:
    """The gprMax commands of one body (its material definition first), or none."""
    if isinstance(body, ClutterSphere):
        eps, sigma = body.eps_r, sigma_host
    else:
        eps, sigma = object_material(body.material)
    lines = [] if eps is None else [f"#material: {_num(eps)} {_num(sigma)} 1 0 {name}"]
    material = "pec" if eps is None else name
    lo, hi = dom.footprint
    if isinstance(body, Pipe):
        clipped = _clip_segment(np.asarray(body.start_m), np.asarray(body.end_m), lo, hi)
        if clipped is None or body.radius_m < dom.cell_m:
            return []
        ends = f"{dom.point(*clipped[0])} {dom.point(*clipped[1])}"
        return [*lines, f"#cylinder: {ends} {_num(body.radius_m)} {material}"]
    if isinstance(body, Box):
        shapes = _box_commands_3d(body, dom, material)
        return [*lines, *shapes] if shapes else []
    x, y, z = body.centre_m
    if body.radius_m < dom.cell_m or not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
        return []
    return [*lines, f"#sphere: {dom.point(x, y, z)} {_num(body.radius_m)} {material}"]


def _box_commands_3d(box: Box, dom: _Domain3D, material: str) -> list[str]:
    """A box as a ``#box`` (axis-aligned) or as triangular prisms of its clipped footprint."""
    cx, cy, _ = box.centre_m
    c, s = math.cos(box.azimuth_rad), math.sin(box.azimuth_rad)
    hx, hy = 0.5 * box.size_m[0], 0.5 * box.size_m[1]
    local = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
    corners = [(cx + c * u - s * v, cy + s * u + c * v) for u, v in local]
    top, bottom = box.top_m, box.centre_m[2] + 0.5 * box.size_m[2]
    lo, hi = dom.footprint
    if bottom - top < dom.cell_m:
        return []
    quarter = box.azimuth_rad / (0.5 * math.pi)
    if abs(quarter - round(quarter)) < 1e-9:
        pts = np.array(corners)
        a, b = np.maximum(pts.min(axis=0), lo), np.minimum(pts.max(axis=0), hi)
        if np.any(b - a < dom.cell_m):
            return []
        return [f"#box: {dom.point(a[0], a[1], bottom)} {dom.point(b[0], b[1], top)} {material}"]
    polygon = _clip_polygon(corners, lo, hi)
    if len(polygon) < 3:
        return []
    return [
        f"#triangle: {dom.point(*polygon[0], bottom)} {dom.point(*polygon[i], bottom)} "
        f"{dom.point(*polygon[i + 1], bottom)} {_num(bottom - top)} {material}"
        for i in range(1, len(polygon) - 1)
    ]


def _equal_steps(tx: FloatArray) -> bool:
    return tx.shape[0] < 3 or bool(np.allclose(np.diff(tx, axis=0), tx[1] - tx[0], atol=1e-9))


def _input_3d(
    scene: Scene,
    model: _Model3D,
    rows: slice,
    window_ns: float,
    without_objects: bool,
    omp_threads: int | None,
) -> str:
    """The text of the model whose runs step the antennas along ``model.tx_m[rows]``."""
    medium, ant, dom = scene.medium, scene.antenna, model.domain
    c = _num(dom.cell_m)
    size = f"{_num(dom.size_x_m)} {_num(dom.ground_m + dom.air_m)} {_num(dom.size_y_m)}"
    tw = _num(window_ns * 1e-9)
    lines = [
        f"#title: scancloud 3-D scene{' (background, no objects)' if without_objects else ''}",
        f"#domain: {size}",
        f"#dx_dy_dz: {c} {c} {c}",
        f"#time_window: {tw if ('e' in tw or '.' in tw) else tw + '.0'}",
    ]
    if omp_threads is not None:
        lines.append(f"#omp_threads: {int(omp_threads)}")
    ground_box = f"0 0 0 {_num(dom.size_x_m)} {_num(dom.ground_m)} {_num(dom.size_y_m)}"
    soil = _fractal_soil(scene)
    if soil is None:
        lines += [
            f"#material: {_num(medium.eps_r)} {_num(medium.sigma_s_per_m)} 1 0 ground",
            f"#box: {ground_box} ground",
        ]
    else:
        lines += [
            f"#soil_peplinski: {_num(soil.sand_fraction)} {_num(soil.clay_fraction)} "
            f"{_num(soil.bulk_density_g_cm3)} {_num(soil.sand_density_g_cm3)} "
            f"{_num(soil.water_fraction_low)} {_num(soil.water_fraction_high)} soil",
            f"#fractal_box: {ground_box} {_num(soil.fractal_dimension)} 1 1 1 "
            f"{soil.n_materials} soil ground {soil.seed}",
        ]
    depth = 0.0
    for k, layer in enumerate(medium.layers):
        y0, y1 = _num(dom.ground_m - depth - layer.thickness_m), _num(dom.ground_m - depth)
        lines += [
            f"#material: {_num(layer.eps_r)} {_num(layer.sigma_s_per_m)} 1 0 layer{k}",
            f"#box: 0 {y0} 0 {_num(dom.size_x_m)} {y1} {_num(dom.size_y_m)} layer{k}",
        ]
        depth += layer.thickness_m
    for k, body in enumerate(model.clutter):
        lines += _body_commands_3d(body, f"clutter{k}", dom, medium.sigma_s_per_m)
    for k, body in enumerate(() if without_objects else model.objects):
        lines += _body_commands_3d(body, f"body{k}", dom, medium.sigma_s_per_m)
    tx, rx = model.tx_m[rows], model.rx_m[rows]
    step = (tx[1] - tx[0]) if tx.shape[0] > 1 else np.zeros(2)
    steps = f"{_num(step[0])} 0 {_num(step[1])}"
    pol = model.polarisation
    lines += [
        f"#waveform: ricker 1 {_num(ant.freq_hz)} source_wavelet",
        f"#hertzian_dipole: {pol} {dom.point(tx[0, 0], tx[0, 1], 0.0)} source_wavelet",
        f"#rx: {dom.point(rx[0, 0], rx[0, 1], 0.0)}",
        f"#src_steps: {steps}",
        f"#rx_steps: {steps}",
    ]
    return "\n".join(lines) + "\n"


def to_gprmax_input_3d(
    scene: Scene,
    x_m: npt.ArrayLike,
    y_m: npt.ArrayLike,
    heading_rad: float = 0.0,
    cell_m: float = 0.01,
    *,
    without_objects: bool = False,
    depth_m: float | None = None,
    clutter: bool = True,
    omp_threads: int | None = None,
) -> str:
    """The gprMax input of a small scene in 3-D, its runs stepping along the given midpoints.

    Parameters
    ----------
    scene : Scene
        The scene; its area (plus padding) is the domain's footprint.
    x_m, y_m : array_like of float, scalar or shape (n,), m
        Tx-Rx midpoints, equally spaced along a straight line (one run of the input each,
        ``#src_steps`` / ``#rx_steps``); the first transmitter fixes the grid, and every other
        antenna position must lie on it.
    heading_rad : float
        Direction of travel, a multiple of pi/2 (the dipoles lie along a grid axis).
    cell_m : float
        Cubic cell size, m.
    without_objects : bool, keyword only
        Leave the objects out (ground, layers, soil and clutter kept): the background run.
    depth_m : float or None, keyword only
        Ground modelled below the surface (before the padding), m; None as in 2-D.
    clutter : bool, keyword only
        Put the scene's clutter field in (ignored with a soil).
    omp_threads : int or None, keyword only
        OpenMP threads of gprMax.

    Returns
    -------
    str
        The ``.in`` text; run it with ``n`` models.

    Raises
    ------
    ValueError
        Above :data:`CELL_BUDGET_3D` cells, for positions off the grid or not equally spaced,
        or for a heading not along x or y.

    Notes
    -----
    Axes: gprMax ``X = x - x0``, ``Y = ground - depth`` (up; the surface is the plane
    ``Y = ground``), ``Z = y - y0``: the 2-D slices' convention with the crossline axis added
    (a slice is this model made invariant along Z). The Tx is a Hertzian dipole along Z for a
    heading along x (the slices' z-polarised dipole) and along X for a heading along y, both
    on the surface; the receiver records that component. Spheres are ``#sphere``, pipes
    ``#cylinder`` (clipped to the footprint), boxes a ``#box`` when axis-aligned, else
    ``#triangle`` prisms of their footprint clipped to the domain; the soil is
    ``#soil_peplinski`` on a ``#fractal_box``; layers are boxes over the ground.
    """
    model = _model_3d(scene, x_m, y_m, heading_rad, cell_m, depth_m, clutter)
    if not _equal_steps(model.tx_m):
        raise ValueError("the midpoints must be equally spaced along a line for one input")
    window = time_window_ns(scene.antenna)
    return _input_3d(scene, model, slice(None), window, without_objects, omp_threads)


def _direct_peak_3d(
    scene: Scene,
    model: _Model3D,
    workdir: Path,
    invocation: Invocation,
    omp_threads: int | None,
) -> float:
    eps_max = max([scene.medium.eps_r, *(layer.eps_r for layer in scene.medium.layers)])
    ant = scene.antenna
    window = _direct_window_ns(ant.freq_hz, ant.offset_m, eps_max, time_window_ns(ant))
    text = _input_3d(scene, model, slice(0, 1), window, True, omp_threads)
    component = f"E{model.polarisation}"
    traces, _, _ = run_gprmax_input(text, Path(workdir) / "direct.in", 1, component, invocation)
    return signed_envelope_peak(traces[0])


def direct_wave_peak_3d(
    scene: Scene,
    x_m: npt.ArrayLike,
    y_m: npt.ArrayLike,
    workdir: Path,
    cell_m: float = 0.01,
    *,
    heading_rad: float = 0.0,
    depth_m: float | None = None,
    clutter: bool = True,
    invocation: Invocation = Invocation.IN_PROCESS,
    omp_threads: int | None = None,
) -> float:
    """Signed envelope peak of the direct wave of a 3-D model, V/m.

    As :func:`direct_wave_peak_2d`: one run at the first midpoint, without the objects, on
    the domain and grid of the model of all the midpoints, for the short direct-wave window.
    """
    model = _model_3d(scene, x_m, y_m, heading_rad, cell_m, depth_m, clutter)
    return _direct_peak_3d(scene, model, workdir, invocation, omp_threads)


def run_scene_3d(
    scene: Scene,
    x_m: npt.ArrayLike,
    y_m: npt.ArrayLike,
    workdir: Path,
    cell_m: float = 0.01,
    *,
    heading_rad: float = 0.0,
    without_objects: bool = False,
    direct_peak: float | None = None,
    depth_m: float | None = None,
    clutter: bool = True,
    invocation: Invocation = Invocation.IN_PROCESS,
    omp_threads: int | None = None,
) -> npt.NDArray[np.float32]:
    """Traces of a small scene through a 3-D gprMax model, on our time axis.

    Parameters
    ----------
    scene : Scene
        The scene (small: see :data:`CELL_BUDGET_3D`).
    x_m, y_m : array_like of float, scalar or shape (n_traces,), m
        Tx-Rx midpoints, on the grid of the first transmitter (see :func:`to_gprmax_input_3d`).
    workdir : pathlib.Path
        Folder for gprMax's files (created; overwritten).
    cell_m : float
        Cubic cell size, m.
    heading_rad : float, keyword only
        Direction of travel, a multiple of pi/2.
    without_objects : bool, keyword only
        Run the ground alone (layers, soil, clutter): the background run.
    direct_peak : float or None, keyword only
        Signed direct-wave peak to divide by (:func:`direct_wave_peak_3d`); None measures it.
    depth_m : float or None, keyword only
        Ground modelled below the surface, m; None as in 2-D.
    clutter : bool, keyword only
        Put the scene's clutter field in (ignored with a soil).
    invocation : Invocation, keyword only
        How gprMax is started.
    omp_threads : int or None, keyword only
        OpenMP threads of gprMax.

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, scene.antenna.n_samples) on ``scene.antenna.t_ns``, the direct
        wave's envelope peak 1.0, as :func:`run_scene_2d`.

    Notes
    -----
    Midpoints equally spaced along a line run as one input of ``n`` models (gprMax's B-scan
    mode); any others as one single-model input per trace, all on the same grid. No receiver
    noise is added.
    """
    workdir = Path(workdir)
    model = _model_3d(scene, x_m, y_m, heading_rad, cell_m, depth_m, clutter)
    n = model.tx_m.shape[0]
    groups = [slice(0, n)] if _equal_steps(model.tx_m) else [slice(i, i + 1) for i in range(n)]
    window = time_window_ns(scene.antenna)
    name = "background" if without_objects else "scene"
    rows, dt_ns = [], 0.0
    for k, rows_k in enumerate(groups):
        text = _input_3d(scene, model, rows_k, window, without_objects, omp_threads)
        n_k = rows_k.stop - rows_k.start
        traces, dt_ns, elapsed = run_gprmax_input(
            text, workdir / f"{name}{k}.in", n_k, f"E{model.polarisation}", invocation
        )
        log.debug("gprMax 3-D: %.3f s per trace", elapsed / n_k)
        rows.append(traces)
    if direct_peak is None:
        direct_peak = _direct_peak_3d(scene, model, workdir, invocation, omp_threads)
    delay = ricker_delay_ns(scene.antenna.freq_hz)
    out = to_antenna_axis(np.concatenate(rows), dt_ns, delay, scene.antenna)
    out /= np.float32(direct_peak)
    return out
