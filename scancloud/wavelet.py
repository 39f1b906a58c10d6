"""Source wavelets of the GPR forward model.

Times are in nanoseconds and frequencies in hertz throughout, the units of the A-scan time axis.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def ricker(t_ns: npt.ArrayLike, freq_hz: float) -> npt.NDArray[np.float64]:
    """Zero-phase Ricker wavelet, 1 at ``t = 0``.

    Parameters
    ----------
    t_ns : array_like of float, any shape, ns
        Times relative to the centre of the pulse.
    freq_hz : float
        Centre (peak spectral) frequency, Hz; must be positive.

    Returns
    -------
    ndarray of float64, same shape as ``t_ns``, dimensionless
        The wavelet: peak 1 at ``t = 0``, even in ``t``.

    Notes
    -----
    .. math:: r(t) = (1 - 2 \\pi^2 f^2 t^2)\\, e^{-\\pi^2 f^2 t^2}

    the normalised negative second derivative of a Gaussian, gprMax's ``ricker`` without its
    delay (see :func:`ricker_delay_ns`). Zero crossings at ``t = ±1 / (sqrt(2) pi f)``, side
    lobes ``-2 exp(-3/2) ≈ -0.446`` at ``t = ±sqrt(3/2) / (pi f)``.

    Examples
    --------
    >>> ricker(np.array([0.0]), 500e6)
    array([1.])
    """
    if not freq_hz > 0:
        raise ValueError(f"freq_hz must be > 0, got {freq_hz}")
    x2 = (math.pi * freq_hz * 1e-9 * np.asarray(t_ns, dtype=np.float64)) ** 2
    return (1.0 - 2.0 * x2) * np.exp(-x2)


def ricker_delay_ns(freq_hz: float) -> float:
    """Delay gprMax applies to its Ricker source so that it starts from (nearly) zero.

    Parameters
    ----------
    freq_hz : float
        Centre frequency, Hz; must be positive.

    Returns
    -------
    float, ns
        ``sqrt(2) / f`` expressed in nanoseconds.

    Notes
    -----
    gprMax emits ``r(t - chi)`` with ``chi = sqrt(2) / f`` (user guide, waveforms). Our forward
    model uses the zero-phase :func:`ricker` centred on each arrival, so the emission time is
    ``t = 0``; add this delay to our times to compare them with a gprMax A-scan.

    Examples
    --------
    >>> round(ricker_delay_ns(500e6), 6)
    2.828427
    """
    if not freq_hz > 0:
        raise ValueError(f"freq_hz must be > 0, got {freq_hz}")
    return math.sqrt(2.0) / freq_hz * 1e9
