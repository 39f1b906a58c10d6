"""The shape and material classifier: a 3-D CNN over the ScanCloud signature (torch).

In the spirit of 3DmFV-Net (Ben-Shabat et al., 2018): inception blocks of parallel
``1^3 / 3^3 / 5^3`` convolutions over the ``(C, m, m, m)`` signature grid, max pooling, and
fully connected heads. Two heads share the trunk: the shape class (:data:`SHAPES`) and the
object's material (:data:`MATERIALS`, trained only on clouds that hold an object). A few
scalar features (the RoI's depth and extent, the medium's loss) join the trunk before the
heads. Several networks of one configuration, trained apart, make an :class:`EnsembleNet`
whose probabilities are the mean of theirs. Checkpoints are single files holding the
configuration, the number of members, the class lists, the weights and a format version
(:func:`save_checkpoint`, :func:`load_checkpoint`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from scancloud.fisher import mirror_signature
from scancloud.labels import MATERIALS, SHAPES
from scancloud.scene import ShapeClass

CHECKPOINT_FORMAT = 3

__all__ = ["MATERIALS", "SHAPES"]


@dataclass(frozen=True)
class ClassifierConfig:
    """Architecture of :class:`SignatureNet`.

    Attributes
    ----------
    m : int
        Signature grid side (3 to 11).
    in_channels : int
        Feature channels of the signature (20 for the 3DmFV, more with amplitude channels).
    n_scalars : int
        Scalar features joined before the heads.
    width : int
        Channels of each inception branch in the first blocks (doubled after pooling).
    hidden : int
        Units of the fully connected layer.
    dropout : float
        Dropout before the heads (training only).
    """

    m: int = 8
    in_channels: int = 20
    n_scalars: int = 0
    width: int = 12
    hidden: int = 64
    dropout: float = 0.3

    def __post_init__(self) -> None:
        if not 3 <= self.m <= 11:
            raise ValueError(f"m must be in 3..11, got {self.m}")
        if self.in_channels < 1 or self.width < 1 or self.hidden < 1 or self.n_scalars < 0:
            raise ValueError(f"channels, width and hidden must be positive, got {self}")


class Inception3d(nn.Module):
    """Parallel ``1^3``, ``3^3`` and ``5^3`` convolutions (same padding), concatenated."""

    def __init__(self, c_in: int, c_branch: int) -> None:
        super().__init__()
        self.branches = nn.ModuleList(
            nn.Conv3d(c_in, c_branch, k, padding=k // 2, bias=False) for k in (1, 3, 5)
        )
        self.norm = nn.BatchNorm3d(3 * c_branch)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.norm(torch.cat([b(x) for b in self.branches], dim=1)))


class SignatureNet(nn.Module):
    """3-D CNN from a ``(C, m, m, m)`` signature (+ scalars) to shape and material logits."""

    def __init__(self, config: ClassifierConfig) -> None:
        super().__init__()
        self.config = config
        w = config.width
        layers: list[nn.Module] = [Inception3d(config.in_channels, w), Inception3d(3 * w, w)]
        side, c = config.m, 3 * w
        if side >= 4:
            layers.append(nn.MaxPool3d(2))
            side //= 2
        layers.append(Inception3d(c, 2 * w))
        c = 6 * w
        self.trunk = nn.Sequential(*layers, nn.AdaptiveMaxPool3d(2 if side >= 2 else 1))
        flat = c * (8 if side >= 2 else 1)
        # the signature's features and the scalars each get their own layer before they meet,
        # so that the few scalars are not swamped by the signature's hundreds of features
        self.signature_fc = nn.Sequential(nn.Linear(flat, config.hidden), nn.ReLU())
        joined = config.hidden
        if config.n_scalars:
            self.scalar_fc = nn.Sequential(
                nn.Linear(config.n_scalars, config.hidden),
                nn.ReLU(),
                nn.Linear(config.hidden, config.hidden),
                nn.ReLU(),
            )
            joined += config.hidden
        self.fc = nn.Sequential(
            nn.Dropout(config.dropout),
            nn.Linear(joined, config.hidden),
            nn.ReLU(),
            nn.Dropout(config.dropout),
        )
        self.shape_head = nn.Linear(config.hidden, len(SHAPES))
        self.material_head = nn.Linear(config.hidden, len(MATERIALS))
        # standardisation of the scalar features, set from the training data (saved with it)
        self.register_buffer("scalar_mean", torch.zeros(config.n_scalars))
        self.register_buffer("scalar_std", torch.ones(config.n_scalars))

    def forward(
        self, signature: torch.Tensor, scalars: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Shape and material logits, each (batch, classes)."""
        h = self.signature_fc(self.trunk(signature).flatten(1))
        if self.config.n_scalars:
            if scalars is None:
                raise ValueError(f"this network needs {self.config.n_scalars} scalar features")
            z = self.scalar_fc((scalars - self.scalar_mean) / self.scalar_std)
            h = torch.cat([h, z], dim=1)
        h = self.fc(h)
        return self.shape_head(h), self.material_head(h)


class EnsembleNet(nn.Module):
    """Networks of one configuration whose shape and material probabilities are averaged.

    :meth:`forward` returns the logarithm of the members' mean probabilities, so that a
    softmax of its output (what :class:`Classifier` applies) is exactly that mean.
    """

    def __init__(self, members: list[SignatureNet]) -> None:
        super().__init__()
        if not members:
            raise ValueError("an ensemble needs at least one network")
        configs = {m.config for m in members}
        if len(configs) != 1:
            raise ValueError(f"the members' configurations differ: {sorted(map(str, configs))}")
        self.members = nn.ModuleList(members)
        self.config = members[0].config

    def forward(
        self, signature: torch.Tensor, scalars: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Log mean shape and material probabilities, each (batch, classes)."""
        outs = [m(signature, scalars) for m in self.members]
        k = math.log(len(outs))
        shape = torch.logsumexp(torch.stack([torch.log_softmax(o[0], 1) for o in outs]), 0)
        material = torch.logsumexp(torch.stack([torch.log_softmax(o[1], 1) for o in outs]), 0)
        return shape - k, material - k


@dataclass(frozen=True)
class Prediction:
    """One cloud's classification.

    Attributes
    ----------
    shape_probs : dict of str to float
        Probability of each shape class (sums to 1).
    material_probs : dict of str to float
        Probability of each material given an object (sums to 1).
    label : str
        The most probable shape class.
    material : str or None
        The most probable material; None when the label is ``none``.
    entropy : float
        Shannon entropy ``H(P)`` of the shape probabilities, nats.
    confidence : float
        ``r_sc = 1 - H(P) / log N`` (``N`` shape classes).
    """

    shape_probs: dict[str, float]
    material_probs: dict[str, float]
    label: str
    material: str | None
    entropy: float
    confidence: float


def shape_confidence(probs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Entropy ``H(P)`` (nats) and ``r_sc = 1 - H / log N`` of probabilities along the last axis.

    Parameters
    ----------
    probs : numpy.ndarray
        (..., N) non-negative, summing to 1 along the last axis.

    Returns
    -------
    entropy, r_sc : numpy.ndarray
        Shape ``probs.shape[:-1]``; ``r_sc`` is 1 for a certain answer and 0 for uniform.
    """
    p = np.asarray(probs, dtype=np.float64)
    n = p.shape[-1]
    logp = np.log(np.where(p > 0, p, 1.0))
    h = -np.sum(p * logp, axis=-1)
    return h, 1.0 - h / np.log(n)


class Classifier:
    """A trained :class:`SignatureNet` in evaluation mode, for one cloud or a batch."""

    def __init__(
        self,
        net: SignatureNet | EnsembleNet,
        device: str | torch.device = "cpu",
        mirror_average: bool = True,
    ) -> None:
        self.net = net.to(device).eval()
        self.device = torch.device(device)
        self.mirror_average = mirror_average

    @property
    def config(self) -> ClassifierConfig:
        return self.net.config

    @torch.inference_mode()
    def probabilities(
        self, signatures: np.ndarray, scalars: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Shape and material probabilities, (batch, len(SHAPES)) and (batch, len(MATERIALS)).

        With ``mirror_average`` (the default) they are the mean over the signature and its
        mirrors along x, y and both (:func:`scancloud.fisher.mirror_signature`): the
        symmetries the network was trained with, averaged out at inference.
        """
        sig = np.asarray(signatures, np.float32)
        views = [sig]
        if self.mirror_average:
            mx = mirror_signature(sig, 0)
            views += [mx, mirror_signature(sig, 1), mirror_signature(mx, 1)]
        x = torch.as_tensor(np.concatenate(views), device=self.device)
        s = None
        if scalars is not None:
            s = torch.as_tensor(np.tile(np.asarray(scalars, np.float32), (len(views), 1)))
            s = s.to(self.device)
        shape_logits, material_logits = self.net(x, s)
        n = sig.shape[0]
        ps = torch.softmax(shape_logits, 1).view(len(views), n, -1).mean(0)
        pm = torch.softmax(material_logits, 1).view(len(views), n, -1).mean(0)
        return ps.cpu().numpy().astype(np.float64), pm.cpu().numpy().astype(np.float64)

    def predict(self, signature: np.ndarray, scalars: np.ndarray | None = None) -> Prediction:
        """Classify one signature ``(C, m, m, m)`` (with its scalar features)."""
        ps, pm = self.probabilities(signature[None], None if scalars is None else scalars[None])
        ps, pm = ps[0], pm[0]
        h, r_sc = shape_confidence(ps)
        label = SHAPES[int(ps.argmax())]
        return Prediction(
            shape_probs={str(c): float(p) for c, p in zip(SHAPES, ps, strict=True)},
            material_probs={m.value: float(p) for m, p in zip(MATERIALS, pm, strict=True)},
            label=str(label),
            material=None if label is ShapeClass.NONE else MATERIALS[int(pm.argmax())].value,
            entropy=float(h),
            confidence=float(r_sc),
        )


def save_checkpoint(
    path: Path, net: SignatureNet | EnsembleNet, extra: dict[str, Any] | None = None
) -> None:
    """Write the network (or ensemble), its configuration and class lists to one file.

    The file is written beside the target and renamed onto it, so a reader never sees half.
    """
    payload = {
        "format": CHECKPOINT_FORMAT,
        "kind": "scancloud.classifier",
        "config": dataclasses.asdict(net.config),
        "members": len(net.members) if isinstance(net, EnsembleNet) else 0,
        "shapes": [str(s) for s in SHAPES],
        "materials": [m.value for m in MATERIALS],
        "state_dict": net.state_dict(),
        # plain JSON values only, so the file loads with ``weights_only=True``
        "extra": json.loads(json.dumps(extra or {}, default=str)),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def load_checkpoint(path: Path, device: str | torch.device = "cpu") -> tuple[Classifier, dict]:
    """Read a checkpoint of :func:`save_checkpoint`; returns the classifier and its ``extra``.

    A checkpoint without a ``members`` entry (written before ensembles) holds one network.

    Raises
    ------
    ValueError
        When the file is not a classifier checkpoint of this format or its classes differ.
    """
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds on a foreign file
        raise ValueError(f"{path} is not a readable classifier checkpoint: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("kind") != "scancloud.classifier":
        raise ValueError(f"{path} is not a scancloud classifier checkpoint")
    if payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path} has checkpoint format {payload.get('format')}, expected {CHECKPOINT_FORMAT}"
        )
    if payload["shapes"] != [str(s) for s in SHAPES] or payload["materials"] != [
        m.value for m in MATERIALS
    ]:
        raise ValueError(f"{path} was trained on other classes than this version's")
    config = ClassifierConfig(**payload["config"])
    members = int(payload.get("members", 0))
    net: SignatureNet | EnsembleNet = (
        EnsembleNet([SignatureNet(config) for _ in range(members)])
        if members
        else SignatureNet(config)
    )
    try:
        net.load_state_dict(payload["state_dict"])
    except RuntimeError as exc:
        raise ValueError(f"{path} does not match this network's layers: {exc}") from exc
    return Classifier(net, device), dict(payload["extra"])
