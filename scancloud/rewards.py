"""The rewards of Algorithm 1: amplitude every step, RoI and classification periodically.

Per ``PAPER_NOTES.md`` (MDP and DDPG): on an ordinary step the reward is
``w_amp r_amp + C``; on a step that ran the RoI/classification it is
``w_amp r_amp + w_sc r_sc + w_roi r_roi`` and ``C`` becomes that ``r_sc``, carried to the
following ordinary steps. ``r_amp`` is the step's strongest normalised envelope peak, ``r_roi``
the RoI volume reward (:func:`scancloud.roi.r_roi`) and ``r_sc = 1 - H(P) / log N`` the
classifier's confidence (:func:`scancloud.classifier.shape_confidence`). The weights are
named ``w_*`` (the paper reuses alpha and beta, which here are the Renyi order and the stacks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RewardWeights:
    """Weights of Algorithm 1 and the period of its RoI/classification step.

    Attributes
    ----------
    w_amp, w_sc, w_roi : float
        Weights of ``r_amp``, ``r_sc`` and ``r_roi``.
    interval : int
        ``I``: steps between two RoI/classification runs, >= 1.
    """

    w_amp: float = 1.0
    w_sc: float = 1.0
    w_roi: float = 1.0
    interval: int = 25

    def __post_init__(self) -> None:
        if self.interval < 1:
            raise ValueError(f"interval must be >= 1, got {self.interval}")


def combine_rewards(
    r_amp: npt.ArrayLike,
    analysed: npt.ArrayLike,
    r_sc: npt.ArrayLike,
    r_roi: npt.ArrayLike,
    weights: RewardWeights,
    carried: float = 0.0,
) -> tuple[FloatArray, float]:
    """Rewards of consecutive steps, some of which ran the RoI/classification.

    Parameters
    ----------
    r_amp : array_like of float, shape (n,)
        Amplitude reward of each step.
    analysed : array_like of bool, shape (n,)
        Whether the step ran the RoI/classification.
    r_sc, r_roi : array_like of float, shape (n,)
        The analysis' rewards on analysed steps (ignored elsewhere; NaN allowed there).
    weights : RewardWeights
        ``w_amp``, ``w_sc``, ``w_roi``.
    carried : float
        ``C`` before the first step (the ``r_sc`` of the last analysis before them).

    Returns
    -------
    reward : ndarray of float64, shape (n,)
        ``w_amp r_amp + C`` on ordinary steps, ``w_amp r_amp + w_sc r_sc + w_roi r_roi`` on
        analysed ones.
    carried : float
        ``C`` after the last step.
    """
    amp = np.asarray(r_amp, dtype=np.float64)
    done = np.asarray(analysed, dtype=bool)
    sc = np.asarray(r_sc, dtype=np.float64)
    roi = np.asarray(r_roi, dtype=np.float64)
    if not amp.shape == done.shape == sc.shape == roi.shape or amp.ndim != 1:
        raise ValueError("r_amp, analysed, r_sc and r_roi must be 1-D of one length")
    if amp.size == 0:
        return np.zeros(0), float(carried)
    # C on each step: r_sc of the latest analysed step strictly before it (or ``carried``)
    last = np.maximum.accumulate(np.where(done, np.arange(amp.size), -1))
    before = np.concatenate([[-1], last[:-1]])
    c = np.where(before >= 0, sc[np.maximum(before, 0)], carried)
    periodic = weights.w_sc * np.where(done, sc, 0.0) + weights.w_roi * np.where(done, roi, 0.0)
    reward = weights.w_amp * amp + np.where(done, periodic, c)
    after = float(sc[last[-1]]) if amp.size and last[-1] >= 0 else float(carried)
    return reward, after


class RewardTracker:
    """Algorithm 1's reward one step at a time (the environment's and the live cart's).

    Counts the steps since the last RoI/classification run; :meth:`due` says when the next
    one is (every ``weights.interval`` steps).
    """

    def __init__(self, weights: RewardWeights | None = None) -> None:
        self.weights = weights or RewardWeights()
        self.carried = 0.0
        self.since_analysis = 0

    @property
    def due(self) -> bool:
        """Whether this step should run the RoI/classification."""
        return self.since_analysis + 1 >= self.weights.interval

    def step(self, r_amp: float, r_sc: float | None = None, r_roi: float | None = None) -> float:
        """The reward of one step; pass ``r_sc`` and ``r_roi`` when the step ran the analysis."""
        analysed = r_sc is not None
        if analysed and r_roi is None:
            raise ValueError("an analysed step needs both r_sc and r_roi")
        reward, self.carried = combine_rewards(
            [r_amp],
            [analysed],
            [r_sc if analysed else 0.0],
            [r_roi if analysed else 0.0],
            self.weights,
            self.carried,
        )
        self.since_analysis = 0 if analysed else self.since_analysis + 1
        return float(reward[0])
