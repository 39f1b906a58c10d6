"""Arrivals of extended reflectors: pipes, boxes, layer interfaces, and the rough surface.

Every function returns ``(time_ns, amplitude)`` pairs of shape (n_traces, k), the unit that
:func:`scancloud.forward.synthesise` turns into pulses. Geometry is ray optics with one bounce:
the reflection comes from the reflector's point closest to the antenna midpoint ``M``.

Approximations (each is one line of code below):

* a pipe reflects specularly while the foot of the perpendicular from ``M`` lies on its axis;
  the reflection fades over one Fresnel radius ``sqrt(lambda * d / 2)`` past each end, and each
  end also diffracts like a point of the pipe's radius with ``DIFFRACTION_COEFFICIENT`` times
  the pipe's reflection coefficient;
* a cylinder diverges in one plane only: the factor ``sqrt(2a / (2a + L))`` replaces the
  sphere's ``2a / (2a + L)``; a box's top face is a flat mirror (factor 1) whose edges diffract;
* layer interfaces are flat: vertical two-way time through the layers, the offset added with
  the layers' average velocity, transmission losses ``prod (1 - R_i^2)`` above;
* a dielectric body (anything but metal) also returns the echo of its far side: the wave
  crosses it along the ray through its centre (chord ``2a``, at the body's velocity) and
  reflects with ``-R``, so that echo is ``-R (1 - R^2)`` times the near echo's geometry,
  ``4a / v_body`` later (:func:`far_side_echo`);
* objects below layers are delayed by the layers' extra vertical slowness;
* a rough surface shifts every subsurface arrival by ``2 h(x, y) / v`` with ``h`` a fixed,
  seeded sum of cosines of rms ``roughness_std_m``, and scales them by ``coherent_loss``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from scancloud.medium import Medium, reflection_coefficient, velocity_m_per_ns
from scancloud.scene import Box, Pipe

FloatArray = npt.NDArray[np.float64]
Arrivals = tuple[FloatArray, FloatArray]

SPREADING_REF_M = 0.206
"""Two-way path at which a flat perfect reflector (R = -1, no loss) returns amplitude 1, m.

Calibrated against gprMax 3-D for the default antenna (500 MHz, Tx-Rx 0.1 m; see
``docs/physics.md``, amplitude calibration). The echo-to-direct-wave ratio of FDTD depends on
the antenna (the direct wave of a dipole pair on the ground is a near-field quantity): the
same fit gives 0.105 m at 1 GHz and 0.05 m, 0.27 m at 1 GHz and 0.1 m. The engine keeps one
constant, right for the default antenna; other antennas get echo levels off by that ratio.
"""
DIFFRACTION_COEFFICIENT = 0.3
"""Amplitude of an end or edge diffraction relative to the specular reflection of that body."""
ROUGHNESS_MODES = 8
"""Cosines in the seeded surface-height field."""


def _spreading(path_m: FloatArray, power: float) -> FloatArray:
    return (SPREADING_REF_M / path_m) ** power


def _offset_path(mid_m: FloatArray, half_m: FloatArray, foot_m: FloatArray, radius_m: FloatArray):
    """Two-way path ``|Tx - P| + |P - Rx|`` via the surface point ``P`` closest to ``M``.

    ``foot_m`` (n, k, 3) is the reflector's centre point seen from each midpoint (the sphere
    centre, the foot on a pipe axis, a point on a face); ``radius_m`` (k,) its radius (0 for a
    face). Returns the path (n, k), the distance ``|M - foot|`` and ``cos theta`` off vertical.
    """
    dx = mid_m[:, None, 0] - foot_m[..., 0]
    dy = mid_m[:, None, 1] - foot_m[..., 1]
    depth = foot_m[..., 2]
    dist = np.sqrt(dx**2 + dy**2 + depth**2)
    q = dist - radius_m
    qg2 = 2.0 * q * (half_m[:, None, 0] * dx + half_m[:, None, 1] * dy) / dist
    qh2 = q**2 + (half_m[:, None, 0] ** 2 + half_m[:, None, 1] ** 2)
    path = np.sqrt(qh2 + qg2) + np.sqrt(np.maximum(qh2 - qg2, 0.0))
    return path, dist, depth / dist


def _fresnel_taper(inside_m: FloatArray, dist_m: FloatArray, medium: Medium, freq_hz: float):
    """0 -> 1 as the foot moves from one Fresnel radius outside an edge to one inside."""
    wavelength = medium.velocity_m_per_ns / (freq_hz * 1e-9)
    radius = np.sqrt(0.5 * wavelength * dist_m)
    return 0.5 * (1.0 + np.clip(inside_m / radius, -1.0, 1.0))


def far_side_echo(
    material_eps_r: float | None, medium: Medium, radius_m: float
) -> tuple[float, float]:
    """Amplitude factor (relative to ``R`` of the near side) and delay of a body's far-side echo.

    Parameters
    ----------
    material_eps_r : float or None
        Permittivity of the body; None (metal) has no far side.
    medium : Medium
        Host medium.
    radius_m : float
        Radius of the body, m.

    Returns
    -------
    (float, float)
        ``-(1 - R^2)`` and ``4 a / v_body`` ns; ``(0, 0)`` for metal.
    """
    if material_eps_r is None:
        return 0.0, 0.0
    r = float(reflection_coefficient(medium.eps_r, material_eps_r))
    return -(1.0 - r**2), 4.0 * radius_m / float(velocity_m_per_ns(material_eps_r))


def pipe_arrivals(
    pipes: tuple[Pipe, ...],
    tx_m: FloatArray,
    rx_m: FloatArray,
    medium: Medium,
    freq_hz: float,
    spreading_power: float = 1.0,
) -> list[Arrivals]:
    """Specular reflections of pipes and the diffractions of their ends.

    Parameters
    ----------
    pipes : tuple of Pipe
        ``k`` pipes.
    tx_m, rx_m : ndarray of float64, shape (n_traces, 3), m
        Transmitter and receiver on the surface.
    medium : Medium
        Host medium.
    freq_hz : float
        Antenna centre frequency (the Fresnel radius of the end taper).
    spreading_power : float
        1 in 3-D, 0.5 for a 2-D line source.

    Returns
    -------
    list of (time_ns, amplitude)
        The specular arrivals (n, k) and the end diffractions (n, 2k).

    Notes
    -----
    With axis ``A -> B`` and ``u = (M - A) . (B - A) / |B - A|^2`` the foot is
    ``F = A + clip(u, 0, 1) (B - A)``; the specular amplitude is
    ``R (L_ref/L)^p e^{-alpha L} cos^2 theta (2a / (2a + L))^{p/2} w`` with ``w`` the Fresnel
    taper of the signed distance ``min(u, 1 - u) |B - A|`` of the foot inside the axis.
    """
    if not pipes:
        return []
    a = np.array([p.start_m for p in pipes])
    b = np.array([p.end_m for p in pipes])
    radius = np.array([p.radius_m for p in pipes])
    refl = np.array([p.reflection_coefficient(medium) for p in pipes])
    mid, half = 0.5 * (tx_m + rx_m), 0.5 * (rx_m - tx_m)
    axis = b - a
    length = np.linalg.norm(axis, axis=1)
    u = np.einsum("nkj,kj->nk", mid[:, None, :] - a[None], axis) / length**2
    foot = a[None] + np.clip(u, 0.0, 1.0)[..., None] * axis[None]
    path, dist, cos_t = _offset_path(mid, half, foot, radius)
    taper = _fresnel_taper(np.minimum(u, 1.0 - u) * length, dist, medium, freq_hz)
    amp = (
        refl
        * _spreading(path, spreading_power)
        * np.exp(-medium.attenuation_np_per_m * path)
        * cos_t**2
        * (2 * radius / (2 * radius + path)) ** (0.5 * spreading_power)
        * taper
    )
    ends = np.concatenate([a, b])
    end_path, _, end_cos = _offset_path(
        mid,
        half,
        np.broadcast_to(ends, (mid.shape[0], *ends.shape)),
        np.concatenate([radius, radius]),
    )
    two_a = 2 * np.concatenate([radius, radius])
    end_amp = (
        DIFFRACTION_COEFFICIENT
        * np.concatenate([refl, refl])
        * _spreading(end_path, spreading_power)
        * np.exp(-medium.attenuation_np_per_m * end_path)
        * end_cos**2
        * (two_a / (two_a + end_path)) ** spreading_power
    )
    v = medium.velocity_m_per_ns
    far = np.array([far_side_echo(p.material.eps_r, medium, p.radius_m) for p in pipes])
    out = [(path / v, amp), (end_path / v, end_amp)]
    if np.any(far[:, 0]):
        out.append((path / v + far[:, 1], amp * far[:, 0]))
    return out


def box_arrivals(
    boxes: tuple[Box, ...],
    tx_m: FloatArray,
    rx_m: FloatArray,
    medium: Medium,
    freq_hz: float,
    spreading_power: float = 1.0,
) -> list[Arrivals]:
    """Reflections of the top faces of boxes (flat mirrors) and of their edges.

    The point of the top face closest to the midpoint reflects; inside the face (by more than
    a Fresnel radius) it is a specular flat-mirror reflection, outside it fades to an edge
    diffraction of ``DIFFRACTION_COEFFICIENT`` times the face's reflection.
    """
    if not boxes:
        return []
    mid, half = 0.5 * (tx_m + rx_m), 0.5 * (rx_m - tx_m)
    centre = np.array([bx.centre_m for bx in boxes])
    hx = np.array([0.5 * bx.size_m[0] for bx in boxes])
    hy = np.array([0.5 * bx.size_m[1] for bx in boxes])
    top = np.array([bx.top_m for bx in boxes])
    az = np.array([bx.azimuth_rad for bx in boxes])
    refl = np.array([bx.reflection_coefficient(medium) for bx in boxes])
    cos_a, sin_a = np.cos(az), np.sin(az)
    rx_ = mid[:, None, 0] - centre[:, 0]
    ry_ = mid[:, None, 1] - centre[:, 1]
    lx = cos_a * rx_ + sin_a * ry_  # midpoint in the box's frame
    ly = -sin_a * rx_ + cos_a * ry_
    fx, fy = np.clip(lx, -hx, hx), np.clip(ly, -hy, hy)
    foot = np.stack(
        [
            centre[:, 0] + cos_a * fx - sin_a * fy,
            centre[:, 1] + sin_a * fx + cos_a * fy,
            np.broadcast_to(top, fx.shape),
        ],
        axis=-1,
    )
    path, dist, cos_t = _offset_path(mid, half, foot, np.zeros(len(boxes)))
    inside = np.minimum(hx - np.abs(lx), hy - np.abs(ly))
    w = _fresnel_taper(inside, dist, medium, freq_hz)
    amp = (
        refl
        * _spreading(path, spreading_power)
        * np.exp(-medium.attenuation_np_per_m * path)
        * cos_t**2
        * (w + (1.0 - w) * DIFFRACTION_COEFFICIENT)
    )
    return [(path / medium.velocity_m_per_ns, amp)]


def layer_arrivals(
    medium: Medium, tx_m: FloatArray, rx_m: FloatArray, spreading_power: float = 1.0
) -> list[Arrivals]:
    """Reflections of the flat interfaces below each layer of a layered medium.

    Interface ``k`` lies at the bottom of layer ``k``; below the last layer is the host.
    Time ``t = sqrt(t0^2 + (offset / v_avg)^2)`` with ``t0 = 2 sum d_i / v_i`` and
    ``v_avg = 2 z_k / t0``; amplitude ``R_k prod_{i<k}(1 - R_i^2) (L_ref / L)^p
    exp(-2 sum alpha_i d_i)`` with ``L = v_avg t``.
    """
    layers = getattr(medium, "layers", ())
    if not layers:
        return []
    n = tx_m.shape[0]
    offset = np.linalg.norm(rx_m - tx_m, axis=1)[:, None]
    eps = [layer.eps_r for layer in layers] + [medium.eps_r]
    out: list[Arrivals] = []
    t0 = z = loss = 0.0
    transmission = 1.0
    for k, layer in enumerate(layers):
        v = float(velocity_m_per_ns(layer.eps_r))
        t0 += 2.0 * layer.thickness_m / v
        z += layer.thickness_m
        loss += (
            2.0
            * layer.thickness_m
            * float(
                Medium(
                    layer.name or "layer", layer.eps_r, layer.sigma_s_per_m, 0.0
                ).attenuation_np_per_m
            )
        )
        r = float(reflection_coefficient(eps[k], eps[k + 1]))
        v_avg = 2.0 * z / t0
        t = np.sqrt(t0**2 + (offset / v_avg) ** 2)
        amp = r * transmission * _spreading(v_avg * t, spreading_power) * math.exp(-loss)
        out.append((t, np.broadcast_to(amp, (n, 1)).copy()))
        transmission *= 1.0 - r**2
    return out


def layer_delay_ns(medium: Medium, depth_m: FloatArray) -> FloatArray:
    """Extra two-way time of a reflector at ``depth_m`` for the layers above it.

    ``2 sum_i d_i (1 / v_i - 1 / v_host)`` over the part of each layer above the depth.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    extra = np.zeros_like(depth)
    top = 0.0
    slowness_host = 1.0 / medium.velocity_m_per_ns
    for layer in getattr(medium, "layers", ()):
        inside = np.clip(depth - top, 0.0, layer.thickness_m)
        extra += 2.0 * inside * (1.0 / float(velocity_m_per_ns(layer.eps_r)) - slowness_host)
        top += layer.thickness_m
    return extra


def surface_height_m(x_m: FloatArray, y_m: FloatArray, std_m: float, seed: int) -> FloatArray:
    """A fixed rough-surface height field: ``ROUGHNESS_MODES`` seeded cosines of rms ``std_m``.

    Wavelengths are drawn log-uniformly between 0.2 and 2 m with random directions and
    phases; the amplitude of each mode is ``std_m * sqrt(2 / ROUGHNESS_MODES)``.
    """
    x = np.asarray(x_m, dtype=np.float64)
    if std_m == 0:
        return np.zeros_like(x)
    rng = np.random.default_rng([seed, 7919])
    k = 2 * math.pi / np.exp(rng.uniform(math.log(0.2), math.log(2.0), ROUGHNESS_MODES))
    theta = rng.uniform(0, 2 * math.pi, ROUGHNESS_MODES)
    phase = rng.uniform(0, 2 * math.pi, ROUGHNESS_MODES)
    arg = (
        np.multiply.outer(x, k * np.cos(theta))
        + np.multiply.outer(np.asarray(y_m), k * np.sin(theta))
        + phase
    )
    return std_m * math.sqrt(2.0 / ROUGHNESS_MODES) * np.cos(arg).sum(axis=-1)
