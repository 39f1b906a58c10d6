"""Our :class:`~scancloud.scene.Scene` as a full 3-D gprMax model, for small scenes.

:func:`to_gprmax_input_3d` writes the gprMax input of a scene whose runs step the antennas
along given midpoints (within :data:`CELL_BUDGET_3D` cells), :func:`direct_wave_peak_3d`
measures the direct wave of that model, and :func:`run_scene_3d` runs it and returns the
traces on our time axis, as :func:`scancloud.gprmax_scene2d.run_scene_2d` does for a slice.
The conventions (time, amplitude, polarisation, ground, objects, extent) are those of
:mod:`scancloud.gprmax_scene`; the axes are in the notes of :func:`to_gprmax_input_3d`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scancloud.forward import antenna_positions
from scancloud.gprmax_engine import Invocation, run_gprmax_input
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
from scancloud.scene import Box, Pipe, Scene, Sphere
from scancloud.wavelet import ricker_delay_ns

log = logging.getLogger(__name__)

CELL_BUDGET_3D = 4_000_000
"""Largest 3-D domain :func:`to_gprmax_input_3d` builds, cells."""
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

    As :func:`~scancloud.gprmax_scene2d.direct_wave_peak_2d`: one run at the first midpoint,
    without the objects, on the domain and grid of the model of all the midpoints, for the
    short direct-wave window.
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
        wave's envelope peak 1.0, as :func:`~scancloud.gprmax_scene2d.run_scene_2d`.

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
