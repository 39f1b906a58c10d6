"""gprMax as the true-physics engine of a 2-D slice along a cart line (TMz FDTD).

A :class:`Slice2D` is the vertical plane under one cart line: x along the line, y up (the ground
fills ``0 <= y <= ground_depth_m``, air above), and one cell across, so gprMax runs it as a 2-D
TMz model in which every object extends infinitely perpendicular to the slice. The antenna pair
sits on the surface: a z-polarised Hertzian dipole fed by a Ricker wavelet of amplitude 1 at
``first_tx_x_m + k * step_m`` and the receiver ``offset_m`` further along, for
``k = 0 .. n_traces - 1``, as in the reference inputs of ``shared/data/gprmax/inputs``.

:func:`to_gprmax_input` writes the gprMax input file, :func:`run_gprmax` runs it (through
gprMax's Python API in this process by default, or as ``python -m gprMax`` in a child process)
and merges the per-trace output files into one (n_traces, n_samples) array, time last.

Besides circular cylinders a slice holds elliptic cylinders (:class:`Ellipse2D`, a pipe crossing
the line at an angle), rectangles (:class:`Rect2D`, a box or a pipe along the line) and
horizontal layers under the surface (:class:`scancloud.medium.Layer`). :func:`run_gprmax_input`
runs any gprMax input text (the 3-D models of :mod:`scancloud.gprmax_scene3d` use it).

gprMax and h5py are an optional extra (``scancloud[gprmax]``): they are imported only inside
the functions that run gprMax or read its output, and a clear ImportError says how to install
them when they are missing. The in-process run uses gprMax's global configuration, so do not run
two slices at once in threads of one process (use :attr:`Invocation.SUBPROCESS` for that).
"""

from __future__ import annotations

import contextlib
import enum
import importlib
import importlib.util
import io
import logging
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from scancloud.medium import Layer
from scancloud.validation import Bscan
from scancloud.wavelet import ricker_delay_ns

GRID_TOLERANCE = 1e-6
"""Largest distance of an antenna coordinate from the grid, in cells."""

LOG_TAIL_CHARS = 4000
"""How much of gprMax's captured output a :class:`GprMaxError` quotes."""

ACROSS_SEMIAXIS_CELLS = 1000
"""Semi-axis across the slice of the ``#ellipsoid`` that draws an :class:`Ellipse2D`, in cells:
the one-cell-thick slice cuts it where it is (to 5e-7) the ellipse itself."""

_INSTALL_HINT = "install the optional extra: pip install 'scancloud[gprmax]' (gprMax 4.0.1, h5py)"


class Invocation(enum.Enum):
    """How :func:`run_gprmax` starts gprMax."""

    IN_PROCESS = "in_process"
    """``gprMax.run(inputfile=..., n=...)`` in this process, its output captured."""
    SUBPROCESS = "subprocess"
    """``sys.executable -m gprMax file.in -n N`` in a child process, its output captured."""


class GprMaxError(RuntimeError):
    """gprMax rejected the model or failed; the message quotes the end of its log."""


@dataclass(frozen=True)
class Cylinder2D:
    """A circular cylinder perpendicular to the slice (a pipe or bar crossing the line).

    Attributes
    ----------
    x_m : float
        Position of its axis along the line, m.
    depth_m : float
        Depth of its axis (centre) below the surface, m; > 0.
    radius_m : float
        Radius, m; > 0.
    eps_r : float or None
        Relative permittivity (>= 1); None makes it a perfect electric conductor (a metal pipe).
    sigma_s_per_m : float
        Conductivity, S/m (>= 0); ignored for a PEC cylinder.
    """

    x_m: float
    depth_m: float
    radius_m: float
    eps_r: float | None
    sigma_s_per_m: float = 0.0

    def __post_init__(self) -> None:
        if not self.depth_m > 0:
            raise ValueError(f"depth_m must be > 0, got {self.depth_m}")
        if not self.radius_m > 0:
            raise ValueError(f"radius_m must be > 0, got {self.radius_m}")
        if self.eps_r is not None and not self.eps_r >= 1:
            raise ValueError(f"eps_r must be >= 1 or None (PEC), got {self.eps_r}")
        if not self.sigma_s_per_m >= 0:
            raise ValueError(f"sigma_s_per_m must be >= 0, got {self.sigma_s_per_m}")


def _check_material(eps_r: float | None, sigma_s_per_m: float) -> None:
    if eps_r is not None and not eps_r >= 1:
        raise ValueError(f"eps_r must be >= 1 or None (PEC), got {eps_r}")
    if not sigma_s_per_m >= 0:
        raise ValueError(f"sigma_s_per_m must be >= 0, got {sigma_s_per_m}")


@dataclass(frozen=True)
class Ellipse2D:
    """An elliptic cylinder perpendicular to the slice, its axes along the line and the depth.

    The cut of a pipe that crosses the line at an angle: an ellipse wider than the pipe along
    the line (see :func:`scancloud.gprmax_scene2d.slice_from_scene`).

    Attributes
    ----------
    x_m : float
        Position of its centre along the line, m.
    depth_m : float
        Depth of its centre below the surface, m; > 0.
    half_width_m : float
        Semi-axis along the line, m; > 0.
    half_height_m : float
        Semi-axis along the depth, m; > 0.
    eps_r : float or None
        Relative permittivity (>= 1); None makes it a perfect electric conductor.
    sigma_s_per_m : float
        Conductivity, S/m (>= 0); ignored for a PEC ellipse.
    """

    x_m: float
    depth_m: float
    half_width_m: float
    half_height_m: float
    eps_r: float | None
    sigma_s_per_m: float = 0.0

    def __post_init__(self) -> None:
        if not self.depth_m > 0:
            raise ValueError(f"depth_m must be > 0, got {self.depth_m}")
        if not (self.half_width_m > 0 and self.half_height_m > 0):
            raise ValueError(f"half_width_m and half_height_m must be > 0, got {self}")
        _check_material(self.eps_r, self.sigma_s_per_m)


@dataclass(frozen=True)
class Rect2D:
    """A rectangle of the slice (a box cut by the plane, or a pipe running along the line).

    Attributes
    ----------
    x_min_m, x_max_m : float
        Its extent along the line, m; ``x_min_m < x_max_m``.
    top_m, bottom_m : float
        Depths of its top and bottom below the surface, m; ``0 <= top_m < bottom_m``.
    eps_r : float or None
        Relative permittivity (>= 1); None makes it a perfect electric conductor.
    sigma_s_per_m : float
        Conductivity, S/m (>= 0); ignored for a PEC rectangle.
    """

    x_min_m: float
    x_max_m: float
    top_m: float
    bottom_m: float
    eps_r: float | None
    sigma_s_per_m: float = 0.0

    def __post_init__(self) -> None:
        if not (self.x_min_m < self.x_max_m and 0 <= self.top_m < self.bottom_m):
            raise ValueError(f"need x_min_m < x_max_m and 0 <= top_m < bottom_m, got {self}")
        _check_material(self.eps_r, self.sigma_s_per_m)


@dataclass(frozen=True)
class FractalSoil2D:
    """A heterogeneous soil: gprMax's Peplinski mixing model on a fractal water distribution.

    It becomes ``#soil_peplinski`` (the dispersive materials of the mix) and a ``#fractal_box``
    filling the ground, which draws each cell's material from a fractal field.

    Attributes
    ----------
    sand_fraction : float
        Sand fraction of the soil, in [0, 1].
    clay_fraction : float
        Clay fraction of the soil, in [0, 1].
    bulk_density_g_cm3 : float
        Bulk density of the soil, g/cm^3; > 0.
    sand_density_g_cm3 : float
        Density of the sand particles, g/cm^3; > 0.
    water_fraction_low : float
        Lower end of the volumetric water fraction, in [0, 1].
    water_fraction_high : float
        Upper end of the volumetric water fraction, in [water_fraction_low, 1].
    n_materials : int
        Number of materials the water range is split into; >= 1.
    fractal_dimension : float
        Fractal dimension of the water distribution (gprMax's ``D``), in (0, 3).
    seed : int
        Seed of the fractal field, so the object and background runs share one soil.
    """

    sand_fraction: float
    clay_fraction: float
    bulk_density_g_cm3: float
    sand_density_g_cm3: float
    water_fraction_low: float
    water_fraction_high: float
    n_materials: int = 10
    fractal_dimension: float = 1.5
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("sand_fraction", "clay_fraction", "water_fraction_low"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not self.water_fraction_low <= self.water_fraction_high <= 1:
            raise ValueError(
                f"water_fraction_high must be in [{self.water_fraction_low}, 1], "
                f"got {self.water_fraction_high}"
            )
        if not (self.bulk_density_g_cm3 > 0 and self.sand_density_g_cm3 > 0):
            raise ValueError("bulk_density_g_cm3 and sand_density_g_cm3 must be > 0")
        if self.n_materials < 1:
            raise ValueError(f"n_materials must be >= 1, got {self.n_materials}")
        if not 0 < self.fractal_dimension < 3:
            raise ValueError(f"fractal_dimension must be in (0, 3), got {self.fractal_dimension}")


@dataclass(frozen=True)
class Slice2D:
    """The vertical plane under a cart line, its ground, objects and antenna positions.

    Attributes
    ----------
    title : str
        Title of the model (gprMax's ``#title``).
    length_m : float
        Length of the slice along the line, m (x from 0 to it).
    ground_depth_m : float
        Thickness of the ground, m: the surface and the antennas are at ``y = ground_depth_m``.
    air_m : float
        Thickness of the air above the surface, m.
    cell_m : float
        FDTD cell size, m (square cells; gprMax takes the 2-D time step from it).
    time_window_ns : float
        Length of each trace, ns.
    freq_hz : float
        Centre frequency of the Ricker source, Hz.
    offset_m : float
        Receiver position minus transmitter position along the line, m.
    first_tx_x_m : float
        Transmitter position of the first trace, m.
    step_m : float
        Distance between consecutive traces, m (>= 0).
    n_traces : int
        Number of traces (one gprMax model each); >= 1.
    eps_r : float
        Relative permittivity of a homogeneous ground (>= 1); unused when ``soil`` is given.
    sigma_s_per_m : float
        Conductivity of a homogeneous ground, S/m (>= 0); unused when ``soil`` is given.
    soil : FractalSoil2D or None
        A heterogeneous ground that replaces the homogeneous one.
    cylinders : tuple of Cylinder2D
        The buried objects, drawn in order over the ground.
    ellipses : tuple of Ellipse2D
        More buried objects (pipes crossing the line at an angle), drawn after the cylinders.
    rects : tuple of Rect2D
        More buried objects (boxes, pipes along the line), drawn after the ellipses.
    clutter : tuple of Cylinder2D
        Small bodies that belong to the ground (its clutter field), drawn after the layers
        and before the objects, and kept in the background run.
    layers : tuple of scancloud.medium.Layer
        Horizontal layers from the surface down, drawn over the ground (homogeneous or
        fractal) and kept in the background run; their total thickness is less than
        ``ground_depth_m``.
    omp_threads : int or None
        OpenMP threads gprMax uses (``#omp_threads``); None leaves gprMax's default (the
        ``OMP_NUM_THREADS`` variable, else the physical cores).

    Notes
    -----
    The antenna coordinates (``first_tx_x_m``, ``offset_m``, ``step_m``, ``ground_depth_m``)
    must be whole numbers of cells: gprMax would silently snap them to the grid otherwise, and
    the positions reported with the traces would be wrong.
    """

    title: str
    length_m: float
    ground_depth_m: float
    air_m: float
    cell_m: float
    time_window_ns: float
    freq_hz: float
    offset_m: float
    first_tx_x_m: float
    step_m: float
    n_traces: int
    eps_r: float = 1.0
    sigma_s_per_m: float = 0.0
    soil: FractalSoil2D | None = None
    cylinders: tuple[Cylinder2D, ...] = ()
    ellipses: tuple[Ellipse2D, ...] = ()
    rects: tuple[Rect2D, ...] = ()
    layers: tuple[Layer, ...] = ()
    clutter: tuple[Cylinder2D, ...] = ()
    omp_threads: int | None = None

    def __post_init__(self) -> None:
        for name in ("length_m", "ground_depth_m", "air_m", "cell_m", "time_window_ns", "freq_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.n_traces < 1:
            raise ValueError(f"n_traces must be >= 1, got {self.n_traces}")
        if not self.step_m >= 0:
            raise ValueError(f"step_m must be >= 0, got {self.step_m}")
        if not self.eps_r >= 1:
            raise ValueError(f"eps_r must be >= 1, got {self.eps_r}")
        if not self.sigma_s_per_m >= 0:
            raise ValueError(f"sigma_s_per_m must be >= 0, got {self.sigma_s_per_m}")
        if "\n" in self.title:
            raise ValueError("title must be one line")
        for name in ("first_tx_x_m", "offset_m", "step_m", "ground_depth_m"):
            cells = getattr(self, name) / self.cell_m
            if abs(cells - round(cells)) > GRID_TOLERANCE:
                raise ValueError(
                    f"{name} = {getattr(self, name)} m is not a whole number of "
                    f"{self.cell_m} m cells"
                )
        positions = np.concatenate([self.tx_x_m, self.rx_x_m])
        if positions.min() < 0 or positions.max() > self.length_m:
            raise ValueError(
                f"antennas span [{positions.min():.4f}, {positions.max():.4f}] m, "
                f"outside the slice [0, {self.length_m}] m"
            )
        for cyl in (*self.cylinders, *self.clutter):
            if not (0 <= cyl.x_m <= self.length_m and cyl.depth_m < self.ground_depth_m):
                raise ValueError(f"cylinder axis outside the ground: {cyl}")
        for ell in self.ellipses:
            if not (0 <= ell.x_m <= self.length_m and ell.depth_m < self.ground_depth_m):
                raise ValueError(f"ellipse centre outside the ground: {ell}")
        for rect in self.rects:
            inside = rect.x_min_m >= 0 and rect.x_max_m <= self.length_m
            if not (inside and rect.bottom_m <= self.ground_depth_m):
                raise ValueError(f"rectangle outside the ground: {rect}")
        if sum(layer.thickness_m for layer in self.layers) >= self.ground_depth_m:
            raise ValueError("the layers must be thinner than the ground (ground_depth_m)")
        if self.omp_threads is not None and self.omp_threads < 1:
            raise ValueError(f"omp_threads must be >= 1 or None, got {self.omp_threads}")

    @property
    def tx_x_m(self) -> np.ndarray:
        """float64 (n_traces,), transmitter position of each trace, m."""
        return self.first_tx_x_m + self.step_m * np.arange(self.n_traces)

    @property
    def rx_x_m(self) -> np.ndarray:
        """float64 (n_traces,), receiver position of each trace, m."""
        return self.tx_x_m + self.offset_m

    @property
    def midpoint_x_m(self) -> np.ndarray:
        """float64 (n_traces,), Tx-Rx midpoint of each trace, m."""
        return self.tx_x_m + 0.5 * self.offset_m

    @property
    def delay_ns(self) -> float:
        """Time of the Ricker source's peak after t = 0, ns (``sqrt(2) / f``)."""
        return ricker_delay_ns(self.freq_hz)


@dataclass(frozen=True)
class GprMaxResult:
    """The merged B-scan of one gprMax run.

    Attributes
    ----------
    traces : numpy.ndarray
        float32 (n_traces, n_samples), Ez at the receiver, V/m, time last.
    dt_ns : float
        Sample interval (gprMax's time step), ns.
    delay_ns : float
        Time of the Ricker source's peak after t = 0, ns (``sqrt(2) / f``).
    midpoint_x_m : numpy.ndarray
        float64 (n_traces,), Tx-Rx midpoint of each trace, m.
    seconds_per_trace : float
        Wall time of the gprMax run divided by the number of traces, s.
    """

    traces: np.ndarray
    dt_ns: float
    delay_ns: float
    midpoint_x_m: np.ndarray
    seconds_per_trace: float

    def as_bscan(self, background: GprMaxResult | None = None) -> Bscan:
        """This run as a :class:`~scancloud.validation.Bscan`, with a no-object run as background.

        Parameters
        ----------
        background : GprMaxResult or None
            The same slice run with ``without_objects=True``; None removes the mean trace.

        Returns
        -------
        Bscan
            ``traces``, ``dt_ns``, ``delay_ns``, ``midpoint_x_m`` and the background traces.
        """
        return Bscan(
            traces=self.traces,
            dt_ns=self.dt_ns,
            delay_ns=self.delay_ns,
            x_m=self.midpoint_x_m,
            background=None if background is None else background.traces,
        )


def _num(value: float) -> str:
    """A number as gprMax reads it, to 10 significant digits."""
    return format(float(value), ".10g")


def to_gprmax_input(sl: Slice2D, without_objects: bool = False) -> str:
    """The gprMax input file of a slice.

    Parameters
    ----------
    sl : Slice2D
        The slice.
    without_objects : bool
        Leave the cylinders out (the background run of the same ground and antennas).

    Returns
    -------
    str
        The text of the ``.in`` file: one hash command per line.

    Notes
    -----
    The domain is ``length_m x (ground_depth_m + air_m) x cell_m``, one cell thick, which gprMax
    runs as 2-D TMz. The ground is a ``#box`` of one material, or a ``#fractal_box`` of the
    ``#soil_peplinski`` mix; each layer is a ``#box`` of its own material over it, then the
    clutter bodies (kept without objects) are ``#cylinder`` s like the objects; a cylinder
    is a ``#cylinder`` one cell long, an ellipse an ``#ellipsoid`` centred in the plane
    ``z = 0`` with a semi-axis of ``ACROSS_SEMIAXIS_CELLS`` cells across it, a rectangle a
    ``#box`` one cell thick, each of ``pec`` or of its own material. The time window is written
    in seconds (gprMax would read an integer as a number of iterations).

    Examples
    --------
    >>> sl = Slice2D("t", 0.1, 0.06, 0.02, 0.002, 2.0, 1.5e9, 0.02, 0.03, 0.002, 1)
    >>> print(to_gprmax_input(sl).splitlines()[1])
    #domain: 0.1 0.08 0.002
    """
    c = _num(sl.cell_m)
    top = sl.ground_depth_m
    tw = _num(sl.time_window_ns * 1e-9)
    if "e" not in tw and "." not in tw:
        tw += ".0"
    title = sl.title if not without_objects else f"{sl.title} (background, no objects)"
    lines = [
        f"#title: {title}",
        f"#domain: {_num(sl.length_m)} {_num(sl.ground_depth_m + sl.air_m)} {c}",
        f"#dx_dy_dz: {c} {c} {c}",
        f"#time_window: {tw}",
    ]
    if sl.omp_threads is not None:
        lines.append(f"#omp_threads: {int(sl.omp_threads)}")
    ground_box = f"0 0 0 {_num(sl.length_m)} {_num(top)} {c}"
    if sl.soil is None:
        lines.append(f"#material: {_num(sl.eps_r)} {_num(sl.sigma_s_per_m)} 1 0 ground")
        ground = f"#box: {ground_box} ground"
    else:
        s = sl.soil
        lines.append(
            f"#soil_peplinski: {_num(s.sand_fraction)} {_num(s.clay_fraction)} "
            f"{_num(s.bulk_density_g_cm3)} {_num(s.sand_density_g_cm3)} "
            f"{_num(s.water_fraction_low)} {_num(s.water_fraction_high)} soil"
        )
        ground = (
            f"#fractal_box: {ground_box} {_num(s.fractal_dimension)} 1 1 1 "
            f"{s.n_materials} soil ground {s.seed}"
        )
    layers = []
    depth = 0.0
    for k, layer in enumerate(sl.layers):
        name = _material(lines, f"layer{k}", layer.eps_r, layer.sigma_s_per_m)
        y0, y1 = _num(top - depth - layer.thickness_m), _num(top - depth)
        layers.append(f"#box: 0 {y0} 0 {_num(sl.length_m)} {y1} {c} {name}")
        depth += layer.thickness_m
    for k, body in enumerate(sl.clutter):
        material = _material(lines, f"clutter{k}", body.eps_r, body.sigma_s_per_m)
        x, y = _num(body.x_m), _num(top - body.depth_m)
        layers.append(f"#cylinder: {x} {y} 0 {x} {y} {c} {_num(body.radius_m)} {material}")
    cylinders = () if without_objects else sl.cylinders
    objects = []
    for k, cyl in enumerate(cylinders):
        material = _material(lines, f"cylinder{k}", cyl.eps_r, cyl.sigma_s_per_m)
        x, y = _num(cyl.x_m), _num(top - cyl.depth_m)
        objects.append(f"#cylinder: {x} {y} 0 {x} {y} {c} {_num(cyl.radius_m)} {material}")
    for k, ell in enumerate(() if without_objects else sl.ellipses):
        material = _material(lines, f"ellipse{k}", ell.eps_r, ell.sigma_s_per_m)
        x, y, across = _num(ell.x_m), _num(top - ell.depth_m), ACROSS_SEMIAXIS_CELLS * sl.cell_m
        axes = f"{_num(ell.half_width_m)} {_num(ell.half_height_m)} {_num(across)}"
        objects.append(f"#ellipsoid: {x} {y} 0 {axes} {material}")
    for k, rect in enumerate(() if without_objects else sl.rects):
        material = _material(lines, f"rect{k}", rect.eps_r, rect.sigma_s_per_m)
        x0, x1 = _num(rect.x_min_m), _num(rect.x_max_m)
        y0, y1 = _num(top - rect.bottom_m), _num(top - rect.top_m)
        objects.append(f"#box: {x0} {y0} 0 {x1} {y1} {c} {material}")
    lines += [
        f"#waveform: ricker 1 {_num(sl.freq_hz)} source_wavelet",
        f"#hertzian_dipole: z {_num(sl.first_tx_x_m)} {_num(top)} 0 source_wavelet",
        f"#rx: {_num(sl.first_tx_x_m + sl.offset_m)} {_num(top)} 0",
        f"#src_steps: {_num(sl.step_m)} 0 0",
        f"#rx_steps: {_num(sl.step_m)} 0 0",
        ground,
        *layers,
        *objects,
    ]
    return "\n".join(lines) + "\n"


def _material(lines: list[str], name: str, eps_r: float | None, sigma_s_per_m: float) -> str:
    """The gprMax material of an object: ``pec``, or ``name`` defined by a line appended."""
    if eps_r is None:
        return "pec"
    lines.append(f"#material: {_num(eps_r)} {_num(sigma_s_per_m)} 1 0 {name}")
    return name


def _import_optional(name: str) -> ModuleType:
    """Import an optional dependency of this module, or say how to install it."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise ImportError(f"{name} is needed to run gprMax slices: {_INSTALL_HINT}") from exc


def _run_in_process(infile: Path, n: int) -> None:
    """``gprMax.run`` on the input file with its log and progress bars captured."""
    gprmax = _import_optional("gprMax")
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            gprmax.run(inputfile=str(infile), n=n, log_level=logging.ERROR, hide_progress_bars=True)
    except Exception as exc:  # gprMax raises bare ValueError/KeyError on bad models
        raise GprMaxError(
            f"gprMax failed on {infile}: {exc!r}\n{captured.getvalue()[-LOG_TAIL_CHARS:]}"
        ) from exc
    finally:
        # gprMax's console handler was bound to the capture buffer: give it back stderr.
        for handler in logging.getLogger("gprMax").handlers:
            if isinstance(handler, logging.StreamHandler) and handler.stream is captured:
                handler.setStream(sys.stderr)


def _run_subprocess(infile: Path, n: int) -> None:
    """``python -m gprMax file.in -n N`` in a child process of the same interpreter."""
    if importlib.util.find_spec("gprMax") is None:
        raise ImportError(f"gprMax is needed to run gprMax slices: {_INSTALL_HINT}")
    cmd = [sys.executable, "-m", "gprMax", str(infile), "-n", str(n)]
    cmd += ["--log-level", str(logging.ERROR), "--hide-progress-bars"]
    done = subprocess.run(cmd, cwd=infile.parent, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        log = (done.stdout + done.stderr)[-LOG_TAIL_CHARS:]
        raise GprMaxError(f"gprMax exited with {done.returncode} on {infile}:\n{log}")


def _output_files(infile: Path, n: int) -> list[Path]:
    """The per-trace files gprMax writes beside ``name.in``: name.h5, or name1.h5 .. nameN.h5."""
    if n == 1:
        return [infile.with_suffix(".h5")]
    return [infile.with_name(f"{infile.stem}{k}.h5") for k in range(1, n + 1)]


def read_gprmax_traces(files: list[Path], component: str = "Ez") -> tuple[np.ndarray, float]:
    """Merge gprMax output files (one trace each) into one B-scan.

    Parameters
    ----------
    files : list of pathlib.Path
        The files in trace order; each holds ``rxs/rx1/<component>`` and the ``dt`` attribute.
    component : str
        Field component of the receiver to read.

    Returns
    -------
    traces : numpy.ndarray
        float32 (len(files), n_samples), time last.
    dt_ns : float
        Sample interval, ns.

    Raises
    ------
    GprMaxError
        When a file is missing or the files disagree on their sampling.
    """
    h5py = _import_optional("h5py")
    rows, dts = [], []
    for path in files:
        if not path.is_file():
            raise GprMaxError(f"gprMax did not write {path}")
        with h5py.File(path, "r") as f:
            rows.append(np.asarray(f[f"rxs/rx1/{component}"], dtype=np.float32))
            dts.append(float(f.attrs["dt"]))
    if len({r.shape for r in rows}) != 1 or not np.allclose(dts, dts[0], rtol=1e-12):
        raise GprMaxError(f"the output files of one run disagree on their sampling: {files}")
    return np.stack(rows), dts[0] * 1e9


def run_gprmax(
    sl: Slice2D,
    workdir: Path,
    without_objects: bool = False,
    invocation: Invocation = Invocation.IN_PROCESS,
) -> GprMaxResult:
    """Run a slice through gprMax and return its merged B-scan.

    Parameters
    ----------
    sl : Slice2D
        The slice.
    workdir : pathlib.Path
        Folder for the input file and gprMax's per-trace output files (created if missing);
        ``slice.in`` / ``background.in`` and their ``.h5`` files there are overwritten.
    without_objects : bool
        Run the slice without its cylinders (the background run).
    invocation : Invocation
        Through gprMax's Python API in this process (default) or as a child process.

    Returns
    -------
    GprMaxResult
        float32 (n_traces, n_samples) Ez traces with their sampling, delay and positions.

    Raises
    ------
    ImportError
        When gprMax or h5py is not installed.
    GprMaxError
        When gprMax fails or does not write its output.

    Notes
    -----
    gprMax runs ``n_traces`` models, moving source and receiver by ``step_m`` between them
    (``#src_steps`` / ``#rx_steps``), and writes one file per model; they are merged here.
    ``seconds_per_trace`` times the gprMax call only (model builds included).
    """
    infile = Path(workdir) / ("background.in" if without_objects else "slice.in")
    text = to_gprmax_input(sl, without_objects=without_objects)
    traces, dt_ns, elapsed = run_gprmax_input(text, infile, sl.n_traces, invocation=invocation)
    return GprMaxResult(
        traces=traces,
        dt_ns=dt_ns,
        delay_ns=sl.delay_ns,
        midpoint_x_m=sl.midpoint_x_m,
        seconds_per_trace=elapsed / sl.n_traces,
    )


def run_gprmax_input(
    text: str,
    infile: Path,
    n_models: int,
    component: str = "Ez",
    invocation: Invocation = Invocation.IN_PROCESS,
) -> tuple[np.ndarray, float, float]:
    """Run a gprMax input (2-D or 3-D, one receiver) and merge its per-model traces.

    Parameters
    ----------
    text : str
        The input file's text; with ``n_models > 1`` it moves its source and receiver with
        ``#src_steps`` / ``#rx_steps`` between the models.
    infile : pathlib.Path
        Where to write it (its folder is created if missing); gprMax's output files go beside
        it and stale ones of the same name are removed first.
    n_models : int
        Number of models gprMax runs (one trace each); >= 1.
    component : str
        Field component of the receiver to read (``"Ez"``, ``"Ex"``, ...).
    invocation : Invocation
        Through gprMax's Python API in this process (default) or as a child process.

    Returns
    -------
    traces : numpy.ndarray
        float32 (n_models, n_samples), the component at the receiver, V/m, time last.
    dt_ns : float
        Sample interval (gprMax's time step), ns.
    elapsed_s : float
        Wall time of the gprMax call (model builds included), s.

    Raises
    ------
    ImportError
        When gprMax or h5py is not installed.
    GprMaxError
        When gprMax fails or does not write its output.
    """
    if n_models < 1:
        raise ValueError(f"n_models must be >= 1, got {n_models}")
    infile = Path(infile)
    infile.parent.mkdir(parents=True, exist_ok=True)
    infile.write_text(text)
    files = _output_files(infile, n_models)
    for stale in files:
        stale.unlink(missing_ok=True)
    start = time.perf_counter()
    if invocation is Invocation.IN_PROCESS:
        _run_in_process(infile, n_models)
    else:
        _run_subprocess(infile, n_models)
    elapsed = time.perf_counter() - start
    traces, dt_ns = read_gprmax_traces(files, component)
    return traces, dt_ns, elapsed
