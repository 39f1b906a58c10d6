"""Tests of scancloud.validation: the B-scan comparison figures of the gprMax reference README."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from scancloud.amplitude import envelope
from scancloud.sim_validation import shared_gprmax_dir
from scancloud.validation import (
    Bscan,
    BscanComparison,
    compare_bscans,
    envelope_peaks,
    normalised_dot,
    remove_background,
    resample_envelope,
)

SHARED_GPRMAX = shared_gprmax_dir()

DT_NS = 0.01
DELAY_NS = 0.2
N_SAMPLES = 600
SIGMA_NS = 0.08  # envelope width of the synthetic pulse
FREQ_GHZ = 2.0
# a little hyperbola: the apex (trace 3) is the strongest, the flanks later and weaker
PEAK_SAMPLES = np.array([260, 240, 226, 220, 226, 240, 260])
AMPLITUDES = np.array([0.3, 0.5, 0.8, 1.0, 0.8, 0.5, 0.05])
X_M = np.arange(7) * 0.01


def pulses(peak_ns: np.ndarray, amplitude: np.ndarray, dt_ns: float, n_samples: int) -> np.ndarray:
    """Gaussian-modulated cosines, one per trace, envelope peak ``amplitude`` at ``peak_ns``."""
    t = np.arange(n_samples) * dt_ns
    u = t[None, :] - np.asarray(peak_ns, dtype=np.float64)[:, None]
    return (
        amplitude[:, None] * np.exp(-0.5 * (u / SIGMA_NS) ** 2) * np.cos(2 * np.pi * FREQ_GHZ * u)
    )


def synthetic(shift_samples: int = 0) -> Bscan:
    """The hyperbola, shifted later by ``shift_samples``; zero background."""
    traces = pulses((PEAK_SAMPLES + shift_samples) * DT_NS, AMPLITUDES, DT_NS, N_SAMPLES)
    return Bscan(traces, DT_NS, DELAY_NS, X_M, background=np.zeros(N_SAMPLES))


def test_envelope_peaks_of_a_sampled_parabola_is_its_vertex() -> None:
    s = np.arange(10.0)
    env = np.stack([5 - (s - 4.3) ** 2, 9 - 0.5 * (s - 6.0) ** 2])
    value, sample = envelope_peaks(env)
    np.testing.assert_allclose(sample, [4.3, 6.0], atol=1e-12)
    np.testing.assert_array_equal(value, env.max(axis=1))


def test_envelope_peaks_at_the_ends_take_the_argmax() -> None:
    value, sample = envelope_peaks(np.array([[3.0, 2.0, 1.0], [1.0, 2.0, 3.0]]))
    np.testing.assert_array_equal(sample, [0.0, 2.0])
    np.testing.assert_array_equal(value, [3.0, 3.0])


def test_envelope_peak_of_a_pulse_between_samples_is_subsample_accurate() -> None:
    t0_ns = 2.2037  # 0.37 sample past sample 220
    _, sample = envelope_peaks(envelope(pulses(np.array([t0_ns]), np.ones(1), DT_NS, N_SAMPLES)))
    assert abs(sample[0] * DT_NS - t0_ns) < 0.005 * DT_NS


def test_apex_and_peak_times_of_synthetic_pulses_are_recovered_exactly() -> None:
    c = compare_bscans(synthetic(), synthetic())
    assert c.apex_trace_ref == c.apex_trace_cand == 3
    assert c.apex_time_ref_ns == pytest.approx(220 * DT_NS - DELAY_NS, abs=1e-9)
    # the last trace (5 % of the apex) is below the 10 % fraction
    np.testing.assert_array_equal(c.peak_traces, np.arange(6))
    assert c.n_peak_traces == 6
    np.testing.assert_allclose(c.peak_time_ref_ns, PEAK_SAMPLES[:6] * DT_NS - DELAY_NS, atol=1e-9)


def test_a_bscan_against_itself_has_no_error_and_correlation_one() -> None:
    c = compare_bscans(synthetic(), synthetic())
    assert c.apex_rel_err == 0.0
    assert c.peak_rel_err_max == 0.0
    assert c.correlation == pytest.approx(1.0, abs=1e-12)
    assert c.passes(apex_tol=0.0, peak_tol=0.0, min_corr=1.0 - 1e-12)


def test_a_shifted_copy_gives_the_relative_error_of_its_shift() -> None:
    shift = 6
    c = compare_bscans(synthetic(), synthetic(shift))
    t_ref = PEAK_SAMPLES[:6] * DT_NS - DELAY_NS
    assert c.apex_time_cand_ns == pytest.approx(c.apex_time_ref_ns + shift * DT_NS, abs=1e-9)
    assert c.apex_rel_err == pytest.approx(shift * DT_NS / (220 * DT_NS - DELAY_NS), rel=1e-9)
    assert c.peak_rel_err_max == pytest.approx(np.max(shift * DT_NS / t_ref), rel=1e-9)
    assert c.peak_rel_err_max == pytest.approx(c.apex_rel_err, rel=1e-9)  # apex is earliest
    assert 0.0 < c.correlation < 0.99
    assert not c.passes(apex_tol=0.01, peak_tol=0.05, min_corr=0.0)
    assert c.passes(apex_tol=0.03, peak_tol=0.03, min_corr=0.0)


def test_delays_and_sampling_of_each_engine_are_taken_into_account() -> None:
    # the same physical times, but the candidate samples twice as finely and its wavelet
    # peaks 0.5 ns after its t = 0 instead of 0.2 ns: times from the wavelet peak agree
    dt_cand, delay_cand = DT_NS / 2, 0.5
    t_from_peak = PEAK_SAMPLES * DT_NS - DELAY_NS
    traces = pulses(t_from_peak + delay_cand, AMPLITUDES, dt_cand, 2 * N_SAMPLES)
    cand = Bscan(traces, dt_cand, delay_cand, X_M, background=np.zeros(2 * N_SAMPLES))
    c = compare_bscans(synthetic(), cand)
    assert c.apex_time_cand_ns == pytest.approx(c.apex_time_ref_ns, abs=1e-9)
    assert c.apex_rel_err < 1e-9
    assert c.peak_rel_err_max < 1e-9
    assert c.correlation > 0.9999


def test_ignoring_the_delay_is_an_error_of_the_delay() -> None:
    wrong = Bscan(synthetic().traces, DT_NS, 0.0, X_M, background=np.zeros(N_SAMPLES))
    c = compare_bscans(synthetic(), wrong)
    assert c.apex_rel_err == pytest.approx(DELAY_NS / (220 * DT_NS - DELAY_NS), rel=1e-9)


def test_the_no_object_run_is_subtracted_as_background() -> None:
    direct = pulses(np.array([0.5]), np.array([20.0]), DT_NS, N_SAMPLES)[0]
    ref = synthetic()
    with_direct = Bscan(ref.traces + direct, DT_NS, DELAY_NS, X_M, background=direct)
    np.testing.assert_allclose(remove_background(with_direct), ref.traces, atol=1e-12)
    c = compare_bscans(ref, with_direct)
    assert c.apex_rel_err < 1e-9
    assert c.correlation == pytest.approx(1.0, abs=1e-9)


def test_without_a_background_the_mean_trace_is_removed() -> None:
    direct = pulses(np.array([0.5]), np.array([20.0]), DT_NS, N_SAMPLES)[0]
    traces = synthetic().traces + direct
    cleaned = remove_background(Bscan(traces, DT_NS, DELAY_NS, X_M))
    np.testing.assert_allclose(cleaned, traces - traces.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(cleaned.mean(axis=0), 0.0, atol=1e-12)


def test_resample_envelope_is_linear_interpolation_and_zero_outside() -> None:
    env = np.array([[0.0, 1.0, 4.0, 9.0]])  # samples at -0.1, 0.0, 0.1, 0.2 ns
    out = resample_envelope(env, 0.1, 0.1, np.array([-0.2, -0.05, 0.15, 0.2, 0.25]))
    np.testing.assert_allclose(out, [[0.0, 0.5, 6.5, 9.0, 0.0]])


def test_normalised_dot_is_one_for_scaled_copies_and_zero_for_disjoint() -> None:
    a = np.array([[0.0, 1.0, 2.0], [3.0, 0.0, 0.0]])
    assert normalised_dot(a, 5 * a) == pytest.approx(1.0)
    assert normalised_dot(np.array([1.0, 0.0]), np.array([0.0, 2.0])) == 0.0
    assert normalised_dot(np.zeros(3), a[0]) == 0.0


def test_different_positions_are_rejected() -> None:
    ref = synthetic()
    moved = Bscan(ref.traces, DT_NS, DELAY_NS, X_M + 0.002, background=ref.background)
    with pytest.raises(ValueError, match="same trace positions"):
        compare_bscans(ref, moved)
    fewer = Bscan(ref.traces[:5], DT_NS, DELAY_NS, X_M[:5])
    with pytest.raises(ValueError, match="same trace positions"):
        compare_bscans(ref, fewer)


def test_a_peak_before_the_wavelet_peak_is_rejected() -> None:
    late = Bscan(synthetic().traces, DT_NS, 5.0, X_M, background=np.zeros(N_SAMPLES))
    with pytest.raises(ValueError, match="delay_ns"):
        compare_bscans(late, synthetic())


@pytest.mark.parametrize("min_fraction", [0.0, 1.5])
def test_min_fraction_outside_0_1_is_rejected(min_fraction: float) -> None:
    with pytest.raises(ValueError, match="min_fraction"):
        compare_bscans(synthetic(), synthetic(), min_fraction=min_fraction)


def test_bscan_checks_its_shapes() -> None:
    with pytest.raises(ValueError, match="traces"):
        Bscan(np.zeros(10), DT_NS, 0.0, np.zeros(1))
    with pytest.raises(ValueError, match="x_m"):
        Bscan(np.zeros((2, 10)), DT_NS, 0.0, np.zeros(3))
    with pytest.raises(ValueError, match="background"):
        Bscan(np.zeros((2, 10)), DT_NS, 0.0, np.zeros(2), background=np.zeros(9))
    with pytest.raises(ValueError, match="dt_ns"):
        Bscan(np.zeros((2, 10)), 0.0, 0.0, np.zeros(2))


def test_passes_checks_each_tolerance() -> None:
    c = BscanComparison(0, 0, 1.0, 1.01, 0.01, 0.02, 3, 0.99, np.arange(3), np.ones(3), np.ones(3))
    assert c.passes(0.01, 0.02, 0.99)
    assert not c.passes(0.009, 0.02, 0.99)
    assert not c.passes(0.01, 0.019, 0.99)
    assert not c.passes(0.01, 0.02, 0.991)


# --- the shared gprMax reference (README facts) ---------------------------------------------


@pytest.fixture(scope="module")
def gprmax_reference() -> Bscan:
    """The shared gprMax cylinder B-scan with the half-space run as background."""
    if not SHARED_GPRMAX.is_dir():
        pytest.skip(f"shared gprMax reference data not found at {SHARED_GPRMAX}")
    meta = json.loads((SHARED_GPRMAX / "cylinder_meta.json").read_text())
    freq_hz = 1.5e9  # the Ricker of inputs/cylinder_Bscan_2D.in
    return Bscan(
        traces=np.load(SHARED_GPRMAX / "cylinder_Ez.npy"),
        dt_ns=meta["dt_s"] * 1e9,
        delay_ns=math.sqrt(2.0) / freq_hz * 1e9,
        x_m=np.load(SHARED_GPRMAX / "cylinder_x.npy"),
        background=np.load(SHARED_GPRMAX / "halfspace_bg_Ez.npy"),
    )


def test_shared_gprmax_apex_is_trace_30_at_2_285_ns(gprmax_reference: Bscan) -> None:
    ref = gprmax_reference
    c = compare_bscans(ref, ref)
    assert c.apex_trace_ref == 30
    assert ref.x_m[30] == pytest.approx(0.120)
    # README: envelope peak at 2.285 ns before the delay, 1.343 ns of two-way travel after it
    assert c.apex_time_ref_ns + ref.delay_ns == pytest.approx(2.285, abs=ref.dt_ns)
    assert ref.delay_ns == pytest.approx(0.943, abs=5e-4)
    assert c.apex_time_ref_ns == pytest.approx(1.343, abs=ref.dt_ns)


def test_shared_gprmax_against_itself(gprmax_reference: Bscan) -> None:
    c = compare_bscans(gprmax_reference, gprmax_reference)
    assert c.apex_rel_err == 0.0
    assert c.peak_rel_err_max == 0.0
    assert c.correlation == pytest.approx(1.0, abs=1e-12)
    assert 0 < c.n_peak_traces <= 60


def test_shared_gprmax_hyperbola_is_symmetric_about_the_apex(gprmax_reference: Bscan) -> None:
    # the scene is symmetric about x = 0.120 m: traces 30 - k and 30 + k see the same path
    c = compare_bscans(gprmax_reference, gprmax_reference)
    times = dict(zip(c.peak_traces.tolist(), c.peak_time_ref_ns.tolist(), strict=True))
    for k in range(1, 20):
        if 30 - k in times and 30 + k in times:
            assert times[30 - k] == pytest.approx(times[30 + k], rel=0.01)
            assert times[30 + k] > times[30]
