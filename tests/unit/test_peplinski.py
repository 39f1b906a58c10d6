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
    bin_weights,
    fractal_bins,
    fractal_field,
    path_weights,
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


def test_effective_with_weights() -> None:
    soil = PeplinskiSoil(*CHECK_SOIL, 0.05, 0.15, n_materials=4)
    eps, sigma = soil.materials(1.5e9)
    for k in range(4):
        one_hot = np.eye(4)[k]
        assert soil.effective(1.5e9, one_hot) == pytest.approx((eps[k], sigma[k]), rel=1e-14)
        assert soil.clutter_contrast(1.5e9, one_hot) == pytest.approx(0.0, abs=1e-15)
    assert soil.effective(1.5e9, np.ones(4)) == soil.effective(1.5e9)
    w = np.array([1.0, 3.0, 0.0, 4.0])
    assert soil.effective(1.5e9, 10 * w) == pytest.approx(soil.effective(1.5e9, w), rel=1e-14)
    eps_w, sigma_w = soil.effective(1.5e9, w)
    assert eps_w == pytest.approx(np.dot(w / 8, np.sqrt(eps)) ** 2, rel=1e-14)
    assert sigma_w == pytest.approx(np.dot(w / 8, sigma), rel=1e-14)
    # wetter weights give a slower medium
    assert soil.effective(1.5e9, [0, 0, 1, 1])[0] > soil.effective(1.5e9, [1, 1, 0, 0])[0]
    with pytest.raises(ValueError, match="shape"):
        soil.effective(1.5e9, [1.0, 1.0])
    with pytest.raises(ValueError, match=">= 0"):
        soil.effective(1.5e9, [1.0, -1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="not all zero"):
        soil.clutter_contrast(1.5e9, np.zeros(4))


def test_fractal_bins_are_gprmax_digitize_on_n_edges() -> None:
    # n edges over [min, max]: index 0 only for the minimum, n - 1 equal bins above it
    np.testing.assert_array_equal(fractal_bins([3.0, 0.0, 1.0, 2.0], 4), [3, 0, 1, 2])
    np.testing.assert_array_equal(fractal_bins([0.0, 0.1, 0.5, 0.6, 1.0], 3), [0, 1, 1, 2, 2])
    # two materials: the minimum alone is the first, every other cell the second
    v = np.random.default_rng(0).standard_normal((5, 6))
    b = fractal_bins(v, 2)
    assert b.shape == (5, 6) and b.dtype == np.intp
    np.testing.assert_array_equal(b == 0, v == v.min())
    assert fractal_bins(v, 10).max() == 9
    with pytest.raises(ValueError, match="n_materials"):
        fractal_bins(v, 1)


def test_bin_weights() -> None:
    np.testing.assert_array_equal(bin_weights([[0, 1], [1, 3]], 4), [0.25, 0.5, 0.0, 0.25])
    np.testing.assert_array_equal(bin_weights(np.full((3, 3), 2), 3), [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="bins"):
        bin_weights([0, 3], 3)
    with pytest.raises(ValueError, match="bins"):
        bin_weights([], 3)


def test_path_weights_are_length_fractions() -> None:
    bins = np.array([[0, 1], [2, 2]])  # (nx, ny): column x = 0 holds 0 (y < 1) and 1 (y > 1)
    # horizontal through y = 0.5: half in cell (0, 0), half in cell (1, 0)
    np.testing.assert_allclose(path_weights(bins, 1.0, [[0, 0.5], [2, 0.5]], 3), [0.5, 0, 0.5])
    # vertical up x = 0.5, then back down: all in column 0, half each material
    up_down = [[0.5, 0.0], [0.5, 2.0], [0.5, 0.0]]
    np.testing.assert_allclose(path_weights(bins, 1.0, up_down, 3), [0.5, 0.5, 0.0])
    # a diagonal of a uniform map; cell size scales out
    assert path_weights(np.ones((4, 3), int), 0.002, [[0, 0], [0.008, 0.006]], 2)[1] == 1.0
    # an L through three cells of 0.5 m: a quarter, a half (two pieces) and a quarter
    np.testing.assert_allclose(
        path_weights(bins, 0.5, [[0.25, 0.25], [0.25, 0.75], [0.75, 0.75]], 3),
        [0.25, 0.5, 0.25],
    )
    with pytest.raises(ValueError, match="outside"):
        path_weights(bins, 1.0, [[0, 0], [2.5, 0]], 3)
    with pytest.raises(ValueError, match="zero length"):
        path_weights(bins, 1.0, [[1, 1], [1, 1]], 3)
    with pytest.raises(ValueError, match="2-D"):
        path_weights(np.zeros((2, 2, 1), int), 1.0, [[0, 0], [1, 1]], 3)


def test_fractal_field_of_dimension_zero_is_the_centred_noise() -> None:
    # D = 0 leaves the spectrum flat: the field is the seeded white noise minus its mean
    for shape in [(6, 4, 1), (3, 5, 2)]:
        a = np.random.default_rng(11).standard_normal(shape)
        f = fractal_field(shape, 0.0, seed=11, dtype=np.float64)
        np.testing.assert_allclose(f, a - a.mean(), atol=1e-12)


def _roughness(field: np.ndarray) -> float:
    """Rms difference of x-neighbours over the rms of the field."""
    return float(np.std(np.diff(field, axis=0)) / np.std(field))


def test_fractal_field_is_seeded_smooth_and_zero_mean() -> None:
    shape = (64, 48, 1)
    f = fractal_field(shape, 1.5, seed=3)
    assert f.shape == shape and f.dtype == np.float32
    np.testing.assert_array_equal(f, fractal_field(shape, 1.5, seed=3))
    assert not np.array_equal(f, fractal_field(shape, 1.5, seed=4))
    assert abs(float(f.mean())) < 1e-6 * float(f.std())
    # a larger dimension is smoother: neighbours differ less, relative to the spread
    assert _roughness(f) < _roughness(fractal_field(shape, 0.5, seed=3))
    with pytest.raises(ValueError, match="shape"):
        fractal_field((4, 0, 1), 1.5, seed=0)
    with pytest.raises(ValueError, match="weighting"):
        fractal_field((4, 4, 1), 1.5, seed=0, weighting=(1.0, -1.0, 1.0))


def test_fractal_histogram_is_bell_shaped_with_one_cell_in_material_0() -> None:
    bins = fractal_bins(fractal_field((150, 100, 1), 1.5, seed=7), 10)
    w = bin_weights(bins, 10)
    assert w[0] == pytest.approx(1 / bins.size)
    assert w.sum() == pytest.approx(1.0)
    assert int(np.argmax(w)) in (4, 5, 6) and w[1] < w[3] < w[5] and w[9] < w[7] < w[5]


def test_the_validation_soil_is_wetter_above_its_pipe_than_on_average() -> None:
    # scancloud validate-sim's "PEC, fractal soil": 0.30 x 0.20 m of 2 mm cells, D 1.5, seed
    # 7; the apex rays run from the antennas (0.15 and 0.19 m) to the pipe's crown at 0.132 m
    soil = PeplinskiSoil(*CHECK_SOIL, 0.05, 0.15, n_materials=10, water=WATER_GPRMAX_4)
    bins = fractal_bins(fractal_field((150, 100, 1), 1.5, seed=7), 10)[:, :, 0]
    ray = path_weights(bins, 0.002, [(0.15, 0.2), (0.17, 0.132), (0.19, 0.2)], 10)
    eps_equal = soil.effective(1.5e9)[0]
    eps_box = soil.effective(1.5e9, bin_weights(bins, 10))[0]
    eps_ray = soil.effective(1.5e9, ray)[0]
    assert eps_equal == pytest.approx(9.535, abs=1e-3)
    assert eps_box == pytest.approx(9.885, abs=1e-3)
    assert eps_ray == pytest.approx(10.897, abs=1e-3)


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


@pytest.fixture
def gprmax_fractal_volume(monkeypatch: pytest.MonkeyPatch) -> type:
    """gprMax's FractalVolume with the minimal config its generation reads (TMz, 1 thread)."""
    fv = pytest.importorskip("gprMax.fractals.fractal_volume")
    model_config = types.SimpleNamespace(mode="2D TMz", ompthreads=1)
    sim_config = types.SimpleNamespace(dtypes={"float_or_double": np.float32})
    monkeypatch.setattr(fv.config, "get_model_config", lambda: model_config)
    monkeypatch.setattr(fv.config, "sim_config", sim_config, raising=False)
    return fv.FractalVolume


@pytest.mark.parametrize(
    ("shape", "dimension", "seed", "n_materials"),
    [
        ((150, 100, 1), 1.5, 7, 10),  # the validation slice's ground
        ((31, 20, 1), 2.5, 1, 5),
        ((1, 12, 9), 1.7, 0, 4),
        ((9, 8, 7), 0.8, 123, 3),
    ],
)
def test_fractal_bins_match_gprmax_fractal_volume(
    gprmax_fractal_volume: type, shape: tuple, dimension: float, seed: int, n_materials: int
) -> None:
    volume = gprmax_fractal_volume(0, shape[0], 0, shape[1], 0, shape[2], dimension, seed)
    volume.nbins = n_materials
    volume.weighting = np.array([1.0, 1.0, 1.0])
    volume.generate_fractal_volume()
    ours = fractal_bins(fractal_field(shape, dimension, seed), n_materials)
    np.testing.assert_array_equal(ours, volume.fractalvolume.astype(np.intp))
