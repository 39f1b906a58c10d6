"""Training and evaluation of the shape/material classifier on a labelled data set (torch).

The data set is :class:`scancloud.shape_data.Dataset`. An object that left fewer than
:data:`scancloud.shape_data.MIN_DETECTED_POINTS` echo points is invisible in its cloud, so it
is trained as ``none`` (what the cloud shows) and its material is not trained; accuracy is
reported on the detected objects and the no-object clouds, and the detection rate apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from scancloud.classifier import (
    MATERIALS,
    SHAPES,
    Classifier,
    ClassifierConfig,
    EnsembleNet,
    SignatureNet,
)
from scancloud.fisher import mirror_channels
from scancloud.scene import ShapeClass
from scancloud.shape_data import Dataset

NONE_INDEX = SHAPES.index(ShapeClass.NONE)
POINT_BANDS: tuple[tuple[int, int], ...] = ((0, 100), (100, 300), (300, 1_000_000_000))
"""Bands of a cloud's point count for the accuracy by signal strength (lower bound included)."""
PIPE_INDEX = SHAPES.index(ShapeClass.PIPE)


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation of :func:`train_classifier` (``members``: networks averaged).

    ``medium_weights``: ``(medium name, weight)`` pairs that weigh the shape loss of each
    medium's samples (the loss is then the weighted mean over the batch); media not named
    weigh 1, and none named is the plain mean.
    """

    epochs: int = 40
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 1e-4
    material_weight: float = 1.0
    mirror: bool = True
    test_share: float = 0.2
    members: int = 1
    seed: int = 0
    net: ClassifierConfig = field(default_factory=ClassifierConfig)
    medium_weights: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.members < 1 or self.epochs < 1:
            raise ValueError(f"members and epochs must be at least 1, got {self}")
        if any(not (w > 0 and math.isfinite(w)) for _, w in self.medium_weights):
            raise ValueError(
                f"medium weights must be positive and finite, got {self.medium_weights}"
            )

    def check_media(self, media: Sequence[str]) -> None:
        """Raise ValueError when :attr:`medium_weights` names a medium not in ``media``."""
        unknown = sorted({name for name, _ in self.medium_weights} - set(media))
        if unknown:
            raise ValueError(
                f"medium weights name {', '.join(unknown)}, not among the data's media "
                f"{', '.join(media)}"
            )

    def sample_weights(self, data: Dataset) -> torch.Tensor | None:
        """Each sample's shape-loss weight from :attr:`medium_weights` (None when none set).

        Raises
        ------
        ValueError
            When a weighted medium is not one of ``data.media``.
        """
        if not self.medium_weights:
            return None
        self.check_media(data.media)
        per_medium = np.ones(len(data.media), np.float32)
        for name, w in self.medium_weights:
            per_medium[data.media.index(name)] = w
        return torch.as_tensor(per_medium[data.medium])


class Mirror:
    """Random mirroring of signature batches along x and y (the survey plane's symmetries).

    The scene distribution is symmetric under ``x -> -x`` and ``y -> -y``, so each sample is
    mirrored along each of the two axes with probability 1/2
    (:func:`scancloud.fisher.mirror_channels` says how the channels map). Depth is not
    mirrored: the ground is not symmetric in it.
    """

    def __init__(self, device: torch.device) -> None:
        maps = [mirror_channels(a) for a in (0, 1)]
        self.perm = [torch.as_tensor(p, device=device) for p, _ in maps]
        self.sign = [torch.as_tensor(s, device=device).view(1, -1, 1, 1, 1) for _, s in maps]

    def __call__(self, x: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        for axis in (0, 1):
            flip = (torch.rand(x.shape[0], generator=gen) < 0.5).to(x.device)
            mirrored = (x[:, self.perm[axis]] * self.sign[axis]).flip(2 + axis)
            x = torch.where(flip.view(-1, 1, 1, 1, 1), mirrored, x)
        return x


@dataclass
class History:
    """Loss and held-out accuracy per epoch (of each member in turn)."""

    member: list[int] = field(default_factory=list)
    loss: list[float] = field(default_factory=list)
    test_accuracy: list[float] = field(default_factory=list)


def trained_labels(data: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Shape and material targets: undetected objects become ``none`` without material."""
    shape = np.where(data.detected, data.shape, NONE_INDEX)
    material = np.where(data.detected & (data.shape != NONE_INDEX), data.material, -1)
    return shape, material


def split(data: Dataset, test_share: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Train and test indices, stratified by (medium, shape), disjoint scenes."""
    rng = np.random.default_rng(seed)
    train, test = [], []
    cells = data.medium * len(SHAPES) + data.shape
    for c in np.unique(cells):
        idx = rng.permutation(np.flatnonzero(cells == c))
        k = max(1, round(test_share * idx.size)) if idx.size > 1 else 0
        test.extend(idx[:k])
        train.extend(idx[k:])
    return np.sort(np.array(train, np.int64)), np.sort(np.array(test, np.int64))


def device() -> torch.device:
    """CUDA when available, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def train_classifier(
    data: Dataset,
    m: int,
    cfg: TrainConfig | None = None,
    progress: Callable[[int, float, float], None] | None = None,
) -> tuple[Classifier, History, np.ndarray]:
    """Train a :class:`SignatureNet` (or ``cfg.members`` of them) on the ``m`` signatures.

    Every member sees the same training split; member ``k`` draws its initial weights,
    dropout, batch order and mirrors from seed ``cfg.seed + k`` (member 0 is the single
    network of ``members=1``). With several members the classifier is their
    :class:`~scancloud.classifier.EnsembleNet`.

    Parameters
    ----------
    data : Dataset
        Labelled samples with signatures for ``m``.
    m : int
        Grid side.
    cfg : TrainConfig, optional
        Optimisation (defaults when None).
    progress : callable, optional
        ``progress(epoch, loss, test_accuracy)`` after each epoch of each member, ``epoch``
        counting on across members (``members * epochs`` in all); the accuracy is the
        member's alone, without mirror averaging.

    Returns
    -------
    classifier, history, test_indices
        The trained classifier (evaluation mode), its history and the held-out indices.
    """
    cfg = cfg or TrainConfig()
    dev = device()
    train_idx, test_idx = split(data, cfg.test_share, cfg.seed)
    shape, material = trained_labels(data)
    x = torch.as_tensor(data.signatures[m], dtype=torch.float32)
    s = torch.as_tensor(data.scalars, dtype=torch.float32)
    net_cfg = ClassifierConfig(
        **{**cfg.net.__dict__, "m": m, "in_channels": x.shape[1], "n_scalars": s.shape[1]}
    )
    weights = cfg.sample_weights(data)
    history = History()
    nets = []
    for k in range(cfg.members):

        def tick(epoch: int, loss: float, acc: float, k: int = k) -> None:
            history.member.append(k)
            history.loss.append(loss)
            history.test_accuracy.append(acc)
            if progress:
                progress(k * cfg.epochs + epoch, loss, acc)

        nets.append(
            _train_network(
                (x, s, torch.as_tensor(shape), torch.as_tensor(material), weights),
                (train_idx, test_idx),
                net_cfg,
                cfg,
                cfg.seed + k,
                tick,
            )
        )
    net = nets[0] if cfg.members == 1 else EnsembleNet(nets)
    return Classifier(net, dev), history, test_idx


def _train_network(
    tensors: tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor | None],
    indices: tuple[np.ndarray, np.ndarray],
    net_cfg: ClassifierConfig,
    cfg: TrainConfig,
    seed: int,
    tick: Callable[[int, float, float], None],
) -> SignatureNet:
    """One network of :func:`train_classifier` (signatures, scalars, shape, material and the
    samples' shape-loss weights or None)."""
    x, s, ys, ym, weights = tensors
    train_idx, test_idx = indices
    dev = device()
    torch.manual_seed(seed)
    net = SignatureNet(net_cfg)
    net.scalar_mean.copy_(s[train_idx].mean(0))
    net.scalar_std.copy_(s[train_idx].std(0).clamp_min(1e-3))
    # channels-last 3-D convolutions run about a fifth faster on the CPU (same results)
    layout = torch.channels_last_3d
    net.to(dev, memory_format=layout)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps = cfg.epochs * math.ceil(train_idx.size / cfg.batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, cfg.lr, total_steps=max(steps, 1))
    ce_shape = nn.CrossEntropyLoss(reduction="mean" if weights is None else "none")
    ce_material = nn.CrossEntropyLoss(ignore_index=-1)
    gen = torch.Generator().manual_seed(seed)
    mirror = Mirror(dev) if cfg.mirror else None
    monitor = Classifier(net, dev, mirror_average=False)
    for epoch in range(cfg.epochs):
        net.train()
        order = torch.as_tensor(train_idx)[torch.randperm(train_idx.size, generator=gen)]
        total, count = 0.0, 0
        for lo in range(0, order.numel(), cfg.batch_size):
            b = order[lo : lo + cfg.batch_size]
            if b.numel() < 2:
                continue
            xb = x[b].to(dev)
            if mirror is not None:
                xb = mirror(xb, gen)
            shape_logits, material_logits = net(xb.contiguous(memory_format=layout), s[b].to(dev))
            loss = ce_shape(shape_logits, ys[b].to(dev))
            if weights is not None:
                wb = weights[b].to(dev)
                loss = (loss * wb).sum() / wb.sum()
            tm = ym[b].to(dev)
            if (tm >= 0).any():
                loss = loss + cfg.material_weight * ce_material(material_logits, tm)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * b.numel()
            count += b.numel()
        net.eval()
        acc = float("nan")
        if test_idx.size:
            ps, _ = monitor.probabilities(x[test_idx].numpy(), s[test_idx].numpy())
            acc = float((ps.argmax(1) == ys[test_idx].numpy()).mean())
        tick(epoch + 1, total / max(count, 1), acc)
    return net.to(memory_format=torch.contiguous_format).eval()


@dataclass(frozen=True)
class Evaluation:
    """Held-out figures of a classifier and of the geometric estimates."""

    accuracy_full_by_medium: dict[str, float]
    accuracy_partial: float
    accuracy_full: float
    detection_by_medium: dict[str, float]
    material_accuracy: float
    material_by_medium: dict[str, float]
    confusion: list[list[int]]
    depth_rel_err_median: float
    depth_rel_err_by_medium: dict[str, float]
    pipe_azimuth_err_median_deg: float
    roi_by_medium: dict[str, dict[str, float]]
    n_test: int
    material_confusion: list[list[int]] = field(default_factory=list)
    accuracy_full_by_points: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per medium, full-coverage accuracy in each :data:`POINT_BANDS` band (NaN when empty)."""
    count_full_by_points: dict[str, dict[str, int]] = field(default_factory=dict)
    """Per medium, the number of full-coverage clouds scored in each band."""


def band_name(band: tuple[int, int]) -> str:
    """``"100-299"`` for the band ``(100, 300)``, ``">=300"`` for an open-ended last band."""
    lo, hi = band
    return f">={lo}" if hi >= POINT_BANDS[-1][1] else f"{lo}-{hi - 1}"


def _rate(mask: np.ndarray, ok: np.ndarray) -> float:
    return float(ok[mask].mean()) if mask.any() else float("nan")


def evaluate(clf: Classifier, data: Dataset, idx: np.ndarray, m: int) -> Evaluation:
    """Accuracy, confusion, material, depth, orientation and RoI figures on ``idx``."""
    shape, material = trained_labels(data)
    ps, pm = clf.probabilities(data.signatures[m][idx], data.scalars[idx])
    pred, pred_m = ps.argmax(1), pm.argmax(1)
    true = shape[idx]
    # accuracy counts detected objects and no-object clouds (undetected ones: detection rate)
    scored = data.detected[idx]
    ok = pred == true
    full = scored & ~data.partial[idx]
    med = data.medium[idx]
    conf = np.zeros((len(SHAPES), len(SHAPES)), int)
    np.add.at(conf, (true[full], pred[full]), 1)
    has_obj = (data.shape[idx] != NONE_INDEX) & data.detected[idx]
    m_ok = pred_m == material[idx]
    m_conf = np.zeros((len(MATERIALS), len(MATERIALS)), int)
    np.add.at(m_conf, (material[idx][has_obj], pred_m[has_obj]), 1)
    depth_ok = has_obj & np.isfinite(data.depth_est[idx])
    rel = np.abs(data.depth_est[idx] - data.depth_true[idx]) / data.depth_true[idx]
    pipe = has_obj & (data.shape[idx] == PIPE_INDEX) & np.isfinite(data.azimuth_est[idx])
    az = np.abs((data.azimuth_est[idx] - data.azimuth_true[idx] + 90.0) % 180.0 - 90.0)
    roi = {}
    for k, name in enumerate(data.media):
        sel = (med == k) & has_obj & ~data.partial[idx]
        roi[name] = {
            "recall": float(np.nanmedian(data.roi_recall[idx][sel])) if sel.any() else math.nan,
            "precision": float(np.nanmedian(data.roi_precision[idx][sel]))
            if sel.any()
            else math.nan,
            "core_recall": float(np.nanmedian(data.roi_core_recall[idx][sel]))
            if sel.any()
            else math.nan,
            "energy_recall": float(np.nanmedian(data.roi_energy_recall[idx][sel]))
            if sel.any()
            else math.nan,
        }
    objects = data.shape[idx] != NONE_INDEX
    npts = data.n_points[idx]
    bands = {
        name: {
            band_name(b): full & (med == k) & (npts >= b[0]) & (npts < b[1]) for b in POINT_BANDS
        }
        for k, name in enumerate(data.media)
    }
    return Evaluation(
        accuracy_full_by_medium={n: _rate(full & (med == k), ok) for k, n in enumerate(data.media)},
        accuracy_partial=_rate(scored & data.partial[idx], ok),
        accuracy_full=_rate(full, ok),
        detection_by_medium={
            n: _rate(objects & (med == k), data.detected[idx]) for k, n in enumerate(data.media)
        },
        material_accuracy=_rate(has_obj, m_ok),
        material_by_medium={n: _rate(has_obj & (med == k), m_ok) for k, n in enumerate(data.media)},
        confusion=conf.tolist(),
        depth_rel_err_median=float(np.median(rel[depth_ok])) if depth_ok.any() else math.nan,
        depth_rel_err_by_medium={
            n: float(np.median(rel[depth_ok & (med == k)]))
            if (depth_ok & (med == k)).any()
            else math.nan
            for k, n in enumerate(data.media)
        },
        pipe_azimuth_err_median_deg=float(np.median(az[pipe])) if pipe.any() else math.nan,
        roi_by_medium=roi,
        n_test=int(idx.size),
        material_confusion=m_conf.tolist(),
        accuracy_full_by_points={
            n: {b: _rate(sel, ok) for b, sel in by.items()} for n, by in bands.items()
        },
        count_full_by_points={
            n: {b: int(sel.sum()) for b, sel in by.items()} for n, by in bands.items()
        },
    )


def standard_error(p: float, n: int) -> float:
    """Binomial standard error of a rate.

    Parameters
    ----------
    p : float
        The rate, in ``[0, 1]``.
    n : int
        The trials it was measured over.

    Returns
    -------
    float
        ``sqrt(p (1 - p) / n)``; NaN when ``n`` is 0.
    """
    return math.sqrt(p * (1.0 - p) / n) if n else math.nan


def stack_figures(clf: Classifier, data: Dataset, idx: np.ndarray, m: int) -> list[dict]:
    """Full-coverage accuracy of ``idx`` for each stack count its surveys drew.

    Parameters
    ----------
    clf : Classifier
        The classifier scored.
    data : Dataset
        The clouds; ``data.stacks`` holds each survey's stack count.
    idx : numpy.ndarray
        The clouds scored (a held-out split, or every cloud of a fresh plan).
    m : int
        Grid side of the signatures scored.

    Returns
    -------
    list of dict
        One row per stack count, ascending: ``stacks``, ``accuracy`` (all media), ``n`` (the
        clouds it counts), ``standard_error`` and ``by_medium`` (accuracy per medium); empty
        when the data keep no stack counts (every survey of one stack).
    """
    if data.stacks is None:
        return []
    rows = []
    for beta in np.unique(data.stacks[idx]):
        sub = idx[data.stacks[idx] == beta]
        ev = evaluate(clf, data, sub, m)
        n = sum(sum(b.values()) for b in ev.count_full_by_points.values())
        rows.append(
            {
                "stacks": int(beta),
                "accuracy": ev.accuracy_full,
                "n": n,
                "standard_error": standard_error(ev.accuracy_full, n),
                "by_medium": ev.accuracy_full_by_medium,
            }
        )
    return rows


MATERIAL_NAMES = tuple(m.value for m in MATERIALS)
