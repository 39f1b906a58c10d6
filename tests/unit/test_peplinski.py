"""Tests of scancloud.peplinski: the Peplinski mixing model against its check values and gprMax."""

import doctest
import json
import types

import numpy as np
import pytest
from scipy.constants import epsilon_0

import scancloud.peplinski
from scancloud.peplinski import (
    GPRMAX_WATER_FREQ_HZ,
    WATER_GPRMAX_3,
    WATER_GPRMAX_4,
    FreeWater,
    PeplinskiSoil,
    peplinski,
)

CHECK_SOIL = (0.5, 0.5, 2.0, 2.66)  # S, C, rho_b, rho_s of PAPER_NOTES' check values


def test_check_values_of_the_paper() -> None:
    eps, sigma = peplinski(*CHECK_SOIL, 0.1)
    assert eps == pytest.approx(9.71, abs=0.01)
    assert sigma == pytest.approx(0.052, abs=0.001)


def test_free_water_at_1_3_ghz() -> None:
    # 4.9 + 75.2 / (1 + (2 pi 1.3e9 9.231e-12)^2)
    wt = 2 * np.pi * 1.3e9 * 9.231e-12
    assert WATER_GPRMAX_3.eps_real(GPRMAX_WATER_FREQ_HZ) == pytest.approx(4.9 + 75.2 / (1 + wt**2))
    assert WATER_GPRMAX_3.eps_real(0.0) == pytest.approx(80.1)


def test_vectorised_over_water_fraction_and_increasing() -> None:
    mu = np.linspace(0.02, 0.4, 12).reshape(3, 4)
    eps, sigma = peplinski(*CHECK_SOIL, mu)
    assert eps.shape == sigma.shape == (3, 4)
    assert np.all(np.diff(eps.ravel()) > 0)
    for m, e in zip(mu.ravel(), eps.ravel(), strict=True):
        assert peplinski(*CHECK_SOIL, float(m))[0] == pytest.approx(e, rel=1e-14)


def test_validation() -> None:
    with pytest.raises(ValueError, match="water_fraction"):
        peplinski(*CHECK_SOIL, np.array([0.1, 0.0]))
    with pytest.raises(ValueError, match="sand and clay"):
        peplinski(1.2, 0.0, 2.0, 2.66, 0.1)
    with pytest.raises(ValueError, match="particle density"):
        PeplinskiSoil(0.5, 0.5, 2.0, 0.0, 0.05, 0.15)
    with pytest.raises(ValueError, match="water_fraction_low"):
        PeplinskiSoil(0.5, 0.5, 2.0, 2.66, 0.2, 0.1)
    with pytest.raises(ValueError, match="n_materials"):
        PeplinskiSoil(0.5, 0.5, 2.0, 2.66, 0.05, 0.15, n_materials=1)


def test_materials_span_the_water_range_at_bin_midpoints() -> None:
    soil = PeplinskiSoil(*CHECK_SOIL, 0.05, 0.15, n_materials=10)
    mu = soil.water_fractions
    np.testing.assert_allclose(mu, 0.055 + 0.01 * np.arange(10))
    assert 0.05 < mu[0] < mu[-1] < 0.15
    eps, sigma = soil.materials(500e6)
    assert eps.shape == sigma.shape == (10,)
    assert np.all(np.diff(eps) > 0) and np.all(sigma > 0)
    # static values are peplinski() at the midpoints; at 500 MHz the Debye pole lowers eps a bit
    eps_static, sigma_static = peplinski(*CHECK_SOIL, mu)
    assert np.all(eps < eps_static) and np.all(eps > 0.99 * eps_static)
    assert np.all(sigma > sigma_static)


def test_effective_lies_between_the_materials() -> None:
    soil = PeplinskiSoil(*CHECK_SOIL, 0.05, 0.15)
    eps, sigma = soil.materials(500e6)
    eps_eff, sigma_eff = soil.effective(500e6)
    assert eps.min() < eps_eff < eps.max()
    assert sigma.min() < sigma_eff < sigma.max()
    assert eps_eff == pytest.approx(np.mean(np.sqrt(eps)) ** 2)
    assert eps_eff < np.mean(eps)  # the travel-time average is below the arithmetic mean


def test_clutter_contrast() -> None:
    soil = PeplinskiSoil(*CHECK_SOIL, 0.05, 0.15)
    c = soil.clutter_contrast(500e6)
    assert 0.0 < c < 1.0
    wider = PeplinskiSoil(*CHECK_SOIL, 0.02, 0.25)
    assert wider.clutter_contrast(500e6) > c  # a wider water range is more heterogeneous
    n = np.sqrt(soil.materials(500e6)[0])
    n_eff = np.sqrt(soil.effective(500e6)[0])
    assert c == pytest.approx(np.sqrt(np.mean(((n_eff - n) / (n_eff + n)) ** 2)), rel=1e-12)
    uniform = PeplinskiSoil(*CHECK_SOIL, 0.1, 0.1)
    assert uniform.clutter_contrast(500e6) == pytest.approx(0.0, abs=1e-15)


def test_soil_dict_round_trip_through_json() -> None:
    soil = PeplinskiSoil(0.3, 0.2, 1.6, 2.65, 0.01, 0.3, n_materials=7, water=WATER_GPRMAX_4)
    assert PeplinskiSoil.from_dict(json.loads(json.dumps(soil.to_dict()))) == soil


def test_doctests() -> None:
    assert doctest.testmod(scancloud.peplinski).failed == 0


# --- agreement with gprMax's own code (gprMax.materials) --------------------------------


@pytest.fixture
def gprmax_materials(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """gprMax.materials with the minimal model config PeplinskiSoil.calculate_properties reads."""
    gm = pytest.importorskip("gprMax.materials")
    model_config = types.SimpleNamespace(dispersive_averaging=False, materials={"maxpoles": 0})
    monkeypatch.setattr(gm.config, "get_model_config", lambda: model_config)
    return gm


def _gprmax_soil(gm: types.ModuleType, soil: PeplinskiSoil) -> list:
    """The materials gprMax's PeplinskiSoil creates for ``soil`` (a grid stand-in holds them)."""
    grid = types.SimpleNamespace(materials=[])
    g = gm.PeplinskiSoil(
        "soil",
        soil.sand_fraction,
        soil.clay_fraction,
        soil.bulk_density_g_cm3,
        soil.sand_density_g_cm3,
        (soil.water_fraction_low, soil.water_fraction_high),
    )
    g.calculate_properties(soil.n_materials, grid)
    return grid.materials


SOILS = [
    (0.5, 0.5, 2.0, 2.66, 0.05, 0.15, 10),
    (0.5, 0.5, 2.0, 2.66, 0.001, 0.25, 5),  # gprMax's heterogeneous_soil.in example
    (0.9, 0.05, 1.6, 2.66, 0.1, 0.35, 4),
    (0.2, 0.6, 1.3, 2.7, 0.2, 0.4, 3),
]


def test_water_constants_are_gprmax_ones(gprmax_materials: types.ModuleType) -> None:
    gm = gprmax_materials
    eri, er, tau, _ = gm.calculate_water_properties(25, 0)
    assert (WATER_GPRMAX_4.eps_inf, WATER_GPRMAX_4.eps_static, WATER_GPRMAX_4.tau_s) == (
        eri,
        er,
        tau,
    )
    d = gm.DispersiveMaterial  # gprMax 3.x constants, still class attributes in 4.0.1
    assert (d.watereri, d.waterer, d.watertau) == (
        WATER_GPRMAX_3.eps_inf,
        WATER_GPRMAX_3.eps_static,
        WATER_GPRMAX_3.tau_s,
    )
    assert FreeWater.klein_swift(25.0) == WATER_GPRMAX_4


@pytest.mark.parametrize("args", SOILS)
def test_debye_materials_match_gprmax(gprmax_materials: types.ModuleType, args: tuple) -> None:
    soil = PeplinskiSoil(*args, water=WATER_GPRMAX_4)
    created = _gprmax_soil(gprmax_materials, soil)
    eps_inf, delta_eps, sigma, tau_s = soil.debye()
    np.testing.assert_allclose(eps_inf, [m.er for m in created], rtol=1e-13)
    np.testing.assert_allclose(delta_eps, [m.deltaer[0] for m in created], rtol=1e-13)
    np.testing.assert_allclose(sigma, [m.se for m in created], rtol=1e-13)
    assert all(m.tau == [tau_s] for m in created)
    # the static permittivity is peplinski() at the bin midpoints, water at 1.3 GHz
    eps, _ = peplinski(*args[:4], soil.water_fractions, water=WATER_GPRMAX_4)
    np.testing.assert_allclose(eps, [m.er + m.deltaer[0] for m in created], rtol=1e-13)


@pytest.mark.parametrize("freq_hz", [100e6, 500e6, 1.3e9])
def test_materials_at_frequency_match_gprmax_calculate_er(
    gprmax_materials: types.ModuleType, freq_hz: float
) -> None:
    soil = PeplinskiSoil(*SOILS[0], water=WATER_GPRMAX_4)
    er = np.array([m.calculate_er(freq_hz) for m in _gprmax_soil(gprmax_materials, soil)])
    eps, sigma = soil.materials(freq_hz)
    np.testing.assert_allclose(eps, er.real, rtol=1e-12)
    np.testing.assert_allclose(sigma, -er.imag * 2 * np.pi * freq_hz * epsilon_0, rtol=1e-9)


def test_default_water_is_gprmax_with_its_3x_constants(
    gprmax_materials: types.ModuleType, monkeypatch: pytest.MonkeyPatch
) -> None:
    gm = gprmax_materials
    w = WATER_GPRMAX_3
    monkeypatch.setattr(
        gm, "calculate_water_properties", lambda T, S: (w.eps_inf, w.eps_static, w.tau_s, 0.0)
    )
    soil = PeplinskiSoil(*SOILS[0])
    created = _gprmax_soil(gm, soil)
    eps, sigma = peplinski(*SOILS[0][:4], soil.water_fractions)
    np.testing.assert_allclose(eps, [m.er + m.deltaer[0] for m in created], rtol=1e-13)
    np.testing.assert_allclose(sigma, [m.se for m in created], rtol=1e-13)
