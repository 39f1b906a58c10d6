"""Peplinski dielectric mixing model for soils, as gprMax implements it.

:func:`peplinski` is the semi-empirical model of Peplinski, Ulaby and Dobson (1995) for the
0.3-1.3 GHz range, line for line as ``gprMax.materials.PeplinskiSoil.calculate_properties``
(gprMax 4.0.1, ``materials.py``) evaluates it. :class:`PeplinskiSoil` mirrors gprMax's
``#soil_peplinski`` command: the materials it creates across a water-fraction range, and the
homogeneous equivalent of a mixture of them in given proportions.

:func:`fractal_field` and :func:`fractal_bins` reproduce how gprMax's ``#fractal_box``
(``gprMax.fractals.fractal_volume.FractalVolume.generate_fractal_volume``) distributes those
materials over its cells for a given seed, so :func:`bin_weights` (the whole box) and
:func:`path_weights` (the cells a ray crosses) give the proportions a simulation really holds.

The only constants that differ between gprMax versions are those of free water
(:class:`FreeWater`): gprMax 3.x (and the paper's check values) use ``eps_s = 80.1``,
``tau = 9.231 ps``; gprMax 4.0.1 computes them from Klein and Swift (1977) at 25 degC
(``eps_s = 78.24``, ``tau = 8.10 ps``). :data:`WATER_GPRMAX_3` is the default; pass
:data:`WATER_GPRMAX_4` to reproduce the installed gprMax 4.0.1 exactly.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import fftpack
from scipy.constants import epsilon_0

FloatArray = npt.NDArray[np.float64]
FloatOrArray = float | FloatArray
IntArray = npt.NDArray[np.intp]

GPRMAX_WATER_FREQ_HZ = 1.3e9
"""Frequency at which gprMax evaluates free water's permittivity, Hz (hard-coded there)."""

ALPHA = 0.65
"""Peplinski's shape exponent, dimensionless (experimentally derived)."""


@dataclass(frozen=True)
class FreeWater:
    """Single-pole Debye model of free (pore) water.

    Attributes
    ----------
    eps_inf : float
        Relative permittivity at infinite frequency, dimensionless.
    eps_static : float
        Static relative permittivity, dimensionless.
    tau_s : float
        Relaxation time, s.

    Notes
    -----
    .. math:: \\varepsilon_w'(f) = \\varepsilon_\\infty
              + \\frac{\\varepsilon_s - \\varepsilon_\\infty}{1 + (2 \\pi f \\tau)^2}
    """

    eps_inf: float
    eps_static: float
    tau_s: float

    def __post_init__(self) -> None:
        if not 1.0 <= self.eps_inf <= self.eps_static:
            raise ValueError(f"need 1 <= eps_inf <= eps_static, got {self}")
        if not self.tau_s > 0.0:
            raise ValueError(f"tau_s must be > 0, got {self.tau_s}")

    @classmethod
    def klein_swift(cls, temperature_c: float = 25.0) -> FreeWater:
        """Fresh water at ``temperature_c`` (degC), Klein and Swift (1977).

        Mirrors ``gprMax.materials.calculate_water_properties(T, S=0)`` (gprMax 4.0.1):
        ``eps_inf = 4.9``, ``eps_s = 88.045 - 0.4147 T + 6.295e-4 T^2 + 1.075e-5 T^3``,
        ``2 pi tau = 1.1109e-10 - 3.824e-12 T + 6.938e-14 T^2 - 5.096e-16 T^3`` s.
        """
        t = temperature_c
        eps_static = 88.045 - 0.4147 * t + 6.295e-4 * t**2 + 1.075e-5 * t**3
        tau_s = (1.1109e-10 - 3.824e-12 * t + 6.938e-14 * t**2 - 5.096e-16 * t**3) / (2 * np.pi)
        return cls(4.9, float(eps_static), float(tau_s))

    def eps_real(self, freq_hz: FloatOrArray) -> FloatOrArray:
        """Real part of the relative permittivity at ``freq_hz`` (Hz); shape of ``freq_hz``."""
        wt = 2.0 * np.pi * np.asarray(freq_hz, dtype=np.float64) * self.tau_s
        return self.eps_inf + (self.eps_static - self.eps_inf) / (1.0 + wt**2)


WATER_GPRMAX_3 = FreeWater(eps_inf=4.9, eps_static=80.1, tau_s=9.231e-12)
"""gprMax 3.x ``Material.waterer/watereri/watertau`` (doi:10.1109/TGRS.2006.873208); these
give the paper's check values (eps' 9.71 at S = C = 0.5, rho_b = 2.0, rho_s = 2.66, mu = 0.1)."""

WATER_GPRMAX_4 = FreeWater.klein_swift(25.0)
"""gprMax 4.0.1 ``calculate_water_properties(T=25, S=0)``: eps_s 78.239, tau 8.0994 ps
(eps' 9.60 at the same check point)."""


def peplinski(
    sand_fraction: float,
    clay_fraction: float,
    bulk_density_g_cm3: float,
    sand_density_g_cm3: float,
    water_fraction: FloatOrArray,
    freq_hz: float = GPRMAX_WATER_FREQ_HZ,
    water: FreeWater = WATER_GPRMAX_3,
) -> tuple[FloatOrArray, FloatOrArray]:
    """Real relative permittivity and conductivity of a soil, Peplinski's model.

    Parameters
    ----------
    sand_fraction, clay_fraction : float
        Mass fractions of sand and clay, dimensionless, in [0, 1].
    bulk_density_g_cm3 : float
        Bulk density of the soil, g/cm^3, >= 0.
    sand_density_g_cm3 : float
        Density of the sand particles (specific density), g/cm^3, > 0.
    water_fraction : float or ndarray of float64, any shape
        Volumetric water fraction, dimensionless, > 0.
    freq_hz : float
        Frequency at which free water's permittivity ``eps_w'`` is evaluated, Hz. gprMax
        hard-codes 1.3 GHz (:data:`GPRMAX_WATER_FREQ_HZ`), whatever the simulation frequency;
        keep the default to reproduce it.
    water : FreeWater
        Free-water Debye constants; :data:`WATER_GPRMAX_3` (default, the paper's values) or
        :data:`WATER_GPRMAX_4` (the installed gprMax 4.0.1).

    Returns
    -------
    eps_real : float or ndarray of float64, shape of ``water_fraction``, dimensionless
        Real relative permittivity (gprMax uses it as the static permittivity of the soil's
        Debye material).
    sigma_s_per_m : float or ndarray of float64, shape of ``water_fraction``, S/m
        Effective conductivity.

    Notes
    -----
    Mirrors ``gprMax.materials.PeplinskiSoil.calculate_properties`` (gprMax 4.0.1,
    ``materials.py`` lines 674-717: free water at ``f = 1.3e9`` (``erealw``, line 678),
    ``a``, ``es``, ``b1``, ``b2``, the 0.3-1.3 GHz ``sigf`` (line 686), ``er`` with its
    linear correction (lines 703-711) and ``sig`` (line 717)):

    .. math::
        \\varepsilon_s &= (1.01 + 0.44 \\rho_s)^2 - 0.062, \\quad
        \\beta' = 1.2748 - 0.519 S - 0.152 C, \\quad
        \\beta'' = 1.33797 - 0.603 S - 0.166 C \\\\
        \\sigma_f &= 0.0467 + 0.2204 \\rho_b - 0.411 S + 0.6614 C \\\\
        \\varepsilon' &= 1.15 \\left[1 + \\frac{\\rho_b}{\\rho_s}(\\varepsilon_s^\\alpha - 1)
            + m_v^{\\beta'} \\varepsilon_w'^\\alpha - m_v\\right]^{1/\\alpha} - 0.68 \\\\
        \\sigma &= m_v^{\\beta''/\\alpha} \\, \\sigma_f (\\rho_s - \\rho_b) / (\\rho_s m_v)

    with :math:`\\alpha = 0.65` and :math:`\\varepsilon_w'` of ``water`` at ``freq_hz``.

    References
    ----------
    N. R. Peplinski, F. T. Ulaby, M. C. Dobson, "Dielectric properties of soils in the
    0.3-1.3-GHz range", IEEE Trans. Geosci. Remote Sens. 33(3), 803-807, 1995,
    doi:10.1109/36.387598.

    Examples
    --------
    >>> eps, sigma = peplinski(0.5, 0.5, 2.0, 2.66, 0.1)
    >>> round(float(eps), 2), round(float(sigma), 4)
    (9.71, 0.0519)
    """
    mu = np.asarray(water_fraction, dtype=np.float64)
    if not np.all(mu > 0.0):
        raise ValueError("water_fraction must be > 0 (the conductivity divides by it)")
    _check_soil(sand_fraction, clay_fraction, bulk_density_g_cm3, sand_density_g_cm3)
    s, c, rho_b, rho_s = sand_fraction, clay_fraction, bulk_density_g_cm3, sand_density_g_cm3
    eps_w = water.eps_real(freq_hz)
    eps_sand = (1.01 + 0.44 * rho_s) ** 2 - 0.062
    beta1 = 1.2748 - 0.519 * s - 0.152 * c
    beta2 = 1.33797 - 0.603 * s - 0.166 * c
    sigma_f = 0.0467 + 0.2204 * rho_b - 0.411 * s + 0.6614 * c
    inner = 1.0 + (rho_b / rho_s) * (eps_sand**ALPHA - 1.0) + mu**beta1 * eps_w**ALPHA - mu
    eps_real = 1.15 * inner ** (1.0 / ALPHA) - 0.68
    sigma = mu ** (beta2 / ALPHA) * (sigma_f * (rho_s - rho_b)) / (rho_s * mu)
    return eps_real, sigma


@dataclass(frozen=True)
class PeplinskiSoil:
    """A heterogeneous soil as gprMax's ``#soil_peplinski`` command defines it.

    Attributes
    ----------
    sand_fraction, clay_fraction : float
        Mass fractions of sand and clay, dimensionless, in [0, 1].
    bulk_density_g_cm3 : float
        Bulk density, g/cm^3, >= 0.
    sand_density_g_cm3 : float
        Density of the sand particles, g/cm^3, > 0.
    water_fraction_low, water_fraction_high : float
        Range of the volumetric water fraction, dimensionless, ``0 <= low <= high``,
        ``high > 0``.
    n_materials : int
        Number of materials (the ``#fractal_box`` ``n_materials``), >= 2.
    water : FreeWater
        Free-water constants, see :func:`peplinski`.

    Notes
    -----
    gprMax splits ``[low, high]`` into ``n_materials`` equal bins and builds one material at
    the midpoint of each (``PeplinskiSoil.calculate_properties``: ``mubins = linspace(low,
    high, n + 1)``, ``mumaterials`` their midpoints; ``materials.py`` lines 694-697; gprMax
    3.x used ``linspace(low, high, n)`` shifted by half a step instead). Each material is a
    single-pole Debye medium: static permittivity ``eps'`` of :func:`peplinski` (water at 1.3 GHz),
    ``eps_inf = eps' - m_v^(beta''/alpha) (eps_s,w - eps_inf,w)``, relaxation time that of
    water, static conductivity ``sigma`` of :func:`peplinski` (lines 714-729).
    """

    sand_fraction: float
    clay_fraction: float
    bulk_density_g_cm3: float
    sand_density_g_cm3: float
    water_fraction_low: float
    water_fraction_high: float
    n_materials: int = 10
    water: FreeWater = WATER_GPRMAX_3

    def __post_init__(self) -> None:
        if isinstance(self.water, dict):  # from asdict() / JSON
            object.__setattr__(self, "water", FreeWater(**self.water))
        _check_soil(
            self.sand_fraction,
            self.clay_fraction,
            self.bulk_density_g_cm3,
            self.sand_density_g_cm3,
        )
        low, high = self.water_fraction_low, self.water_fraction_high
        if not (0.0 <= low <= high and high > 0.0):
            raise ValueError(
                f"need 0 <= water_fraction_low <= water_fraction_high, high > 0: {self}"
            )
        if int(self.n_materials) != self.n_materials or self.n_materials < 2:
            raise ValueError(f"n_materials must be an integer >= 2, got {self.n_materials}")
        object.__setattr__(self, "n_materials", int(self.n_materials))

    @property
    def water_fractions(self) -> FloatArray:
        """Water fraction of each material, shape (n_materials,), float64, increasing.

        The midpoints of ``n_materials`` equal bins over ``[low, high]``, as gprMax places them.
        """
        edges = np.linspace(self.water_fraction_low, self.water_fraction_high, self.n_materials + 1)
        return 0.5 * (edges[1:] + edges[:-1])

    def debye(self) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        """The Debye parameters of the materials gprMax creates.

        Returns
        -------
        eps_inf : ndarray of float64, shape (n_materials,), dimensionless
            Permittivity at infinite frequency (gprMax ``m.er``).
        delta_eps : ndarray of float64, shape (n_materials,), dimensionless
            Pole strength ``eps_static - eps_inf`` (gprMax ``m.deltaer[0]``).
        sigma_s_per_m : ndarray of float64, shape (n_materials,), S/m
            Static conductivity (gprMax ``m.se``).
        tau_s : float
            Relaxation time of every material, s (gprMax ``m.tau[0]``, that of water).
        """
        mu = self.water_fractions
        eps_static, sigma = peplinski(
            self.sand_fraction,
            self.clay_fraction,
            self.bulk_density_g_cm3,
            self.sand_density_g_cm3,
            mu,
            GPRMAX_WATER_FREQ_HZ,
            self.water,
        )
        beta2 = 1.33797 - 0.603 * self.sand_fraction - 0.166 * self.clay_fraction
        delta_eps = mu ** (beta2 / ALPHA) * (self.water.eps_static - self.water.eps_inf)
        return eps_static - delta_eps, delta_eps, sigma, self.water.tau_s

    def materials(self, freq_hz: float) -> tuple[FloatArray, FloatArray]:
        """Permittivity and conductivity at ``freq_hz`` of the materials gprMax creates.

        Parameters
        ----------
        freq_hz : float
            Frequency at which the Debye materials are evaluated, Hz, > 0. The materials
            themselves are built as gprMax builds them (free water at 1.3 GHz).

        Returns
        -------
        eps_r : ndarray of float64, shape (n_materials,), dimensionless
            Real relative permittivity, increasing with the water fraction.
        sigma_s_per_m : ndarray of float64, shape (n_materials,), S/m
            Effective conductivity: static conductivity plus the Debye pole's dielectric loss.

        Notes
        -----
        The complex permittivity of each material, as ``DispersiveMaterial.calculate_er``
        computes it, is

        .. math:: \\varepsilon(\\omega) = \\varepsilon_\\infty
                  + \\frac{\\Delta\\varepsilon}{1 + j \\omega \\tau}
                  + \\frac{\\sigma}{j \\omega \\varepsilon_0}

        ``eps_r`` is its real part and ``sigma_eff = -omega eps0 Im(eps)
        = sigma + eps0 delta_eps omega^2 tau / (1 + (omega tau)^2)``.
        """
        if not freq_hz > 0.0:
            raise ValueError(f"freq_hz must be > 0, got {freq_hz}")
        eps_inf, delta_eps, sigma, tau_s = self.debye()
        omega = 2.0 * np.pi * freq_hz
        wt2 = (omega * tau_s) ** 2
        eps_r = eps_inf + delta_eps / (1.0 + wt2)
        sigma_eff = sigma + epsilon_0 * delta_eps * omega**2 * tau_s / (1.0 + wt2)
        return eps_r, sigma_eff

    def effective(
        self, freq_hz: float, weights: npt.ArrayLike | None = None
    ) -> tuple[float, float]:
        """Homogeneous equivalent of a mixture of the materials, for travel times.

        Parameters
        ----------
        freq_hz : float
            Frequency, Hz, see :meth:`materials`.
        weights : array_like of float, shape (n_materials,), or None
            Proportion of each material (index 0 the driest), >= 0, not all zero; normalised
            to sum 1. For a gprMax fractal box, :func:`bin_weights` of the whole box or
            :func:`path_weights` along the rays that matter. None weights them equally.

        Returns
        -------
        eps_r : float
            ``(sum_i w_i sqrt(eps_i))**2``, dimensionless: the CRIM / travel-time average.
        sigma_s_per_m : float
            ``sum_i w_i sigma_i``, S/m.

        Notes
        -----
        A ray that spends the fraction ``w_i`` of its length ``L`` in material ``i`` takes
        ``t = (L / c) sum_i w_i sqrt(eps_i)`` (first-order ray theory: the travel time is the
        slowness integrated along the unperturbed ray), so ``eps_r`` is the homogeneous medium
        with the same travel time. The rule holds where the heterogeneity is coarser than the
        wavelength, which is how gprMax's fractal distributes its variance (see
        :func:`fractal_field`: power ``|k|^(-2 D)``, the largest scales dominate). For a mixture
        much finer than the wavelength the quasi-static limit would apply instead, and for the
        2-D TMz field (``E_z`` along every interface) that is the arithmetic mean
        ``sum_i w_i eps_i``. For a 5 to 15 % water range the two differ by 1 % in ``eps_r``
        with equal weights and by 0.2 % with a fractal box's bell-shaped histogram.

        What matters more is *which* weights: a fractal box's materials are neither used
        equally nor uniformly in space. :func:`fractal_bins` maps the field's minimum alone
        to material 0 and the rest to materials 1 .. n - 1 in equal value bins, so the
        histogram is bell-shaped and centred half a material above the middle; and since the
        field's variance sits in box-sized blobs, the soil above one buried object can be
        wetter or drier than the box as a whole by several materials' worth.
        """
        eps_r, sigma = self.materials(freq_hz)
        w = self._normalised(weights)
        return float(np.dot(w, np.sqrt(eps_r)) ** 2), float(np.dot(w, sigma))

    def clutter_contrast(self, freq_hz: float, weights: npt.ArrayLike | None = None) -> float:
        """Rms normal-incidence reflection coefficient of the materials against the mixture.

        Parameters
        ----------
        freq_hz : float
            Frequency, Hz, see :meth:`materials`.
        weights : array_like of float, shape (n_materials,), or None
            Proportion of each material, see :meth:`effective`; None weights them equally.

        Returns
        -------
        float
            ``sqrt(sum_k w_k R_k**2)`` over ``R_k = (n_eff - n_k) / (n_eff + n_k)``,
            ``n_k = sqrt(eps_k)``, ``n_eff = sqrt(eps_eff)`` of :meth:`effective` with the same
            weights; dimensionless, in [0, 1].

        Notes
        -----
        A patch of material ``k`` inside the effective host reflects with ``R_k``: this is the
        strength of the clutter a fractal mixture of the materials shows (it does not depend
        on how finely the water range is split).
        """
        w = self._normalised(weights)
        n = np.sqrt(self.materials(freq_hz)[0])
        n_eff = np.sqrt(self.effective(freq_hz, w)[0])
        r = (n_eff - n) / (n_eff + n)
        return float(np.sqrt(np.dot(w, r**2)))

    def _normalised(self, weights: npt.ArrayLike | None) -> FloatArray:
        """``weights`` as float64 (n_materials,) summing to 1; equal ones for None."""
        if weights is None:
            return np.full(self.n_materials, 1.0 / self.n_materials)
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (self.n_materials,):
            raise ValueError(f"weights must have shape ({self.n_materials},), got {w.shape}")
        if not (np.all(w >= 0.0) and w.sum() > 0.0):
            raise ValueError(f"weights must be >= 0 and not all zero, got {w}")
        return w / w.sum()

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible dict (floats, an int and the nested ``water`` dict)."""
        d: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        d["water"] = {f.name: getattr(self.water, f.name) for f in fields(self.water)}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PeplinskiSoil:
        """Inverse of :meth:`to_dict`; ``water`` may be absent (default constants)."""
        d = dict(d)
        if "water" in d:
            d["water"] = FreeWater(**d["water"])
        return cls(**d)


def fractal_field(
    shape: tuple[int, int, int],
    dimension: float,
    seed: int | None,
    weighting: Sequence[float] = (1.0, 1.0, 1.0),
    dtype: npt.DTypeLike = np.float32,
) -> npt.NDArray[np.floating]:
    """The random field gprMax's ``#fractal_box`` draws its materials from, before binning.

    Parameters
    ----------
    shape : tuple of 3 int
        Cells of the box along x, y, z, each >= 1 (a 2-D TMz slice is ``(nx, ny, 1)``).
    dimension : float
        The box's fractal dimension ``D``, >= 0.
    seed : int or None
        The box's seed (``numpy.random.default_rng(seed)``); None draws a fresh field.
    weighting : sequence of 3 float
        The box's x, y, z weightings, >= 0 (``#fractal_box``'s ``1 1 1`` for isotropy).
    dtype : numpy dtype
        Precision of the result: float32 as gprMax's default single-precision run stores it
        (float64 for a double-precision run). The binning is done at this precision.

    Returns
    -------
    ndarray, shape ``shape``, dtype ``dtype``
        Zero-mean fractal field, arbitrary units.

    Notes
    -----
    Mirrors ``FractalVolume.generate_fractal_volume`` (gprMax 4.0.1,
    ``fractals/fractal_volume.py`` lines 212-275) and the Cython ``generate_fractal3D`` it
    calls, for a 3-D box or the one-cell-thick box of a 2-D TMz model (not the two-cell
    shadow volume of 2-D TE). The weighting is scaled by ``min(n) / n`` (over the other two
    axes when exactly one is a single cell), ``w = weighting * scaling``, ``v1 = w * n / 2``;
    white Gaussian noise
    ``a`` (``rng.standard_normal(shape)``) is filtered in the Fourier domain,

    .. math:: F_{ijk} = \\frac{\\mathrm{FFT}(a)_{ijk}}{r_{ijk}^{D}}, \\quad
              r_{ijk} = \\lVert w \\odot ((i, j, k) + \\lfloor n/2 \\rfloor \\bmod n) - v_1
              \\rVert

    (``r = 0`` becomes ``r^D = 0.9``; ``D`` is passed to Cython as a C float), the DC term is
    zeroed and the field is the real part of the inverse FFT. Its power spectrum falls as
    ``|k|^(-2 D)``: for ``D = 1.5`` in 2-D the variance per octave grows with the scale, so
    the field is dominated by blobs the size of the box.

    Examples
    --------
    >>> f = fractal_field((8, 4, 1), 1.5, seed=7)
    >>> f.shape, f.dtype, bool(abs(f.mean()) < 1e-6)
    ((8, 4, 1), dtype('float32'), True)
    """
    n = np.asarray(shape, dtype=np.intp)
    w = np.asarray(weighting, dtype=np.float64)
    if n.shape != (3,) or np.any(n < 1):
        raise ValueError(f"shape must be 3 cell counts >= 1, got {shape}")
    if w.shape != (3,) or np.any(w < 0.0):
        raise ValueError(f"weighting must be 3 values >= 0, got {weighting}")
    if not dimension >= 0.0:
        raise ValueError(f"dimension must be >= 0, got {dimension}")
    long_axes = n > 1 if np.count_nonzero(n == 1) == 1 else np.ones(3, dtype=bool)
    scaling = np.ones(3)
    scaling[long_axes] = n[long_axes].min() / n[long_axes]
    w = w * scaling
    v1 = w * n / 2.0
    shifted = np.meshgrid(*((np.arange(m) + m // 2) % m for m in n), indexing="ij")
    r = np.sqrt(sum((w[a] * shifted[a] - v1[a]) ** 2 for a in range(3)))
    b = r ** float(np.float32(dimension))
    b[b == 0.0] = 0.9
    a = np.random.default_rng(seed=seed).standard_normal(size=tuple(n))
    spectrum = fftpack.fftn(a) / b
    spectrum[0, 0, 0] = 0.0
    return np.ascontiguousarray(np.real(fftpack.ifftn(spectrum)), dtype=dtype)


def fractal_bins(field: npt.ArrayLike, n_materials: int) -> IntArray:
    """Material index of every cell, as gprMax's ``#fractal_box`` bins its field.

    Parameters
    ----------
    field : array_like of float, any shape
        The fractal field (:func:`fractal_field`), or any values to bin.
    n_materials : int
        Number of materials, >= 2.

    Returns
    -------
    ndarray of intp, shape of ``field``, values in [0, n_materials - 1]
        Index into the mixing model's materials, 0 the first (for ``#soil_peplinski`` the
        driest: ``PeplinskiSoil.calculate_properties`` creates them in increasing water
        fraction and the box stores their IDs in that order, ``material_ids``).

    Notes
    -----
    gprMax 4.0.1 (``fractals/fractal_volume.py`` lines 277-283) computes
    ``np.digitize(v, np.linspace(v.min(), v.max(), n), right=True)``: ``n`` edges, not
    ``n + 1``, so index 0 holds only the cells equal to the minimum (one cell in practice)
    and indices 1 .. n - 1 split ``(min, max]`` into ``n - 1`` equal bins. The
    ``#fractal_box`` build then replaces index ``i`` by ``material_ids[i]``
    (``user_objects/cmds_geometry/fractal_box.py`` lines 206 and 273-279).

    Examples
    --------
    >>> fractal_bins([0.0, 0.1, 0.5, 0.6, 1.0], 3)
    array([0, 1, 1, 2, 2])
    """
    if int(n_materials) != n_materials or n_materials < 2:
        raise ValueError(f"n_materials must be an integer >= 2, got {n_materials}")
    v = np.asarray(field)
    edges = np.linspace(np.amin(v), np.amax(v), int(n_materials))
    return np.digitize(v, edges, right=True).astype(np.intp)


def bin_weights(bins: npt.ArrayLike, n_materials: int) -> FloatArray:
    """Fraction of the cells that hold each material.

    Parameters
    ----------
    bins : array_like of int, any shape, values in [0, n_materials - 1]
        Material index of each cell (:func:`fractal_bins`).
    n_materials : int
        Number of materials, >= 1.

    Returns
    -------
    ndarray of float64, shape (n_materials,)
        Fractions, summing to 1.

    Examples
    --------
    >>> bin_weights([[0, 1], [1, 3]], 4)
    array([0.25, 0.5 , 0.  , 0.25])
    """
    b = np.asarray(bins).ravel()
    if b.size == 0 or b.min() < 0 or b.max() >= n_materials:
        raise ValueError(f"bins must be non-empty, in [0, {n_materials - 1}]")
    return np.bincount(b, minlength=n_materials) / b.size


def path_weights(
    bins: npt.ArrayLike,
    cell_m: float,
    vertices_m: npt.ArrayLike,
    n_materials: int,
    samples_per_cell: int = 16,
) -> FloatArray:
    """Fraction of the length of a straight-segment path that lies in each material.

    Parameters
    ----------
    bins : array_like of int, shape (nx, ny)
        Material index of each square cell of a 2-D map (:func:`fractal_bins` of a slice's
        ground, ``[:, :, 0]``); cell ``(i, j)`` spans ``[i, i + 1) * cell_m`` in x and
        ``[j, j + 1) * cell_m`` in y.
    cell_m : float
        Cell size, m, > 0.
    vertices_m : array_like of float, shape (k, 2), k >= 2
        The path's vertices ``(x, y)`` in metres, in the map's frame, inside
        ``[0, nx cell_m] x [0, ny cell_m]``; several paths can be joined end to end.
    n_materials : int
        Number of materials, >= 1.
    samples_per_cell : int
        Sample points per cell length along each segment, >= 1.

    Returns
    -------
    ndarray of float64, shape (n_materials,)
        Length fractions, summing to 1: the weights for which
        :meth:`PeplinskiSoil.effective` gives this path's travel time.

    Notes
    -----
    Each segment is cut into ``ceil(samples_per_cell * length / cell_m)`` equal pieces and
    each piece counts with its length for the cell of its midpoint.

    Examples
    --------
    >>> path_weights([[0, 1], [2, 2]], 1.0, [[0.0, 0.5], [2.0, 0.5]], 3)
    array([0.5, 0. , 0.5])
    """
    b = np.asarray(bins)
    v = np.asarray(vertices_m, dtype=np.float64)
    if b.ndim != 2:
        raise ValueError(f"bins must be a 2-D map (nx, ny), got shape {b.shape}")
    if v.ndim != 2 or v.shape[0] < 2 or v.shape[1] != 2:
        raise ValueError(f"vertices_m must be (k >= 2, 2), got shape {v.shape}")
    if not cell_m > 0.0 or samples_per_cell < 1:
        raise ValueError("need cell_m > 0 and samples_per_cell >= 1")
    extent = np.array(b.shape) * cell_m
    if np.any(v < 0.0) or np.any(v > extent * (1.0 + 1e-12)):
        raise ValueError(f"vertices outside the map [0, {extent[0]}] x [0, {extent[1]}] m")
    totals = np.zeros(n_materials)
    for start, stop in itertools.pairwise(v):
        length = float(np.hypot(*(stop - start)))
        if length == 0.0:
            continue
        pieces = int(np.ceil(samples_per_cell * length / cell_m))
        t = (np.arange(pieces) + 0.5) / pieces
        points = start + t[:, None] * (stop - start)
        ij = np.minimum((points / cell_m).astype(np.intp), np.array(b.shape) - 1)
        totals += (length / pieces) * np.bincount(b[ij[:, 0], ij[:, 1]], minlength=n_materials)
    if not totals.sum() > 0.0:
        raise ValueError("the path has zero length")
    return totals / totals.sum()


def _check_soil(sand: float, clay: float, bulk_g_cm3: float, particle_g_cm3: float) -> None:
    """The checks of gprMax's ``SoilPeplinski.build``; raises ValueError."""
    if not (0.0 <= sand <= 1.0 and 0.0 <= clay <= 1.0):
        raise ValueError(f"sand and clay fractions must be in [0, 1], got {sand}, {clay}")
    if not bulk_g_cm3 >= 0.0:
        raise ValueError(f"bulk density must be >= 0, got {bulk_g_cm3}")
    if not particle_g_cm3 > 0.0:
        raise ValueError(f"sand particle density must be > 0, got {particle_g_cm3}")
