"""``scancloud check-classifier``: the shipped checkpoint on a tiny fresh plan, end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.check_classifier import CheckError, fresh_configs
from cli.main import app
from scancloud.analysis import analysis_config
from scancloud.classifier import load_checkpoint
from scancloud.classifier_training import standard_error

CHECKPOINT = Path("scancloud/data/classifier.pt")


def test_a_tiny_check_reports_each_medium_beside_the_training_split(tmp_path: Path) -> None:
    report = tmp_path / "fresh.md"
    args = ["check-classifier", "--per-cell", "1", "--data-seeds", "7", "--workers", "1"]
    result = CliRunner().invoke(app, [*args, "--report", str(report)])
    assert result.exit_code == 0, result.output
    figures = json.loads(report.with_suffix(".json").read_text())
    assert figures["command"] == "scancloud check-classifier --per-cell 1 --data-seeds 7"
    _, extra = load_checkpoint(CHECKPOINT)
    split = extra["evaluation"]["accuracy_full_by_medium"]
    rows = {r["medium"]: r for r in figures["media"]}
    assert set(rows) == set(split)
    # 7 shapes per medium, one scene each: at most 7 full-coverage clouds are scored
    assert 0 < sum(r["n"] for r in rows.values()) <= 4 * 7
    for name, r in rows.items():
        assert r["split_accuracy"] == split[name]
        assert r["n"] <= 7
        if r["n"]:
            assert 0.0 <= r["accuracy"] <= 1.0
            assert r["standard_error"] == pytest.approx(standard_error(r["accuracy"], r["n"]))
    text = report.read_text()
    assert "| peplinski_soil |" in text and "held-out split" in text
    assert extra["command"] in text


def test_a_check_with_stacks_reports_each_stack_count(tmp_path: Path) -> None:
    report = tmp_path / "stacked.md"
    args = ["check-classifier", "--per-cell", "1", "--data-seeds", "8", "--workers", "1"]
    args += ["--max-stacks", "4", "--report", str(report)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    figures = json.loads(report.with_suffix(".json").read_text())
    assert figures["command"].endswith("--data-seeds 8 --max-stacks 4")
    stacks = figures["stacks"]
    assert {r["stacks"] for r in stacks} <= {1, 2, 3, 4} and len(stacks) > 1
    assert sum(r["n"] for r in stacks) == sum(r["n"] for r in figures["media"])
    assert "By the stack count of the survey" in report.read_text()


@pytest.mark.parametrize(
    ("option", "value", "reason"),
    [
        ("--data-seeds", "3,2", "data seed(s) 2 drew the checkpoint's training data (seeds 1, 2)"),
        ("--media", "peplinski_soil,clay", "medium clay is not one the checkpoint learnt"),
    ],
)
def test_a_check_that_cannot_run_is_refused_with_its_reason(
    tmp_path: Path, option: str, value: str, reason: str
) -> None:
    args = ["check-classifier", "--per-cell", "1", option, value]
    result = CliRunner().invoke(app, [*args, "--report", str(tmp_path / "r.md")])
    assert result.exit_code == 2
    assert reason in result.output
    assert not (tmp_path / "r.md").exists()


def test_fresh_plans_keep_the_checkpoint_data_settings_and_analysis() -> None:
    clf, extra = load_checkpoint(CHECKPOINT)
    (cfg,) = fresh_configs(extra, clf.config.m, 5, (9,))
    assert (cfg.per_cell, cfg.seed, cfg.ms) == (5, 9, (clf.config.m,))
    assert cfg.partial_share == extra["data"]["partial_share"]
    assert list(cfg.media) == extra["data"]["media"]
    assert cfg.analysis == analysis_config(extra, clf.config.m)
    assert cfg.max_stacks == 1  # the checkpoint's data had one stack
    (stacked,) = fresh_configs(extra, clf.config.m, 5, (9,), max_stacks=4)
    assert stacked.max_stacks == 4
    with pytest.raises(CheckError, match="seed"):
        fresh_configs({"data": {"seed": 4}}, 8, 1, (4,))


def test_a_paired_check_scores_the_same_soil_scenes_at_two_stack_counts(tmp_path: Path) -> None:
    report = tmp_path / "paired.md"
    args = ["check-classifier", "--per-cell", "1", "--data-seeds", "11", "--workers", "1"]
    args += ["--media", "peplinski_soil", "--full-coverage", "--paired-stacks", "4"]
    result = CliRunner().invoke(app, [*args, "--report", str(report)])
    assert result.exit_code == 0, result.output
    figures = json.loads(report.with_suffix(".json").read_text())
    assert figures["command"].endswith(
        "--data-seeds 11 --media peplinski_soil --full-coverage --paired-stacks 4"
    )
    assert [r["medium"] for r in figures["media"]] == ["peplinski_soil"]
    assert figures["evaluation"]["accuracy_partial"] is None or math.isnan(
        figures["evaluation"]["accuracy_partial"]
    )
    (row,) = figures["paired"]
    assert figures["paired_stacks"] == 4
    # the plan's own survey is the medium's row; every cloud of the 7 scenes is full coverage
    assert row["n"] == figures["media"][0]["n"] and 0 < row["n"] <= 7
    assert row["accuracy"] == figures["media"][0]["accuracy"]
    # four stacks halve the noise and the threshold: here they detect all that one stack does
    assert row["n_own"] >= row["n"] and row["detection_paired"] >= row["detection"]
    text = report.read_text()
    assert "The same scenes surveyed again at 4 stacks" in text
    assert "bound: every cloud of 100 points or more right" in text


def test_fresh_plans_narrowed_to_media_and_full_coverage() -> None:
    clf, extra = load_checkpoint(CHECKPOINT)
    (cfg,) = fresh_configs(extra, clf.config.m, 5, (9,), media=("wet_sand",), full_coverage=True)
    assert cfg.media == ("wet_sand",)
    assert (cfg.partial_share, cfg.block_share, cfg.frontier_share) == (0.0, 0.0, 0.0)
    assert cfg.analysis == analysis_config(extra, clf.config.m)
