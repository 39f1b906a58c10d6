"""Repeated coverage in a ScanCloud: the A-scans that first covered their ground.

A lawnmower survey records each spot of ground once: its A-scans lie a trace spacing apart
along its lines and a line spacing apart across them. A cart that steers itself (the adaptive
survey) drives back over ground it has recorded and records it again, so part of its cloud is
covered twice or more, more densely than any survey the classifier learnt from. The analysis
reads such a cloud as the survey that recorded each spot once would have made it:
:func:`first_coverage` keeps the points of the A-scans that were the first to cover their
ground, and drops those of every later A-scan within a radius of one kept before it: half
the trace spacing of the surveys the classifier learnt from (0.05 m), or half the cloud's
own spacing where it was recorded more densely.

A-scans are told apart by their position (every point of an A-scan carries its antenna
position), so A-scans recorded at exactly one position count as one and keep all their
points (a cart standing still). They are ordered by their first point: acquisition order in
the environment; in the service, id order, which is frame order (a frame's points are stored
in spatial order, so of two A-scans of one frame over one spot either may be kept).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree


def revisit_radius(xy: np.ndarray, radius_m: float) -> float:
    """The radius within which an A-scan re-covers an earlier one's ground, m.

    Parameters
    ----------
    xy : numpy.ndarray
        float (k, 2), the A-scans' positions in acquisition order, m.
    radius_m : float
        The largest radius (half the nominal trace spacing), m.

    Returns
    -------
    float
        ``min(radius_m, s / 2)`` with ``s`` the median distance between consecutive A-scans:
        a survey recorded more densely than the nominal spacing (the simulator's 2 cm, a
        field recording's 1-2 cm) keeps its consecutive traces, which cover neighbouring
        ground. (Where few of its A-scans hold points, consecutive ones lie farther apart
        and the radius stays at ``radius_m``.)

    Examples
    --------
    >>> xy = np.array([[0.0, 0.0], [0.01, 0.0], [0.02, 0.0], [0.03, 0.0]])
    >>> round(revisit_radius(xy, 0.025), 9)
    0.005
    """
    if xy.shape[0] < 2:
        return float(radius_m)
    steps = np.hypot(*np.diff(xy, axis=0).T)
    return float(min(radius_m, 0.5 * np.median(steps)))


def first_coverage(x: npt.ArrayLike, y: npt.ArrayLike, radius_m: float) -> npt.NDArray[np.bool_]:
    """The points of the A-scans that first covered their ground.

    Parameters
    ----------
    x, y : array_like of float, shape (n,)
        The points' antenna positions, m, in acquisition order; the points of one A-scan
        share its position exactly.
    radius_m : float
        Half the nominal trace spacing, m (> 0); a cloud sampled more densely uses half its
        own spacing (:func:`revisit_radius`).

    Returns
    -------
    numpy.ndarray
        bool (n,): True for the points of an A-scan kept. The A-scans are taken in order; one
        within the radius of an A-scan kept before it is dropped (a greedy pass, so an A-scan
        near a dropped one only is kept). A cloud sampled once everywhere keeps every point.

    Raises
    ------
    ValueError
        When ``x`` and ``y`` differ in shape or ``radius_m <= 0``.

    Examples
    --------
    Two passes over one line, the second 1 cm to the side of the first:

    >>> x = [0.0, 0.05, 0.1, 0.1, 0.05, 0.0]
    >>> y = [0.0, 0.0, 0.0, 0.01, 0.01, 0.01]
    >>> first_coverage(x, y, 0.025).tolist()
    [True, True, True, False, False, False]
    """
    px, py = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if px.shape != py.shape or px.ndim != 1:
        raise ValueError(f"x and y must be 1-D of one shape, got {px.shape} and {py.shape}")
    if not radius_m > 0:
        raise ValueError(f"radius_m must be > 0, got {radius_m}")
    if px.size == 0:
        return np.ones(0, bool)
    # one complex key per position: a 1-D sort, several times faster than unique rows
    key = np.stack([px, py], axis=1).view(np.complex128).ravel()
    positions, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # A-scans in acquisition order
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    xy = np.stack([positions.real, positions.imag], axis=1)[order]
    tree = cKDTree(xy, balanced_tree=False, compact_nodes=False)  # builds in half the time
    pairs = tree.query_pairs(revisit_radius(xy, radius_m), output_type="ndarray")
    keep = np.ones(xy.shape[0], bool)
    if pairs.size:
        # by the later A-scan, so an earlier one's fate is settled before it is read
        pairs = pairs[np.lexsort((pairs[:, 0], pairs[:, 1]))]
        for i, j in pairs.tolist():
            if keep[i]:
                keep[j] = False
    return keep[rank[inverse.reshape(-1)]]
