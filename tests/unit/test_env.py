"""The adaptive-survey environment, its observation and the baseline survey policies."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from scancloud.env import (
    ENV_ID,
    TEST_SEED_STRIDE,
    EnvConfig,
    SurveyEnv,
    decode_action,
    draw_scene_seed,
    encode_action,
    move,
    object_plan_box,
    plan_iou,
)
from scancloud.labels import SHAPES
from scancloud.observation import (
    ObservationConfig,
    amplitude_level,
    build_observation,
    observation_bounds,
    observation_layout,
    observation_size,
)
from scancloud.rewards import RewardWeights
from scancloud.scene import Area, Box, ObjectMaterial, Pipe, Sphere
from scancloud.survey_policies import LawnmowerPolicy, RandomWalkPolicy, lawnmower_waypoints

AREA = Area(0.0, 4.0, 0.0, 4.0)


@pytest.fixture(scope="module")
def env() -> SurveyEnv:
    return SurveyEnv(EnvConfig(max_steps=40))


def test_check_env_passes(env: SurveyEnv) -> None:
    check_env(env, skip_render_check=True)


def test_registered_id_makes_the_env() -> None:
    made = gym.make(ENV_ID, config=EnvConfig(max_steps=5))
    obs, info = made.reset(seed=1)
    assert made.observation_space.contains(obs)
    assert info["ascans"] == 0
    made.close()


def test_seeded_episodes_reproduce(env: SurveyEnv) -> None:
    def run() -> tuple[list[float], np.ndarray]:
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(3)
        rewards = []
        for _ in range(12):
            obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
            rewards.append(r)
            if term or trunc:
                break
        return rewards, obs

    (r1, o1), (r2, o2) = run(), run()
    assert r1 == r2
    np.testing.assert_array_equal(o1, o2)


def test_splits_never_share_scene_seeds() -> None:
    rng = np.random.default_rng(0)
    train = [draw_scene_seed(rng, "train") for _ in range(2000)]
    test = [draw_scene_seed(rng, "test") for _ in range(2000)]
    assert all(s % TEST_SEED_STRIDE for s in train)
    assert all(s % TEST_SEED_STRIDE == 0 for s in test)


def test_test_split_env_draws_held_out_seeds() -> None:
    held = SurveyEnv(EnvConfig(split="test", max_steps=2))
    for seed in range(5):
        _, info = held.reset(seed=seed)
        assert info["scene_seed"] % TEST_SEED_STRIDE == 0


def test_move_is_clipped_into_the_area() -> None:
    assert move(AREA, (1.0, 1.0), 0.0, 0.5) == pytest.approx((1.5, 1.0))
    assert move(AREA, (3.8, 1.0), 0.0, 0.5) == pytest.approx((4.0, 1.0))
    assert move(AREA, (1.0, 0.1), -0.5 * math.pi, 1.0) == pytest.approx((1.0, 0.0))
    # oblique into an edge: the cart slides along it (a policy heading there is not stuck)
    x, y = move(AREA, (3.9, 3.0), math.pi / 4, 2.0)
    assert (x, y) == pytest.approx((4.0, 4.0))
    x, y = move(AREA, (2.0, 0.0), -0.1 * math.pi, 0.5)
    assert (x, y) == pytest.approx((2.0 + 0.5 * math.cos(0.1 * math.pi), 0.0))
    # straight out of the area: no move at all
    assert move(AREA, (2.0, 0.0), -0.5 * math.pi, 0.5) == pytest.approx((2.0, 0.0))


def test_decode_inverts_encode() -> None:
    cfg = EnvConfig()
    for heading, speed, stacks in [(0.0, 0.1, 1), (2.0, 0.3, 4), (-1.0, 0.5, 8)]:
        h, v, b = decode_action(encode_action(heading, speed, stacks, cfg), cfg)
        assert h == pytest.approx(heading, abs=1e-6)
        assert v == pytest.approx(speed, abs=1e-6)
        assert b == stacks
    assert decode_action([5.0, -5.0, 5.0], cfg) == (math.pi, 0.1, cfg.max_stacks)


def test_step_records_ascans_along_the_move(env: SurveyEnv) -> None:
    env.reset(seed=2)
    start = env.xy
    cfg = env.cfg
    # full speed for one second along x towards the middle: a survey line, 0.5 m at 0.05 m
    # spacing is 10 A-scans
    heading = 0.0 if start[0] < 2.0 else math.pi
    _, _, _, _, info = env.step(encode_action(heading, 0.5, 3, cfg))
    assert info["ascans"] == 10
    assert info["distance_m"] == pytest.approx(0.5)
    assert math.dist(start, env.xy) == pytest.approx(0.5)
    np.testing.assert_allclose(env.trace_positions()[-1], env.xy)
    cost = cfg.battery.per_m * 0.5 + cfg.battery.per_shot * 10 * 3
    assert info["battery"] == pytest.approx(1.0 - cost)


@pytest.mark.parametrize("record_transit", [False, True])
def test_transit_across_the_lines_records_nothing_unless_asked(record_transit: bool) -> None:
    env = SurveyEnv(EnvConfig(record_transit=record_transit))
    env.reset(seed=3, options={"scene_seed": 12})
    env.xy = (2.0, 2.0)
    # along y, then 30 degrees off x (beyond the 10 degree tolerance), then 5 degrees off x
    moves = [(0.5 * math.pi, 0.5), (math.radians(30), 0.4), (math.pi + math.radians(5), 0.3)]
    battery, ascans = 1.0, 0
    for heading, speed in moves:
        _, _, _, _, info = env.step(encode_action(heading, speed, 2, env.cfg))
        recorded = record_transit or heading == moves[-1][0]
        n = round(speed / env.cfg.trace_spacing_m) if recorded else 0
        assert info["ascans"] - ascans == n
        ascans = info["ascans"]
        battery -= env.cfg.battery.cost(speed, n, 2)  # the distance is paid either way
        assert info["battery"] == pytest.approx(battery)
        if not recorded:
            assert info["r_amp"] == 0.0 and env.latest.shape == (0, 2)
    assert info["distance_m"] == pytest.approx(1.2)
    assert len(env.cloud()[0]) <= ascans
    with pytest.raises(ValueError, match="line_tolerance_deg"):
        EnvConfig(line_tolerance_deg=90.0)


def test_rewards_follow_algorithm_1() -> None:
    weights = RewardWeights(w_amp=2.0, w_sc=1.0, w_roi=0.5, interval=3)
    env = SurveyEnv(EnvConfig(weights=weights, max_steps=9, confidence_stop=2.0))
    env.reset(seed=4, options={"scene_seed": 11})
    policy = LawnmowerPolicy()
    policy.reset(env)
    carried = 0.0
    for step in range(1, 10):
        _, reward, _, _, info = env.step(policy.act(env))
        if step % 3 == 0:
            assert info["analysed"]
            r_sc = 0.0 if env.predicted == "none" else env.r_sc
            expected = 2.0 * info["r_amp"] + r_sc + 0.5 * env.r_roi
            carried = r_sc
        else:
            assert not info["analysed"]
            expected = 2.0 * info["r_amp"] + carried
        expected -= env.cfg.edge_penalty * info["edge_share"]
        assert reward == pytest.approx(expected)


def test_confident_classification_ends_the_episode() -> None:
    # an object scene surveyed until an analysis names an object with any confidence
    env = SurveyEnv(EnvConfig(confidence_stop=0.0, max_steps=200))
    env.reset(seed=0, options={"scene_seed": 12})
    assert env.scene is not None and env.scene.objects
    policy = LawnmowerPolicy()
    policy.reset(env)
    for _ in range(200):
        _, _, term, trunc, info = env.step(policy.act(env))
        if term or trunc:
            break
    assert term and not trunc
    assert info["analysed"] and info["predicted"] != "none"


def test_finish_bonus_is_paid_on_the_early_end() -> None:
    def last_reward(bonus: float) -> float:
        env = SurveyEnv(EnvConfig(confidence_stop=0.0, finish_bonus=bonus, max_steps=200))
        env.reset(seed=0, options={"scene_seed": 12})
        policy = LawnmowerPolicy()
        policy.reset(env)
        while True:
            _, reward, term, trunc, _ = env.step(policy.act(env))
            if term or trunc:
                return reward

    assert last_reward(7.0) - last_reward(0.0) == pytest.approx(7.0)


def test_bad_action_is_refused(env: SurveyEnv) -> None:
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3 finite numbers"):
        env.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="3 finite numbers"):
        env.step(np.zeros(2))


def test_object_plan_box_and_iou() -> None:
    sphere = Sphere((1.0, 2.0, 0.5), 0.2, ObjectMaterial.PEC)
    assert object_plan_box((sphere,)) == pytest.approx((0.8, 1.8, 1.2, 2.2))
    pipe = Pipe((0.0, 1.0, 0.5), (2.0, 1.0, 0.5), 0.1, ObjectMaterial.PVC)
    assert object_plan_box((pipe,)) == pytest.approx((-0.1, 0.9, 2.1, 1.1))
    box = Box((2.0, 2.0, 0.5), (2.0, 1.0, 0.2), math.pi / 2, ObjectMaterial.CONCRETE)
    assert object_plan_box((box,)) == pytest.approx((1.5, 1.0, 2.5, 3.0))
    assert object_plan_box(()) is None
    assert plan_iou((0, 0, 1, 1), (0, 0, 1, 1)) == 1.0
    assert plan_iou((0, 0, 1, 1), (2, 2, 3, 3)) == 0.0
    assert plan_iou(None, (0, 0, 1, 1)) == 0.0


# --- observation -------------------------------------------------------------------------


def test_amplitude_level_is_a_clipped_log_scale() -> None:
    np.testing.assert_allclose(
        amplitude_level([1e-6, 1e-4, 1e-3, 1e-2, 1.0, 10.0]), [0, 0, 0.25, 0.5, 1, 1]
    )


def test_observation_layout_tiles_the_vector() -> None:
    cfg = ObservationConfig(envelope_bins=4, map_cells=3)
    lay = observation_layout(cfg)
    covered = np.zeros(observation_size(cfg), int)
    for s in lay.values():
        covered[s] += 1
    assert (covered == 1).all()
    assert observation_size(cfg) == 7 + 4 + 9 + 9 + len(SHAPES) + 2


def test_observation_maps_and_envelope_exact() -> None:
    cfg = ObservationConfig(envelope_bins=4, max_depth_m=2.0, map_cells=2, coverage_traces=4)
    lay = observation_layout(cfg)
    traces = [(0.5, 0.5), (0.6, 0.5), (3.0, 0.5), (3.0, 3.0), (3.1, 3.0), (3.2, 3.0)]
    points = [(0.5, 0.5, 1e-2), (0.6, 0.5, 1e-3), (3.0, 3.0, 1.0)]
    latest = [(0.1, 1e-2), (1.9, 1e-3), (5.0, 1.0)]  # the last is deeper than max_depth
    probs = np.eye(len(SHAPES))[2]
    obs = build_observation(
        cfg,
        AREA,
        (4.0, 0.0),
        math.pi / 2,
        0.25,
        0.5,
        0.1,
        traces,
        points,
        latest,
        probs,
        0.8,
        0.3,
    )
    np.testing.assert_allclose(obs[lay["cart"]], [1, -1, 0, 1, 0.25, 0.5, 0.1], atol=1e-7)
    # cells in row-major order of (y, x): (0,0) (0,1) (1,0) (1,1)
    np.testing.assert_allclose(obs[lay["coverage"]], [0.5, 0.25, 0, 0.75])
    np.testing.assert_allclose(obs[lay["map_amplitude"]], [0.5, 0, 0, 1])
    np.testing.assert_allclose(obs[lay["envelope"]], [0.5, 0, 0, 1])
    np.testing.assert_array_equal(obs[lay["probabilities"]], probs)
    assert obs[lay["r_sc"]][0] == pytest.approx(0.8)
    assert obs[lay["r_roi"]][0] == pytest.approx(0.3)
    low, high = observation_bounds(cfg)
    assert np.all(obs >= low) and np.all(obs <= high)


def test_observation_before_any_point_is_zero_but_the_cart() -> None:
    cfg = ObservationConfig()
    obs = build_observation(cfg, AREA, (2, 2), 0.0, 1.0, 0.0, 0.0, [], [], [], None, 0, 0)
    lay = observation_layout(cfg)
    assert obs[lay["cart"].stop :].sum() == 0


def test_observation_rejects_wrong_probabilities() -> None:
    with pytest.raises(ValueError, match="probabilities must have shape"):
        build_observation(
            ObservationConfig(), AREA, (2, 2), 0.0, 1.0, 0.0, 0.0, [], [], [], [0.5, 0.5], 0, 0
        )


# --- baseline policies ------------------------------------------------------------------


def test_lawnmower_waypoints_cover_the_area_from_the_nearest_corner(env: SurveyEnv) -> None:
    env.reset(seed=0)
    env.xy = (3.9, 0.1)
    pts = lawnmower_waypoints(env, 0.25)
    assert len(pts) == 2 * 17
    assert pts[0] == (4.0, 0.0) and pts[1] == (0.0, 0.0) and pts[2] == (0.0, 0.25)
    assert pts[-1][1] == pytest.approx(4.0)


def test_lawnmower_policy_drives_the_lines(env: SurveyEnv) -> None:
    env.reset(seed=5)
    policy = LawnmowerPolicy()
    policy.reset(env)
    for _ in range(30):
        env.step(policy.act(env))
    ys = env.trace_positions()[:, 1]
    # after the first line end it runs along lines at 0.25 m spacing
    assert np.isin(np.round(ys[-50:], 6), np.round(np.arange(17) * 0.25, 6)).mean() > 0.8


def test_random_walk_policy_is_seeded(env: SurveyEnv) -> None:
    env.reset(seed=1)
    a = [RandomWalkPolicy(seed=3).act(env) for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    assert env.action_space.contains(a[0])


def test_doctests() -> None:
    import doctest

    import scancloud.env
    import scancloud.observation

    assert doctest.testmod(scancloud.env).failed == 0
    assert doctest.testmod(scancloud.observation).failed == 0


def test_a_move_cut_by_the_edge_is_penalised(env: SurveyEnv) -> None:
    env.reset(seed=0)
    env.xy, cfg = (3.8, 2.0), env.cfg
    _, reward, _, _, info = env.step(encode_action(0.0, 0.5, 1, cfg))  # 0.2 of 0.5 m possible
    assert env.xy == pytest.approx((4.0, 2.0))
    assert info["edge_share"] == pytest.approx(0.6)
    assert reward == pytest.approx(info["r_amp"] - cfg.edge_penalty * 0.6)


def _lawnmower_rewards(
    scene_seed: int, truth: bool, bonus: float = 10.0
) -> tuple[list[float], list[dict], bool]:
    env = SurveyEnv(EnvConfig(confidence_stop=0.0, truth_reward=truth, finish_bonus=bonus))
    env.reset(seed=0, options={"scene_seed": scene_seed})
    policy = LawnmowerPolicy()
    policy.reset(env)
    rewards, infos = [], []
    while True:
        _, reward, term, trunc, info = env.step(policy.act(env))
        rewards.append(reward)
        infos.append(info)
        if term or trunc:
            return rewards, infos, term


def test_truth_reward_signs_the_confidence_by_the_ground_truth() -> None:
    seen = set()
    # scenes that show the four cases with the shipped classifier (1: its first analysis is
    # right and the episode settles on a wrong class; 2: settles right; 47: a wrong first
    # analysis, the only one among scenes 1 to 50); should the classifier change and a case go
    # missing, the assertion below names what was seen, and a scan of range(1, 60) finds others
    for scene_seed in (1, 2, 47):
        plain, infos, settled = _lawnmower_rewards(scene_seed, truth=False)
        signed, _, _ = _lawnmower_rewards(scene_seed, truth=True)
        first = next(k for k, info in enumerate(infos) if info["analysed"])
        np.testing.assert_allclose(signed[:first], plain[:first])  # no analysis yet: the same
        info = infos[first]
        if info["predicted"] in (info["label"], "none"):
            assert signed[first] == pytest.approx(plain[first])
            seen.add("right")
        else:  # a wrong class costs its confidence instead of paying it (w_sc = 1)
            assert signed[first] - plain[first] == pytest.approx(-2.0 * info["confidence"])
            seen.add("wrong")
        if settled:  # the early end pays the bonus on the right class, costs it on a wrong one
            no_bonus, _, _ = _lawnmower_rewards(scene_seed, truth=True, bonus=0.0)
            right = infos[-1]["class_correct"]
            assert signed[-1] - no_bonus[-1] == pytest.approx(10.0 if right else -10.0)
            seen.add(f"settled {'right' if right else 'wrong'}")
        if {"right", "wrong", "settled right", "settled wrong"} <= seen:
            break
    assert {"right", "wrong", "settled right", "settled wrong"} <= seen, seen


class _Counting:
    """A classifier that counts its calls (and passes them on)."""

    def __init__(self, inner: object) -> None:
        self.inner, self.calls = inner, 0

    def predict(self, signature: np.ndarray, scalars: np.ndarray | None = None) -> object:
        self.calls += 1
        return self.inner.predict(signature, scalars)


def test_an_unchanged_cloud_is_not_analysed_again(env: SurveyEnv) -> None:
    def run(memo: bool) -> tuple[list, int]:
        clf = _Counting(env.classifier)
        e = SurveyEnv(EnvConfig(max_steps=120), classifier=clf, analysis=env.analysis)
        obs, _ = e.reset(seed=5, options={"scene_seed": 3})
        rng = np.random.default_rng(8)
        out = []
        for _ in range(120):
            if not memo:
                e.analysed_points = -1  # forget the last analysis: every one is computed
            obs, r, term, trunc, info = e.step(rng.uniform(-1, 1, 3).astype(np.float32))
            out.append((obs, r, info, e.r_roi, e.probabilities))
            if term or trunc:
                break
        return out, clf.calls

    fast, fast_calls = run(memo=True)
    full, full_calls = run(memo=False)
    np.testing.assert_equal(fast, full)  # the same episode, step for step (NaN equal to NaN)
    assert 0 < fast_calls < full_calls  # a random walk crosses empty ground: clouds unchanged


class _AlwaysPipe:
    """A classifier that names every cloud a pipe, confidently (analysis itself unchanged)."""

    def __init__(self, inner: object) -> None:
        self.inner = inner

    def predict(self, signature: np.ndarray, scalars: np.ndarray | None = None) -> object:
        return dataclasses.replace(
            self.inner.predict(signature, scalars), label="pipe", confidence=0.99
        )


def test_only_analyses_of_a_grown_cloud_confirm_the_class(env: SurveyEnv) -> None:
    e = SurveyEnv(
        EnvConfig(confidence_stop=0.5, confirmations=2, weights=RewardWeights(interval=1)),
        classifier=_AlwaysPipe(env.classifier),
        analysis=env.analysis,
    )
    e.reset(seed=0, options={"scene_seed": 12})  # a sphere near (1.38, 1.36)
    e.xy = (0.6, 1.36)
    ended, sizes = [], []
    for heading in (0.0, math.pi / 2, -math.pi / 2, 0.0):  # line, transit there and back, line
        _, _, term, _, info = e.step(encode_action(heading, 0.5, 1, e.cfg))
        assert info["analysed"] and info["predicted"] == "pipe"
        ended.append(term)
        sizes.append(e.points.size)
    assert sizes[0] > 0 and sizes[1] == sizes[2] == sizes[0] < sizes[3]
    # the transits' analyses repeat the first line's cloud: no confirmation until it grows
    assert ended == [False, False, False, True]
    assert e.analyses == [("pipe", 0.99), ("pipe", 0.99)]
