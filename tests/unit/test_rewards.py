"""Tests of scancloud.rewards: Algorithm 1's reward sequence and its one-step tracker."""

import math

import numpy as np
import pytest

from scancloud.rewards import RewardTracker, RewardWeights, combine_rewards


def test_combine_rewards_hand_sequence() -> None:
    w = RewardWeights(w_amp=2.0, w_sc=3.0, w_roi=5.0, interval=2)
    r_amp = [0.1, 0.2, 0.3, 0.4, 0.5]
    analysed = [False, True, False, False, True]
    # NaN on ordinary steps is ignored
    r_sc = [math.nan, 0.6, math.nan, math.nan, 0.9]
    r_roi = [math.nan, 0.7, math.nan, math.nan, 0.8]
    reward, carried = combine_rewards(r_amp, analysed, r_sc, r_roi, w, carried=0.25)
    expected = [
        2 * 0.1 + 0.25,  # before any analysis: the carried C
        2 * 0.2 + 3 * 0.6 + 5 * 0.7,
        2 * 0.3 + 0.6,  # C = r_sc of step 1
        2 * 0.4 + 0.6,
        2 * 0.5 + 3 * 0.9 + 5 * 0.8,
    ]
    assert reward.dtype == np.float64
    assert reward.shape == (5,)
    np.testing.assert_allclose(reward, expected, rtol=0, atol=1e-12)
    assert carried == pytest.approx(0.9, abs=0)


def test_combine_rewards_c_is_strictly_before() -> None:
    # two analysed steps in a row: the second gets its own periodic reward, not C
    w = RewardWeights(w_amp=1.0, w_sc=1.0, w_roi=0.0)
    reward, carried = combine_rewards(
        [0.0, 0.0, 0.0, 0.0], [True, True, False, False], [0.3, 0.7, 0.0, 0.0], [9, 9, 9, 9], w
    )
    np.testing.assert_allclose(reward, [0.3, 0.7, 0.7, 0.7], atol=1e-12)
    assert carried == pytest.approx(0.7)


def test_combine_rewards_without_analysis_keeps_carried() -> None:
    w = RewardWeights(w_amp=0.5)
    reward, carried = combine_rewards([1.0, 2.0, 4.0], [False] * 3, [0.9] * 3, [0.9] * 3, w, 0.4)
    np.testing.assert_allclose(reward, [0.9, 1.4, 2.4], atol=1e-12)
    assert carried == pytest.approx(0.4)


def test_combine_rewards_last_step_analysed_sets_carried() -> None:
    w = RewardWeights()
    _, carried = combine_rewards([0.0, 0.0], [False, True], [0.0, 0.35], [0.0, 0.0], w, 0.1)
    assert carried == pytest.approx(0.35)


def test_combine_rewards_empty_sequence() -> None:
    reward, carried = combine_rewards([], [], [], [], RewardWeights(), 0.3)
    assert reward.shape == (0,)
    assert carried == pytest.approx(0.3)


@pytest.mark.parametrize(
    "args",
    [
        ([0.1, 0.2], [True], [0.1, 0.2], [0.1, 0.2]),
        ([0.1, 0.2], [True, False], [0.1], [0.1, 0.2]),
        ([0.1, 0.2], [True, False], [0.1, 0.2], [0.1, 0.2, 0.3]),
        ([[0.1, 0.2]], [[True, False]], [[0.1, 0.2]], [[0.1, 0.2]]),
        (0.1, True, 0.1, 0.1),
    ],
)
def test_combine_rewards_shape_errors(args: tuple) -> None:
    with pytest.raises(ValueError, match="1-D of one length"):
        combine_rewards(*args, RewardWeights())


@pytest.mark.parametrize("interval", [0, -1])
def test_weights_interval_validation(interval: int) -> None:
    with pytest.raises(ValueError, match="interval"):
        RewardWeights(interval=interval)


def test_weights_interval_one_is_valid() -> None:
    assert RewardWeights(interval=1).interval == 1


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_tracker_matches_combine_rewards(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 60
    w = RewardWeights(
        w_amp=float(rng.uniform(0.1, 2)),
        w_sc=float(rng.uniform(0.1, 2)),
        w_roi=float(rng.uniform(0.1, 2)),
        interval=int(rng.integers(1, 8)),
    )
    r_amp = rng.uniform(0, 1, n)
    analysed = rng.random(n) < 0.3
    r_sc = np.where(analysed, rng.uniform(0, 1, n), np.nan)
    r_roi = np.where(analysed, rng.uniform(0, 1, n), np.nan)
    expected, carried = combine_rewards(r_amp, analysed, r_sc, r_roi, w)
    tracker = RewardTracker(w)
    got = [
        tracker.step(a, s, r) if done else tracker.step(a)
        for a, done, s, r in zip(r_amp, analysed, r_sc, r_roi, strict=True)
    ]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert tracker.carried == pytest.approx(carried, abs=1e-15)
    # the same sequence split in two chunks, chaining ``carried``
    first, c1 = combine_rewards(r_amp[:25], analysed[:25], r_sc[:25], r_roi[:25], w)
    second, c2 = combine_rewards(r_amp[25:], analysed[25:], r_sc[25:], r_roi[25:], w, c1)
    np.testing.assert_allclose(np.concatenate([first, second]), expected, atol=1e-12)
    assert c2 == pytest.approx(carried)


def test_tracker_step_returns_float_and_updates_carried() -> None:
    tracker = RewardTracker(RewardWeights(w_amp=1.0, w_sc=2.0, w_roi=4.0))
    assert tracker.carried == 0.0
    r0 = tracker.step(0.5)
    assert isinstance(r0, float)
    assert r0 == pytest.approx(0.5)
    assert tracker.step(0.5, 0.25, 0.125) == pytest.approx(0.5 + 0.5 + 0.5)
    assert tracker.carried == pytest.approx(0.25)
    assert tracker.step(0.0) == pytest.approx(0.25)


@pytest.mark.parametrize("interval", [1, 2, 3, 5])
def test_tracker_due_every_interval_steps(interval: int) -> None:
    tracker = RewardTracker(RewardWeights(interval=interval))
    due = []
    for _ in range(4 * interval):
        is_due = tracker.due
        due.append(is_due)
        if is_due:
            tracker.step(0.1, 0.5, 0.5)
        else:
            tracker.step(0.1)
    expected = [(i + 1) % interval == 0 for i in range(4 * interval)]
    assert due == expected


def test_tracker_due_counts_since_last_analysis() -> None:
    tracker = RewardTracker(RewardWeights(interval=3))
    tracker.step(0.0)
    assert not tracker.due
    tracker.step(0.0, 0.5, 0.5)  # an early analysis restarts the count
    assert tracker.since_analysis == 0
    assert not tracker.due
    tracker.step(0.0)
    assert not tracker.due
    tracker.step(0.0)
    assert tracker.due
    tracker.step(0.0)  # skipping a due analysis: still due
    assert tracker.due


def test_tracker_default_weights() -> None:
    tracker = RewardTracker()
    assert tracker.weights == RewardWeights()
    assert tracker.weights.interval == 25


def test_tracker_r_sc_without_r_roi_raises() -> None:
    tracker = RewardTracker()
    with pytest.raises(ValueError, match="r_sc and r_roi"):
        tracker.step(0.1, 0.5)
    # the failed step changed nothing
    assert tracker.carried == 0.0
    assert tracker.since_analysis == 0
