"""Tests of scancloud.shape_data: object tops, plan distances and the labelled data set."""

import math
from pathlib import Path

import numpy as np
import pytest

from scancloud.analysis import SCALAR_NAMES
from scancloud.classifier import MATERIALS, SHAPES
from scancloud.scene import Box, ObjectMaterial, Pipe, ShapeClass, Sphere
from scancloud.shape_data import (
    DEPTH_BY_MEDIUM,
    DataConfig,
    Dataset,
    make_dataset,
    make_sample,
    medium_names,
    object_top_m,
    plan_distance_m,
)

PEC = ObjectMaterial.PEC
SPHERE = Sphere((0.0, 0.0, 0.8), 0.15, PEC)
PIPE = Pipe((0.0, 0.0, 1.0), (2.0, 0.0, 0.6), 0.1, PEC)
BOX = Box((0.0, 0.0, 0.5), (2.0, 1.0, 0.2), 0.0, PEC)


def test_object_top_m() -> None:
    assert object_top_m([SPHERE]) == pytest.approx(0.65)
    assert object_top_m([PIPE]) == pytest.approx(0.5)  # the shallower end, less the radius
    assert object_top_m([BOX]) == pytest.approx(0.4)
    assert object_top_m((SPHERE, PIPE, BOX)) == pytest.approx(0.4)
    assert object_top_m((SPHERE, PIPE)) == pytest.approx(0.5)
    assert math.isnan(object_top_m(()))


def test_plan_distance_pipe() -> None:
    pipe = Pipe((0.0, 0.0, 0.5), (2.0, 0.0, 0.5), 0.1, PEC)
    x = np.array([1.0, 1.0, 3.0, -1.0, 0.5, 1.0])
    y = np.array([1.0, -1.0, 0.0, 0.0, 0.0, 0.05])
    got = plan_distance_m((pipe,), x, y)
    # 1 m off the axis, beyond either end (to the end point), on the axis, inside the radius
    np.testing.assert_allclose(got, [0.9, 0.9, 0.9, 0.9, 0.0, 0.0], atol=1e-12)


def test_plan_distance_pipe_diagonal() -> None:
    pipe = Pipe((0.0, 0.0, 0.5), (1.0, 1.0, 0.5), 0.1, PEC)
    got = plan_distance_m((pipe,), np.array([1.0]), np.array([0.0]))
    assert got[0] == pytest.approx(math.sqrt(0.5) - 0.1, abs=1e-12)


def test_plan_distance_sphere() -> None:
    sphere = Sphere((1.0, 2.0, 0.5), 0.2, PEC)
    got = plan_distance_m((sphere,), np.array([2.0, 1.0, 1.1]), np.array([2.0, 1.0, 2.0]))
    np.testing.assert_allclose(got, [0.8, 0.8, 0.0], atol=1e-12)


def test_plan_distance_box() -> None:
    # 2 m along x by 1 m along y, centred on the origin
    got = plan_distance_m(
        (BOX,), np.array([0.5, 0.0, 2.0, 0.0, 4.0]), np.array([0.2, 0.0, 0.0, 1.5, 4.5])
    )
    np.testing.assert_allclose(got, [0.0, 0.0, 1.0, 1.0, 5.0], atol=1e-12)


def test_plan_distance_rotated_box() -> None:
    # its 2 m edge turned onto +y
    box = Box((0.0, 0.0, 0.5), (2.0, 1.0, 0.2), math.pi / 2, PEC)
    got = plan_distance_m((box,), np.array([0.0, 0.0, 1.5, 0.3]), np.array([1.5, 0.9, 0.0, 0.0]))
    np.testing.assert_allclose(got, [0.5, 0.0, 1.0, 0.0], atol=1e-12)


def test_plan_distance_nearest_object_and_none() -> None:
    a = Sphere((0.0, 0.0, 0.5), 0.1, PEC)
    b = Sphere((3.0, 0.0, 0.5), 0.1, PEC)
    x, y = np.array([0.5, 2.0]), np.zeros(2)
    np.testing.assert_allclose(plan_distance_m((a, b), x, y), [0.4, 0.9], atol=1e-12)
    assert np.isinf(plan_distance_m((), x, y)).all()


def test_medium_names_and_depth_table() -> None:
    names = medium_names()
    assert names
    assert set(names) <= set(DEPTH_BY_MEDIUM)
    for lo, hi in DEPTH_BY_MEDIUM.values():
        assert 0 < lo < hi


TINY = DataConfig(per_cell=1, ms=(3, 8), media=("dry_sand",))


@pytest.fixture(scope="module")
def tiny() -> Dataset:
    return make_dataset(TINY, workers=1)


COLUMNS = (
    "scalars",
    "shape",
    "material",
    "medium",
    "partial",
    "detected",
    "n_points",
    "roi_recall",
    "roi_precision",
    "roi_core_recall",
    "roi_energy_recall",
    "depth_true",
    "depth_est",
    "azimuth_true",
    "azimuth_est",
    "stacks",
)


def test_tiny_dataset_layout(tiny: Dataset) -> None:
    n = len(SHAPES)
    assert len(tiny) == n
    for name in COLUMNS:
        assert getattr(tiny, name).shape[0] == n, name
    np.testing.assert_array_equal(tiny.shape, np.arange(n))  # one sample per shape, plan order
    assert tiny.shape.dtype == tiny.material.dtype == tiny.medium.dtype == np.int64
    assert tiny.n_points.dtype == np.int64
    assert tiny.partial.dtype == tiny.detected.dtype == bool
    np.testing.assert_array_equal(tiny.medium, 0)
    assert tiny.media == ("dry_sand",)
    assert tiny.scalars.shape == (n, len(SCALAR_NAMES))
    assert tiny.scalars.dtype == np.float32
    assert set(tiny.signatures) == {3, 8}
    for m, sig in tiny.signatures.items():
        assert sig.shape == (n, 20, m, m, m)
        assert sig.dtype == np.float32
        assert np.isfinite(sig).all()


def test_tiny_dataset_labels(tiny: Dataset) -> None:
    none = tiny.shape == SHAPES.index(ShapeClass.NONE)
    assert none.sum() == 1
    np.testing.assert_array_equal(tiny.material[none], -1)
    assert ((tiny.material[~none] >= 0) & (tiny.material[~none] < len(MATERIALS))).all()
    # the none sample has no object truth
    assert np.isnan(tiny.depth_true[none]).all()
    assert np.isnan(tiny.roi_recall[none]).all()
    assert tiny.detected[none].all()
    assert np.isfinite(tiny.depth_true[~none]).all()
    _, hi = DEPTH_BY_MEDIUM["dry_sand"]
    assert ((tiny.depth_true[~none] > 0) & (tiny.depth_true[~none] < hi)).all()
    # an azimuth truth for the straight pipe only
    pipe = tiny.shape == SHAPES.index(ShapeClass.PIPE)
    assert np.isfinite(tiny.azimuth_true[pipe]).all()
    assert ((tiny.azimuth_true[pipe] >= 0) & (tiny.azimuth_true[pipe] < 180)).all()
    assert np.isnan(tiny.azimuth_true[~pipe]).all()
    for name in ("roi_recall", "roi_precision", "roi_core_recall", "roi_energy_recall"):
        v = getattr(tiny, name)
        ok = np.isfinite(v)
        assert ((v[ok] >= 0) & (v[ok] <= 1)).all(), name
    assert (tiny.n_points >= 0).all()


def test_make_sample_deterministic(tiny: Dataset) -> None:
    i = SHAPES.index(ShapeClass.SPHERE)
    a = make_sample(TINY, i, "dry_sand", ShapeClass.SPHERE)
    b = make_sample(TINY, i, "dry_sand", ShapeClass.SPHERE)
    for m in TINY.ms:
        np.testing.assert_array_equal(a["signatures"][m], b["signatures"][m])
        np.testing.assert_array_equal(a["signatures"][m], tiny.signatures[m][i])
    np.testing.assert_array_equal(a["scalars"], tiny.scalars[i])
    assert a["n_points"] == b["n_points"] == tiny.n_points[i]
    assert a["material"] == tiny.material[i]


def test_make_dataset_progress_and_seed() -> None:
    cfg = DataConfig(
        per_cell=1, ms=(3,), media=("dry_sand",), shapes=(ShapeClass.NONE, ShapeClass.SPHERE)
    )
    seen: list[int] = []
    ds = make_dataset(cfg, workers=1, progress=seen.append)
    assert seen == [1, 2]
    np.testing.assert_array_equal(ds.shape, [0, 1])
    np.testing.assert_array_equal(ds.material[:1], [-1])
    again = make_dataset(cfg, workers=1)
    np.testing.assert_array_equal(ds.signatures[3], again.signatures[3])
    other = make_dataset(DataConfig(**{**vars(cfg), "seed": 1}), workers=1)
    assert not np.array_equal(ds.n_points, other.n_points) or not np.array_equal(
        ds.signatures[3], other.signatures[3]
    )


def test_two_workers_make_the_plan_one_makes(tiny: Dataset) -> None:
    pooled = make_dataset(TINY, workers=2)
    for name in ("shape", "material", "n_points", "detected", "stacks"):
        np.testing.assert_array_equal(getattr(pooled, name), getattr(tiny, name))
    # the workers' BLAS runs on one thread: sums may round differently, nothing more
    np.testing.assert_allclose(pooled.signatures[8], tiny.signatures[8], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(pooled.scalars, tiny.scalars, rtol=1e-5, atol=1e-6)


def test_dataset_save_load_round_trip(tiny: Dataset, tmp_path: Path) -> None:
    path = tmp_path / "tiny.npz"
    tiny.save(str(path))
    back = Dataset.load(str(path))
    assert len(back) == len(tiny)
    assert back.media == tiny.media
    assert set(back.signatures) == set(tiny.signatures)
    for m, sig in tiny.signatures.items():
        np.testing.assert_array_equal(back.signatures[m], sig)
        assert back.signatures[m].dtype == sig.dtype
    for name in COLUMNS:
        got, want = getattr(back, name), getattr(tiny, name)
        np.testing.assert_array_equal(got, want, err_msg=name)  # NaNs compare equal here
        assert got.dtype == want.dtype, name


def test_dataset_concat_keeps_order_columns_and_signatures(tiny: Dataset) -> None:
    both = Dataset.concat([tiny, tiny])
    n = len(tiny)
    assert len(both) == 2 * n and both.media == tiny.media
    for m, sig in tiny.signatures.items():
        np.testing.assert_array_equal(both.signatures[m][:n], sig)
        np.testing.assert_array_equal(both.signatures[m][n:], sig)
    for name in COLUMNS:
        got, want = getattr(both, name), getattr(tiny, name)
        np.testing.assert_array_equal(got[n:], want, err_msg=name)
        assert got.dtype == want.dtype, name


def test_dataset_concat_refuses_mismatched_parts(tiny: Dataset) -> None:
    with pytest.raises(ValueError, match="no data sets"):
        Dataset.concat([])
    fewer = Dataset(**{**vars(tiny), "signatures": {3: tiny.signatures[3]}})
    with pytest.raises(ValueError, match="grid sides"):
        Dataset.concat([tiny, fewer])
    other = Dataset(**{**vars(tiny), "media": ("wet_sand",)})
    with pytest.raises(ValueError, match="media"):
        Dataset.concat([tiny, other])


def test_one_stack_is_the_default_and_max_stacks_draws_a_count_per_scene(tiny: Dataset) -> None:
    np.testing.assert_array_equal(tiny.stacks, 1)
    with pytest.raises(ValueError, match="max_stacks"):
        DataConfig(max_stacks=0)
    base = dict(per_cell=6, ms=(3,), media=("peplinski_soil",), shapes=(ShapeClass.SPHERE,))
    one = make_dataset(DataConfig(**base, partial_share=0.0), workers=1)
    many = make_dataset(DataConfig(**base, partial_share=0.0, max_stacks=8), workers=1)
    assert many.stacks.dtype == np.int64
    assert ((many.stacks >= 1) & (many.stacks <= 8)).all() and len(set(many.stacks)) > 1
    again = make_dataset(DataConfig(**base, partial_share=0.0, max_stacks=8), workers=1)
    np.testing.assert_array_equal(again.stacks, many.stacks)
    np.testing.assert_array_equal(again.n_points, many.n_points)
    # the same scenes: their clouds differ where more than one stack was drawn
    stacked = many.stacks > 1
    assert (many.n_points[stacked] != one.n_points[stacked]).any()


def test_a_fixed_stack_count_surveys_the_same_scenes_with_weaker_noise() -> None:
    with pytest.raises(ValueError, match="stacks must be >= 1 or None"):
        DataConfig(stacks=0)
    base = dict(per_cell=3, ms=(3,), media=("peplinski_soil",), shapes=(ShapeClass.PIPE,))
    one = make_dataset(DataConfig(**base), workers=1)
    four = make_dataset(DataConfig(**base, stacks=4), workers=1)
    np.testing.assert_array_equal(four.stacks, 4)
    for name in ("shape", "material", "partial", "depth_true", "azimuth_true"):
        np.testing.assert_array_equal(getattr(four, name), getattr(one, name))
    # half the noise against half the threshold: the weaker tails of the echoes are picked too
    assert four.n_points.sum() > one.n_points.sum()
    # stacks overrides max_stacks: nothing is drawn, so the scenes are still the same
    drawn = make_dataset(DataConfig(**base, stacks=4, max_stacks=8), workers=1)
    np.testing.assert_array_equal(drawn.stacks, 4)
    np.testing.assert_array_equal(drawn.n_points, four.n_points)


def test_a_file_saved_without_stacks_loads_with_none_and_joins_without(
    tiny: Dataset, tmp_path: Path
) -> None:
    old = Dataset(**{**vars(tiny), "stacks": None})
    path = tmp_path / "old.npz"
    old.save(str(path))
    back = Dataset.load(str(path))
    assert back.stacks is None
    np.testing.assert_array_equal(back.n_points, tiny.n_points)
    assert Dataset.concat([tiny, back]).stacks is None
    assert len(Dataset.concat([tiny, back])) == 2 * len(tiny)


def test_block_samples_are_partial_clouds_over_a_few_cells() -> None:
    full = DataConfig(per_cell=1, ms=(3,), media=("dry_sand",), partial_share=0.0)
    block = DataConfig(per_cell=1, ms=(3,), media=("dry_sand",), partial_share=0.0, block_share=1.0)
    a = make_sample(full, 0, "dry_sand", ShapeClass.SPHERE)
    b = make_sample(block, 0, "dry_sand", ShapeClass.SPHERE)
    assert not a["partial"] and b["partial"]
    # the same scene: one to four cells of 0.5 m hold fewer traces, hence fewer points
    assert a["depth_true"] == b["depth_true"]
    assert 0 < b["n_points"] < a["n_points"]
    with pytest.raises(ValueError, match="at most 1"):
        DataConfig(partial_share=0.5, block_share=0.6)
    with pytest.raises(ValueError, match="non-negative"):
        DataConfig(block_share=-0.1)


def test_frontier_samples_are_surveyed_along_the_frontier_survey() -> None:
    cfg = DataConfig(
        per_cell=1,
        ms=(3,),
        media=("wet_sand",),
        partial_share=0.0,
        frontier_share=1.0,
        frontier_steps=(30, 30),
    )
    s = make_sample(cfg, 0, "wet_sand", ShapeClass.PIPE)
    again = make_sample(cfg, 0, "wet_sand", ShapeClass.PIPE)
    assert s["partial"] and s["n_points"] == again["n_points"] > 0
    np.testing.assert_array_equal(s["signatures"][3], again["signatures"][3])
    with pytest.raises(ValueError, match="frontier_share"):
        DataConfig(partial_share=0.3, block_share=0.4, frontier_share=0.4)
