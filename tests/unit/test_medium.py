"""Tests of scancloud.medium: velocity, attenuation, reflection and the default media."""

import dataclasses
import doctest
import json

import numpy as np
import pytest

import scancloud.medium
from scancloud.medium import (
    C0_M_PER_NS,
    DEFAULT_MEDIA,
    SURFACE_MODELS,
    Layer,
    Medium,
    Surface,
    SurfaceModel,
    attenuation_np_per_m,
    medium_by_name,
    reflection_coefficient,
    roughness_coherent_loss,
    velocity_m_per_ns,
)
from scancloud.peplinski import PeplinskiSoil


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
        "pavement": (9.0, 0.01),  # the subgrade host below the layers
    }
    got = {k: (m.eps_r, m.sigma_s_per_m) for k, m in DEFAULT_MEDIA.items()}
    assert set(got) == {*expected, "peplinski_soil"}
    assert {k: got[k] for k in expected} == expected
    assert all(name == m.name for name, m in DEFAULT_MEDIA.items())
    soil_medium = DEFAULT_MEDIA["peplinski_soil"]
    assert soil_medium.soil == PeplinskiSoil(0.5, 0.5, 2.0, 2.66, 0.05, 0.15, n_materials=10)
    assert (soil_medium.eps_r, soil_medium.sigma_s_per_m) == soil_medium.soil.effective(500e6)
    assert soil_medium.clutter == soil_medium.soil.clutter_contrast(500e6) > 0.04
    assert soil_medium.eps_r == pytest.approx(9.65, abs=0.01)
    assert soil_medium.sigma_s_per_m == pytest.approx(0.0535, abs=0.0005)
    assert soil_medium.surface is Surface.ROUGH
    assert DEFAULT_MEDIA["dry_sand"].surface is Surface.SMOOTH


def test_medium_by_name() -> None:
    assert medium_by_name("pavement") is DEFAULT_MEDIA["pavement"]
    with pytest.raises(ValueError, match=r"unknown medium 'clay'.*dry_sand"):
        medium_by_name("clay")


@pytest.mark.parametrize("name", sorted(DEFAULT_MEDIA))
def test_medium_dict_round_trip_through_json(name: str) -> None:
    m = DEFAULT_MEDIA[name]
    d = json.loads(json.dumps(m.to_dict()))
    assert Medium.from_dict(d) == m
    assert isinstance(d["surface"], str) and isinstance(d["layers"], list)


@pytest.mark.parametrize("name", sorted(DEFAULT_MEDIA))
def test_medium_rebuilt_from_asdict_through_json(name: str) -> None:
    # the path scancloud.scene takes: Medium(**asdict(medium)) after JSON
    m = DEFAULT_MEDIA[name]
    back = Medium(**json.loads(json.dumps(dataclasses.asdict(m))))
    assert back == m
    assert isinstance(back.layers, tuple) and isinstance(back.surface, Surface)


def test_from_dict_of_the_old_layout_is_homogeneous_and_smooth() -> None:
    m = Medium.from_dict({"name": "x", "eps_r": 4.0, "sigma_s_per_m": 0.0, "clutter": 0.1})
    assert m == Medium("x", 4.0, 0.0, 0.1)
    assert m.layers == () and m.surface is Surface.SMOOTH and m.soil is None


def test_new_fields_are_keyword_only_and_validated() -> None:
    with pytest.raises(TypeError):
        Medium("x", 4.0, 0.0, 0.0, ())  # type: ignore[misc]
    with pytest.raises(ValueError, match="thickness_m"):
        Medium("x", 4.0, 0.0, 0.0, layers=(Layer("a", 0.0, 4.0, 0.0),))
    with pytest.raises(ValueError, match="eps_r"):
        Layer("a", 0.1, 0.5, 0.0)
    with pytest.raises(TypeError, match="layers"):
        Medium("x", 4.0, 0.0, 0.0, layers=((0.1, 4.0),))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="muddy"):
        Medium("x", 4.0, 0.0, 0.0, surface="muddy")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="soil"):
        Medium("x", 4.0, 0.0, 0.0, soil=0.5)  # type: ignore[arg-type]


def test_interfaces_of_pavement() -> None:
    pavement = DEFAULT_MEDIA["pavement"]
    asphalt, base = pavement.layers
    depth_m, eps_above, eps_below, sigma_above = pavement.interfaces()
    np.testing.assert_allclose(
        depth_m, [asphalt.thickness_m, asphalt.thickness_m + base.thickness_m]
    )
    np.testing.assert_array_equal(eps_above, [asphalt.eps_r, base.eps_r])
    np.testing.assert_array_equal(eps_below, [base.eps_r, pavement.eps_r])
    np.testing.assert_array_equal(sigma_above, [asphalt.sigma_s_per_m, base.sigma_s_per_m])
    assert 0.06 <= asphalt.thickness_m <= 0.1 and 5 <= asphalt.eps_r <= 6
    assert base.thickness_m == 0.25 and 7 <= base.eps_r <= 8 and pavement.eps_r == 9.0
    interfaces = pavement.interfaces()
    assert np.all(interfaces.reflection < 0)  # each layer is slower than the one above
    np.testing.assert_allclose(
        interfaces.two_way_time_ns,
        np.cumsum([asphalt.two_way_time_ns, base.two_way_time_ns]),
    )
    assert asphalt.two_way_time_ns == pytest.approx(2 * 0.08 * np.sqrt(5.5) / C0_M_PER_NS)


def test_interfaces_of_a_homogeneous_medium_are_empty() -> None:
    interfaces = DEFAULT_MEDIA["dry_sand"].interfaces()
    assert all(a.shape == (0,) and a.dtype == np.float64 for a in interfaces)


def test_layer_velocity() -> None:
    assert Layer("a", 0.1, 4.0, 0.0).velocity_m_per_ns == pytest.approx(C0_M_PER_NS / 2)


def test_surface_models_are_sane() -> None:
    assert set(SURFACE_MODELS) == set(Surface)
    for model in SURFACE_MODELS.values():
        assert 0.0 < model.coherent_loss <= 1.0
        assert -1.0 <= model.ground_reflection <= 1.0
        assert model.roughness_std_m >= 0.0 and 0.0 <= model.shallow_clutter <= 1.0
    smooth, rough = SURFACE_MODELS[Surface.SMOOTH], SURFACE_MODELS[Surface.ROUGH]
    water, grass = SURFACE_MODELS[Surface.WATER], SURFACE_MODELS[Surface.GRASS]
    assert smooth == SurfaceModel(0.0, 0.0, 1.0, 0.0)
    assert rough.roughness_std_m == 0.02 and rough.coherent_loss < 1.0
    assert water.ground_reflection == pytest.approx(-0.6, abs=0.05) and water.coherent_loss < 1
    assert grass.shallow_clutter > 0 and rough.coherent_loss < grass.coherent_loss < 1.0
    assert DEFAULT_MEDIA["peplinski_soil"].surface_model is rough
    with pytest.raises(ValueError, match="coherent_loss"):
        SurfaceModel(0.0, 0.0, 0.0, 0.0)


def test_roughness_coherent_loss() -> None:
    k0 = 2 * np.pi * 500e6 / 299792458.0
    assert roughness_coherent_loss(0.02, 500e6) == pytest.approx(np.exp(-((2 * k0 * 0.02) ** 2)))
    assert roughness_coherent_loss(0.0, 500e6) == 1.0
    assert roughness_coherent_loss(0.02, 500e6, ground_eps_r=1.0) == 1.0  # no contrast
    loss = roughness_coherent_loss(np.array([0.01, 0.02, 0.04]), 500e6)
    assert np.all(np.diff(loss) < 0)


def test_doctests() -> None:
    assert doctest.testmod(scancloud.medium).failed == 0


def test_depth_from_host_depth_through_layers() -> None:
    from scancloud.medium import DEFAULT_MEDIA, Layer, Medium

    m = Medium("x", 9.0, 0.0, 0.0, layers=(Layer("a", 0.1, 4.0, 0.0), Layer("b", 0.2, 6.25, 0.0)))
    v = m.velocity_m_per_ns
    t_a, t_b = m.layers[0].two_way_time_ns, m.layers[1].two_way_time_ns
    # a reflector inside the first layer, at its bottom, inside the second, in the host
    for t, true in [
        (0.5 * t_a, 0.05),
        (t_a, 0.1),
        (t_a + 0.5 * t_b, 0.2),
        (t_a + t_b + 2 * 0.4 / v, 0.7),
    ]:
        assert m.depth_from_host_depth(v * t / 2) == pytest.approx(true, rel=1e-12)
    arr = m.depth_from_host_depth(np.array([v * t_a / 2, 0.0]))
    np.testing.assert_allclose(arr, [0.1, 0.0], atol=1e-12)
    # a homogeneous medium leaves depths as they are
    assert DEFAULT_MEDIA["dry_sand"].depth_from_host_depth(0.37) == 0.37
