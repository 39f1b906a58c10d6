"""The Markdown tables of the classifier's reports: point bands with their bound, paired surveys."""

from __future__ import annotations

import math

from cli.check_classifier import paired_table
from cli.train_classifier import points_table
from scancloud.classifier_training import Evaluation


def evaluation(acc: dict[str, float], count: dict[str, int]) -> Evaluation:
    """An evaluation of one medium, ``soil``, whose only figures are its point bands."""
    nan = math.nan
    return Evaluation(
        accuracy_full_by_medium={"soil": nan},
        accuracy_partial=nan,
        accuracy_full=nan,
        detection_by_medium={"soil": nan},
        material_accuracy=nan,
        material_by_medium={"soil": nan},
        confusion=[],
        depth_rel_err_median=nan,
        depth_rel_err_by_medium={"soil": nan},
        pipe_azimuth_err_median_deg=nan,
        roi_by_medium={},
        n_test=sum(count.values()),
        accuracy_full_by_points={"soil": acc},
        count_full_by_points={"soil": count},
    )


def test_the_bound_counts_only_the_errors_of_the_smallest_clouds() -> None:
    # 20 clouds under 100 points, 5 wrong; 50 and 30 above, 4 and 1 wrong: 90 of 100 right
    ev = evaluation(
        {"0-99": 0.75, "100-299": 0.92, ">=300": 29 / 30}, {"0-99": 20, "100-299": 50, ">=300": 30}
    )
    head, rule, row = points_table(ev, ["soil"], bound=True)
    assert "bound: every cloud of 100 points or more right" in head
    assert rule == "|---|---|---|---|---|"
    # with every cloud of 100 points or more right only the 5 errors are left: 95 of 100
    assert row == "| soil | 75.0 % (20) | 92.0 % (50) | 96.7 % (30) | 95.0 % |"
    assert points_table(ev, ["soil"])[2] == "| soil | 75.0 % (20) | 92.0 % (50) | 96.7 % (30) |"


def test_a_medium_without_small_clouds_is_bounded_at_one_and_an_empty_one_at_nan() -> None:
    nan = math.nan
    ev = evaluation(
        {"0-99": nan, "100-299": 0.5, ">=300": nan}, {"0-99": 0, "100-299": 4, ">=300": 0}
    )
    assert points_table(ev, ["soil"], bound=True)[2].endswith("| 100.0 % |")
    empty = evaluation(
        {"0-99": nan, "100-299": nan, ">=300": nan}, {"0-99": 0, "100-299": 0, ">=300": 0}
    )
    assert (
        points_table(empty, ["soil"], bound=True)[2]
        == "| soil | n/a (0) | n/a (0) | n/a (0) | n/a |"
    )


def test_the_paired_table_puts_both_surveys_side_by_side() -> None:
    row = {
        "medium": "soil",
        "accuracy": 0.9,
        "n": 100,
        "accuracy_same_objects": 0.95,
        "accuracy_own": 0.91,
        "n_own": 110,
        "detection": 0.8,
        "detection_paired": 0.88,
    }
    head, _, line = paired_table([row], 4)
    assert "4 stacks, the same objects" in head and "detection rate at 4 stacks" in head
    assert line == "| soil | 90.0 % (100) | 95.0 % | 91.0 % (110) | 80.0 % | 88.0 % |"
