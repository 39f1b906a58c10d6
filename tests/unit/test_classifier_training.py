"""Tests of scancloud.classifier_training: labels, split, members and held-out evaluation."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from scancloud.classifier import ClassifierConfig, EnsembleNet, SignatureNet
from scancloud.classifier_training import (
    NONE_INDEX,
    POINT_BANDS,
    Mirror,
    TrainConfig,
    band_name,
    evaluate,
    split,
    stack_figures,
    standard_error,
    train_classifier,
    trained_labels,
)
from scancloud.fisher import mirror_signature
from scancloud.labels import MATERIALS, SHAPES
from scancloud.shape_data import Dataset

M = 3
TINY = ClassifierConfig(m=M, width=3, hidden=8, dropout=0.0)


def tiny_data(per_cell: int = 6, seed: int = 0) -> Dataset:
    """Signatures whose channel ``shape % 20`` is raised: a learnable toy, two media."""
    rng = np.random.default_rng(seed)
    media = ("dry_sand", "wet_sand")
    shape = np.tile(np.repeat(np.arange(len(SHAPES)), per_cell), len(media))
    medium = np.repeat(np.arange(len(media)), len(SHAPES) * per_cell)
    n = shape.size
    sig = rng.normal(scale=0.1, size=(n, 20, M, M, M)).astype(np.float32)
    sig[np.arange(n), shape] += 1.0
    material = np.where(shape == NONE_INDEX, -1, np.arange(n) % len(MATERIALS))
    detected = np.ones(n, bool)
    detected[::9] = shape[::9] == NONE_INDEX  # a few objects left too few points
    nan = np.full(n, np.nan)
    roi = np.where(shape == NONE_INDEX, np.nan, 0.8)
    return Dataset(
        signatures={M: sig},
        scalars=rng.normal(size=(n, 2)).astype(np.float32),
        shape=shape,
        material=material,
        medium=medium,
        partial=np.arange(n) % 4 == 0,
        detected=detected,
        n_points=np.array([50, 150, 500])[np.arange(n) % 3],
        roi_recall=roi,
        roi_precision=roi,
        roi_core_recall=roi,
        roi_energy_recall=roi,
        depth_true=np.where(shape == NONE_INDEX, np.nan, 0.5),
        depth_est=np.where(shape == NONE_INDEX, np.nan, 0.52),
        azimuth_true=nan,
        azimuth_est=nan,
        media=media,
    )


def test_trained_labels_make_undetected_objects_none_without_material() -> None:
    data = tiny_data()
    shape, material = trained_labels(data)
    lost = ~data.detected
    assert lost.any()
    assert (shape[lost] == NONE_INDEX).all() and (material[lost] == -1).all()
    kept = data.detected & (data.shape != NONE_INDEX)
    np.testing.assert_array_equal(shape[kept], data.shape[kept])
    np.testing.assert_array_equal(material[kept], data.material[kept])
    assert (material[shape == NONE_INDEX] == -1).all()


def test_split_is_disjoint_complete_and_stratified() -> None:
    data = tiny_data(per_cell=10)
    train, test = split(data, 0.2, seed=3)
    assert np.intersect1d(train, test).size == 0
    np.testing.assert_array_equal(np.sort(np.concatenate([train, test])), np.arange(len(data)))
    cells = data.medium * len(SHAPES) + data.shape
    assert (np.bincount(cells[test]) == 2).all()  # 20 % of every (medium, shape) cell
    np.testing.assert_array_equal(split(data, 0.2, seed=3)[1], test)


def test_mirror_flips_each_sample_as_mirror_signature_does() -> None:
    x = torch.as_tensor(tiny_data().signatures[M][:16])
    gen = torch.Generator().manual_seed(0)
    out = Mirror(torch.device("cpu"))(x, gen).numpy()
    views = {
        "id": x.numpy(),
        "x": mirror_signature(x.numpy(), 0),
        "y": mirror_signature(x.numpy(), 1),
        "xy": mirror_signature(mirror_signature(x.numpy(), 0), 1),
    }
    seen = set()
    for i in range(len(x)):
        match = [k for k, v in views.items() if np.allclose(out[i], v[i], atol=1e-6)]
        assert match, f"sample {i} is none of its mirrors"
        seen.update(match)
    assert len(seen) > 1  # 16 samples: the flips differ between them


def test_members_share_the_split_and_member_zero_is_the_single_network() -> None:
    data = tiny_data()
    one = TrainConfig(epochs=2, batch_size=16, seed=4, net=TINY)
    two = TrainConfig(epochs=2, batch_size=16, seed=4, members=2, net=TINY)
    clf1, h1, test1 = train_classifier(data, M, one)
    clf2, h2, test2 = train_classifier(data, M, two)
    np.testing.assert_array_equal(test1, test2)
    assert isinstance(clf1.net, SignatureNet)
    assert isinstance(clf2.net, EnsembleNet) and len(clf2.net.members) == 2
    assert h1.member == [0, 0] and h2.member == [0, 0, 1, 1]
    assert h2.loss[:2] == h1.loss
    first, second = clf2.net.members
    for (name, p), q, r in zip(
        clf1.net.state_dict().items(),
        first.state_dict().values(),
        second.state_dict().values(),
        strict=True,
    ):
        torch.testing.assert_close(p, q, rtol=0, atol=0, msg=name)
        if p.dtype.is_floating_point and p.numel() > 1 and "scalar" not in name:
            assert not torch.equal(p, r), f"member 1 repeats member 0's {name}"


def test_progress_counts_epochs_across_members() -> None:
    seen = []
    cfg = TrainConfig(epochs=2, batch_size=16, members=3, net=TINY)
    train_classifier(tiny_data(), M, cfg, lambda e, loss, acc: seen.append(e))
    assert seen == [1, 2, 3, 4, 5, 6]


def test_a_learnable_toy_is_learnt_and_evaluated() -> None:
    data = tiny_data(per_cell=12)
    cfg = TrainConfig(epochs=25, batch_size=16, lr=5e-3, net=TINY)
    clf, history, test = train_classifier(data, M, cfg)
    assert history.loss[-1] < history.loss[0]
    ev = evaluate(clf, data, test, M)
    assert ev.accuracy_full > 0.9
    assert set(ev.accuracy_full_by_medium) == set(data.media)
    assert ev.depth_rel_err_median == pytest.approx(0.04)
    assert ev.roi_by_medium["dry_sand"]["recall"] == pytest.approx(0.8)
    scored = (data.detected & ~data.partial)[test]
    assert sum(map(sum, ev.confusion)) == int(scored.sum())
    counts = ev.count_full_by_points
    assert list(counts["dry_sand"]) == ["0-99", "100-299", ">=300"]
    assert sum(sum(c.values()) for c in counts.values()) == int(scored.sum())
    for medium, by in ev.accuracy_full_by_points.items():
        for band, acc in by.items():
            assert (acc >= 0.0) if counts[medium][band] else np.isnan(acc)


def test_stack_figures_score_each_stack_count_of_the_clouds_given() -> None:
    data = tiny_data()
    clf, _, test = train_classifier(data, M, TrainConfig(epochs=1, batch_size=16, net=TINY))
    assert stack_figures(clf, data, test, M) == []  # no stack counts kept: one stack
    data = dataclasses.replace(data, stacks=np.arange(len(data)) % 3 + 1)
    rows = stack_figures(clf, data, test, M)
    assert [r["stacks"] for r in rows] == [1, 2, 3]
    scored = (data.detected & ~data.partial)[test]
    assert sum(r["n"] for r in rows) == int(scored.sum())
    for r in rows:
        sub = test[data.stacks[test] == r["stacks"]]
        ev = evaluate(clf, data, sub, M)
        assert r["accuracy"] == ev.accuracy_full
        assert r["by_medium"] == ev.accuracy_full_by_medium
        assert r["standard_error"] == pytest.approx(standard_error(ev.accuracy_full, r["n"]))
    only_ones = test[data.stacks[test] == 1]
    assert [r["stacks"] for r in stack_figures(clf, data, only_ones, M)] == [1]


def test_standard_error_of_a_rate() -> None:
    assert standard_error(0.5, 100) == pytest.approx(0.05)
    assert standard_error(1.0, 10) == 0.0
    assert math.isnan(standard_error(0.0, 0))


def test_band_names() -> None:
    assert [band_name(b) for b in POINT_BANDS] == ["0-99", "100-299", ">=300"]


@pytest.mark.parametrize("kwargs", [{"members": 0}, {"epochs": 0}])
def test_train_config_refuses_nothing_to_train(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="at least 1"):
        TrainConfig(**kwargs)


def _contradicting_media() -> Dataset:
    """The toy with wet sand's samples copies of dry sand's, labelled one shape further on."""
    data = tiny_data(per_cell=12)
    dry, wet = np.flatnonzero(data.medium == 0), np.flatnonzero(data.medium == 1)
    sig = data.signatures[M].copy()
    sig[wet] = sig[dry]
    scalars = data.scalars.copy()
    scalars[wet] = scalars[dry]
    shape = data.shape.copy()
    shape[wet] = (shape[dry] + 1) % len(SHAPES)
    material = np.where(shape == NONE_INDEX, -1, np.maximum(data.material, 0))
    return dataclasses.replace(
        data,
        signatures={M: sig},
        scalars=scalars,
        shape=shape,
        material=material,
        detected=np.ones(len(data), bool),
    )


def test_medium_weights_decide_between_contradicting_media() -> None:
    data = _contradicting_media()
    dry = data.medium == 0
    shapes = []
    for heavy in ("dry_sand", "wet_sand"):
        cfg = TrainConfig(
            epochs=25, batch_size=16, lr=5e-3, net=TINY, medium_weights=((heavy, 20.0),)
        )
        clf, _, _ = train_classifier(data, M, cfg)
        ps, _ = clf.probabilities(data.signatures[M][dry], data.scalars[dry])
        shapes.append(ps.argmax(1))
    dry_labels = data.shape[dry]
    wet_labels = (dry_labels + 1) % len(SHAPES)
    # each run answers the heavy medium's label for the inputs the two media share
    assert (shapes[0] == dry_labels).mean() > 0.8
    assert (shapes[1] == wet_labels).mean() > 0.8


def test_sample_weights_follow_the_media_and_refuse_unknown_ones() -> None:
    data = tiny_data()
    assert TrainConfig().sample_weights(data) is None
    w = TrainConfig(medium_weights=(("wet_sand", 3.0),)).sample_weights(data)
    assert w is not None
    np.testing.assert_array_equal(w.numpy(), np.where(data.medium == 1, 3.0, 1.0))
    with pytest.raises(ValueError, match="peplinski_soil, not among the data's media"):
        TrainConfig(medium_weights=(("peplinski_soil", 2.0),)).sample_weights(data)
    with pytest.raises(ValueError, match="positive"):
        TrainConfig(medium_weights=(("wet_sand", 0.0),))
