"""The reproduction's pieces on tiny exact inputs: settling step, sweep media, report."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from scancloud.medium import HETEROGENEOUS_SOIL, MEDIUM_REF_FREQ_HZ
from scancloud.reproduction import paper
from scancloud.reproduction.convergence import settling_step
from scancloud.reproduction.detection import sweep_medium
from scancloud.reproduction.protocol import FULL, QUICK, Protocol
from scancloud.reproduction.report import results_markdown
from scancloud.reproduction.reward_choices import REWARD_CHOICES, weights_for
from scancloud.rewards import RewardWeights


def test_a_step_curve_settles_at_its_step() -> None:
    assert settling_step([10, 20, 30, 40, 50], [0, 0, 5, 5, 5], window=1) == (30, True)


def test_smoothing_delays_the_settling_by_the_window() -> None:
    # trailing mean of 2: 0, 0, 2.5, 5, 5 -> settles where the mean reaches 5
    assert settling_step([1, 2, 3, 4, 5, 6], [0, 0, 5, 5, 5, 5], window=2) == (4, True)


def test_a_flat_curve_settles_at_once_and_a_late_jump_is_a_lower_bound() -> None:
    assert settling_step([1, 2, 3], [2.0, 2.0, 2.0]) == (1, True)
    step, settled = settling_step([1, 2, 3, 4], [0, 0, 0, 9], window=1)
    assert (step, settled) == (4, False)


def test_the_band_is_a_share_of_the_range() -> None:
    steps = np.arange(1, 7)
    # final value 10, range 10: a wide band (0.5) accepts 6, a narrow one (0.1) does not
    curve = [0, 6, 10, 10, 10, 10]
    assert settling_step(steps, curve, band_share=0.5, window=1) == (2, True)
    assert settling_step(steps, curve, band_share=0.1, window=1) == (3, True)


def test_settling_rejects_bad_curves() -> None:
    with pytest.raises(ValueError):
        settling_step([], [])
    with pytest.raises(ValueError):
        settling_step([1, 2], [1.0])


def test_sweep_media_follow_the_peplinski_model() -> None:
    base = sweep_medium(HETEROGENEOUS_SOIL.bulk_density_g_cm3, 0.1)
    eps, sigma = HETEROGENEOUS_SOIL.effective(MEDIUM_REF_FREQ_HZ)
    assert (base.eps_r, base.sigma_s_per_m) == pytest.approx((eps, sigma))  # 5-15 %, as shipped
    wet = [sweep_medium(1.6, w) for w in (0.05, 0.15, 0.3)]
    assert all(a.eps_r < b.eps_r for a, b in itertools.pairwise(wet))
    assert all(a.sigma_s_per_m < b.sigma_s_per_m for a, b in itertools.pairwise(wet))
    dense = [sweep_medium(r, 0.1) for r in (1.3, 1.7, 2.1)]
    assert all(a.eps_r < b.eps_r for a, b in itertools.pairwise(dense))
    # sigma ~ (rho_s - rho_b): a denser soil conducts less at the same water fraction
    assert all(a.sigma_s_per_m > b.sigma_s_per_m for a, b in itertools.pairwise(dense))


def test_reward_choices_keep_the_analysis_period() -> None:
    base = RewardWeights(interval=7)
    assert weights_for("roi", base) == RewardWeights(0.0, 0.0, 1.0, interval=7)
    assert set(REWARD_CHOICES) == set(paper.TABLE_II)


def test_protocols_are_consistent() -> None:
    for p in (FULL, QUICK):
        assert p.ddpg_steps % p.eval_every == 0
        assert set(p.ms) <= set(paper.TABLE_III)
    assert FULL.ms == (3, 4, 5, 8, 11)
    with pytest.raises(ValueError):
        Protocol(**{**QUICK.__dict__, "eval_every": 0})


def _results() -> dict:
    media = paper.MEDIA
    return {
        "command": "scancloud reproduce --quick",
        "protocol": {"name": "quick", "ms": [3, 8]},
        "machine": "2 cores",
        "date": "2026-12-15",
        "seconds": 90.0,
        "convergence_rule": "the rule.",
        "table_ii": {
            "accuracy": {c: {m: 0.5 for m in media} for c in (*REWARD_CHOICES, "lawnmower")},
            "scenes_per_medium": 2,
        },
        "table_iii": [
            {
                "m": m,
                "steps": [30, 60],
                "returns": {md: [1.0, 2.0] for md in media},
                "settling": {md: 60 for md in media},
                "settled": {md: md != "pavement" for md in media},
            }
            for m in (3, 8)
        ],
        "fig5": [
            {
                "parameter": "water",
                "value": 0.1,
                "bulk_density_g_cm3": 1.6,
                "water_fraction": 0.1,
                "eps_r": 8.7,
                "sigma_s_per_m": 0.07,
                "attenuation_db_per_m": 40.4,
                "scenes": 2,
                "detected": 0.5,
                "echoes": math.nan,
            }
        ],
        "fig6": {
            "accuracy": {"3": 0.25, "8": 0.75},
            "accuracy_by_medium": {k: {m: 0.5 for m in media} for k in ("3", "8")},
            "n_test": 12,
            "n_samples": 56,
        },
    }


def test_the_report_puts_each_table_beside_the_papers_numbers() -> None:
    text = results_markdown(_results())
    lines = text.splitlines()
    combined = next(ln for ln in lines if ln.startswith("| combined |"))
    assert combined.split("|")[2].strip() == "50.0" and "91.3" in combined and "88.0" in combined
    assert next(ln for ln in lines if ln.startswith("| lawnmower |")).endswith("| - |")
    eight = next(ln for ln in lines if ln.startswith("| 8 x 8 x 8 |"))
    assert "2,610" in eight and "3,560" in eight and "60 (>=)" in eight  # pavement unsettled
    assert "| water | 1.60 | 0.10 |" in text and "n/a" in text  # a NaN rate reads n/a
    assert next(ln for ln in lines if ln.startswith("| 8 | 75.0 |"))
    for png in ("fig5_detection.png", "fig6_grid_size.png", "table3_curves.png"):
        assert png in text
    assert "Convergence rule: the rule." in text
    # each table says in words what it shows against the paper
    assert "ours amplitude > classification > roi > combined (not the same)" in text
    assert "6 of 8 curves settled" in text and "Earliest settled grid: dry sand m = 3" in text
    assert "Accuracy peaks at m = 8 (75.0 %) and rises with m throughout" in text
