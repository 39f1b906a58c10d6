"""``scancloud train-classifier`` end to end on a tiny plan: data, training, report, checkpoint."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from cli.main import app
from scancloud.analysis import AnalysisConfig, analyse_cloud
from scancloud.classifier import SHAPES, EnsembleNet, load_checkpoint
from scancloud.clouds import survey_cloud
from scancloud.labels import MATERIALS
from scancloud.shapes import random_scene
from scancloud.trajectory import lawnmower


def test_a_tiny_run_writes_a_loadable_checkpoint_and_its_report(tmp_path: Path) -> None:
    ckpt, report = tmp_path / "clf.pt", tmp_path / "report.md"
    args = ["train-classifier", "--per-cell", "2", "--ms", "3,4", "--m", "3", "--epochs", "2"]
    args += ["--sweep-epochs", "1", "--members", "2", "--data-seeds", "1,2"]
    args += ["--medium-weights", "peplinski_soil=3", "--block-share", "0.2"]
    args += ["--frontier-share", "0.2", "--max-stacks", "3"]
    args += ["--workers", "1", "--checkpoint", str(ckpt), "--report", str(report)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    text = report.read_text()
    assert "Accuracy against m" in text and "| dry_sand |" in text and "Confusion" in text
    assert "by the points in the cloud" in text and ">=300 points" in text
    assert "Material confusion" in text and "the other grid sides of the sweep: 1" in text
    assert "--sweep-epochs 1 --members 2 --seed 1 --data-seeds 1,2" in text
    assert (
        "--medium-weights peplinski_soil=3 --block-share 0.2 --frontier-share 0.2 --max-stacks 3`"
        in text
    )
    assert "each scene surveyed with 1 to 3 stacks (drawn uniformly)" in text
    assert "20 % along the frontier survey's path over the scene (20-170 steps" in text
    assert "20 % over a block of 1-4 x 1-4 cells of 0.5 m around the object" in text
    assert "Shape loss weighted by medium: peplinski_soil 3 (the others 1)" in text
    assert "averages 2 networks" in text and "seeds 1, 2" in text
    figures = json.loads(report.with_suffix(".json").read_text())
    # two plans of 2 scenes per (medium, shape): 4 per cell, 1 of each held out
    assert set(figures) == {"3", "4", "stacks"} and figures["3"]["n_test"] == 28
    # the held-out clouds of m = 3 by stack count: every scored one counted once
    assert {r["stacks"] for r in figures["stacks"]} <= {1, 2, 3} and len(figures["stacks"]) > 1
    scored = sum(sum(b.values()) for b in figures["3"]["count_full_by_points"].values())
    assert sum(r["n"] for r in figures["stacks"]) == scored
    assert "by the stack count of the survey" in text and "| stacks | all media |" in text
    assert len(figures["3"]["material_confusion"]) == len(MATERIALS)
    clf, extra = load_checkpoint(ckpt)
    assert clf.config.m == 3 and extra["analysis"]["m"] == 8  # the RoI/signature settings used
    assert isinstance(clf.net, EnsembleNet) and len(clf.net.members) == 2
    assert extra["history"]["member"] == [0, 0, 1, 1] and extra["train"]["members"] == 2
    assert extra["data_seeds"] == [1, 2] and extra["data"]["block_share"] == 0.2
    assert extra["data"]["frontier_share"] == 0.2
    assert extra["train"]["medium_weights"] == [["peplinski_soil", 3.0]]
    # the saved classifier reads a cloud the way the worker will
    rng = np.random.default_rng(5)
    scene = random_scene(rng, medium="dry_sand")
    cloud = survey_cloud(scene, lawnmower(scene.area, 0.25, 0.05), rng)
    an = analyse_cloud(
        cloud.x_m, cloud.y_m, cloud.depth_m, cloud.amplitude, AnalysisConfig(m=3), clf
    )
    assert an.prediction.label in {str(s) for s in SHAPES}
    assert abs(sum(an.prediction.shape_probs.values()) - 1.0) < 1e-6


def test_reuse_checkpoint_evaluates_it_again_and_trains_the_other_sides(tmp_path: Path) -> None:
    ckpt, report, data = tmp_path / "clf.pt", tmp_path / "report.md", tmp_path / "data.npz"
    args = ["train-classifier", "--per-cell", "2", "--ms", "3,4", "--m", "3", "--epochs", "2"]
    args += ["--sweep-epochs", "1", "--workers", "1", "--checkpoint", str(ckpt)]
    args += ["--report", str(report), "--data", str(data)]
    runner = CliRunner()
    assert runner.invoke(app, args).exit_code == 0
    first = json.loads(report.with_suffix(".json").read_text())
    weights = ckpt.read_bytes()

    result = runner.invoke(app, [*args, "--reuse-checkpoint"])
    assert result.exit_code == 0, result.output
    assert ckpt.read_bytes() == weights  # read, not written
    again = json.loads(report.with_suffix(".json").read_text())
    assert again["3"] == first["3"]  # the same classifier on the same held-out split
    assert set(again) == {"3", "4"}  # and the sweep trained again
    assert "read back and evaluated on the same held-out split" in report.read_text()

    other = [*args, "--epochs", "3", "--reuse-checkpoint"]  # not what made the checkpoint
    result = runner.invoke(app, other)
    assert result.exit_code == 2 and "was made by" in result.output
    missing = [*args, "--checkpoint", str(tmp_path / "none.pt"), "--reuse-checkpoint"]
    result = runner.invoke(app, missing)
    assert result.exit_code == 2 and "does not exist" in result.output


def test_bad_medium_weights_are_refused_before_any_simulation(tmp_path: Path) -> None:
    base = ["train-classifier", "--checkpoint", str(tmp_path / "c.pt")]
    base += ["--report", str(tmp_path / "r.md"), "--medium-weights"]
    for value, message in (
        ("soil=3", "not among the data's media"),
        ("peplinski_soil=-1", "must be positive and finite"),
        ("peplinski_soil=inf", "must be positive and finite"),
        ("peplinski_soil", "not medium=weight"),
        ("wet_sand=2,wet_sand=3", "weighted twice"),
    ):
        result = CliRunner().invoke(app, [*base, value])
        assert result.exit_code == 2, result.output
        text = " ".join(re.sub("[\u2500-\u257f]", " ", result.output).split())  # no box
        assert message in text, result.output
    assert not (tmp_path / "r.md").exists() and not (tmp_path / "c.pt").exists()


def test_shares_beyond_the_whole_are_refused_before_any_simulation(tmp_path: Path) -> None:
    args = ["train-classifier", "--checkpoint", str(tmp_path / "c.pt")]
    args += ["--report", str(tmp_path / "r.md"), "--block-share", "0.4", "--frontier-share", "0.4"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    text = " ".join(re.sub("[\u2500-\u257f]", " ", result.output).split())
    assert "leave no room beside the 0.3 of partial paths" in text, result.output
    assert not (tmp_path / "r.md").exists()
