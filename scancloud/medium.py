"""Electromagnetic properties of the host medium: velocity, attenuation, reflection.

The functions take floats or numpy arrays (any shape, broadcast together) and return the same
kind: a float in gives a numpy float64 out, an array in gives a float64 array out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.constants import epsilon_0, mu_0

C0_M_PER_NS = 0.299792458
"""Speed of light in vacuum, m/ns."""

ETA0_OHM = float(np.sqrt(mu_0 / epsilon_0))
"""Impedance of free space ``sqrt(mu0 / eps0)``, ohm (≈ 376.73)."""

FloatOrArray = float | npt.NDArray[np.float64]


def velocity_m_per_ns(eps_r: FloatOrArray) -> FloatOrArray:
    """Propagation velocity in a low-loss, non-magnetic medium.

    Parameters
    ----------
    eps_r : float or ndarray of float64, any shape
        Relative permittivity, dimensionless, >= 1.

    Returns
    -------
    float or ndarray of float64, shape of ``eps_r``, m/ns
        ``c0 / sqrt(eps_r)``.

    Examples
    --------
    >>> float(velocity_m_per_ns(4.0))
    0.149896229
    """
    return C0_M_PER_NS / np.sqrt(eps_r)


def attenuation_np_per_m(eps_r: FloatOrArray, sigma_s_per_m: FloatOrArray) -> FloatOrArray:
    """Amplitude attenuation constant in the low-loss approximation.

    Parameters
    ----------
    eps_r : float or ndarray of float64, any shape
        Relative permittivity, dimensionless.
    sigma_s_per_m : float or ndarray of float64, broadcastable with ``eps_r``
        Conductivity, S/m.

    Returns
    -------
    float or ndarray of float64, broadcast shape, Np/m
        Field amplitude decays as ``exp(-alpha * distance)``.

    Notes
    -----
    .. math:: \\alpha = \\frac{\\sigma}{2} \\sqrt{\\frac{\\mu_0}{\\varepsilon_0 \\varepsilon_r}}
              = \\frac{\\sigma \\eta_0}{2 \\sqrt{\\varepsilon_r}}

    valid when ``sigma << omega eps0 eps_r`` (loss tangent << 1); frequency-independent.

    Examples
    --------
    >>> round(float(attenuation_np_per_m(4.0, 0.001)), 5)
    0.09418
    """
    return 0.5 * sigma_s_per_m * ETA0_OHM / np.sqrt(eps_r)


def reflection_coefficient(eps1: FloatOrArray, eps2: FloatOrArray) -> FloatOrArray:
    """Normal-incidence amplitude reflection coefficient from medium 1 into medium 2.

    Parameters
    ----------
    eps1 : float or ndarray of float64, any shape
        Relative permittivity of the medium the wave travels in.
    eps2 : float or ndarray of float64, broadcastable with ``eps1``
        Relative permittivity of the medium it meets.

    Returns
    -------
    float or ndarray of float64, broadcast shape, dimensionless in [-1, 1]
        Negative when the wave meets a denser (slower) medium: the pulse flips polarity.

    Notes
    -----
    .. math:: R = \\frac{\\sqrt{\\varepsilon_1} - \\sqrt{\\varepsilon_2}}
                       {\\sqrt{\\varepsilon_1} + \\sqrt{\\varepsilon_2}}

    (electric field, lossless, non-magnetic). A perfect conductor is the limit
    ``eps2 -> inf``, ``R = -1``; callers use -1 directly for metal.

    Examples
    --------
    >>> float(reflection_coefficient(4.0, 1.0))
    0.3333333333333333
    """
    n1, n2 = np.sqrt(eps1), np.sqrt(eps2)
    return (n1 - n2) / (n1 + n2)


@dataclass(frozen=True)
class Medium:
    """Homogeneous host medium with a statistical clutter level.

    Attributes
    ----------
    name : str
        Label, e.g. ``"dry_sand"``.
    eps_r : float
        Relative permittivity, dimensionless, >= 1.
    sigma_s_per_m : float
        Conductivity, S/m, >= 0.
    clutter : float
        Heterogeneity level in [0, 1], dimensionless. The forward model turns it into point
        scatterers whose density and rms reflection coefficient both grow with it
        (see :func:`scancloud.forward.clutter_scatterers`).
    """

    name: str
    eps_r: float
    sigma_s_per_m: float
    clutter: float

    def __post_init__(self) -> None:
        if not self.eps_r >= 1.0:
            raise ValueError(f"eps_r must be >= 1, got {self.eps_r}")
        if not self.sigma_s_per_m >= 0.0:
            raise ValueError(f"sigma_s_per_m must be >= 0, got {self.sigma_s_per_m}")
        if not 0.0 <= self.clutter <= 1.0:
            raise ValueError(f"clutter must be in [0, 1], got {self.clutter}")

    @property
    def velocity_m_per_ns(self) -> float:
        """Propagation velocity, m/ns."""
        return float(velocity_m_per_ns(self.eps_r))

    @property
    def attenuation_np_per_m(self) -> float:
        """Low-loss amplitude attenuation constant, Np/m."""
        return float(attenuation_np_per_m(self.eps_r, self.sigma_s_per_m))


DEFAULT_MEDIA: dict[str, Medium] = {
    m.name: m
    for m in (
        Medium("dry_sand", eps_r=4.0, sigma_s_per_m=0.001, clutter=0.05),
        Medium("wet_sand", eps_r=20.0, sigma_s_per_m=0.01, clutter=0.05),
        Medium("pavement", eps_r=6.0, sigma_s_per_m=0.005, clutter=0.03),
        # gprMax PeplinskiSoil(S=C=0.5, rho_b=2.0, rho_s=2.66, mu=0.1): eps' 9.71, 0.052 S/m.
        Medium("peplinski_soil", eps_r=9.7, sigma_s_per_m=0.05, clutter=0.15),
    )
}
"""The media of the paper's evaluation (Sec. V), homogeneous here; keyed by name."""
