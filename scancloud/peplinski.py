"""Peplinski dielectric mixing model for soils, as gprMax implements it.

:func:`peplinski` is the semi-empirical model of Peplinski, Ulaby and Dobson (1995) for the
0.3-1.3 GHz range, line for line as ``gprMax.materials.PeplinskiSoil.calculate_properties``
(gprMax 4.0.1, ``materials.py``) evaluates it. :class:`PeplinskiSoil` mirrors gprMax's
``#soil_peplinski`` command: the materials it creates across a water-fraction range, and the
homogeneous equivalent of a fractal mixture of them.

The only constants that differ between gprMax versions are those of free water
(:class:`FreeWater`): gprMax 3.x (and the paper's check values) use ``eps_s = 80.1``,
``tau = 9.231 ps``; gprMax 4.0.1 computes them from Klein and Swift (1977) at 25 degC
(``eps_s = 78.24``, ``tau = 8.10 ps``). :data:`WATER_GPRMAX_3` is the default; pass
:data:`WATER_GPRMAX_4` to reproduce the installed gprMax 4.0.1 exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.constants import epsilon_0

FloatArray = npt.NDArray[np.float64]
FloatOrArray = float | FloatArray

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

    def effective(self, freq_hz: float) -> tuple[float, float]:
        """Homogeneous equivalent of a fractal mixture of the materials, for travel times.

        Parameters
        ----------
        freq_hz : float
            Frequency, Hz, see :meth:`materials`.

        Returns
        -------
        eps_r : float
            ``mean(sqrt(eps_i))**2``, dimensionless: the CRIM / travel-time average (the mean
            slowness of a path through equal parts of every material).
        sigma_s_per_m : float
            ``mean(sigma_i)``, S/m.

        Notes
        -----
        The materials are weighted equally. gprMax's fractal box does not use them equally:
        ``FractalVolume.generate_fractal_volume`` maps the fractal's values to materials with
        ``np.digitize(v, np.linspace(v.min(), v.max(), n), right=True)``, so material 0 takes
        only the single minimum cell and the others follow the bell-shaped histogram of the
        fractal field (for a 64^3 box, dimension 1.5, seed 0 and n = 10, the middle three
        materials fill about 83 % of the cells). The equal weights here are a documented
        approximation, not a fit.
        """
        eps_r, sigma = self.materials(freq_hz)
        return float(np.mean(np.sqrt(eps_r)) ** 2), float(np.mean(sigma))

    def clutter_contrast(self, freq_hz: float) -> float:
        """Rms normal-incidence reflection coefficient of the materials against the mixture.

        Parameters
        ----------
        freq_hz : float
            Frequency, Hz, see :meth:`materials`.

        Returns
        -------
        float
            ``sqrt(mean(R_k**2))`` over ``R_k = (n_eff - n_k) / (n_eff + n_k)``,
            ``n_k = sqrt(eps_k)``, ``n_eff = sqrt(eps_eff)`` of :meth:`effective`;
            dimensionless, in [0, 1].

        Notes
        -----
        A patch of material ``k`` inside the effective host reflects with ``R_k``: this is the
        strength of the clutter a fractal mixture of the materials shows (it does not depend
        on how finely the water range is split).
        """
        n = np.sqrt(self.materials(freq_hz)[0])
        n_eff = np.sqrt(self.effective(freq_hz)[0])
        r = (n_eff - n) / (n_eff + n)
        return float(np.sqrt(np.mean(r**2)))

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


def _check_soil(sand: float, clay: float, bulk_g_cm3: float, particle_g_cm3: float) -> None:
    """The checks of gprMax's ``SoilPeplinski.build``; raises ValueError."""
    if not (0.0 <= sand <= 1.0 and 0.0 <= clay <= 1.0):
        raise ValueError(f"sand and clay fractions must be in [0, 1], got {sand}, {clay}")
    if not bulk_g_cm3 >= 0.0:
        raise ValueError(f"bulk density must be >= 0, got {bulk_g_cm3}")
    if not particle_g_cm3 > 0.0:
        raise ValueError(f"sand particle density must be > 0, got {particle_g_cm3}")
