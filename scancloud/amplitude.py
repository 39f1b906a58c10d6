"""Amplitude analysis: from raw A-scans to ScanCloud points (paper Sec. IV-A-1, Eqs. 2-4).

The chain, applied per cart with the traces in sequence order:

1. lateral stacking (running mean over ``stack`` traces, carried across batches);
2. optional dewow (subtract a running mean along time);
3. background removal: subtract the running mean trace of the cart (an exponential moving
   average over ``background_span`` traces, carried across batches), which removes the direct
   (air/ground) wave and the flat layers that every trace shares;
4. Hilbert envelope ``|m_a| = sqrt(m**2 + H{m}**2)`` (Eq. 3 with the squares the paper drops);
5. mute of the direct-wave window and of everything before time zero;
6. optional time gain;
7. normalisation by the cart's direct-wave reference amplitude (its first trace), so ``h`` and
   ``r_amp`` mean the same in every medium;
8. picking of up to ``k`` local envelope maxima above ``h`` with parabolic sub-sample refinement
   (``h`` is one shot's threshold: a trace of ``beta`` stacked shots, whose receiver noise is
   ``sqrt(beta)`` times lower, is picked against ``h * beta ** -e``, ``e = 0.5`` by default);
9. two-way time from the time-zero sample and depth from the medium velocity with the Tx-Rx
   offset taken into account.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.fft as sp_fft
from scipy.ndimage import uniform_filter1d

from scancloud.medium import C0_M_PER_NS


@dataclass(frozen=True)
class AmplitudeConfig:
    """Operating parameters of the amplitude analyser.

    Attributes
    ----------
    k_peaks : int
        Most points kept per trace (the ``k`` strongest local envelope maxima).
    threshold : float
        ``h`` of Algorithm 1, line 13: a peak enters the ScanCloud when its normalised
        amplitude (envelope over the direct-wave reference) exceeds it. It is the threshold
        of a trace of one shot; see ``stack_threshold_exponent`` for stacked traces.
    stack_threshold_exponent : float
        ``e``: a trace of ``beta`` stacked shots is picked against ``h * beta ** -e``.
        Averaging ``beta`` shots divides the receiver noise by ``sqrt(beta)``, so ``e = 0.5``
        (the default) keeps the one-shot threshold's margin over the noise and its
        false-alarm rate, and a stacked trace shows echoes ``sqrt(beta)`` times weaker;
        ``e = 0`` is the paper's one fixed ``h``, under which stacking only removes noise
        peaks and reveals no weaker echo.
    stack : int
        Lateral stack: each trace is replaced by the mean of itself and the ``stack - 1``
        traces before it (1 disables stacking).
    background_span : int
        Span in traces of the running mean trace removed as background.
    mute_periods : float
        The direct-wave window, in periods of the antenna centre frequency after the direct
        arrival ``offset / c0``, in which no peak is picked.
    dewow_ns : float or None
        Window of the dewow running mean along time, ns; None disables dewow.
    gain_power : float
        Time gain ``(t / t_ref) ** gain_power`` applied to the envelope (0 disables it).
    """

    k_peaks: int = 3
    threshold: float = 0.002
    stack_threshold_exponent: float = 0.5
    stack: int = 1
    background_span: int = 256
    mute_periods: float = 1.5
    dewow_ns: float | None = None
    gain_power: float = 0.0

    def __post_init__(self) -> None:
        if self.k_peaks < 1:
            raise ValueError(f"k_peaks must be >= 1, got {self.k_peaks}")
        if self.stack < 1:
            raise ValueError(f"stack must be >= 1, got {self.stack}")
        if self.background_span < 1:
            raise ValueError(f"background_span must be >= 1, got {self.background_span}")
        if not self.threshold >= 0:
            raise ValueError(f"threshold must be >= 0, got {self.threshold}")
        if not self.stack_threshold_exponent >= 0:
            raise ValueError(
                f"stack_threshold_exponent must be >= 0, got {self.stack_threshold_exponent}"
            )

    def trace_thresholds(self, stacks: npt.ArrayLike | None, n: int) -> np.ndarray:
        """``h * beta ** -e`` for each of ``n`` traces of ``stacks`` shots (one shot if None).

        Raises
        ------
        ValueError
            When ``stacks`` is neither a scalar nor ``n`` values, or holds a value below 1.
        """
        beta = np.ones(n) if stacks is None else np.asarray(stacks, np.float64)
        if beta.ndim == 0:
            beta = np.full(n, float(beta))
        if beta.shape != (n,):
            raise ValueError(f"stacks: expected one value or {n}, got shape {beta.shape}")
        if n and beta.min() < 1:
            raise ValueError(f"stacks must be >= 1, got {beta.min():g}")
        return self.threshold * beta**-self.stack_threshold_exponent


@dataclass(frozen=True)
class Acquisition:
    """Time sampling and geometry shared by the traces of one frame.

    Attributes
    ----------
    dt_ns : float
        Sample interval, ns.
    time_zero_sample : float
        Sample index of the transmit time (t = 0).
    antenna_freq_hz : float
        Antenna centre frequency, Hz.
    antenna_offset_m : float
        Transmitter-receiver separation, m.
    velocity_m_per_ns : float
        Wave velocity of the medium, m/ns, used for depth.
    """

    dt_ns: float
    time_zero_sample: float
    antenna_freq_hz: float
    antenna_offset_m: float
    velocity_m_per_ns: float


@dataclass
class CartState:
    """What the analyser carries from one batch of a cart to the next.

    Attributes
    ----------
    background : numpy.ndarray or None
        float64 (n_samples,), the running mean trace; None before the first batch.
    reference : float
        Direct-wave reference amplitude: peak of the first trace inside the direct-wave window.
    tail : numpy.ndarray
        float32 (<= stack - 1, n_samples), the last traces, for lateral stacking.
    n_traces : int
        Traces seen so far.
    """

    background: np.ndarray | None = None
    reference: float = 1.0
    tail: np.ndarray = field(default_factory=lambda: np.empty((0, 0), np.float32))
    n_traces: int = 0


@dataclass(frozen=True)
class Picks:
    """Points picked from a batch of traces, one row per point.

    Attributes
    ----------
    trace : numpy.ndarray
        int64 (n_points,), index of the trace in the batch.
    rank : numpy.ndarray
        uint8 (n_points,), 0 for the strongest peak of its trace.
    twt_ns : numpy.ndarray
        float32 (n_points,), two-way travel time from time zero, ns.
    depth_m : numpy.ndarray
        float32 (n_points,), depth below the surface, m.
    amplitude : numpy.ndarray
        float32 (n_points,), envelope over the direct-wave reference (``r_amp``).
    polarity : numpy.ndarray
        int8 (n_points,), sign of the cleaned trace at the peak (-1, 0 or +1): the sign of the
        reflection coefficient times the wavelet's centre lobe, so a metal or water-filled
        object and an air void or plastic pipe in the same soil give opposite signs.
    """

    trace: np.ndarray
    rank: np.ndarray
    twt_ns: np.ndarray
    depth_m: np.ndarray
    amplitude: np.ndarray
    polarity: np.ndarray

    def __len__(self) -> int:
        return int(self.trace.shape[0])

    @classmethod
    def concat(cls, parts: list[Picks], offsets: list[int] | np.ndarray) -> Picks:
        """Join the picks of consecutive chunks; chunk ``i`` starts at trace ``offsets[i]``."""
        return cls(
            trace=np.concatenate([p.trace + off for p, off in zip(parts, offsets, strict=True)]),
            rank=np.concatenate([p.rank for p in parts]),
            twt_ns=np.concatenate([p.twt_ns for p in parts]),
            depth_m=np.concatenate([p.depth_m for p in parts]),
            amplitude=np.concatenate([p.amplitude for p in parts]),
            polarity=np.concatenate([p.polarity for p in parts]),
        )


def envelope_power(traces: np.ndarray) -> np.ndarray:
    """Squared envelope of real traces, ``abs(scipy.signal.hilbert(traces, axis=-1)) ** 2``.

    Parameters
    ----------
    traces : numpy.ndarray
        float32 or float64 (n_traces, n_samples), time last.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype (float32 for integer input), ``>= 0``.

    Notes
    -----
    ``|m_a|^2 = m^2 + H{m}^2``. The Hilbert transform is computed with one real FFT and one
    inverse real FFT, ``H{m} = irfft(-1j * rfft(m))`` with the DC and Nyquist bins zeroed,
    which equals the imaginary part of scipy's analytic signal and costs about half of its
    complex transforms.
    """
    x = np.asarray(traces)
    if not np.issubdtype(x.dtype, np.floating):
        x = x.astype(np.float32)
    n = x.shape[-1]
    spectrum = sp_fft.rfft(x, axis=-1)
    spectrum[..., 0] = 0
    if n % 2 == 0:
        spectrum[..., -1] = 0
    spectrum *= np.asarray(-1j, dtype=spectrum.dtype)
    h = sp_fft.irfft(spectrum, n=n, axis=-1, overwrite_x=True).astype(x.dtype, copy=False)
    np.multiply(h, h, out=h)
    h += x * x
    return h


def envelope(traces: np.ndarray) -> np.ndarray:
    """Envelope of real traces, ``abs(scipy.signal.hilbert(traces, axis=-1))``.

    Parameters
    ----------
    traces : numpy.ndarray
        float32 or float64 (n_traces, n_samples), time last.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype (float32 for integer input), ``>= 0``.

    Notes
    -----
    ``|m_a| = sqrt(m**2 + H{m}**2)`` (Eq. 3 of the paper with its squares restored), the root
    of :func:`envelope_power`.

    Examples
    --------
    >>> t = np.arange(256)
    >>> bool(np.allclose(envelope(3 * np.cos(2 * np.pi * 8 * t / 256))[None], 3))
    True
    """
    power = envelope_power(traces)
    return np.sqrt(power, out=power)


def stack_traces(traces: np.ndarray, beta: int, tail: np.ndarray | None = None) -> np.ndarray:
    """Running lateral stack: each trace becomes the mean of itself and the beta-1 before it.

    Parameters
    ----------
    traces : numpy.ndarray
        float (n_traces, n_samples).
    beta : int
        Stack count, >= 1.
    tail : numpy.ndarray, optional
        float (n_tail <= beta - 1, n_samples), the traces that came just before ``traces``
        (carried from the previous batch); the first traces average over fewer when absent.

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, n_samples).

    Notes
    -----
    Averaging ``beta`` traces with independent noise of standard deviation sigma leaves
    ``sigma / sqrt(beta)``, the SNR gain that the cart pays for in time and energy.
    """
    x = np.asarray(traces, dtype=np.float32)
    if beta == 1:
        return x
    head = np.empty((0, x.shape[1]), np.float32) if tail is None or tail.size == 0 else tail
    full = np.concatenate([head.astype(np.float32), x])
    csum = np.cumsum(full, axis=0, dtype=np.float64)
    csum = np.concatenate([np.zeros((1, x.shape[1])), csum])
    end = np.arange(head.shape[0], full.shape[0]) + 1
    start = np.maximum(end - beta, 0)
    return ((csum[end] - csum[start]) / (end - start)[:, None]).astype(np.float32)


def dewow(traces: np.ndarray, window_samples: int) -> np.ndarray:
    """Subtract a running mean along time (removes the low-frequency 'wow').

    Parameters
    ----------
    traces : numpy.ndarray
        float (n_traces, n_samples).
    window_samples : int
        Length of the running mean, samples.

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, n_samples).
    """
    x = np.asarray(traces, dtype=np.float32)
    return x - uniform_filter1d(x, size=max(int(window_samples), 1), axis=-1, mode="nearest")


@functools.lru_cache(maxsize=32)
def _ema_operators(span: int, block: int) -> tuple[np.ndarray, np.ndarray]:
    """``L[k, j] = w (1 - w)^(k - j)`` (k >= j) and ``(1 - w)^(k + 1)`` for one block size."""
    w = 2.0 / (span + 1.0)
    k = np.arange(block)
    lag = k[:, None] - k[None, :]
    lower = np.where(lag >= 0, w * (1.0 - w) ** np.maximum(lag, 0), 0.0).astype(np.float32)
    decay = ((1.0 - w) ** (k + 1)).astype(np.float32)[:, None]
    lower.flags.writeable = False
    decay.flags.writeable = False
    return lower, decay


def running_background(
    traces: np.ndarray,
    span: int,
    initial: np.ndarray | None,
    block: int = 32,
    *,
    subtract: bool = False,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Background trace before each trace: an exponential moving mean over ``span`` traces.

    Parameters
    ----------
    traces : numpy.ndarray
        float (n_traces, n_samples), in acquisition order.
    span : int
        Span of the moving mean, traces; the weight of a new trace is ``w = 2 / (span + 1)``.
    initial : numpy.ndarray or None
        float (n_samples,), the background before the first trace; None starts from the first
        trace itself (a cart's first batch), so the result never depends on how a cart's
        traces were split into batches.
    block : int
        Traces per matrix product (speed only; the result does not depend on it).
    subtract : bool
        Return ``traces - background`` instead of the background (one pass, no temporary).
    out : numpy.ndarray, optional
        float32 (n_traces, n_samples) to write the result into.

    Returns
    -------
    background : numpy.ndarray
        float32 (n_traces, n_samples), the background of each trace (built from the traces
        before it only), or the traces minus it when ``subtract``.
    final : numpy.ndarray
        float64 (n_samples,), the background after the last trace, to carry over.

    Notes
    -----
    ``y_i = w x_i + (1 - w) y_{i-1}`` with ``y_{-1}`` the initial background; trace ``i``
    gets ``y_{i-1}``. Within a block of ``b`` traces the recursion is the product of a
    lower-triangular ``L[k, j] = w (1 - w)^(k - j)`` with the block plus ``(1 - w)^(k + 1)``
    times the carried state, so the loop runs over blocks, not traces.
    """
    x = np.asarray(traces, dtype=np.float32)
    n = x.shape[0]
    y = np.asarray(x[0] if initial is None else initial, np.float32)
    lower, decay = _ema_operators(span, block)
    result = np.empty(x.shape, np.float32) if out is None else out
    for s in range(0, n, block):
        xb = x[s : s + block]
        b = xb.shape[0]
        yb = lower[:b, :b] @ xb
        yb += decay[:b] * y
        if subtract:
            np.subtract(xb[0], y, out=result[s])
            np.subtract(xb[1:], yb[:-1], out=result[s + 1 : s + b])
        else:
            result[s] = y
            result[s + 1 : s + b] = yb[:-1]
        y = yb[-1]
    return result, np.array(y, dtype=np.float64)


def direct_wave_window_ns(acq: Acquisition, mute_periods: float) -> tuple[float, float]:
    """Time window of the direct (air/ground) wave, ns from time zero.

    Parameters
    ----------
    acq : Acquisition
        Sampling and antenna of the traces.
    mute_periods : float
        Window length after the direct arrival, in periods of the centre frequency.

    Returns
    -------
    (float, float)
        Start and end of the window; the start is one period before the air arrival
        ``offset / c0``.
    """
    period_ns = 1e9 / acq.antenna_freq_hz
    arrival = acq.antenna_offset_m / C0_M_PER_NS
    return arrival - period_ns, arrival + mute_periods * period_ns


def direct_wave_reference(background: np.ndarray, acq: Acquisition, mute_periods: float) -> float:
    """Peak ``|background|`` inside the direct-wave window: the amplitude reference.

    Parameters
    ----------
    background : numpy.ndarray
        float (n_samples,), the running mean trace of a cart.
    acq : Acquisition
        Sampling and antenna of the traces.
    mute_periods : float
        Window length after the direct arrival, in periods.

    Returns
    -------
    float
        The reference, > 0 (1.0 when the window holds nothing).
    """
    t = (np.arange(background.shape[-1]) - acq.time_zero_sample) * acq.dt_ns
    lo, hi = direct_wave_window_ns(acq, mute_periods)
    inside = np.abs(background[(t >= lo) & (t <= hi)])
    ref = float(inside.max()) if inside.size else 0.0
    return ref if ref > 1e-12 else 1.0


def pick_peaks(
    amplitude: np.ndarray, k: int, threshold: float | np.ndarray
) -> tuple[np.ndarray, ...]:
    """Up to ``k`` strongest local maxima per trace above ``threshold``.

    Parameters
    ----------
    amplitude : numpy.ndarray
        float (n_traces, n_samples), a non-negative envelope.
    k : int
        Most peaks per trace.
    threshold : float or numpy.ndarray
        A peak must exceed it strictly: one value, or one per trace (shape (n_traces,)).

    Returns
    -------
    trace, rank, sample, value : numpy.ndarray
        int64, uint8, float64 (sub-sample position by parabolic interpolation), float32; one
        entry per peak, traces in order, strongest first within a trace.
    """
    e = np.asarray(amplitude)
    n, ns = e.shape
    if ns < 3:  # no interior sample, so no local maximum
        empty = np.empty(0, np.int64)
        return empty, empty.astype(np.uint8), empty.astype(np.float64), empty.astype(np.float32)
    mid = e[:, 1:-1]
    threshold = np.asarray(threshold, e.dtype)
    if threshold.ndim:
        threshold = threshold.reshape(-1, 1)  # one per trace, or one for all
    inner = mid > threshold
    inner &= mid > e[:, :-2]
    inner &= mid >= e[:, 2:]
    v = mid * inner  # local maxima above the threshold, 0 elsewhere; column j is sample j + 1
    rows = np.arange(n)
    idx = np.empty((n, k), np.int64)
    val = np.empty((n, k), e.dtype)
    for j in range(k):
        i = v.argmax(axis=-1)
        idx[:, j] = i + 1
        val[:, j] = v[rows, i]
        v[rows, i] = 0
    keep = val > threshold
    trace = np.broadcast_to(rows[:, None], (n, k))[keep]
    rank = np.broadcast_to(np.arange(k, dtype=np.uint8)[None, :], (n, k))[keep]
    i = idx[keep]
    left, mid, right = e[trace, i - 1], e[trace, i], e[trace, np.minimum(i + 1, ns - 1)]
    curv = left - 2 * mid + right
    safe = np.where(curv < 0, curv, -1.0)
    delta = np.clip(np.where(curv < 0, 0.5 * (left - right) / safe, 0.0), -0.5, 0.5)
    return trace, rank, i + delta, val[keep].astype(np.float32)


def depth_from_twt(twt_ns: np.ndarray, velocity_m_per_ns: float, offset_m: float) -> np.ndarray:
    """Depth of a reflector below the antenna midpoint from its two-way time.

    Parameters
    ----------
    twt_ns : numpy.ndarray
        float (n,), two-way travel time, ns.
    velocity_m_per_ns : float
        Wave velocity of the medium, m/ns.
    offset_m : float
        Tx-Rx separation, m.

    Returns
    -------
    numpy.ndarray
        float32 (n,), depth in metres, ``sqrt(max((v t / 2)^2 - (d / 2)^2, 0))``.
    """
    half_path = 0.5 * velocity_m_per_ns * np.asarray(twt_ns, dtype=np.float64)
    return np.sqrt(np.maximum(half_path**2 - (0.5 * offset_m) ** 2, 0.0)).astype(np.float32)


def clean_traces(
    traces: np.ndarray,
    acq: Acquisition,
    config: AmplitudeConfig,
    state: CartState,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Steps 1-3 of the chain: lateral stack, dewow, background removal (stateful).

    Parameters
    ----------
    traces : numpy.ndarray
        float32 or int16 (n_traces, n_samples), in acquisition order, following the traces
        that ``state`` has seen.
    acq : Acquisition
        Time sampling, antenna and medium velocity.
    config : AmplitudeConfig
        Operating parameters.
    state : CartState
        Carried state of the cart; updated in place (the first trace of a cart sets its
        direct-wave reference).
    out : numpy.ndarray, optional
        float32 (n_traces, n_samples) to write the result into (a slice of a batch).

    Returns
    -------
    numpy.ndarray
        float32 (n_traces, n_samples), ``out`` or a new array (``traces`` is left as it was).
    """
    x = np.asarray(traces, dtype=np.float32)
    n, ns = x.shape
    if state.background is not None and state.background.shape[0] != ns:
        raise ValueError(f"cart changed its trace length from {state.background.shape[0]} to {ns}")
    stacked = stack_traces(x, config.stack, state.tail if state.tail.size else None)
    if config.stack > 1:
        recent = np.concatenate([state.tail, x]) if state.tail.size else x
        state.tail = recent[-(config.stack - 1) :].copy()
    if config.dewow_ns:
        stacked = dewow(stacked, round(config.dewow_ns / acq.dt_ns))
    if state.background is None:
        state.reference = direct_wave_reference(stacked[0], acq, config.mute_periods)
    cleaned, state.background = running_background(
        stacked, config.background_span, state.background, subtract=True, out=out
    )
    state.n_traces += n
    return cleaned


def pick_points(
    cleaned: np.ndarray,
    acq: Acquisition,
    config: AmplitudeConfig,
    reference: float,
    stacks: npt.ArrayLike | None = None,
) -> Picks:
    """Steps 4-9 of the chain: envelope, mute, gain, peaks, time and depth (stateless).

    Each trace is treated on its own, so chunks of a batch can be picked in parallel.

    Parameters
    ----------
    cleaned : numpy.ndarray
        float32 (n_traces, n_samples), output of :func:`clean_traces`.
    acq : Acquisition
        Time sampling, antenna and medium velocity.
    config : AmplitudeConfig
        Operating parameters.
    reference : float
        The cart's direct-wave reference amplitude (``CartState.reference``).
    stacks : int or array_like of int, optional
        Shots stacked in each trace (one value or one per row of ``cleaned``); a trace of
        ``beta`` is picked against ``h * beta ** -e``
        (:meth:`AmplitudeConfig.trace_thresholds`). None: one shot each.

    Returns
    -------
    Picks
        Points with ``trace`` indexing the rows of ``cleaned``.

    Notes
    -----
    Peaks are found on the envelope power ``|m_a|^2`` against ``(h * reference)^2`` (the same
    maxima, without a square root over the whole batch); only the picked values are rooted.
    """
    ns = cleaned.shape[1]
    power = envelope_power(cleaned)
    t_ns = (np.arange(ns) - acq.time_zero_sample) * acq.dt_ns
    _, mute_end = direct_wave_window_ns(acq, config.mute_periods)
    first = int(np.searchsorted(t_ns, max(mute_end, 0.0), side="right"))
    power[:, :first] = 0
    if config.gain_power:
        t_ref = max(mute_end, acq.dt_ns)
        power *= (np.maximum(t_ns, t_ref) / t_ref).astype(np.float32) ** (2 * config.gain_power)
    start = max(first - 1, 0)  # the muted samples hold no peak: search from the mute on
    h = config.trace_thresholds(stacks, cleaned.shape[0])
    level = ((h * reference) ** 2).astype(np.float32)
    if h.size and not np.ptp(h):  # one stack count in the batch: one level for all
        level = level[:1]
    trace, rank, sample, value = pick_peaks(power[:, start:], config.k_peaks, level)
    amplitude = (np.sqrt(value) / np.float32(reference)).astype(np.float32)
    twt = ((sample + start - acq.time_zero_sample) * acq.dt_ns).astype(np.float32)
    depth = depth_from_twt(twt, acq.velocity_m_per_ns, acq.antenna_offset_m)
    at = np.clip(np.rint(sample).astype(np.int64) + start, 0, ns - 1)
    polarity = np.sign(cleaned[trace, at]).astype(np.int8)
    return Picks(
        trace=trace, rank=rank, twt_ns=twt, depth_m=depth, amplitude=amplitude, polarity=polarity
    )


def analyse(
    traces: np.ndarray,
    acq: Acquisition,
    config: AmplitudeConfig,
    state: CartState,
    stacks: npt.ArrayLike | None = None,
) -> Picks:
    """Run the whole amplitude analysis on consecutive traces of one cart.

    ``pick_points(clean_traces(traces, acq, config, state), acq, config, state.reference,
    stacks)``.

    Parameters
    ----------
    traces : numpy.ndarray
        float32 or int16 (n_traces, n_samples), in acquisition order, following the traces
        that ``state`` has seen.
    acq : Acquisition
        Time sampling, antenna and medium velocity.
    config : AmplitudeConfig
        Operating parameters.
    state : CartState
        Carried state of the cart; updated in place.
    stacks : int or array_like of int, optional
        Shots stacked in each trace (:func:`pick_points`); None: one shot each.

    Returns
    -------
    Picks
        The ScanCloud points of the batch.
    """
    cleaned = clean_traces(traces, acq, config, state)
    return pick_points(cleaned, acq, config, state.reference, stacks)
