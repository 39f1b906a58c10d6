"""The frontier survey's paths over given scenes (training data for the adaptive cart's clouds)."""

from __future__ import annotations

import numpy as np
import pytest

from scancloud.adaptive_paths import frontier_path
from scancloud.env import EnvConfig, SurveyEnv
from scancloud.shapes import random_scene


def test_a_frontier_path_lies_in_the_area_along_its_headings() -> None:
    scene = random_scene(np.random.default_rng(4), medium="dry_sand")
    path = frontier_path(scene, 60, np.random.default_rng(1))
    a = scene.area
    assert len(path) > 60  # several A-scans a step
    assert (path.x_m >= a.x_min_m - 1e-9).all() and (path.x_m <= a.x_max_m + 1e-9).all()
    assert (path.y_m >= a.y_min_m - 1e-9).all() and (path.y_m <= a.y_max_m + 1e-9).all()
    # consecutive A-scans of one move lie 5 cm apart along its heading
    step = np.hypot(np.diff(path.x_m), np.diff(path.y_m))
    same_move = np.isclose(step, 0.05, atol=1e-6) & (np.diff(path.heading_rad) == 0)
    assert same_move.mean() > 0.5
    h = path.heading_rad[1:][same_move]
    np.testing.assert_allclose(np.diff(path.x_m)[same_move], 0.05 * np.cos(h), atol=1e-6)
    np.testing.assert_allclose(np.diff(path.y_m)[same_move], 0.05 * np.sin(h), atol=1e-6)
    # survey lines along x, several of them; the transits between them along y record nothing
    assert np.isclose(np.abs(np.cos(path.heading_rad)), 1.0).all()
    assert np.unique(np.round(path.y_m, 6)).size > 1


def test_frontier_paths_are_seeded_and_refuse_no_steps() -> None:
    scene = random_scene(np.random.default_rng(2), medium="wet_sand")
    a = frontier_path(scene, 15, np.random.default_rng(3))
    b = frontier_path(scene, 15, np.random.default_rng(3))
    np.testing.assert_array_equal(a.x_m, b.x_m)
    np.testing.assert_array_equal(a.heading_rad, b.heading_rad)
    longer = frontier_path(scene, 30, np.random.default_rng(3))
    np.testing.assert_array_equal(longer.x_m[: len(a)], a.x_m)  # the same survey, further on
    with pytest.raises(ValueError, match="steps"):
        frontier_path(scene, 0, np.random.default_rng(0))


def test_the_environment_takes_a_scene_of_ones_own() -> None:
    scene = random_scene(np.random.default_rng(9), medium="pavement")
    env = SurveyEnv(EnvConfig(max_steps=3))
    _, info = env.reset(seed=0, options={"scene": scene})
    assert env.scene is scene and info["scene_seed"] == -1 and info["medium"] == "pavement"
    with pytest.raises(TypeError, match="must be a Scene"):
        env.reset(seed=0, options={"scene": "dry_sand"})
