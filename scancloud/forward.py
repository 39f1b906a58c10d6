"""Simple vectorised forward model of GPR A-scans (ray optics, one bounce per reflector).

Each trace is a sum of zero-phase Ricker pulses, one per arrival, plus white noise:

1. the direct wave from Tx to Rx through the air, ``t = offset / c0``, amplitude 1.0 (the
   amplitude unit; identical in every trace, so background removal takes it out);
2. one specular reflection per buried sphere, from the surface point closest to the
   antenna midpoint (the hyperbola of a point-like target, see :func:`sphere_arrivals`);
3. the soil clutter: a fixed field of small spheres drawn from the scene's clutter seed,
   handled by the same model (:func:`clutter_scatterers`);
4. receiver noise ``N(0, (noise_std / sqrt(stacks))**2)`` drawn from the caller's generator.

Not modelled (a later physics engine replaces this module): refraction at the surface and the
transmission loss into the ground, multiples, dispersion, shadowing between reflectors and
layered media. Vectorised over traces and arrivals; the only Python loop runs over reflector
chunks.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.fft as sp_fft

from scancloud.medium import C0_M_PER_NS, SURFACE_MODELS, Medium
from scancloud.reflectors import (
    SPREADING_REF_M,
    box_arrivals,
    far_side_echo,
    layer_arrivals,
    layer_delay_ns,
    pipe_arrivals,
    surface_height_m,
)
from scancloud.scene import Antenna, Box, Pipe, Scene, Sphere
from scancloud.wavelet import ricker

FloatArray = npt.NDArray[np.float64]
Arrivals = tuple[FloatArray, FloatArray]
"""``(time_ns, amplitude)``, both of shape (n_traces, k): ``k`` pulses per trace."""

CLUTTER_DENSITY_PER_M3 = 200.0
"""Clutter scatterers per cubic metre at ``Medium.clutter == 1`` (scaled by the clutter)."""
CLUTTER_RADIUS_M = 0.02
"""Radius of every clutter scatterer, m."""
CLUTTER_MIN_DEPTH_M = 0.05
"""Shallowest clutter scatterer centre, m."""
MIN_ARRIVAL_AMPLITUDE = 3e-5
"""Arrivals weaker than this (1/70 of the default one-shot noise std) are not synthesised."""

_TAPS = np.arange(-2, 4)  # 6-tap Lagrange fractional delay, nodes around floor(position)
_LAGRANGE_DENOMINATORS = np.array(
    [np.prod([j - m for m in _TAPS if m != j]) for j in _TAPS], dtype=np.float64
)
_KERNEL_HALF_WIDTH = 4.0  # Ricker kernel half width in units of 1/(pi f): |r| < 4e-6 beyond
_PAIRS_PER_CHUNK = 1 << 18  # (trace, reflector) pairs evaluated at once, bounds memory


@dataclass(frozen=True, eq=False)
class Scatterers:
    """Spherical reflectors, the unit of the forward model.

    Attributes
    ----------
    centre_m : ndarray of float64, shape (n, 3), m
        Centres ``(x, y, depth)``, depth positive down.
    radius_m : ndarray of float64, shape (n,), m
        Radii; every sphere lies below the surface.
    reflection : ndarray of float64, shape (n,), dimensionless
        Normal-incidence amplitude reflection coefficient of each surface (-1 for metal).
    """

    centre_m: FloatArray
    radius_m: FloatArray
    reflection: FloatArray

    def __len__(self) -> int:
        return self.radius_m.shape[0]

    def __getitem__(self, index: slice) -> Scatterers:
        return Scatterers(self.centre_m[index], self.radius_m[index], self.reflection[index])

    @staticmethod
    def concat(*parts: Scatterers) -> Scatterers:
        """All reflectors of ``parts`` in order."""
        return Scatterers(
            np.concatenate([p.centre_m for p in parts]).reshape(-1, 3),
            np.concatenate([p.radius_m for p in parts]),
            np.concatenate([p.reflection for p in parts]),
        )


def object_scatterers(spheres: tuple[Sphere, ...], medium: Medium) -> tuple[Scatterers, FloatArray]:
    """Buried spheres as :class:`Scatterers`, with the far-side echo of dielectric ones.

    Returns the scatterers (each sphere, then one more per dielectric sphere for its far
    side, see :func:`scancloud.reflectors.far_side_echo`) and their extra delays, ns.
    """
    centre = np.array([o.centre_m for o in spheres], dtype=np.float64).reshape(-1, 3)
    radius = np.array([o.radius_m for o in spheres], dtype=np.float64)
    refl = np.array([o.reflection_coefficient(medium) for o in spheres], dtype=np.float64)
    far = np.array([far_side_echo(o.material.eps_r, medium, o.radius_m) for o in spheres])
    far = far.reshape(-1, 2)
    dielectric = far[:, 0] != 0
    scatterers = Scatterers(
        np.concatenate([centre, centre[dielectric]]),
        np.concatenate([radius, radius[dielectric]]),
        np.concatenate([refl, refl[dielectric] * far[dielectric, 0]]),
    )
    return scatterers, np.concatenate([np.zeros(len(spheres)), far[dielectric, 1]])


@functools.lru_cache(maxsize=16)
def clutter_scatterers(scene: Scene) -> Scatterers:
    """The fixed soil clutter field of a scene, drawn from ``scene.clutter_seed``.

    Cached per scene (a survey simulates one scene in many small batches); the arrays are
    read-only.

    Returns
    -------
    Scatterers
        ``round(clutter * CLUTTER_DENSITY_PER_M3 * volume)`` spheres of radius
        ``CLUTTER_RADIUS_M``, uniform over the area and over depths from ``CLUTTER_MIN_DEPTH_M``
        to the deepest depth the time window sees (``v * t_max / 2``), with reflection
        coefficients ``N(0, clutter**2)`` clipped to [-1, 1]. Empty when ``clutter == 0``.
    """
    area, medium, antenna = scene.area, scene.medium, scene.antenna
    z_max = medium.velocity_m_per_ns * float(antenna.t_ns[-1]) / 2.0
    z_min = CLUTTER_MIN_DEPTH_M
    volume = (area.x_max_m - area.x_min_m) * (area.y_max_m - area.y_min_m) * max(z_max - z_min, 0)
    n = round(medium.clutter * CLUTTER_DENSITY_PER_M3 * volume)
    rng = np.random.default_rng(scene.clutter_seed)
    low = np.array([area.x_min_m, area.y_min_m, z_min])
    high = np.array([area.x_max_m, area.y_max_m, max(z_max, z_min)])
    centre = rng.uniform(low, high, size=(n, 3))
    reflection = np.clip(rng.normal(0.0, medium.clutter, size=n), -1.0, 1.0)
    field = Scatterers(centre, np.full(n, CLUTTER_RADIUS_M), reflection)
    for a in (field.centre_m, field.radius_m, field.reflection):
        a.flags.writeable = False
    return field


def antenna_positions(
    x_m: FloatArray, y_m: FloatArray, heading_rad: FloatArray, offset_m: float
) -> tuple[FloatArray, FloatArray]:
    """Tx and Rx positions of a bistatic antenna on the surface.

    Parameters
    ----------
    x_m, y_m, heading_rad : ndarray of float64, shape (n,)
        Midpoint (m) and heading (rad, 0 = +x) of each trace.
    offset_m : float
        Tx-Rx separation, m; Tx trails, Rx leads along the heading.

    Returns
    -------
    tx_m, rx_m : ndarray of float64, shape (n, 3), m
        ``(x, y, 0)`` of transmitter and receiver.
    """
    zero = np.zeros_like(x_m)
    half = 0.5 * offset_m * np.stack([np.cos(heading_rad), np.sin(heading_rad), zero], axis=-1)
    mid = np.stack([x_m, y_m, zero], axis=-1)
    return mid - half, mid + half


def sphere_arrivals(
    scatterers: Scatterers,
    tx_m: FloatArray,
    rx_m: FloatArray,
    medium: Medium,
    spreading_power: float = 1.0,
) -> Arrivals:
    """Two-way time and amplitude of each sphere's reflection in each trace.

    Parameters
    ----------
    scatterers : Scatterers
        ``k`` spheres.
    tx_m, rx_m : ndarray of float64, shape (n_traces, 3), m
        Transmitter and receiver positions on the surface (``z = 0``), as from
        :func:`antenna_positions`.
    medium : Medium
        Host medium (velocity and attenuation).
    spreading_power : float
        ``(L_ref / L) ** spreading_power``: 1 for a point source in 3-D, 0.5 for the line
        source of a 2-D (TMz) simulation.

    Returns
    -------
    time_ns, amplitude : ndarray of float64, shape (n_traces, k)
        Arrival time, ns, and signed peak amplitude (direct wave = 1).

    Notes
    -----
    ``P`` is the sphere's surface point closest to the Tx-Rx midpoint ``M``, the path is
    ``L = |Tx - P| + |P - Rx|`` and ``t = L / v``. With ``Tx, Rx = M -/+ h``, centre ``C``,
    ``d = |M - C|``, ``q = |M - P| = d - a`` and ``g = h . (M - C) / d``:
    ``L = sqrt(q^2 + |h|^2 - 2 q g) + sqrt(q^2 + |h|^2 + 2 q g)``. The amplitude is

    .. math:: A = R \\frac{L_{ref}}{L} e^{-\\alpha L} \\cos^2\\theta \\frac{2a}{2a + L}

    with ``theta`` the angle of ``MP`` off vertical (Tx and Rx patterns ``cos theta`` each) and
    ``a / (a + L/2)`` the geometric-optics divergence of a convex spherical mirror of radius
    ``a`` relative to a flat one (-> 1 as ``a -> inf``), so bigger spheres reflect more.
    """
    mid = 0.5 * (tx_m + rx_m)
    half = 0.5 * (rx_m - tx_m)  # horizontal half offset
    dx = mid[:, 0:1] - scatterers.centre_m[:, 0]  # (n, k): centre -> midpoint
    dy = mid[:, 1:2] - scatterers.centre_m[:, 1]
    depth = scatterers.centre_m[:, 2]
    dist = np.sqrt(dx**2 + dy**2 + depth**2)  # > radius
    q = dist - scatterers.radius_m  # |P - M|
    qg2 = 2.0 * q * (half[:, 0:1] * dx + half[:, 1:2] * dy) / dist  # 2 q (h . (M - C)) / |M - C|
    qh2 = q**2 + (half[:, 0:1] ** 2 + half[:, 1:2] ** 2)
    path = np.sqrt(qh2 + qg2) + np.sqrt(qh2 - qg2)
    cos_theta = depth / dist  # MP points along centre -> midpoint
    two_a = 2.0 * scatterers.radius_m
    amplitude = (
        scatterers.reflection
        * (SPREADING_REF_M / path) ** spreading_power
        * np.exp(-medium.attenuation_np_per_m * path)
        * cos_theta**2
        * (two_a / (two_a + path)) ** spreading_power
    )
    return path / medium.velocity_m_per_ns, amplitude


def _lagrange_weights(mu: FloatArray) -> FloatArray:
    """Weights of the Lagrange interpolator on the nodes ``_TAPS`` at ``mu``, (m,) -> (m, 6).

    ``w_j = prod_{m != j} (mu - m) / (j - m)``, from prefix and suffix products of ``mu - m``.
    """
    diff = mu[:, None] - _TAPS
    ones = np.ones((mu.shape[0], 1))
    left = np.cumprod(np.concatenate([ones, diff[:, :-1]], axis=1), axis=1)
    right = np.cumprod(np.concatenate([ones, diff[:, :0:-1]], axis=1), axis=1)[:, ::-1]
    return left * right / _LAGRANGE_DENOMINATORS


def _deposit(
    arrivals: list[Arrivals], n_traces: int, antenna: Antenna, pad: int, width: int
) -> tuple[npt.NDArray[np.int64], FloatArray]:
    """Flat buffer indices and weights of the fractional-delay impulses of ``arrivals``.

    The impulses come item by item, each item's trace by trace (the order in which
    :func:`synthesise` sums them), from one pass over all the items' columns.
    """
    arrivals = [(t, a) for t, a in arrivals if t.size]
    if not arrivals:
        return np.empty(0, np.int64), np.empty(0)
    time_ns = np.concatenate([t.reshape(n_traces, -1) for t, _ in arrivals], axis=1)
    amplitude = np.concatenate([a.reshape(n_traces, -1) for _, a in arrivals], axis=1)
    item = np.repeat(np.arange(len(arrivals)), [t.size // n_traces for t, _ in arrivals])
    pos = time_ns / antenna.dt_ns + (antenna.time_zero_sample + pad)  # buffer sample index
    keep = (np.abs(amplitude) >= MIN_ARRIVAL_AMPLITUDE) & (pos >= -_TAPS[0])
    keep &= pos < width - _TAPS[-1]
    flat = np.flatnonzero(keep)  # trace by trace
    flat = flat[np.argsort(item[flat % pos.shape[1]], kind="stable")]  # item by item
    trace = flat // pos.shape[1]
    pos, amplitude = pos.ravel()[flat], amplitude.ravel()[flat]
    base = np.floor(pos)
    weights = _lagrange_weights(pos - base) * amplitude[:, None]
    index = (trace * width + base.astype(np.int64))[:, None] + _TAPS
    return index.ravel(), weights.ravel()


def synthesise(
    arrivals: Iterable[Arrivals], n_traces: int, antenna: Antenna
) -> npt.NDArray[np.float32]:
    """Sum of Ricker pulses placed at the given arrival times, noise free.

    Parameters
    ----------
    arrivals : iterable of (time_ns, amplitude)
        Each a pair of float64 arrays of shape (n_traces, k_i), ns and amplitude; ``k_i`` may
        differ between items (e.g. one item per chunk of reflectors).
    n_traces : int
        Number of traces.
    antenna : Antenna
        Centre frequency and time axis (``antenna.t_ns``).

    Returns
    -------
    ndarray of float32, shape (n_traces, antenna.n_samples)
        ``traces[i, s] = sum_j amplitude[i, j] * ricker(t_ns[s] - time_ns[i, j])``.

    Notes
    -----
    Each arrival is deposited on the sample grid with 6-tap Lagrange fractional-delay weights
    and the impulse trains are convolved once with the sampled Ricker: exact at sample times
    up to the interpolation error, below 1e-4 of the pulse peak for ``f * dt <= 0.05`` (20
    samples per period, the default antenna). Arrivals weaker than ``MIN_ARRIVAL_AMPLITUDE``
    or whose pulse misses the window are skipped. The impulses are summed item by item, each
    item's trace by trace, whatever the number of items.
    """
    half = math.ceil(_KERNEL_HALF_WIDTH / (math.pi * antenna.freq_hz * antenna.dt_ns * 1e-9))
    width = antenna.n_samples + 2 * half
    index, weight = _deposit(list(arrivals), n_traces, antenna, half, width)
    impulses = np.bincount(index, weight, minlength=n_traces * width).reshape(n_traces, width)
    nf = sp_fft.next_fast_len(width, real=True)
    spectrum = _ricker_spectrum(antenna.freq_hz, antenna.dt_ns, half, nf)
    return _convolve_valid(impulses.astype(np.float32), spectrum, nf, 2 * half + 1)


@functools.lru_cache(maxsize=16)
def _ricker_spectrum(freq_hz: float, dt_ns: float, half: int, nf: int) -> npt.NDArray[np.complex64]:
    """The ``nf``-point spectrum of the Ricker sampled at ``dt_ns`` over ``[-half, half]``
    samples (cached: one antenna serves a whole survey; read-only)."""
    kernel = ricker((np.arange(2 * half + 1) - half) * dt_ns, freq_hz)
    spectrum = sp_fft.rfft(kernel, nf).astype(np.complex64)
    spectrum.flags.writeable = False
    return spectrum


def _convolve_valid(
    rows: npt.NDArray[np.float32], spectrum: npt.NDArray[np.complex64], nf: int, k: int
) -> npt.NDArray[np.float32]:
    """``'valid'`` linear convolution of every row with an odd-length kernel of ``k`` taps,
    given as its ``nf``-point float32 spectrum, by FFT.

    A circular convolution of length ``nf >= rows.shape[1]`` is exact on the valid part
    ``[k - 1, rows.shape[1])``: what wraps around lands before it.
    """
    width = rows.shape[1]
    full = sp_fft.irfft(sp_fft.rfft(rows, nf, axis=1) * spectrum, nf, axis=1)
    return full[:, k - 1 : width]


def _reflector_arrivals(
    scatterers: Scatterers,
    tx_m: FloatArray,
    rx_m: FloatArray,
    medium: Medium,
    spreading_power: float = 1.0,
    delay_ns: FloatArray | None = None,
) -> Iterator[Arrivals]:
    """:func:`sphere_arrivals` over chunks of reflectors (bounded memory), plus a delay each."""
    step = max(1, _PAIRS_PER_CHUNK // max(1, tx_m.shape[0]))
    for start in range(0, len(scatterers), step):
        time_ns, amp = sphere_arrivals(
            scatterers[start : start + step], tx_m, rx_m, medium, spreading_power
        )
        if delay_ns is not None:
            time_ns += delay_ns[start : start + step]
        yield time_ns, amp


def audible(scatterers: Scatterers, tx_m: FloatArray, rx_m: FloatArray, power: float) -> Scatterers:
    """The scatterers whose arrival can reach ``MIN_ARRIVAL_AMPLITUDE`` in any of the traces.

    An upper bound of :func:`sphere_arrivals`'s amplitude over the traces uses the lateral
    distance from each scatterer to the bounding box of the antenna midpoints: the path is at
    least ``2 (d_min - a)`` and ``cos theta`` at most ``z / d_min``. Dropping the others
    changes nothing (their pulses would be skipped by :func:`synthesise`); it saves the work.
    """
    if len(scatterers) == 0:
        return scatterers
    mid = 0.5 * (tx_m + rx_m)
    lo, hi = mid[:, :2].min(axis=0), mid[:, :2].max(axis=0)
    c = scatterers.centre_m
    rho = np.linalg.norm(np.maximum(np.maximum(lo - c[:, :2], c[:, :2] - hi), 0.0), axis=1)
    d_min = np.sqrt(rho**2 + c[:, 2] ** 2)
    path = np.maximum(2.0 * (d_min - scatterers.radius_m), 1e-6)
    two_a = 2.0 * scatterers.radius_m
    bound = (
        np.abs(scatterers.reflection)
        * (SPREADING_REF_M / path) ** power
        * (c[:, 2] / d_min) ** 2
        * (two_a / (two_a + path)) ** power
    )
    keep = bound >= MIN_ARRIVAL_AMPLITUDE
    return Scatterers(c[keep], scatterers.radius_m[keep], scatterers.reflection[keep])


def _subsurface(scene: Scene, tx: FloatArray, rx: FloatArray, power: float) -> list[Arrivals]:
    """Every arrival from below the surface: objects, clutter, layers (no surface effects)."""
    medium, freq = scene.medium, scene.antenna.freq_hz
    spheres = tuple(o for o in scene.objects if isinstance(o, Sphere))
    pipes = tuple(o for o in scene.objects if isinstance(o, Pipe))
    boxes = tuple(o for o in scene.objects if isinstance(o, Box))
    bodies, far_delay = object_scatterers(spheres, medium)
    clutter = audible(clutter_scatterers(scene), tx, rx, power)
    point_like = Scatterers.concat(bodies, clutter)
    delay = layer_delay_ns(medium, point_like.centre_m[:, 2] - point_like.radius_m)
    delay[: len(bodies)] += far_delay
    out = list(_reflector_arrivals(point_like, tx, rx, medium, power, delay))
    # a pipe's or box's arrivals are delayed by the layers above its shallowest point
    pipe_delay = layer_delay_ns(medium, np.array([min(p.start_m[2], p.end_m[2]) for p in pipes]))
    for time_ns, amp in pipe_arrivals(pipes, tx, rx, medium, freq, power):  # specular, then ends
        out.append((time_ns + np.resize(pipe_delay, time_ns.shape[1]), amp))
    box_delay = layer_delay_ns(medium, np.array([b.top_m for b in boxes]))
    for time_ns, amp in box_arrivals(boxes, tx, rx, medium, freq, power):
        out.append((time_ns + box_delay, amp))
    out.extend(layer_arrivals(medium, tx, rx, power))
    return out


def simulate_ascans(
    scene: Scene,
    x_m: npt.ArrayLike,
    y_m: npt.ArrayLike,
    rng: np.random.Generator,
    stacks: int | npt.ArrayLike = 1,
    *,
    heading_rad: float | npt.ArrayLike = 0.0,
    spreading: Literal["3d", "2d"] = "3d",
) -> npt.NDArray[np.float32]:
    """Simulate (stacked) A-scans at the given antenna positions.

    Parameters
    ----------
    scene : Scene
        Medium, antenna, objects and clutter seed.
    x_m, y_m : array_like of float, shape (n_traces,), m
        Antenna midpoints on the surface.
    rng : numpy.random.Generator
        Source of the receiver noise (the only random part; the clutter is fixed by the scene).
    stacks : int or array_like of int, scalar or shape (n_traces,)
        Shots averaged per trace, >= 1.
    heading_rad : float or array_like of float, scalar or shape (n_traces,), rad
        Direction of travel (0 = +x); orients the Tx-Rx offset.
    spreading : {"3d", "2d"}
        Geometric spreading of a point source (``1 / L``), or of the line source of a 2-D
        simulation (``1 / sqrt(L)``), for comparison with 2-D FDTD.

    Returns
    -------
    ndarray of float32, shape (n_traces, antenna.n_samples)
        Traces on the time axis ``scene.antenna.t_ns``; the direct wave has amplitude 1.

    Notes
    -----
    The trace is the direct air wave (``offset / c0``, amplitude 1), the ground wave of the
    surface model, and every subsurface arrival (objects, clutter, layer interfaces; see
    :mod:`scancloud.reflectors`), delayed by ``2 h(x, y) / v`` for the rough-surface height
    ``h`` and scaled by the surface's coherent loss, plus receiver noise.

    Stacking ``N`` shots at one position averages ``N`` traces with the same deterministic
    part and independent white noise, so the result is that part plus noise of std
    ``noise_std / sqrt(N)``: one draw at the reduced std is equivalent in distribution and
    ``N`` times cheaper, hence no separate stacking function. The output is a deterministic
    function of the scene, the positions and the state of ``rng``.

    Memory is about ``n_traces * (n_samples + 60) * 8`` bytes; simulate large surveys in
    batches.
    """
    x, y, heading, n_stack = np.broadcast_arrays(
        np.atleast_1d(np.asarray(x_m, dtype=np.float64)),
        np.atleast_1d(np.asarray(y_m, dtype=np.float64)),
        np.asarray(heading_rad, dtype=np.float64),
        np.asarray(stacks),
    )
    if x.ndim != 1:
        raise ValueError(f"x_m and y_m must be 1-D, got shape {x.shape}")
    if np.any(n_stack < 1):
        raise ValueError("stacks must be >= 1")
    antenna, medium, n = scene.antenna, scene.medium, x.shape[0]
    surface = SURFACE_MODELS[medium.surface]
    power = 1.0 if spreading == "3d" else 0.5
    tx, rx = antenna_positions(x, y, heading, antenna.offset_m)
    shift = 2.0 * surface_height_m(x, y, surface.roughness_std_m, scene.clutter_seed)[:, None]
    shift /= medium.velocity_m_per_ns
    subsurface = [
        (t + shift, a * surface.coherent_loss) for t, a in _subsurface(scene, tx, rx, power)
    ]
    direct = (np.full((n, 1), antenna.offset_m / C0_M_PER_NS), np.ones((n, 1)))
    ground = (
        np.full((n, 1), antenna.offset_m / medium.velocity_m_per_ns),
        np.full((n, 1), surface.ground_reflection),
    )
    traces = synthesise(itertools.chain([direct, ground], subsurface), n, antenna)
    noise_std = (antenna.noise_std / np.sqrt(n_stack.astype(np.float64))).astype(np.float32)
    traces += rng.standard_normal(traces.shape, dtype=np.float32) * noise_std[:, None]
    return traces
