"""Tests of scancloud.classifier: network shapes, confidence, prediction and checkpoints."""

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from scancloud.classifier import (
    CHECKPOINT_FORMAT,
    MATERIALS,
    SHAPES,
    Classifier,
    ClassifierConfig,
    EnsembleNet,
    SignatureNet,
    load_checkpoint,
    save_checkpoint,
    shape_confidence,
)

SMALL = {"width": 4, "hidden": 16}


def small_net(m: int = 4, n_scalars: int = 0, seed: int = 0) -> SignatureNet:
    torch.manual_seed(seed)
    return SignatureNet(ClassifierConfig(m=m, n_scalars=n_scalars, **SMALL))


def signatures(n: int, m: int, seed: int = 0, channels: int = 20) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(n, channels, m, m, m)).astype(np.float32)


@pytest.mark.parametrize("m", [3, 4, 5, 8, 11])
@pytest.mark.parametrize("n_scalars", [0, 7])
def test_signature_net_output_shapes(m: int, n_scalars: int) -> None:
    net = small_net(m, n_scalars).eval()
    x = torch.as_tensor(signatures(3, m))
    s = torch.randn(3, n_scalars) if n_scalars else None
    with torch.no_grad():
        shape_logits, material_logits = net(x, s)
    assert shape_logits.shape == (3, len(SHAPES))
    assert material_logits.shape == (3, len(MATERIALS))
    assert torch.isfinite(shape_logits).all()
    assert torch.isfinite(material_logits).all()


def test_signature_net_train_mode_batch() -> None:
    net = small_net(5).train()
    shape_logits, material_logits = net(torch.as_tensor(signatures(2, 5)))
    (shape_logits.sum() + material_logits.sum()).backward()
    assert net.shape_head.weight.grad is not None


def test_signature_net_other_in_channels() -> None:
    torch.manual_seed(0)
    net = SignatureNet(ClassifierConfig(m=4, in_channels=23, **SMALL)).eval()
    with torch.no_grad():
        shape_logits, _ = net(torch.as_tensor(signatures(2, 4, channels=23)))
    assert shape_logits.shape == (2, len(SHAPES))


def test_signature_net_scalars_required() -> None:
    net = small_net(4, n_scalars=3).eval()
    with pytest.raises(ValueError, match="3 scalar features"):
        net(torch.as_tensor(signatures(1, 4)))


def test_signature_net_scalars_change_output() -> None:
    net = small_net(4, n_scalars=2).eval()
    x = torch.as_tensor(signatures(1, 4))
    with torch.no_grad():
        a, _ = net(x, torch.zeros(1, 2))
        b, _ = net(x, torch.full((1, 2), 5.0))
    assert not torch.allclose(a, b)


def test_class_lists() -> None:
    assert [str(s) for s in SHAPES] == ["none", "sphere", "pipe", "T", "L", "X", "box"]
    assert [m.value for m in MATERIALS] == ["pec", "pvc", "water", "concrete", "air"]


def test_shape_confidence_uniform_and_one_hot() -> None:
    n = len(SHAPES)
    h, r_sc = shape_confidence(np.full(n, 1.0 / n))
    assert h == pytest.approx(math.log(n), rel=1e-12)
    assert r_sc == pytest.approx(0.0, abs=1e-12)
    h, r_sc = shape_confidence(np.eye(n)[2])
    assert h == 0.0
    assert r_sc == 1.0


def test_shape_confidence_batch_and_hand_value() -> None:
    probs = np.array([[0.5, 0.5, 0.0, 0.0], [0.25, 0.25, 0.25, 0.25], [1.0, 0.0, 0.0, 0.0]])
    h, r_sc = shape_confidence(probs)
    assert h.shape == r_sc.shape == (3,)
    np.testing.assert_allclose(h, [math.log(2), math.log(4), 0.0], atol=1e-12)
    np.testing.assert_allclose(r_sc, [0.5, 0.0, 1.0], atol=1e-12)


def test_predict_probabilities_and_label() -> None:
    clf = Classifier(small_net(4, n_scalars=7))
    assert not clf.net.training
    assert clf.config.m == 4
    rng = np.random.default_rng(3)
    for i in range(3):
        sig = signatures(1, 4, seed=i)[0]
        p = clf.predict(sig, rng.normal(size=7).astype(np.float32))
        assert list(p.shape_probs) == [str(s) for s in SHAPES]
        assert list(p.material_probs) == [m.value for m in MATERIALS]
        assert sum(p.shape_probs.values()) == pytest.approx(1.0, abs=1e-6)
        assert sum(p.material_probs.values()) == pytest.approx(1.0, abs=1e-6)
        assert p.label == max(p.shape_probs, key=p.shape_probs.__getitem__)
        ps = np.array(list(p.shape_probs.values()))
        h, r_sc = shape_confidence(ps)
        assert p.entropy == pytest.approx(float(h), abs=1e-9)
        assert p.confidence == pytest.approx(float(r_sc), abs=1e-9)
        assert 0.0 <= p.confidence <= 1.0
        if p.label != "none":
            assert p.material == max(p.material_probs, key=p.material_probs.__getitem__)


def test_probabilities_batch() -> None:
    clf = Classifier(small_net(3))
    ps, pm = clf.probabilities(signatures(4, 3))
    assert ps.shape == (4, len(SHAPES))
    assert pm.shape == (4, len(MATERIALS))
    assert ps.dtype == pm.dtype == np.float64
    np.testing.assert_allclose(ps.sum(1), 1.0, atol=1e-6)
    np.testing.assert_allclose(pm.sum(1), 1.0, atol=1e-6)


def force(net: SignatureNet, shape_index: int, material_index: int) -> None:
    """Make the heads answer the given classes whatever the input."""
    with torch.no_grad():
        net.shape_head.weight.zero_()
        net.shape_head.bias.zero_()
        net.shape_head.bias[shape_index] = 20.0
        net.material_head.weight.zero_()
        net.material_head.bias.zero_()
        net.material_head.bias[material_index] = 20.0


def test_predict_none_has_no_material() -> None:
    net = small_net(4)
    force(net, SHAPES.index("none"), 2)
    p = Classifier(net).predict(signatures(1, 4)[0])
    assert p.label == "none"
    assert p.material is None
    assert p.shape_probs["none"] > 0.999
    assert p.confidence > 0.99
    # the material head still answers, it is just not reported as the object's
    assert sum(p.material_probs.values()) == pytest.approx(1.0, abs=1e-6)


def test_predict_object_has_material() -> None:
    net = small_net(4)
    force(net, SHAPES.index("pipe"), 3)
    p = Classifier(net).predict(signatures(1, 4)[0])
    assert p.label == "pipe"
    assert p.material == "concrete"


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    net = small_net(5, n_scalars=7, seed=4)
    # non-trivial batch-norm statistics
    net.train()
    with torch.no_grad():
        net(torch.as_tensor(signatures(4, 5, seed=9)), torch.randn(4, 7))
    net.eval()
    buffers = {}
    for name in ("scalar_mean", "scalar_std"):  # scalar standardisation, where the net has it
        if hasattr(net, name):
            with torch.no_grad():
                getattr(net, name).copy_(torch.linspace(0.5, 2.0, 7))
            buffers[name] = getattr(net, name).clone()
    path = tmp_path / "sub" / "clf.pt"
    save_checkpoint(path, net, extra={"epoch": 3, "note": "x"})
    assert path.exists()
    assert not path.with_suffix(".pt.tmp").exists()
    clf, extra = load_checkpoint(path)
    assert extra == {"epoch": 3, "note": "x"}
    assert clf.config == net.config
    assert not clf.net.training
    x = torch.as_tensor(signatures(3, 5, seed=1))
    s = torch.randn(3, 7)
    with torch.no_grad():
        a = net(x, s)
        b = clf.net(x, s)
    torch.testing.assert_close(a[0], b[0], rtol=0, atol=0)
    torch.testing.assert_close(a[1], b[1], rtol=0, atol=0)
    for name, value in buffers.items():
        torch.testing.assert_close(getattr(clf.net, name), value, rtol=0, atol=0)


def test_checkpoint_without_extra(tmp_path: Path) -> None:
    path = tmp_path / "clf.pt"
    save_checkpoint(path, small_net(3))
    _, extra = load_checkpoint(path)
    assert extra == {}


def test_load_checkpoint_not_a_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "junk.pt"
    path.write_bytes(b"this is not a torch file")
    with pytest.raises(ValueError, match="not a readable classifier checkpoint"):
        load_checkpoint(path)


def test_load_checkpoint_foreign_torch_file(tmp_path: Path) -> None:
    path = tmp_path / "tensor.pt"
    torch.save(torch.zeros(3), path)
    with pytest.raises(ValueError, match="not a scancloud classifier checkpoint"):
        load_checkpoint(path)
    torch.save({"kind": "something.else", "format": CHECKPOINT_FORMAT}, path)
    with pytest.raises(ValueError, match="not a scancloud classifier checkpoint"):
        load_checkpoint(path)


def test_load_checkpoint_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a readable"):
        load_checkpoint(tmp_path / "absent.pt")


def rewrite(path: Path, **changes: object) -> None:
    payload = torch.load(path, weights_only=True)
    payload.update(changes)
    torch.save(payload, path)


def test_load_checkpoint_wrong_format(tmp_path: Path) -> None:
    path = tmp_path / "clf.pt"
    save_checkpoint(path, small_net(3))
    rewrite(path, format=CHECKPOINT_FORMAT + 1)
    with pytest.raises(ValueError, match=f"format {CHECKPOINT_FORMAT + 1}, expected"):
        load_checkpoint(path)


@pytest.mark.parametrize(
    "changes",
    [
        {"shapes": [str(s) for s in SHAPES][:-1]},
        {"shapes": [str(s) for s in reversed(SHAPES)]},
        {"materials": [m.value for m in MATERIALS] + ["wood"]},
    ],
)
def test_load_checkpoint_other_classes(tmp_path: Path, changes: dict) -> None:
    path = tmp_path / "clf.pt"
    save_checkpoint(path, small_net(3))
    rewrite(path, **changes)
    with pytest.raises(ValueError, match="other classes"):
        load_checkpoint(path)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"m": 2},
        {"m": 12},
        {"in_channels": 0},
        {"width": 0},
        {"hidden": 0},
        {"n_scalars": -1},
    ],
)
def test_classifier_config_validation(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        ClassifierConfig(**kwargs)


def test_classifier_config_defaults() -> None:
    cfg = ClassifierConfig()
    assert (cfg.m, cfg.in_channels, cfg.n_scalars) == (8, 20, 0)
    for m in (3, 11):
        assert ClassifierConfig(m=m).m == m


def test_ensemble_probabilities_are_the_members_mean() -> None:
    a, b = small_net(4, n_scalars=2, seed=0).eval(), small_net(4, n_scalars=2, seed=1).eval()
    x, s = torch.as_tensor(signatures(5, 4)), torch.randn(5, 2)
    with torch.no_grad():
        outs = [net(x, s) for net in (a, b)]
        shape, material = EnsembleNet([a, b]).eval()(x, s)
    for head, got in enumerate((shape, material)):
        mean = (torch.softmax(outs[0][head], 1) + torch.softmax(outs[1][head], 1)) / 2
        torch.testing.assert_close(torch.softmax(got, 1), mean, rtol=0, atol=1e-6)
    # the classifier averages mirrors over the members' mean
    ens = Classifier(EnsembleNet([a, b]))
    ps, _ = ens.probabilities(signatures(3, 4), np.zeros((3, 2), np.float32))
    pa, _ = Classifier(a).probabilities(signatures(3, 4), np.zeros((3, 2), np.float32))
    pb, _ = Classifier(b).probabilities(signatures(3, 4), np.zeros((3, 2), np.float32))
    np.testing.assert_allclose(ps, (pa + pb) / 2, atol=1e-6)


def test_ensemble_of_one_is_the_network() -> None:
    net = small_net(3).eval()
    x = torch.as_tensor(signatures(2, 3))
    with torch.no_grad():
        got, want = EnsembleNet([net])(x)[0], net(x)[0]
    torch.testing.assert_close(torch.softmax(got, 1), torch.softmax(want, 1), atol=1e-7, rtol=0)


def test_ensemble_refuses_mixed_or_no_members() -> None:
    with pytest.raises(ValueError, match="at least one"):
        EnsembleNet([])
    with pytest.raises(ValueError, match="configurations differ"):
        EnsembleNet([small_net(3), small_net(4)])


def test_ensemble_checkpoint_round_trip(tmp_path: Path) -> None:
    ens = EnsembleNet([small_net(4, 7, seed=k) for k in range(3)]).eval()
    path = tmp_path / "ens.pt"
    save_checkpoint(path, ens, {"members": "three"})
    clf, extra = load_checkpoint(path)
    assert isinstance(clf.net, EnsembleNet) and len(clf.net.members) == 3
    assert clf.config == ens.config and extra == {"members": "three"}
    x, s = torch.as_tensor(signatures(2, 4)), torch.randn(2, 7)
    with torch.no_grad():
        torch.testing.assert_close(clf.net(x, s)[0], ens(x, s)[0], rtol=0, atol=0)


def test_checkpoint_written_before_ensembles_loads_as_one_network(tmp_path: Path) -> None:
    path = tmp_path / "old.pt"
    save_checkpoint(path, small_net(3))
    payload = torch.load(path, weights_only=True)
    del payload["members"]
    torch.save(payload, path)
    clf, _ = load_checkpoint(path)
    assert isinstance(clf.net, SignatureNet)
