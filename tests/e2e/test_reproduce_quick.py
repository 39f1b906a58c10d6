"""`scancloud reproduce --quick` as the suite runs it: every table and plot, shape and sanity."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from PIL import Image

from scancloud.reproduction import paper
from scancloud.reproduction.protocol import QUICK
from scancloud.reproduction.reward_choices import REWARD_CHOICES
from tests.conftest import run_cli


def _share(v: float) -> bool:
    return math.isnan(v) or 0.0 <= v <= 1.0


@pytest.mark.e2e
def test_quick_reproduction_writes_every_table_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "results"
    run_cli("reproduce", "--quick", "--out", str(out), timeout_s=900)
    r = json.loads((out / "reproduction.json").read_text())
    assert r["protocol"]["name"] == "quick" and r["seconds"] > 0

    t2 = r["table_ii"]
    assert set(t2["accuracy"]) == {*REWARD_CHOICES, "lawnmower"}
    for row in t2["accuracy"].values():
        assert set(row) == set(paper.MEDIA) and all(_share(v) for v in row.values())
    assert t2["scenes_per_medium"] == QUICK.heldout_scenes

    runs = r["table_iii"]
    assert [run["m"] for run in runs] == list(QUICK.ms)
    evals = QUICK.ddpg_steps // QUICK.eval_every
    for run in runs:
        assert run["steps"] == [QUICK.eval_every * (k + 1) for k in range(evals)]
        for md in paper.MEDIA:
            assert len(run["returns"][md]) == evals
            assert all(math.isfinite(v) for v in run["returns"][md])
            assert run["settling"][md] in run["steps"]

    fig5 = r["fig5"]
    assert [p["parameter"] for p in fig5] == ["bulk_density"] * len(QUICK.bulk_densities) + [
        "water"
    ] * len(QUICK.water_fractions)
    assert all(_share(p["detected"]) and _share(p["echoes"]) for p in fig5)
    assert all(p["scenes"] == QUICK.fig5_scenes and p["attenuation_db_per_m"] > 0 for p in fig5)

    fig6 = r["fig6"]
    assert list(fig6["accuracy"]) == [str(m) for m in QUICK.ms]
    assert all(_share(v) for v in fig6["accuracy"].values())
    assert fig6["n_samples"] == QUICK.per_cell * len(paper.MEDIA) * 7

    text = (out / "reproduction.md").read_text()
    for heading in ("## Table II", "## Table III", "## Fig. 5", "## Fig. 6"):
        assert heading in text
    assert "91.3" in text and "2,610" in text  # the paper's numbers beside ours
    for name in ("fig5_detection.png", "fig6_grid_size.png", "table3_curves.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.width > 300 and im.height > 200
