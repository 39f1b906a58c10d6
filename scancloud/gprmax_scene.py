"""What the 2-D and 3-D gprMax models of our :class:`~scancloud.scene.Scene` share.

:mod:`scancloud.gprmax_scene2d` cuts a scene along a cart line into a 2-D slice and runs it;
:mod:`scancloud.gprmax_scene3d` builds and runs a full 3-D model of a small scene. This module
holds what both use: the padding and the grid (:data:`PML_CELLS`, :data:`MARGIN_CELLS`), the
objects' materials (:func:`object_material`), the time window (:func:`time_window_ns`) and the
depth it sees (:func:`reach_m`), the ground's thickness and fractal soil, the clutter field as
dielectric bodies (:func:`clutter_bodies`), the resampling of gprMax's traces onto our time
axis (:func:`to_antenna_axis`) and the direct wave's amplitude (:func:`signed_envelope_peak`,
over the short window of :data:`DIRECT_WINDOW_PERIODS`).

Conventions shared by both:

* **Time**: our sample ``i`` is at ``t_ns[i] = (i - time_zero_sample) * dt_ns`` after the peak
  of the emitted pulse (:attr:`scancloud.scene.Antenna.t_ns`); gprMax's Ricker peaks
  ``sqrt(2) / f`` after its ``t = 0``. Each gprMax trace is read at ``t_ns + sqrt(2) / f`` by
  linear interpolation (:func:`to_antenna_axis`); times before gprMax's start read 0.
* **Amplitude**: divided by the signed envelope peak of the direct wave, measured on a short
  run of the same model without its objects
  (:func:`~scancloud.gprmax_scene2d.direct_wave_peak_2d`,
  :func:`~scancloud.gprmax_scene3d.direct_wave_peak_3d`), so the direct wave has envelope
  peak 1.0 and its largest extremum is positive, like the fast engine's direct wave
  (amplitude 1, a positive Ricker).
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

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scancloud.amplitude import envelope
from scancloud.forward import clutter_scatterers
from scancloud.gprmax_engine import FractalSoil2D, GprMaxError
from scancloud.medium import C0_M_PER_NS, velocity_m_per_ns
from scancloud.scene import Antenna, ObjectMaterial, Scene
from scancloud.wavelet import ricker_delay_ns

FloatArray = npt.NDArray[np.float64]

PML_CELLS = 10
"""Thickness of gprMax's default PML, cells (it lies inside the domain)."""
MARGIN_CELLS = 10
"""Cells between the PML and anything modelled (antennas, area, bodies)."""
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


# --- clutter bodies ---------------------------------------------------------------------------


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


# --- the ground -------------------------------------------------------------------------------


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


# --- gprMax's traces on our time axis ---------------------------------------------------------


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
