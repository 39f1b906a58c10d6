"""The frontier survey: its choice of cell on tiny maps, and its lawnmower lines in the env."""

from __future__ import annotations

import math

import numpy as np

from scancloud.env import EnvConfig, SurveyEnv, decode_action
from scancloud.observation import ObservationConfig, observation_layout, observation_size
from scancloud.survey_policies import FrontierPolicy, frontier_target

CFG = ObservationConfig(map_cells=4)
LAY = observation_layout(CFG)


def observation(x: float, y: float, coverage=None, level=None) -> np.ndarray:
    obs = np.zeros(observation_size(CFG), np.float32)
    obs[LAY["cart"].start : LAY["cart"].start + 4] = [x, y, 1.0, 0.0]
    if coverage is not None:
        obs[LAY["coverage"]] = np.asarray(coverage, np.float32).ravel()
    if level is not None:
        obs[LAY["map_amplitude"]] = np.asarray(level, np.float32).ravel()
    return obs


def test_nothing_seen_heads_for_the_nearest_cell() -> None:
    assert frontier_target(observation(-0.9, -0.9), CFG) == (-0.75, -0.75)
    assert frontier_target(observation(0.6, -0.1), CFG) == (0.75, -0.25)


def test_an_echo_draws_the_survey_to_its_uncovered_neighbours() -> None:
    coverage = np.zeros((4, 4))
    level = np.zeros((4, 4))
    coverage[0, :] = 1.0  # the first row (y = -0.75) was surveyed
    level[0, :] = 0.2  # clutter
    level[0, 3] = 0.9  # an echo under the cell at x = 0.75
    # the cart sits at the row's left end: the empty cell above it is nearest, but the cells
    # beside the echo come first
    assert frontier_target(observation(-0.9, -0.75, coverage, level), CFG) in {
        (0.25, -0.25),
        (0.75, -0.25),
    }
    # without the echo, the nearest uncovered cell
    level[0, 3] = 0.2
    assert frontier_target(observation(-0.9, -0.75, coverage, level), CFG) == (-0.75, -0.25)


def test_covered_cells_are_never_chosen_while_others_remain() -> None:
    coverage = np.ones((4, 4))
    coverage[3, 0] = 0.0
    assert frontier_target(observation(0.9, -0.9, coverage), CFG) == (-0.75, 0.75)


def test_the_frontier_survey_drives_lawnmower_lines() -> None:
    env = SurveyEnv(EnvConfig(split="test"))
    policy = FrontierPolicy()
    obs, _ = env.reset(seed=0, options={"scene_seed": 5})
    policy.reset(env)
    headings = []
    along_x_y = []
    for _ in range(60):
        action = policy.act(env, obs)
        heading, _, stacks = decode_action(action, env.cfg)
        before = env.xy
        obs, _, terminated, truncated, _ = env.step(action)
        headings.append(heading)
        if abs(math.sin(heading)) < 1e-6 and math.dist(before, env.xy) > 0:
            along_x_y.append(env.xy[1])
        assert stacks == 1
        if terminated or truncated:
            break
    # every move is along x or along y
    assert all(min(abs(math.sin(h)), abs(math.cos(h))) < 1e-6 for h in headings)
    # the moves along x lie on the 0.25 m lines (line centres at 0.125 + k 0.25, within 5 cm)
    offsets = (np.asarray(along_x_y) - 0.125) / 0.25
    assert len(offsets) > 20 and np.all(np.abs(offsets - np.round(offsets)) * 0.25 <= 0.05 + 1e-9)
