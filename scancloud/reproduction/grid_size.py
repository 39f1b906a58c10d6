"""Fig. 6: held-out shape accuracy against the signature's grid side ``m``, per medium.

One simulated data set (:func:`scancloud.shape_data.make_dataset`: every medium and shape,
30 % of the clouds from partial surveys) holds the signatures of every ``m``; one classifier
per ``m`` is trained on the same training split (:func:`scancloud.classifier_training.
train_classifier`) and scored on the same held-out clouds of full coverage. The classifiers
are kept: Table III's DDPG runs analyse with them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from scancloud.analysis import AnalysisConfig
from scancloud.classifier import Classifier
from scancloud.classifier_training import TrainConfig, evaluate, train_classifier
from scancloud.shape_data import DataConfig, Dataset, make_dataset


@dataclass
class GridSizeResult:
    """Fig. 6's numbers and the classifier of each grid side."""

    accuracy: dict[int, float]  # m -> held-out accuracy, full coverage, all media
    accuracy_by_medium: dict[int, dict[str, float]]
    n_test: int
    n_samples: int
    classifiers: dict[int, Classifier] = dataclasses.field(repr=False, default_factory=dict)
    analysis: dict[int, AnalysisConfig] = dataclasses.field(repr=False, default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready numbers (no networks)."""
        return {
            "accuracy": {str(m): v for m, v in self.accuracy.items()},
            "accuracy_by_medium": {str(m): v for m, v in self.accuracy_by_medium.items()},
            "n_test": self.n_test,
            "n_samples": self.n_samples,
        }


def grid_size_sweep(
    ms: tuple[int, ...],
    per_cell: int,
    epochs: int,
    seed: int,
    workers: int = 1,
    progress: Callable[[str], None] | None = None,
    data: Dataset | None = None,
) -> GridSizeResult:
    """Simulate the data set, train and score one classifier per grid side.

    Parameters
    ----------
    ms : tuple of int
        Grid sides.
    per_cell : int
        Clouds per (medium, shape).
    epochs : int
        Training epochs of each classifier.
    seed : int
        Seed of the data set and of the training split.
    workers : int
        Processes that simulate the clouds.
    progress : callable, optional
        Called with a line of text after each step.
    data : Dataset, optional
        A data set with signatures for every ``m`` to use instead of simulating one.

    Returns
    -------
    GridSizeResult
    """
    cfg = DataConfig(per_cell=per_cell, ms=tuple(sorted(set(ms))), seed=seed)
    if data is None:
        data = make_dataset(cfg, workers)
    if progress:
        progress(f"{len(data)} simulated clouds")
    result = GridSizeResult({}, {}, 0, len(data))
    train_cfg = TrainConfig(epochs=epochs, seed=seed)
    for m in ms:
        clf, _, test_idx = train_classifier(data, m, train_cfg)
        ev = evaluate(clf, data, test_idx, m)
        result.accuracy[m] = ev.accuracy_full
        result.accuracy_by_medium[m] = dict(ev.accuracy_full_by_medium)
        result.n_test = int(test_idx.size)
        result.classifiers[m] = clf
        result.analysis[m] = dataclasses.replace(cfg.analysis, m=m)
        if progress:
            progress(f"m = {m}: held-out accuracy {100 * ev.accuracy_full:.1f} %")
    return result
