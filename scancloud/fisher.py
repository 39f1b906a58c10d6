"""The ScanCloud signature: the 3D modified Fisher vector (3DmFV) of a point cloud.

Paper Sec. IV-A-3 classifies the shape of a region of interest from its 3DmFV (Ben-Shabat,
Lindenbaum and Fischer, 2018): the gradients of the log-likelihood of the points under a fixed
Gaussian mixture, with ``m**3`` Gaussians on a uniform grid in ``[-1, 1]**3``, pooled over the
points by max, min and sum. The chain:

1. :func:`normalise_cloud` centres the cloud and scales it isotropically into the unit ball;
2. :func:`grid_gaussians` gives the mixture (means on the grid, equal weights, one sigma);
3. :func:`fisher_features` gives the raw ``(20, m**3)`` gradients;
4. :func:`fisher_vector` applies the signed square root and the L2 normalisation and returns
   the ``(20, m, m, m)`` float32 tensor that the 3D CNN takes;
5. :func:`signature` does all of it from the ``x``, ``y``, ``depth`` columns of a cloud.

Formulas, feature order and normalisation follow the reference implementation,
3DmFV-Net's ``get_3dmfv`` (TensorFlow) and 3DmFV-Net-MATLAB's ``compute_3dmfv``.
"""

from __future__ import annotations

import functools
import operator
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

M_MIN = 3
"""Fewest Gaussians per axis accepted by :func:`grid_gaussians`."""
M_MAX = 11
"""Most Gaussians per axis accepted by :func:`grid_gaussians`."""

FEATURE_NAMES: tuple[str, ...] = (
    "pi_max",
    "pi_sum",
    "mu_max_x",
    "mu_max_y",
    "mu_max_z",
    "mu_min_x",
    "mu_min_y",
    "mu_min_z",
    "mu_sum_x",
    "mu_sum_y",
    "mu_sum_z",
    "sigma_max_x",
    "sigma_max_y",
    "sigma_max_z",
    "sigma_min_x",
    "sigma_min_y",
    "sigma_min_z",
    "sigma_sum_x",
    "sigma_sum_y",
    "sigma_sum_z",
)
"""Names of the 20 feature channels, in the order of the first axis of the signature.

``pi`` is the gradient with respect to the Gaussian weight, ``mu`` with respect to the mean and
``sigma`` with respect to the standard deviation; ``max``, ``min`` and ``sum`` the pooling over
the points; ``x``, ``y``, ``z`` the axis (``z`` is depth). This is the reference's order:
``[d_pi, d_mu, d_sigma]`` with ``d_pi = [max, sum]`` and ``d_mu``, ``d_sigma`` each
``[max (x, y, z), min (x, y, z), sum (x, y, z)]``.
"""
N_FEATURES = len(FEATURE_NAMES)

POWER_EPS = 1e-12
"""Floor of ``|v|`` under the signed square root (the reference's ``epsilon``)."""
L2_EPS = 1e-12
"""Floor of the squared norm in the L2 normalisation (``tf.nn.l2_normalize``'s default)."""

DEFAULT_CHUNK = 512
"""Points per block in :func:`fisher_features`; the working set is about ``40 * chunk * m**3``
bytes (20 MiB at ``m = 11``)."""
DEFAULT_MAX_POINTS = 8192
"""Points :func:`signature` keeps by default (see :func:`subsample_indices`)."""

L2Mode = Literal["channel", "global"]
CentreMode = Literal["bbox", "centroid"]


@dataclass(frozen=True, eq=False)
class Gaussians:
    """A Gaussian mixture with its means on a uniform 3D grid, equal weights and one sigma.

    Build it with :func:`grid_gaussians`; :func:`fisher_features` relies on the grid structure
    (the soft assignment factorises over the axes), which ``__post_init__`` checks.

    Attributes
    ----------
    m : int
        Gaussians per axis; ``K = m**3`` in all.
    axis : numpy.ndarray
        float64 (m,), the grid coordinates of one axis, ``(2 i - (m - 1)) / m``, i.e.
        ``linspace(1/m - 1, 1 - 1/m, m)`` without its rounding.
    means : numpy.ndarray
        float64 (K, 3), read-only; C order with x slowest: row ``(i * m + j) * m + k`` is
        ``(axis[i], axis[j], axis[k])``, so ``reshape(m, m, m)`` of a per-Gaussian quantity maps
        ``[i, j, k]`` to the Gaussian at ``(x_i, y_j, z_k)``.
    weights : numpy.ndarray
        float64 (K,), read-only, all ``1 / K``.
    sigma : float
        Standard deviation shared by every Gaussian and axis (isotropic, diagonal covariance).
    """

    m: int
    axis: np.ndarray
    means: np.ndarray
    weights: np.ndarray
    sigma: float

    def __post_init__(self) -> None:
        m = self.m
        if self.axis.shape != (m,) or self.means.shape != (m**3, 3):
            raise ValueError(
                f"axis must be ({m},) and means ({m**3}, 3), "
                f"got {self.axis.shape} and {self.means.shape}"
            )
        if not np.array_equal(self.means, _grid_means(self.axis)):
            raise ValueError("means must be the C-order product grid of axis")
        if self.weights.shape != (m**3,) or not np.all(self.weights == self.weights[0]):
            raise ValueError("weights must be equal, one per Gaussian")
        if not (np.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"sigma must be finite and > 0, got {self.sigma}")
        for a in (self.axis, self.means, self.weights):
            a.flags.writeable = False

    @property
    def n(self) -> int:
        """Number of Gaussians, ``m**3``."""
        return self.m**3


def _grid_means(axis: np.ndarray) -> np.ndarray:
    gx, gy, gz = np.meshgrid(axis, axis, axis, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)


def grid_gaussians(m: int, sigma: float | None = None) -> Gaussians:
    """The 3DmFV mixture: ``m**3`` Gaussians on a uniform grid in ``[-1, 1]**3``.

    Parameters
    ----------
    m : int
        Gaussians per axis, ``3 <= m <= 11``.
    sigma : float, optional
        Shared standard deviation; default ``1 / m``, half the grid spacing (3DmFV's choice:
        3DmFV-Net trains ``m = 8`` with variance 0.0156 and ``m = 5`` with 0.04).

    Returns
    -------
    Gaussians
        Means ``(axis[i], axis[j], axis[k])`` with ``axis = (2 i - (m - 1)) / m`` (the
        ``linspace(1/m - 1, 1 - 1/m, m)`` of the paper, computed exactly) in C order (x slowest),
        weights ``1 / m**3``. Cached: the same ``m`` and ``sigma`` return
        the same (immutable) object.

    Raises
    ------
    ValueError
        If ``m`` is not an integer in ``[3, 11]`` or ``sigma`` is not finite and positive.

    Examples
    --------
    >>> g = grid_gaussians(3)
    >>> g.axis.round(4).tolist(), g.means.shape, g.sigma
    ([-0.6667, 0.0, 0.6667], (27, 3), 0.3333333333333333)
    """
    try:
        if isinstance(m, bool):
            raise TypeError
        m = operator.index(m)
    except TypeError:
        raise ValueError(f"m must be an integer in [{M_MIN}, {M_MAX}], got {m!r}") from None
    if not M_MIN <= m <= M_MAX:
        raise ValueError(f"m must be an integer in [{M_MIN}, {M_MAX}], got {m}")
    return _grid_gaussians(m, 1.0 / m if sigma is None else float(sigma))


@functools.lru_cache(maxsize=32)
def _grid_gaussians(m: int, s: float) -> Gaussians:
    # (2i - (m - 1)) / m is linspace(1/m - 1, 1 - 1/m, m) correctly rounded: exactly symmetric,
    # exactly 0 in the middle for odd m, and exactly {-2/3, 0, 2/3} for m = 3.
    axis = (2.0 * np.arange(m) - (m - 1)) / m
    k = m**3
    return Gaussians(m=m, axis=axis, means=_grid_means(axis), weights=np.full(k, 1.0 / k), sigma=s)


class NormalisedCloud(NamedTuple):
    """A cloud moved into the unit ball, ``points = (original - centre) / scale``.

    Attributes
    ----------
    points : numpy.ndarray
        float64 (n, 3), every row of norm ``<= 1`` (one of norm 1 unless degenerate).
    centre : numpy.ndarray
        float64 (3,), in the input's units (metres for a ScanCloud).
    scale : float
        In the input's units; 1.0 for a degenerate cloud (one point, or all identical).
    """

    points: np.ndarray
    centre: np.ndarray
    scale: float


def _check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got shape {p.shape}")
    if p.shape[0] == 0:
        raise ValueError("points is empty: the Fisher vector of no points is undefined")
    if not np.isfinite(p).all():
        raise ValueError("points contains NaN or inf")
    return p


def _check_weights(weights: np.ndarray | None, n: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n,):
        raise ValueError(f"weights must be ({n},), got shape {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError("weights must be finite and >= 0")
    if not w.sum() > 0:
        raise ValueError("weights must not all be zero")
    return w


def normalise_cloud(
    points: np.ndarray,
    weights: np.ndarray | None = None,
    *,
    centre: CentreMode = "bbox",
) -> NormalisedCloud:
    """Centre a cloud and scale it isotropically into the unit ball.

    Parameters
    ----------
    points : numpy.ndarray
        float (n, 3), ``n >= 1``, finite; for a ScanCloud ``(x_m, y_m, depth_m)``.
    weights : numpy.ndarray, optional
        float (n,), ``>= 0``, not all zero; used only by ``centre="centroid"``.
    centre : {"bbox", "centroid"}
        ``"bbox"`` (default): the centre of the axis-aligned bounding box, which does not move
        with the sampling density (dense where the trajectory lingers, sparse between passes).
        ``"centroid"``: the (``weights``-weighted) mean.

    Returns
    -------
    NormalisedCloud
        ``(points, centre, scale)`` with ``points = (input - centre) / scale``.

    Raises
    ------
    ValueError
        If ``points`` is not (n, 3), is empty or holds NaN or inf, or ``weights`` is invalid.

    Notes
    -----
    ``scale = max_i ||p_i - c||``, one factor for all three axes, so the aspect ratio (and with
    it the shape: a pipe is long, a sphere round) survives. A degenerate cloud (one point, or
    all points equal) has ``scale = 0``; it is given ``scale = 1`` and lands on the origin.
    The result is invariant to translation and to uniform scaling of the input (up to
    rounding) and, for ``"bbox"`` and for unweighted ``"centroid"``, to the order of the points.
    """
    p = _check_points(points)
    w = _check_weights(weights, p.shape[0])
    if centre == "bbox":
        c = 0.5 * (p.min(axis=0) + p.max(axis=0))
    elif centre == "centroid":
        c = np.average(p, axis=0, weights=w)
    else:
        raise ValueError(f"centre must be 'bbox' or 'centroid', got {centre!r}")
    q = p - c
    radius = float(np.sqrt(np.max(np.einsum("ij,ij->i", q, q))))
    scale = radius if radius > 0 else 1.0
    q /= scale
    return NormalisedCloud(points=q, centre=c, scale=scale)


_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_SEED = np.uint64(0x9E3779B97F4A7C15)


def _splitmix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def subsample_indices(points: np.ndarray, max_points: int) -> np.ndarray:
    """Indices of a deterministic pseudo-random subsample of at most ``max_points`` points.

    Parameters
    ----------
    points : numpy.ndarray
        float (n, 3).
    max_points : int
        ``>= 1``; with ``n <= max_points`` every index is returned.

    Returns
    -------
    numpy.ndarray
        int64 (min(n, max_points),), increasing.

    Notes
    -----
    Each point gets a 64-bit hash of the bits of its three float64 coordinates (splitmix64
    mixing) and the ``max_points`` smallest hashes are kept. The choice depends only on the
    coordinates, not on the order of the rows or on any random state, so a cloud and any
    permutation of it give the same subset and the same signature; it is spatially unbiased
    (a hash is not correlated with position), unlike a stride through rows in trajectory order.
    """
    max_points = operator.index(max_points)
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points}")
    p = np.asarray(points, dtype=np.float64)
    n = p.shape[0]
    if n <= max_points:
        return np.arange(n, dtype=np.int64)
    bits = np.ascontiguousarray(p + 0.0).view(np.uint64)  # + 0.0 turns -0.0 into 0.0
    h = np.full(n, _SEED, dtype=np.uint64)
    for d in range(3):
        h = _splitmix(h ^ bits[:, d])
    idx = np.argpartition(h, max_points - 1)[:max_points]
    idx.sort()
    return idx.astype(np.int64, copy=False)


def _axis_factors(xd: np.ndarray, g: Gaussians) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-axis soft assignment and its first and second moments, each float64 (m, c)."""
    u = (xd[None, :] - g.axis[:, None]) / g.sigma
    logit = -0.5 * u * u
    logit -= logit.max(axis=0)  # log-sum-exp shift: the largest term is exp(0) = 1
    p = np.exp(logit)
    p /= p.sum(axis=0)
    pu = p * u
    return p, pu, pu * u - p


_GEMM_BLOCK = 32


def _contract(f: np.ndarray, pair: np.ndarray) -> np.ndarray:
    """``f @ pair.T`` over the point axis, as a stack of small products.

    Each product sees at most ``_GEMM_BLOCK`` points, below OpenBLAS's threading threshold: a
    threaded product this small gains nothing and leaves worker threads spinning on the cores
    the element-wise work needs (measured: twice the CPU time and up to twice the wall time).
    """
    r, c = f.shape
    full = c - c % _GEMM_BLOCK
    out = np.zeros((r, pair.shape[0]))
    if full:
        fb = np.ascontiguousarray(f[:, :full].reshape(r, -1, _GEMM_BLOCK).transpose(1, 0, 2))
        pb = np.ascontiguousarray(pair[:, :full].reshape(-1, full // _GEMM_BLOCK, _GEMM_BLOCK))
        out += np.matmul(fb, pb.transpose(1, 2, 0)).sum(axis=0)
    if full < c:
        out += f[:, full:] @ pair[:, full:].T
    return out


def fisher_features(
    points: np.ndarray,
    gaussians: Gaussians,
    *,
    chunk: int = DEFAULT_CHUNK,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Raw 3DmFV gradients of a cloud, before the signed square root and L2 normalisation.

    Parameters
    ----------
    points : numpy.ndarray
        float (n, 3), ``n >= 1``, finite; normally from :func:`normalise_cloud`.
    gaussians : Gaussians
        From :func:`grid_gaussians`.
    chunk : int
        Points processed per block; changes speed and memory, not the result (sums are
        accumulated in float64; maxima and minima, float32, do not depend on the blocks).
    weights : numpy.ndarray, optional
        float (n,), ``>= 0``, not all zero. Points of weight 0 are dropped; the others count
        ``a_i = weights_i * n' / sum(weights)`` times (mean 1 over the ``n'`` kept points), so
        all-equal weights give the unweighted result.

    Returns
    -------
    numpy.ndarray
        float64 (20, K), ``K = m**3``; rows in the order of :data:`FEATURE_NAMES`, columns in
        the order of ``gaussians.means``.

    Raises
    ------
    ValueError
        If ``points`` is not (n, 3), is empty or holds NaN or inf, or ``weights`` is invalid.

    Notes
    -----
    With ``u_ik = (x_i - mu_k) / sigma`` (per axis), the soft assignment
    ``gamma_ik = w_k N(x_i; mu_k, sigma^2 I) / sum_j w_j N(x_i; mu_j, sigma^2 I)`` and the
    per-point terms

    * ``d_pi_ik    = (gamma_ik - w_k) / sqrt(w_k)``,
    * ``d_mu_ik    = gamma_ik u_ik / sqrt(w_k)``,
    * ``d_sigma_ik = gamma_ik (u_ik**2 - 1) / sqrt(2 w_k)``,

    the features of Gaussian ``k`` are ``max_i``, ``min_i`` and ``sum_i`` of the terms, each
    divided by the number of points ``N`` (``d_pi``: max and sum only), as in 3DmFV-Net's
    ``get_3dmfv``. With weights, each term is multiplied by ``a_i``.

    Because the weights are equal and the covariance is ``sigma^2 I`` on a product grid,
    ``gamma_ik = p^x_{i,a} p^y_{i,b} p^z_{i,c}`` exactly, with ``k = (a, b, c)`` and ``p^x``
    the softmax over the ``m`` grid coordinates of ``-(x_i - axis_a)**2 / (2 sigma**2)``.
    The softmaxes are computed with the log-sum-exp shift, so no point underflows to 0/0
    however far it lies from the grid (the reference divides densities and can). Sums are
    three-factor contractions done by matrix products; maxima and minima are taken over
    float32 products of the factors, block by block, so memory stays ``O(chunk * K)``.
    """
    p = _check_points(points)
    a = _check_weights(weights, p.shape[0])
    if a is not None:
        keep = a > 0
        p, a = p[keep], a[keep]
        a = a * (a.shape[0] / a.sum())
    chunk = operator.index(chunk)
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    g = gaussians
    m, k, n = g.m, g.n, p.shape[0]
    m2 = m * m

    # Running pools. Axis order of the blocks: x pools come out as (a, bc), y pools as
    # (b, ac) and z pools as (c, ab); they are transposed to (a, b, c) at the end.
    n_max = 7  # pi, mu x/y/z, sigma x/y/z
    run_max = np.full((n_max, m, m2), -np.inf, dtype=np.float32)
    run_min = np.full((n_max - 1, m, m2), np.inf, dtype=np.float32)
    sum_x = np.zeros((3 * m, m2))  # gamma, gamma u_x, gamma (u_x^2 - 1) against (b, c)
    sum_y = np.zeros((2 * m, m2))  # gamma u_y, gamma (u_y^2 - 1) against (a, c)
    sum_z = np.zeros((2 * m, m2))  # gamma u_z, gamma (u_z^2 - 1) against (a, b)
    block = np.empty((m, m2, min(chunk, n)), dtype=np.float32)
    pooled = np.empty((m, m2), dtype=np.float32)
    w0 = float(g.weights[0])

    for start in range(0, n, chunk):
        x = p[start : start + chunk]
        c = x.shape[0]
        (px, ux, vx), (py, uy, vy), (pz, uz, vz) = (_axis_factors(x[:, d], g) for d in range(3))
        pair_yz = (py[:, None, :] * pz[None, :, :]).reshape(m2, c)
        pair_xz = (px[:, None, :] * pz[None, :, :]).reshape(m2, c)
        pair_xy = (px[:, None, :] * py[None, :, :]).reshape(m2, c)
        if a is not None:
            ac = a[start : start + c]
            pair_yz *= ac
            pair_xz *= ac
            pair_xy *= ac
        sum_x += _contract(np.concatenate([px, ux, vx]), pair_yz)
        sum_y += _contract(np.concatenate([uy, vy]), pair_xz)
        sum_z += _contract(np.concatenate([uz, vz]), pair_xy)

        t = block[:, :, :c]
        for pair, factors, slots in (
            (pair_yz, (px, ux, vx), (0, 1, 4)),
            (pair_xz, (uy, vy), (2, 5)),
            (pair_xy, (uz, vz), (3, 6)),
        ):
            pair32 = pair.astype(np.float32)[None, :, :]
            for factor, slot in zip(factors, slots, strict=True):
                np.multiply(factor.astype(np.float32)[:, None, :], pair32, out=t)
                if slot == 0 and a is not None:  # max_i a_i (gamma_ik - w_k)
                    t -= np.float32(w0) * ac.astype(np.float32)
                np.maximum.reduce(t, axis=2, out=pooled)
                np.maximum(run_max[slot], pooled, out=run_max[slot])
                if slot:
                    np.minimum.reduce(t, axis=2, out=pooled)
                    np.minimum(run_min[slot - 1], pooled, out=run_min[slot - 1])

    def to_abc(pool: np.ndarray, axis: int) -> np.ndarray:
        """(m, m*m) block pooled along axis 0=x, 1=y, 2=z -> (K,) in (a, b, c) order."""
        cube = pool.astype(np.float64).reshape(m, m, m)
        order = ((0, 1, 2), (1, 0, 2), (1, 2, 0))[axis]
        return cube.transpose(order).reshape(k)

    s0 = to_abc(sum_x[:m], 0)
    sums_mu = [to_abc(sum_x[m : 2 * m], 0), to_abc(sum_y[:m], 1), to_abc(sum_z[:m], 2)]
    sums_sigma = [to_abc(sum_x[2 * m :], 0), to_abc(sum_y[m:], 1), to_abc(sum_z[m:], 2)]
    pi_max = to_abc(run_max[0], 0)
    if a is None:
        pi_max = pi_max - w0
    mu_max = [to_abc(run_max[1 + d], d) for d in range(3)]
    mu_min = [to_abc(run_min[d], d) for d in range(3)]
    sigma_max = [to_abc(run_max[4 + d], d) for d in range(3)]
    sigma_min = [to_abc(run_min[3 + d], d) for d in range(3)]

    out = np.empty((N_FEATURES, k))
    out[0] = pi_max
    out[1] = s0 - w0 * n  # sum_i a_i (gamma_ik - w_k), with sum_i a_i = n
    out[2:5], out[5:8], out[8:11] = mu_max, mu_min, sums_mu
    out[11:14], out[14:17], out[17:20] = sigma_max, sigma_min, sums_sigma
    sqrt_w = np.sqrt(g.weights)
    out[:2] /= n * sqrt_w
    out[2:11] /= n * sqrt_w
    out[11:] /= n * np.sqrt(2.0 * g.weights)
    return out


def normalise_features(raw: np.ndarray, l2: L2Mode = "channel") -> np.ndarray:
    """Signed square root, then L2 normalisation, of raw features.

    Parameters
    ----------
    raw : numpy.ndarray
        float (20, K), from :func:`fisher_features`.
    l2 : {"channel", "global"}
        ``"channel"`` (default, the reference): each of the 20 feature channels is divided by
        its norm over the ``K`` Gaussians. ``"global"``: the whole vector by its norm.

    Returns
    -------
    numpy.ndarray
        float64 (20, K).

    Notes
    -----
    ``v <- sign(v) sqrt(max(|v|, 1e-12))``, then ``v <- v / sqrt(max(sum v**2, 1e-12))``, the
    order and floors of 3DmFV-Net's ``get_3dmfv`` (power normalisation, then
    ``tf.nn.l2_normalize`` over the Gaussian axis of each of ``d_pi``, ``d_mu``, ``d_sigma``,
    i.e. per channel; 3DmFV-Net-MATLAB's ``compute_3dmfv`` does the same). ``"channel"`` also
    cancels the ``1 / N`` of the max and min channels, so their weight against the sum channels
    does not depend on the number of points; with ``"global"`` it does.
    """
    v = np.sign(raw) * np.sqrt(np.maximum(np.abs(raw), POWER_EPS))
    if l2 == "channel":
        sq = np.einsum("ij,ij->i", v, v)[:, None]
    elif l2 == "global":
        sq = np.array(np.einsum("ij,ij->", v, v))
    else:
        raise ValueError(f"l2 must be 'channel' or 'global', got {l2!r}")
    return v / np.sqrt(np.maximum(sq, L2_EPS))


def fisher_vector(
    points: np.ndarray,
    gaussians: Gaussians,
    chunk: int = DEFAULT_CHUNK,
    *,
    weights: np.ndarray | None = None,
    l2: L2Mode = "channel",
) -> np.ndarray:
    """The 3DmFV of a normalised cloud, shaped for a 3D CNN.

    Parameters
    ----------
    points : numpy.ndarray
        float (n, 3), ``n >= 1``, finite, normally inside the unit ball
        (:func:`normalise_cloud`).
    gaussians : Gaussians
        From :func:`grid_gaussians`.
    chunk : int
        Points per block (speed and memory only; see :func:`fisher_features`).
    weights : numpy.ndarray, optional
        float (n,) per-point weights (see :func:`fisher_features`).
    l2 : {"channel", "global"}
        L2 normalisation (see :func:`normalise_features`); ``"channel"`` is the reference's.

    Returns
    -------
    numpy.ndarray
        float32 (20, m, m, m). Channel ``c`` is ``FEATURE_NAMES[c]``; ``[c, i, j, k]`` belongs
        to the Gaussian at ``(axis[i], axis[j], axis[k])`` (x, y, z). With ``"channel"`` every
        channel has unit L2 norm (a channel that is zero everywhere stays zero); with
        ``"global"`` the whole tensor has.

    Raises
    ------
    ValueError
        If ``points`` is empty (the Fisher vector of no points is undefined: callers decide
        what an empty region means), not (n, 3), or holds NaN or inf.

    Notes
    -----
    Invariant to the order of the points; cost about ``20 * n * m**3`` float32 operations,
    memory ``O(chunk * m**3)`` (about 20 MiB at ``m = 11`` and the default chunk, whatever
    ``n``).
    """
    raw = fisher_features(points, gaussians, chunk=chunk, weights=weights)
    m = gaussians.m
    return normalise_features(raw, l2).astype(np.float32).reshape(N_FEATURES, m, m, m)


def signature(
    x: np.ndarray,
    y: np.ndarray,
    depth: np.ndarray,
    m: int,
    weights: np.ndarray | None = None,
    *,
    centre: CentreMode = "bbox",
    max_points: int | None = DEFAULT_MAX_POINTS,
    l2: L2Mode = "channel",
    chunk: int = DEFAULT_CHUNK,
) -> np.ndarray:
    """The signature of a ScanCloud region: normalise, subsample, 3DmFV.

    Parameters
    ----------
    x, y, depth : numpy.ndarray
        float (n,) each, metres; ``depth`` positive downwards, used as the z axis unchanged.
    m : int
        Gaussians per axis, ``3 <= m <= 11``.
    weights : numpy.ndarray, optional
        float (n,), ``>= 0`` (e.g. normalised amplitude): weights the Fisher vector (see
        :func:`fisher_features`) and, with ``centre="centroid"``, the centre.
    centre : {"bbox", "centroid"}
        See :func:`normalise_cloud`.
    max_points : int or None
        Clouds larger than this are reduced to ``max_points`` points by
        :func:`subsample_indices` (deterministic, order-independent) after normalisation,
        which uses every point. None keeps all points. The cost is linear in the points kept:
        5 to 9 us per point at ``m = 8`` on one CPU core, growing as ``m**3``. The default,
        8192, keeps the signature under 0.1 s whatever the cloud's size, leaving most of the
        250 ms analysis budget at 100,000 points to the RoI and the CNN; 3DmFV-Net itself
        uses 1024 to 2048 points per cloud. Use the same value for training and inference.
    l2 : {"channel", "global"}
        See :func:`normalise_features`.
    chunk : int
        See :func:`fisher_features`.

    Returns
    -------
    numpy.ndarray
        float32 (20, m, m, m), see :func:`fisher_vector`.

    Raises
    ------
    ValueError
        If the columns differ in length, the cloud is empty or holds NaN or inf, ``weights`` is
        invalid, or ``m`` is out of range.

    Notes
    -----
    Invariant to translation and uniform scaling of ``(x, y, depth)`` (up to rounding) and
    to the order of the points. When subsampling, the subset is chosen from the raw
    coordinates, so a translated or scaled copy of a cloud keeps a different (statistically
    equivalent) subset.
    """
    g = grid_gaussians(m)
    cols = [np.asarray(v, dtype=np.float64) for v in (x, y, depth)]
    if not all(v.ndim == 1 and v.shape == cols[0].shape for v in cols):
        raise ValueError(f"x, y, depth must be 1-D of one length, got {[v.shape for v in cols]}")
    points = np.stack(cols, axis=1)
    w = _check_weights(weights, points.shape[0])
    cloud = normalise_cloud(points, w, centre=centre)
    q = cloud.points
    if max_points is not None and q.shape[0] > max_points:
        idx = subsample_indices(points, max_points)
        q = q[idx]
        w = None if w is None else w[idx]
    return fisher_vector(q, g, chunk, weights=w, l2=l2)


def mirror_channels(axis: int) -> tuple[np.ndarray, np.ndarray]:
    """How the 20 channels map when the cloud is mirrored along one axis (0 x, 1 y, 2 depth).

    Mirroring ``u -> -u`` on that axis reverses the grid along it and, per point, negates the
    mean gradient's component on it: its ``max`` becomes minus the old ``min`` and its ``sum``
    changes sign; the weight and sigma gradients (even in ``u``) are unchanged. The signed
    square root and per-channel L2 norm commute with this. So the mirrored signature is
    ``sign[:, None, None, None] * sig[perm]`` reversed along grid axis ``axis``.

    Returns
    -------
    perm : numpy.ndarray
        int64 (20,), source channel of each output channel.
    sign : numpy.ndarray
        float32 (20,), +1 or -1.
    """
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis}")
    names = list(FEATURE_NAMES)
    c = "xyz"[axis]
    perm = np.arange(N_FEATURES)
    sign = np.ones(N_FEATURES, np.float32)
    hi, lo, total = (
        names.index(f"mu_max_{c}"),
        names.index(f"mu_min_{c}"),
        names.index(f"mu_sum_{c}"),
    )
    perm[hi], perm[lo] = lo, hi
    sign[[hi, lo, total]] = -1.0
    return perm, sign


def mirror_signature(sig: np.ndarray, axis: int) -> np.ndarray:
    """The signature of the mirrored cloud (see :func:`mirror_channels`); ``(..., 20, m, m, m)``."""
    perm, sign = mirror_channels(axis)
    out = np.take(sig, perm, axis=-4) * sign.reshape(20, 1, 1, 1)
    return np.flip(out, axis=sig.ndim - 3 + axis).astype(sig.dtype)
