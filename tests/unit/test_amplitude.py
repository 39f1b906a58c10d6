"""Tests of scancloud.amplitude: envelope, stacking, background, picking, depth, the chain."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import hilbert

from scancloud.amplitude import (
    Acquisition,
    AmplitudeConfig,
    CartState,
    Picks,
    analyse,
    depth_from_twt,
    direct_wave_reference,
    direct_wave_window_ns,
    envelope,
    pick_peaks,
    running_background,
    stack_traces,
)
from scancloud.medium import C0_M_PER_NS
from scancloud.wavelet import ricker

# -- envelope --------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [64, 65, 256, 101])
@pytest.mark.parametrize("k", [1, 3, 7])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_envelope_of_a_cosine_is_its_amplitude(n: int, k: int, dtype: type) -> None:
    samples = np.arange(n)
    amplitudes = np.array([0.5, 2.0, 3.0])[:, None]
    x = (amplitudes * np.cos(2 * np.pi * k * samples / n + 0.3)).astype(dtype)
    env = envelope(x)
    assert env.dtype == dtype
    assert env.shape == x.shape
    tol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(env, np.broadcast_to(amplitudes, x.shape), rtol=tol, atol=tol)


@pytest.mark.parametrize("n", [2, 3, 8, 9, 128, 257])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_envelope_equals_abs_of_scipy_hilbert(n: int, dtype: type) -> None:
    x = np.random.default_rng(n).standard_normal((4, n)).astype(dtype)
    want = np.abs(hilbert(x.astype(np.float64), axis=-1))
    tol = 2e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(envelope(x), want, rtol=tol, atol=tol * np.abs(x).max())


def test_envelope_of_a_single_trace_and_of_a_stack_of_them_agree() -> None:
    x = np.random.default_rng(5).standard_normal((3, 50))
    np.testing.assert_allclose(envelope(x[1]), envelope(x)[1], rtol=1e-12)


def test_envelope_of_int16_is_float32_and_matches_scipy() -> None:
    x = np.random.default_rng(2).integers(-30000, 30000, (3, 77)).astype(np.int16)
    env = envelope(x)
    assert env.dtype == np.float32
    want = np.abs(hilbert(x.astype(np.float64), axis=-1))
    np.testing.assert_allclose(env, want, rtol=2e-5, atol=1.0)


def test_envelope_does_not_modify_its_input() -> None:
    x = np.random.default_rng(3).standard_normal((2, 32)).astype(np.float32)
    before = x.copy()
    envelope(x)
    np.testing.assert_array_equal(x, before)


def test_envelope_is_non_negative_and_bounds_the_trace() -> None:
    x = np.random.default_rng(4).standard_normal((5, 100))
    env = envelope(x)
    assert np.all(env >= 0)
    assert np.all(env >= np.abs(x) - 1e-12)


# -- stack_traces ----------------------------------------------------------------------------

TINY = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])


def test_stack_of_one_is_the_input() -> None:
    got = stack_traces(TINY, 1)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, TINY)


@pytest.mark.parametrize(
    ("beta", "want"),
    [
        (2, [[1, 2], [2, 3], [4, 5], [6, 7]]),
        (3, [[1, 2], [2, 3], [3, 4], [5, 6]]),
        (4, [[1, 2], [2, 3], [3, 4], [4, 5]]),
        (9, [[1, 2], [2, 3], [3, 4], [4, 5]]),
    ],
)
def test_stack_exact_means_without_tail(beta: int, want: list[list[float]]) -> None:
    got = stack_traces(TINY, beta)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, want)


def test_stack_exact_means_with_tail() -> None:
    tail = np.array([[-3.0, -2.0], [-1.0, 0.0]])
    np.testing.assert_array_equal(stack_traces(TINY, 3, tail), [[-1, 0], [1, 2], [3, 4], [5, 6]])
    np.testing.assert_array_equal(stack_traces(TINY, 2, tail[1:]), [[0, 1], [2, 3], [4, 5], [6, 7]])
    np.testing.assert_array_equal(stack_traces(TINY, 3, np.empty((0, 2))), stack_traces(TINY, 3))


@pytest.mark.parametrize("beta", [2, 3, 5])
def test_stack_with_carried_tail_equals_one_stack(beta: int) -> None:
    x = np.random.default_rng(beta).standard_normal((12, 6)).astype(np.float32)
    whole = stack_traces(x, beta)
    first = stack_traces(x[:7], beta)
    second = stack_traces(x[7:], beta, x[7 - (beta - 1) : 7])
    np.testing.assert_allclose(np.concatenate([first, second]), whole, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("beta", [4, 16])
def test_stacking_cuts_noise_by_sqrt_beta(beta: int) -> None:
    rng = np.random.default_rng(beta)
    signal = np.sin(np.linspace(0, 6, 64))
    noisy = signal + rng.standard_normal((3000, 64))
    stacked = stack_traces(noisy, beta)[beta - 1 :]  # full windows only
    ratio = (stacked - signal).std() / (noisy - signal).std()
    assert ratio == pytest.approx(1 / np.sqrt(beta), rel=0.05)


# -- running_background ----------------------------------------------------------------------


def _ema_loop(x: np.ndarray, span: int, initial: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w = 2.0 / (span + 1.0)
    y = np.asarray(initial, np.float64)
    before = []
    for row in np.asarray(x, np.float64):
        before.append(y)
        y = w * row + (1 - w) * y
    return np.array(before), y


X5 = np.array(
    [[4.0, 0.0, -8.0], [2.0, 2.0, 0.0], [0.0, 6.0, 8.0], [8.0, -2.0, 2.0], [6.0, 4.0, 4.0]]
)


@pytest.mark.parametrize("block", [1, 2, 3, 5, 32])
def test_background_equals_the_recursion_exactly_for_w_one_half(block: int) -> None:
    initial = np.array([1.0, -1.0, 0.5])
    want_before, want_final = _ema_loop(X5, 3, initial)  # span 3: w = 1/2, dyadic and exact
    before, final = running_background(X5, 3, initial, block=block)
    assert before.dtype == np.float32
    assert final.dtype == np.float64
    assert before.shape == X5.shape
    np.testing.assert_array_equal(before, want_before)
    np.testing.assert_array_equal(final, want_final)


@pytest.mark.parametrize("block", [1, 2, 4, 7, 32])
@pytest.mark.parametrize("span", [1, 4, 10, 256])
def test_background_equals_the_recursion(block: int, span: int) -> None:
    x = np.random.default_rng(span).standard_normal((23, 5)).astype(np.float32)
    initial = np.random.default_rng(1).standard_normal(5)
    want_before, want_final = _ema_loop(x, span, initial)
    before, final = running_background(x, span, initial, block=block)
    np.testing.assert_allclose(before, want_before, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(final, want_final, rtol=1e-5, atol=1e-5)


def test_background_without_initial_starts_from_the_first_trace() -> None:
    want_before, want_final = _ema_loop(X5, 3, X5[0])
    before, final = running_background(X5, 3, None, block=2)
    np.testing.assert_array_equal(before[0], X5[0].astype(np.float32))
    np.testing.assert_allclose(before, want_before, rtol=1e-6)
    np.testing.assert_allclose(final, want_final, rtol=1e-6)


def test_background_of_a_trace_uses_only_the_traces_before_it() -> None:
    x = np.zeros((6, 2))
    x[3] = 100.0
    before, _ = running_background(x, 3, np.zeros(2), block=4)
    np.testing.assert_array_equal(before[:4], 0.0)
    assert np.all(before[4:] > 0)


@pytest.mark.parametrize("cut", [1, 7, 32, 33])
def test_background_carried_across_calls_equals_one_call(cut: int) -> None:
    x = np.random.default_rng(cut).standard_normal((50, 4)).astype(np.float32)
    initial = np.arange(4.0)
    whole, whole_final = running_background(x, 8, initial)
    first, mid = running_background(x[:cut], 8, initial)
    second, final = running_background(x[cut:], 8, mid)
    np.testing.assert_allclose(np.concatenate([first, second]), whole, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(final, whole_final, rtol=1e-5, atol=1e-6)


# -- pick_peaks ------------------------------------------------------------------------------

BUMPS = np.array(
    [
        [0.0, 1.0, 0.0, 0.0, 3.0, 0.0, 0.0, 2.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [5.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.0],  # edges are not local maxima
    ]
)


def test_pick_peaks_orders_ranks_by_height() -> None:
    trace, rank, sample, value = pick_peaks(BUMPS, 3, 0.0)
    assert trace.dtype == np.int64
    assert rank.dtype == np.uint8
    assert sample.dtype == np.float64
    assert value.dtype == np.float32
    np.testing.assert_array_equal(trace, [0, 0, 0, 2])
    np.testing.assert_array_equal(rank, [0, 1, 2, 0])
    np.testing.assert_array_equal(sample, [4.0, 7.0, 1.0, 2.0])  # symmetric: no shift
    np.testing.assert_array_equal(value, [3.0, 2.0, 1.0, 0.5])


@pytest.mark.parametrize(
    ("threshold", "samples"),
    [(0.0, [4, 7, 1]), (0.99, [4, 7, 1]), (1.0, [4, 7]), (1.5, [4, 7]), (2.5, [4]), (3.0, [])],
)
def test_pick_peaks_threshold_is_strict(threshold: float, samples: list[int]) -> None:
    trace, _, sample, value = pick_peaks(BUMPS[:1], 3, threshold)
    np.testing.assert_array_equal(sample, samples)
    assert np.all(value > threshold)
    assert np.all(trace == 0)


@pytest.mark.parametrize(("k", "samples"), [(1, [4]), (2, [4, 7]), (3, [4, 7, 1]), (5, [4, 7, 1])])
def test_pick_peaks_keeps_at_most_k(k: int, samples: list[int]) -> None:
    _, rank, sample, _ = pick_peaks(BUMPS[:1], k, 0.0)
    np.testing.assert_array_equal(sample, samples)
    np.testing.assert_array_equal(rank, np.arange(len(samples)))


@pytest.mark.parametrize("apex", [3.3, 3.0, 2.51, 3.49, 6.2])
def test_pick_peaks_parabolic_refinement_is_exact_on_a_parabola(apex: float) -> None:
    i = np.arange(10.0)
    e = (10.0 - 0.7 * (i - apex) ** 2)[None, :]
    _, _, sample, value = pick_peaks(e, 1, 0.0)
    assert sample[0] == pytest.approx(apex, abs=1e-12)
    nearest = round(apex)
    assert value[0] == np.float32(e[0, nearest])  # the value is the sample's, not refined


def test_pick_peaks_takes_one_threshold_per_trace() -> None:
    # trace 0 against 1.5 keeps its peaks of 3 and 2; trace 2 against 0.4 keeps its 0.5
    trace, _, sample, value = pick_peaks(BUMPS, 3, np.array([1.5, 0.0, 0.4]))
    np.testing.assert_array_equal(trace, [0, 0, 2])
    np.testing.assert_array_equal(sample, [4.0, 7.0, 2.0])
    np.testing.assert_array_equal(value, [3.0, 2.0, 0.5])
    same = pick_peaks(BUMPS, 3, np.full(3, 1.5))
    for got, want in zip(same, pick_peaks(BUMPS, 3, 1.5), strict=True):
        np.testing.assert_array_equal(got, want)


def test_pick_peaks_on_a_plateau_picks_its_first_sample() -> None:
    e = np.array([[0.0, 1.0, 2.0, 2.0, 1.0, 0.0]])
    _, _, sample, value = pick_peaks(e, 3, 0.0)
    assert len(sample) == 1
    assert 2.0 <= sample[0] <= 2.5
    assert value[0] == 2.0


# -- depth, direct wave ----------------------------------------------------------------------


def test_depth_with_zero_offset_is_half_the_path() -> None:
    twt = np.array([0.0, 1.0, 10.0, 33.3])
    depth = depth_from_twt(twt, 0.1, 0.0)
    assert depth.dtype == np.float32
    np.testing.assert_allclose(depth, 0.1 * twt / 2, rtol=1e-7)


def test_depth_with_offset_removes_the_half_offset() -> None:
    # v t / 2 = 0.5 and d / 2 = 0.3: a 3-4-5 triangle, depth 0.4
    assert depth_from_twt(np.array([10.0]), 0.1, 0.6)[0] == pytest.approx(0.4, rel=1e-6)
    twt = np.array([2.0, 8.0, 20.0])
    want = np.sqrt((0.12 * twt / 2) ** 2 - 0.05**2)
    np.testing.assert_allclose(depth_from_twt(twt, 0.12, 0.1), want, rtol=1e-6)


def test_depth_clamps_at_zero_before_the_direct_path() -> None:
    depth = depth_from_twt(np.array([-1.0, 0.0, 1.0, 5.0]), 0.1, 0.6)  # v t / 2 <= 0.3
    np.testing.assert_array_equal(depth, 0.0)
    assert not np.isnan(depth).any()


ACQ = Acquisition(
    dt_ns=0.1, time_zero_sample=16.0, antenna_freq_hz=5e8, antenna_offset_m=0.1,
    velocity_m_per_ns=0.1,
)  # fmt: skip


def test_direct_wave_window_is_around_the_air_arrival() -> None:
    lo, hi = direct_wave_window_ns(ACQ, 1.5)
    arrival = 0.1 / C0_M_PER_NS
    assert lo == pytest.approx(arrival - 2.0)  # one 2 ns period before
    assert hi == pytest.approx(arrival + 3.0)  # 1.5 periods after


def test_direct_wave_reference_is_the_peak_inside_the_window() -> None:
    t = (np.arange(256) - ACQ.time_zero_sample) * ACQ.dt_ns
    background = -2.5 * ricker(t - t[19], 5e8)  # peak on a sample, at 0.3 ns
    background[200] = 40.0  # 18.4 ns: outside the window, ignored
    background[52] = -30.0  # 3.6 ns: just after the window end (3.33 ns), ignored
    background[14] = -2.0  # -0.2 ns: inside the window, smaller
    assert direct_wave_reference(background, ACQ, 1.5) == pytest.approx(2.5, rel=1e-12)


def test_direct_wave_reference_without_energy_is_one() -> None:
    t = (np.arange(256) - ACQ.time_zero_sample) * ACQ.dt_ns
    background = np.where(t > 10.0, 7.0, 0.0)
    assert direct_wave_reference(background, ACQ, 1.5) == 1.0
    assert direct_wave_reference(np.zeros(256), ACQ, 1.5) == 1.0


# -- AmplitudeConfig -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"k_peaks": 0}, "k_peaks"),
        ({"stack": 0}, "stack"),
        ({"background_span": 0}, "background_span"),
        ({"threshold": -0.1}, "threshold"),
        ({"threshold": float("nan")}, "threshold"),
        ({"stack_threshold_exponent": -0.5}, "stack_threshold_exponent"),
    ],
)
def test_config_rejects_bad_values(kwargs: dict, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        AmplitudeConfig(**kwargs)


def test_config_defaults_are_valid() -> None:
    cfg = AmplitudeConfig()
    assert cfg.k_peaks >= 1
    assert cfg.stack >= 1


def test_trace_thresholds_divide_h_by_the_root_of_the_stacks() -> None:
    cfg = AmplitudeConfig(threshold=0.002)
    np.testing.assert_array_equal(cfg.trace_thresholds([1, 4, 16], 3), [0.002, 0.001, 0.0005])
    np.testing.assert_array_equal(cfg.trace_thresholds(None, 2), [0.002, 0.002])
    np.testing.assert_array_equal(cfg.trace_thresholds(4, 2), [0.001, 0.001])
    fixed = AmplitudeConfig(threshold=0.002, stack_threshold_exponent=0.0)
    np.testing.assert_array_equal(fixed.trace_thresholds([1, 4, 16], 3), [0.002] * 3)


@pytest.mark.parametrize(("stacks", "word"), [([1, 2], "expected one value or 3"), (0, ">= 1")])
def test_trace_thresholds_reject_bad_stacks(stacks: object, word: str) -> None:
    with pytest.raises(ValueError, match=word):
        AmplitudeConfig().trace_thresholds(stacks, 3)


# -- analyse, end to end ---------------------------------------------------------------------

NS, N, APEX_X_M, APEX_DEPTH_M, REFLECTOR = 400, 300, 3.0, 0.5, 0.5
X_M = np.arange(N) * 0.02
TWT_NS = 2 * np.sqrt(APEX_DEPTH_M**2 + (X_M - APEX_X_M) ** 2) / ACQ.velocity_m_per_ns
HAS_REFLECTOR = np.abs(X_M - APEX_X_M) <= 0.5
CFG = AmplitudeConfig(k_peaks=3, threshold=0.15)


def _traces(seed: int = 0) -> np.ndarray:
    """A direct wave in every trace; a hyperbolic reflector in the traces near the apex."""
    t = (np.arange(NS) - ACQ.time_zero_sample) * ACQ.dt_ns
    direct = ricker(t - 0.33, 5e8)[None, :]
    pulse = ricker(t[None, :] - TWT_NS[:, None], 5e8)
    noise = 0.002 * np.random.default_rng(seed).standard_normal((N, NS))
    return (direct + REFLECTOR * HAS_REFLECTOR[:, None] * pulse + noise).astype(np.float32)


def _rank0(picks: Picks, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    twt, depth, amp = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n)
    first = picks.rank == 0
    twt[picks.trace[first]] = picks.twt_ns[first]
    depth[picks.trace[first]] = picks.depth_m[first]
    amp[picks.trace[first]] = picks.amplitude[first]
    return twt, depth, amp


def test_analyse_finds_the_reflector_at_its_two_way_time() -> None:
    state = CartState()
    picks = analyse(_traces(), ACQ, CFG, state)
    twt, depth, amp = _rank0(picks, N)
    assert state.n_traces == N
    assert state.reference == pytest.approx(1.0, abs=0.02)  # the direct wave's peak
    # every trace with the reflector has its rank-0 point at the true time, within a sample
    assert not np.isnan(twt[HAS_REFLECTOR]).any()
    np.testing.assert_allclose(twt[HAS_REFLECTOR], TWT_NS[HAS_REFLECTOR], atol=ACQ.dt_ns)
    want_depth = np.sqrt((ACQ.velocity_m_per_ns * TWT_NS / 2) ** 2 - 0.05**2)
    np.testing.assert_allclose(
        depth[HAS_REFLECTOR], want_depth[HAS_REFLECTOR], atol=ACQ.velocity_m_per_ns * ACQ.dt_ns
    )
    np.testing.assert_allclose(amp[HAS_REFLECTOR], REFLECTOR, rtol=0.1)
    # the direct wave is removed by the background and the mute: nothing elsewhere
    assert not np.isin(picks.trace, np.flatnonzero(~HAS_REFLECTOR)).any()
    assert np.all(picks.amplitude > CFG.threshold)
    assert picks.twt_ns.min() > direct_wave_window_ns(ACQ, CFG.mute_periods)[1]
    assert len(picks) == len(picks.rank) == len(picks.depth_m)


def test_a_stacked_trace_shows_an_echo_below_the_one_shot_threshold() -> None:
    # the reflector at 0.5 against h = 0.6: missed by one shot, seen by 4 (h / 2 = 0.3)
    cfg = AmplitudeConfig(k_peaks=3, threshold=0.6)
    one = analyse(_traces(), ACQ, cfg, CartState())
    assert len(one) == 0
    stacks = np.where(np.arange(N) % 2 == 0, 4, 1)
    picks = analyse(_traces(), ACQ, cfg, CartState(), stacks)
    seen = np.unique(picks.trace)
    assert seen.size > 0
    assert np.all(stacks[seen] == 4)  # only the stacked traces, and the reflector's
    assert np.all(HAS_REFLECTOR[seen])
    np.testing.assert_array_equal(seen, np.flatnonzero(HAS_REFLECTOR & (stacks == 4)))
    # one shot everywhere, or the paper's fixed h: the picks of no stacks at all
    for args in (([1] * N,), ()):
        again = analyse(_traces(), ACQ, CFG, CartState(), *args)
        base = analyse(_traces(), ACQ, CFG, CartState())
        np.testing.assert_array_equal(again.twt_ns, base.twt_ns)
    fixed = replace(cfg, stack_threshold_exponent=0.0)
    assert len(analyse(_traces(), ACQ, fixed, CartState(), stacks)) == 0


def test_analyse_int16_traces_find_the_same_reflector() -> None:
    traces = np.round(_traces() * 10000).astype(np.int16)
    twt, _, _ = _rank0(analyse(traces, ACQ, CFG, CartState()), N)
    np.testing.assert_allclose(twt[HAS_REFLECTOR], TWT_NS[HAS_REFLECTOR], atol=ACQ.dt_ns)
    assert np.isnan(twt[~HAS_REFLECTOR]).all()


def _prime() -> CartState:
    """A cart state after a first batch holding only the direct wave."""
    state = CartState()
    direct_only = _traces(seed=9)[~HAS_REFLECTOR][:40]
    assert len(analyse(direct_only, ACQ, CFG, state)) == 0
    return state


def _concat(a: Picks, b: Picks, offset: int) -> Picks:
    return Picks.concat([a, b], [0, offset])


@pytest.mark.parametrize("stack", [1, 3])
@pytest.mark.parametrize("cut", [100, 150, 161])
def test_analyse_state_carries_across_calls(stack: int, cut: int) -> None:
    cfg = AmplitudeConfig(k_peaks=3, threshold=0.15, stack=stack)
    traces = _traces()
    primed = _prime()
    one_state, two_state = copy.deepcopy(primed), copy.deepcopy(primed)
    one = analyse(traces.copy(), ACQ, cfg, one_state)
    first = analyse(traces[:cut].copy(), ACQ, cfg, two_state)
    second = analyse(traces[cut:].copy(), ACQ, cfg, two_state)
    two = _concat(first, second, cut)
    assert len(one) > 50
    np.testing.assert_array_equal(two.trace, one.trace)
    np.testing.assert_array_equal(two.rank, one.rank)
    np.testing.assert_allclose(two.twt_ns, one.twt_ns, atol=1e-3)
    np.testing.assert_allclose(two.depth_m, one.depth_m, atol=1e-4)
    np.testing.assert_allclose(two.amplitude, one.amplitude, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(two_state.background, one_state.background, rtol=1e-5, atol=1e-6)
    assert two_state.reference == one_state.reference
    assert two_state.n_traces == one_state.n_traces == 40 + N


@pytest.mark.parametrize("cut", [1, 77, 161])
def test_analyse_from_a_fresh_cart_does_not_depend_on_batching(cut: int) -> None:
    cfg = AmplitudeConfig(k_peaks=3, threshold=0.15, stack=2)
    traces = _traces()
    one_state, two_state = CartState(), CartState()
    one = analyse(traces.copy(), ACQ, cfg, one_state)
    first = analyse(traces[:cut].copy(), ACQ, cfg, two_state)
    two = _concat(first, analyse(traces[cut:].copy(), ACQ, cfg, two_state), cut)
    assert len(one) > 50
    np.testing.assert_array_equal(two.trace, one.trace)
    np.testing.assert_array_equal(two.rank, one.rank)
    np.testing.assert_allclose(two.twt_ns, one.twt_ns, atol=1e-3)
    np.testing.assert_allclose(two.amplitude, one.amplitude, rtol=1e-4, atol=1e-5)
    assert two_state.reference == one_state.reference


def test_analyse_refuses_a_change_of_trace_length() -> None:
    state = _prime()
    with pytest.raises(ValueError, match="trace length"):
        analyse(np.zeros((3, NS + 1), np.float32), ACQ, CFG, state)


@pytest.mark.parametrize("stack", [1, 3])
def test_analyse_does_not_modify_its_input(stack: int) -> None:
    traces = _traces()
    before = traces.copy()
    analyse(traces, ACQ, AmplitudeConfig(stack=stack), CartState())
    np.testing.assert_array_equal(traces, before)


def test_analyse_carries_the_stack_tail_across_short_batches() -> None:
    cfg = AmplitudeConfig(stack=4)
    x = np.random.default_rng(0).standard_normal((4, 16)).astype(np.float32)
    state = CartState()
    analyse(x[:2].copy(), ACQ, cfg, state)
    analyse(x[2:].copy(), ACQ, cfg, state)
    np.testing.assert_array_equal(state.tail, x[1:])
