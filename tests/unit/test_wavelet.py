"""Tests of scancloud.wavelet: the zero-phase Ricker and gprMax's delay convention."""

import math

import numpy as np
import pytest

from scancloud.wavelet import ricker, ricker_delay_ns

F_HZ = 500e6


def test_ricker_peaks_at_one_at_time_zero() -> None:
    t_ns = np.linspace(-5.0, 5.0, 1001)  # contains 0 exactly (index 500)
    r = ricker(t_ns, F_HZ)
    assert r[500] == 1.0
    assert np.argmax(r) == 500
    assert np.all(np.abs(r) <= 1.0)


def test_ricker_is_even() -> None:
    t_ns = np.linspace(0.0, 4.0, 81)
    np.testing.assert_array_equal(ricker(t_ns, F_HZ), ricker(-t_ns, F_HZ))


def test_ricker_zero_crossing_and_side_lobe() -> None:
    zero_ns = 1e9 / (math.sqrt(2.0) * math.pi * F_HZ)
    lobe_ns = 1e9 * math.sqrt(1.5) / (math.pi * F_HZ)
    assert abs(ricker(np.array([zero_ns]), F_HZ)[0]) < 1e-12
    assert ricker(np.array([lobe_ns]), F_HZ)[0] == pytest.approx(-2.0 * math.exp(-1.5))


def test_ricker_has_zero_mean() -> None:
    t_ns = np.arange(-20.0, 20.0, 0.01)
    assert abs(ricker(t_ns, F_HZ).sum() * 0.01) < 1e-9


def test_ricker_scales_with_frequency() -> None:
    t_ns = np.array([0.3, 0.7])
    np.testing.assert_allclose(ricker(t_ns, 2 * F_HZ), ricker(2 * t_ns, F_HZ))


def test_ricker_keeps_shape() -> None:
    assert ricker(np.zeros((3, 4)), F_HZ).shape == (3, 4)


def test_ricker_delay_is_sqrt2_over_f_in_ns() -> None:
    assert ricker_delay_ns(F_HZ) == pytest.approx(2.0 * math.sqrt(2.0))
    assert ricker_delay_ns(1e9) == pytest.approx(math.sqrt(2.0))
    # gprMax's delayed pulse starts from (almost) zero at t = 0
    assert abs(ricker(np.array([-ricker_delay_ns(F_HZ)]), F_HZ)[0]) < 1e-6


@pytest.mark.parametrize("freq_hz", [0.0, -1.0])
def test_non_positive_frequency_is_rejected(freq_hz: float) -> None:
    with pytest.raises(ValueError, match="freq_hz"):
        ricker(np.zeros(1), freq_hz)
    with pytest.raises(ValueError, match="freq_hz"):
        ricker_delay_ns(freq_hz)
