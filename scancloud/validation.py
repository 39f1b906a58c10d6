"""Comparison of two B-scans of the same line: the validation figures of one engine against another.

The definitions are those of the gprMax reference data (``shared/data/gprmax/README.md``), so
that every comparison measures the same thing:

- background removal: subtract the no-object run when there is one, else the mean trace;
- envelope: ``abs(scipy.signal.hilbert(trace))`` along time (:func:`scancloud.amplitude.envelope`);
- apex: the trace with the largest envelope maximum; its time is that maximum's time;
- per-trace peak time: the envelope argmax of each trace whose maximum is at least a fraction
  (10 %) of the apex's;
- every time is measured from the engine's own wavelet peak (its ``delay_ns`` is subtracted), so
  engines with other time-zero conventions compare fairly;
- envelope correlation: the normalised dot product of the two background-removed envelope
  images, the candidate linearly resampled onto the reference's time axis after both delays are
  removed.

Peak times are refined below the sample interval by parabolic interpolation of the envelope
around its maximum, so a 1 % error is measurable on gprMax's 4.7 ps grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scancloud.amplitude import envelope

X_TOLERANCE_M = 1e-6
"""Largest difference of trace positions, m, for two B-scans to count as the same line."""


@dataclass(frozen=True)
class Bscan:
    """Traces of one line with their time axis and positions.

    Attributes
    ----------
    traces : numpy.ndarray
        float (n_traces, n_samples), the field at the receiver, time last (any unit).
    dt_ns : float
        Sample interval, ns; > 0. Sample ``i`` is at ``i * dt_ns`` after the engine's t = 0.
    delay_ns : float
        Time of the wavelet's peak after the engine's t = 0, ns (gprMax's Ricker:
        ``sqrt(2) / f``); every time of the comparison is measured from it.
    x_m : numpy.ndarray
        float (n_traces,), position (Tx-Rx midpoint) of each trace along the line, m.
    background : numpy.ndarray or None
        float (n_traces, n_samples) or (n_samples,), the same line without the objects (the
        no-object run), subtracted as background; None subtracts the mean trace instead.
    """

    traces: np.ndarray
    dt_ns: float
    delay_ns: float
    x_m: np.ndarray
    background: np.ndarray | None = None

    def __post_init__(self) -> None:
        if np.ndim(self.traces) != 2:
            raise ValueError(f"traces must be (n_traces, n_samples), got {np.shape(self.traces)}")
        n_traces, n_samples = np.shape(self.traces)
        if n_traces < 1 or n_samples < 3:
            raise ValueError(f"need >= 1 trace of >= 3 samples, got {np.shape(self.traces)}")
        if not self.dt_ns > 0:
            raise ValueError(f"dt_ns must be > 0, got {self.dt_ns}")
        if np.shape(self.x_m) != (n_traces,):
            raise ValueError(f"x_m must be ({n_traces},), got {np.shape(self.x_m)}")
        if self.background is not None and np.shape(self.background) not in {
            (n_traces, n_samples),
            (n_samples,),
        }:
            raise ValueError(
                f"background must be ({n_traces}, {n_samples}) or ({n_samples},), "
                f"got {np.shape(self.background)}"
            )

    @property
    def time_ns(self) -> np.ndarray:
        """float64 (n_samples,), time of each sample from the wavelet's peak, ns."""
        return np.arange(np.shape(self.traces)[1]) * self.dt_ns - self.delay_ns


@dataclass(frozen=True)
class BscanComparison:
    """Validation figures of a candidate B-scan against a reference B-scan.

    Attributes
    ----------
    apex_trace_ref, apex_trace_cand : int
        Index of the apex trace (largest envelope maximum) in each B-scan.
    apex_time_ref_ns, apex_time_cand_ns : float
        Envelope-peak time of each apex trace, from the engine's wavelet peak, ns.
    apex_rel_err : float
        ``|apex_time_cand_ns - apex_time_ref_ns| / apex_time_ref_ns``.
    peak_rel_err_max : float
        Largest ``|t_cand - t_ref| / t_ref`` of the per-trace peak times over the traces of
        :attr:`peak_traces`.
    n_peak_traces : int
        Number of traces compared trace by trace: those whose reference envelope maximum is at
        least ``min_fraction`` of the reference apex's.
    correlation : float
        Normalised dot product of the two envelope images, in [0, 1] (1: same shape).
    peak_traces : numpy.ndarray
        int64 (n_peak_traces,), the indices of those traces.
    peak_time_ref_ns, peak_time_cand_ns : numpy.ndarray
        float64 (n_peak_traces,), their envelope-peak times in each B-scan, ns from the wavelet
        peak.
    """

    apex_trace_ref: int
    apex_trace_cand: int
    apex_time_ref_ns: float
    apex_time_cand_ns: float
    apex_rel_err: float
    peak_rel_err_max: float
    n_peak_traces: int
    correlation: float
    peak_traces: np.ndarray
    peak_time_ref_ns: np.ndarray
    peak_time_cand_ns: np.ndarray

    def passes(self, apex_tol: float, peak_tol: float, min_corr: float) -> bool:
        """Whether the candidate agrees with the reference within the tolerances.

        Parameters
        ----------
        apex_tol : float
            Largest accepted :attr:`apex_rel_err` (0.01 is 1 %).
        peak_tol : float
            Largest accepted :attr:`peak_rel_err_max`.
        min_corr : float
            Smallest accepted :attr:`correlation`.

        Returns
        -------
        bool
            True when all three figures are within their tolerance.
        """
        return bool(
            self.apex_rel_err <= apex_tol
            and self.peak_rel_err_max <= peak_tol
            and self.correlation >= min_corr
        )


def remove_background(bscan: Bscan) -> np.ndarray:
    """Traces minus the background: the no-object run when given, else the mean trace.

    Parameters
    ----------
    bscan : Bscan
        The line.

    Returns
    -------
    numpy.ndarray
        float64 (n_traces, n_samples), same unit as ``bscan.traces``.
    """
    traces = np.asarray(bscan.traces, dtype=np.float64)
    if bscan.background is None:
        return traces - traces.mean(axis=0)
    return traces - np.asarray(bscan.background, dtype=np.float64)


def envelope_image(bscan: Bscan) -> np.ndarray:
    """Envelope of the background-removed traces.

    Parameters
    ----------
    bscan : Bscan
        The line.

    Returns
    -------
    numpy.ndarray
        float64 (n_traces, n_samples), ``abs(hilbert(traces - background))`` along time, >= 0.
    """
    return envelope(remove_background(bscan))


def envelope_peaks(env: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximum of each envelope and its sub-sample position.

    Parameters
    ----------
    env : numpy.ndarray
        float (n_traces, n_samples), non-negative envelopes; n_samples >= 3.

    Returns
    -------
    value : numpy.ndarray
        float64 (n_traces,), the largest sample of each envelope.
    sample : numpy.ndarray
        float64 (n_traces,), its position in samples, refined by the parabola through the
        maximum and its two neighbours (the argmax itself at either end of the trace).

    Notes
    -----
    With ``l, m, r`` the envelope at ``i - 1, i, i + 1`` of the argmax ``i``, the vertex of the
    parabola is at ``i + (l - r) / (2 (l - 2 m + r))``, clipped to ``±0.5`` sample.

    Examples
    --------
    >>> envelope_peaks(np.array([[0.0, 3.0, 4.0, 3.0, 0.0]]))
    (array([4.]), array([2.]))
    """
    e = np.asarray(env, dtype=np.float64)
    rows = np.arange(e.shape[0])
    i = e.argmax(axis=-1)
    value = e[rows, i]
    inner = np.clip(i, 1, e.shape[-1] - 2)
    left, mid, right = e[rows, inner - 1], e[rows, inner], e[rows, inner + 1]
    curv = left - 2.0 * mid + right
    ok = (i == inner) & (curv < 0)
    delta = np.where(ok, 0.5 * (left - right) / np.where(ok, curv, -1.0), 0.0)
    return value, i + np.clip(delta, -0.5, 0.5)


def resample_envelope(
    env: np.ndarray, dt_ns: float, delay_ns: float, time_ns: np.ndarray
) -> np.ndarray:
    """Envelopes resampled by linear interpolation onto other times (0 outside their span).

    Parameters
    ----------
    env : numpy.ndarray
        float (n_traces, n_samples), sampled at ``i * dt_ns - delay_ns``, ns from the wavelet
        peak.
    dt_ns : float
        Their sample interval, ns.
    delay_ns : float
        Their wavelet delay, ns.
    time_ns : numpy.ndarray
        float (n_out,), the times to sample, ns from the wavelet peak.

    Returns
    -------
    numpy.ndarray
        float64 (n_traces, n_out).
    """
    e = np.asarray(env, dtype=np.float64)
    n_samples = e.shape[-1]
    pos = (np.asarray(time_ns, dtype=np.float64) + delay_ns) / dt_ns
    slack = 1e-9  # a time on the last sample stays inside despite rounding of (t + delay) / dt
    inside = (pos >= -slack) & (pos <= n_samples - 1 + slack)
    i0 = np.clip(np.floor(pos).astype(np.int64), 0, n_samples - 2)
    w = np.clip(pos - i0, 0.0, 1.0)
    out = e[:, i0] * (1.0 - w) + e[:, i0 + 1] * w
    out[:, ~inside] = 0.0
    return out


def normalised_dot(a: np.ndarray, b: np.ndarray) -> float:
    """``sum(a * b) / sqrt(sum(a**2) sum(b**2))`` of two arrays of one shape (0 if one is 0).

    Parameters
    ----------
    a, b : numpy.ndarray
        float, same shape.

    Returns
    -------
    float
        In [-1, 1]; in [0, 1] for non-negative inputs such as envelopes.
    """
    a64, b64 = np.ravel(a).astype(np.float64), np.ravel(b).astype(np.float64)
    norm = float(np.sqrt(np.dot(a64, a64) * np.dot(b64, b64)))
    return float(np.dot(a64, b64)) / norm if norm > 0 else 0.0


def _relative_error(candidate: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``|candidate - reference| / reference`` of times that must be positive."""
    if np.any(reference <= 0):
        raise ValueError(
            "reference peak times must be > 0 after the wavelet delay is removed "
            f"(got {reference.min():.4g} ns): check delay_ns"
        )
    return np.abs(candidate - reference) / reference


def compare_bscans(
    reference: Bscan, candidate: Bscan, min_fraction: float = 0.1
) -> BscanComparison:
    """Validation figures of ``candidate`` against ``reference`` (same line, same positions).

    Parameters
    ----------
    reference : Bscan
        The trusted B-scan (e.g. gprMax).
    candidate : Bscan
        The B-scan under test; its sampling and delay may differ, its positions may not.
    min_fraction : float
        A trace enters the per-trace comparison when its reference envelope maximum is at least
        this fraction of the reference apex's; in (0, 1].

    Returns
    -------
    BscanComparison
        Apex indices and times, relative errors and the envelope correlation.

    Raises
    ------
    ValueError
        When the two B-scans do not have the same trace positions (within ``X_TOLERANCE_M``),
        when ``min_fraction`` is outside (0, 1], or when a reference peak time is not positive.

    Notes
    -----
    Times are ``t = s dt - delay`` with ``s`` the sub-sample envelope peak
    (:func:`envelope_peaks`). The per-trace comparison uses the same trace indices in both
    B-scans, selected on the reference. The correlation is

    .. math:: \\rho = \\frac{\\sum E_r E_c'}{\\sqrt{\\sum E_r^2 \\sum E_c'^2}}

    with ``E_c'`` the candidate envelope linearly interpolated at the reference's times (both
    measured from their wavelet peaks; 0 outside the candidate's window).

    Examples
    --------
    >>> t = np.arange(200)
    >>> pulse = np.exp(-(((t - 120) / 6.0) ** 2)) * np.cos(0.8 * (t - 120))
    >>> b = Bscan(np.stack([0.5 * pulse, pulse, 0.5 * pulse]), 0.01, 0.2, np.arange(3.0))
    >>> c = compare_bscans(b, b)
    >>> c.apex_trace_ref, round(c.apex_time_ref_ns, 6), c.apex_rel_err, round(c.correlation, 12)
    (1, 1.0, 0.0, 1.0)
    """
    if not 0 < min_fraction <= 1:
        raise ValueError(f"min_fraction must be in (0, 1], got {min_fraction}")
    x_ref = np.asarray(reference.x_m, dtype=np.float64)
    x_cand = np.asarray(candidate.x_m, dtype=np.float64)
    if x_ref.shape != x_cand.shape or not np.allclose(x_ref, x_cand, rtol=0, atol=X_TOLERANCE_M):
        raise ValueError(
            "the two B-scans must have the same trace positions: "
            f"{x_ref.shape[0]} traces over [{x_ref.min():.4f}, {x_ref.max():.4f}] m against "
            f"{x_cand.shape[0]} over [{x_cand.min():.4f}, {x_cand.max():.4f}] m"
        )
    env_ref, env_cand = envelope_image(reference), envelope_image(candidate)
    value_ref, sample_ref = envelope_peaks(env_ref)
    value_cand, sample_cand = envelope_peaks(env_cand)
    time_ref = sample_ref * reference.dt_ns - reference.delay_ns
    time_cand = sample_cand * candidate.dt_ns - candidate.delay_ns

    apex_ref, apex_cand = int(value_ref.argmax()), int(value_cand.argmax())
    apex_err = _relative_error(np.array([time_cand[apex_cand]]), np.array([time_ref[apex_ref]]))

    picked = np.flatnonzero(value_ref >= min_fraction * value_ref[apex_ref])
    peak_err = _relative_error(time_cand[picked], time_ref[picked])

    resampled = resample_envelope(env_cand, candidate.dt_ns, candidate.delay_ns, reference.time_ns)
    return BscanComparison(
        apex_trace_ref=apex_ref,
        apex_trace_cand=apex_cand,
        apex_time_ref_ns=float(time_ref[apex_ref]),
        apex_time_cand_ns=float(time_cand[apex_cand]),
        apex_rel_err=float(apex_err[0]),
        peak_rel_err_max=float(peak_err.max()),
        n_peak_traces=int(picked.size),
        correlation=normalised_dot(env_ref, resampled),
        peak_traces=picked.astype(np.int64),
        peak_time_ref_ns=time_ref[picked],
        peak_time_cand_ns=time_cand[picked],
    )
