"""Tests of scancloud.medium: velocity, attenuation, reflection and the default media."""

import numpy as np
import pytest

from scancloud.medium import (
    C0_M_PER_NS,
    DEFAULT_MEDIA,
    Medium,
    attenuation_np_per_m,
    reflection_coefficient,
    velocity_m_per_ns,
)


def test_velocity_in_vacuum_is_c0_and_halves_at_eps_4() -> None:
    assert velocity_m_per_ns(1.0) == C0_M_PER_NS
    assert velocity_m_per_ns(4.0) == pytest.approx(C0_M_PER_NS / 2)


def test_velocity_is_vectorised() -> None:
    v = velocity_m_per_ns(np.array([[1.0, 4.0], [9.0, 16.0]]))
    np.testing.assert_allclose(v, C0_M_PER_NS / np.array([[1.0, 2.0], [3.0, 4.0]]))


def test_attenuation_low_loss_formula() -> None:
    # sigma / 2 * sqrt(mu0 / eps0) = 0.005 * 376.730313... Np/m in vacuum
    assert attenuation_np_per_m(1.0, 0.01) == pytest.approx(1.883651567, rel=1e-8)
    assert attenuation_np_per_m(4.0, 0.01) == pytest.approx(1.883651567 / 2, rel=1e-8)
    assert attenuation_np_per_m(9.0, 0.0) == 0.0


def test_attenuation_broadcasts() -> None:
    alpha = attenuation_np_per_m(np.array([1.0, 4.0]), np.array([[0.01], [0.02]]))
    assert alpha.shape == (2, 2)
    np.testing.assert_allclose(alpha[1], 2 * alpha[0])


def test_reflection_coefficient_sign_and_magnitude() -> None:
    assert reflection_coefficient(4.0, 1.0) == pytest.approx(1 / 3)  # into faster: same sign
    assert reflection_coefficient(1.0, 4.0) == pytest.approx(-1 / 3)  # into slower: flips
    assert reflection_coefficient(5.0, 5.0) == 0.0
    assert reflection_coefficient(4.0, 81.0) == pytest.approx((2 - 9) / (2 + 9))


def test_reflection_coefficient_tends_to_minus_one_for_a_conductor() -> None:
    r = reflection_coefficient(4.0, np.array([1e2, 1e4, 1e8]))
    assert np.all(np.diff(r) < 0)
    assert r[-1] == pytest.approx(-1.0, abs=1e-3)


def test_medium_properties_and_validation() -> None:
    m = Medium("x", eps_r=4.0, sigma_s_per_m=0.001, clutter=0.1)
    assert m.velocity_m_per_ns == pytest.approx(C0_M_PER_NS / 2)
    assert m.attenuation_np_per_m == pytest.approx(attenuation_np_per_m(4.0, 0.001))
    with pytest.raises(ValueError, match="eps_r"):
        Medium("x", eps_r=0.5, sigma_s_per_m=0.0, clutter=0.0)
    with pytest.raises(ValueError, match="clutter"):
        Medium("x", eps_r=4.0, sigma_s_per_m=0.0, clutter=1.5)


def test_default_media() -> None:
    expected = {
        "dry_sand": (4.0, 0.001),
        "wet_sand": (20.0, 0.01),
        "pavement": (6.0, 0.005),
        "peplinski_soil": (9.7, 0.05),
    }
    assert {k: (m.eps_r, m.sigma_s_per_m) for k, m in DEFAULT_MEDIA.items()} == expected
    assert all(name == m.name for name, m in DEFAULT_MEDIA.items())
    clutter = {k: m.clutter for k, m in DEFAULT_MEDIA.items()}
    assert clutter["peplinski_soil"] == max(clutter.values())
