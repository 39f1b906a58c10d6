"""One analysis of a ScanCloud: RoI, object properties, signature and classification.

:func:`analyse_cloud` is what the periodic RoI worker, the learning environment and the
training data all run: :func:`scancloud.roi.find_roi` on the cloud, the object's depth, extent
and orientation from the RoI's brightest points (:func:`object_properties`), the 3DmFV
signature of the RoI (:func:`scancloud.fisher.signature`) with the scalar features the
classifier reads (:func:`scalar_features`), and, given a classifier, its shape and material
probabilities and ``r_sc``. This module needs no torch: the classifier is passed in.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from scancloud.coverage import first_coverage
from scancloud.fisher import signature
from scancloud.medium import C0_M_PER_NS, Medium
from scancloud.migration import MigrationConfig, focus_points
from scancloud.reflectors import SPREADING_REF_M
from scancloud.roi import RoiConfig, RoiResult, find_roi

FloatArray = npt.NDArray[np.float64]

SCALAR_NAMES: tuple[str, ...] = (
    "log10_gain_amp_p50",
    "log10_gain_amp_p90",
    "depth_top_m",
    "extent_major_m",
    "extent_minor_m",
    "depth_spread_m",
    "log10_points",
    "core_polarity",
    "host_eps_r",
    "focus_major_m",
    "focus_minor_m",
    "focus_fill",
    "top_polarity",
    "arm_h1",
    "arm_h2",
    "arm_h3",
    "arm_h4",
)
"""The scalar features joined to the signature, in order (:func:`scalar_features`)."""
BRIGHT_SHARE = 0.5
"""Points at least this share of the RoI's 95th-percentile amplitude make its bright core."""
MIN_SIGNATURE_POINTS = 8
"""Fewer RoI points than this: the signature is taken over the whole cloud."""
TOP_WINDOW_M = 0.04
"""Core points within this of the core's top depth give ``top_polarity`` (the first echo's sign,
before a dielectric object's opposite far-side echo)."""
SCOPES = ("focus", "core", "roi", "cloud")
"""What the signature may describe (:attr:`AnalysisConfig.signature_scope`)."""


@dataclass(frozen=True)
class AnalysisConfig:
    """Parameters of :func:`analyse_cloud`.

    Attributes
    ----------
    roi : RoiConfig
        RoI parameters.
    m : int
        Signature grid side.
    max_points : int
        Signature subsample (:func:`scancloud.fisher.signature`); the same in training and use.
    attenuation_np_per_m : float
        The medium's amplitude attenuation, Np/m, undone in the gain-corrected amplitude (0 when
        the medium is not known).
    velocity_m_per_ns : float or None
        The survey's velocity; gives the host permittivity feature (0 when None), against which
        an object's reflection sign means a denser or lighter material.
    signature_scope : {"focus", "core", "roi", "cloud"}
        Points the signature describes: the RoI migrated and focused
        (:func:`scancloud.migration.focus_points`: the object's plan, weighted by focus), the
        RoI's bright core (the hyperbolas' apex region), the RoI's points (the paper), or the
        whole cloud's. The default ``focus``: on the same 5,600 simulated clouds (m = 8, 30
        epochs, seed 1) held-out full-coverage shape accuracy was 87.1 % from the focused
        plan against 81.6 % from the core (and, on 1,120 clouds at m = 5, 60 % from the core
        against 47 % from the whole RoI, whose hyperbola flanks blur the plan). The RoI
        itself still gives the box, volume and ``r_roi``; a RoI that focuses to fewer than
        :data:`MIN_SIGNATURE_POINTS` cells falls back to its core.
    medium : Medium or None
        The survey's medium: its layers turn the object's depth (converted by the ingest
        with the host velocity alone) into the depth through the layers
        (:meth:`scancloud.medium.Medium.depth_from_host_depth`). None: no correction.
    rotate_plan : bool
        Describe the focused cells in their principal frame (:func:`principal_plan`), so that
        the signature does not depend on the object's azimuth. On 2,800 clouds (m = 8, 20
        epochs) it raised held-out accuracy from 80.5 % to 81.5 % (full coverage) and from
        65.3 % to 70.1 % (partial coverage); on 11,200 clouds (30 epochs) the two were
        equal within noise (85.4 % / 71.0 % with it, 85.9 % / 72.4 % without).
    migration : MigrationConfig
        Grid, aperture and focus threshold of the ``focus`` scope and the focus features.
    focus_reach_m : float or None
        Which points the migration focuses (:func:`focus_input`): None, every point of the
        cloud; a distance, the points within it of the RoI's plan box. The RoI's index sets
        often cut an object's arms or a pipe's ends, which its hyperbolas still show outside
        the box. On the same 2,800 simulated clouds (m = 8, 20 epochs, seed 1) held-out
        full-coverage shape accuracy was 77.1 % focusing the RoI's points alone, 84.4 % within
        0.5 m of its box and 90.4 % over the whole cloud (partial coverage 61.2 / 70.1 /
        74.1 %); where the RoI kept less than 80 % of the object's core, the shipped
        RoI-only classifier was right on 51 % of the clouds, elsewhere on 95 %.
    revisit_radius_m : float or None
        The analysis reads a cloud as the survey that recorded each spot of ground once
        would have made it (:func:`scancloud.coverage.first_coverage`): the points of an
        A-scan within this of an A-scan kept before it (half the 0.05 m trace spacing of the
        classifier's surveys, or half the cloud's own spacing where it was recorded more
        densely: :func:`scancloud.coverage.revisit_radius`) are left out, as the classifier
        learnt from surveys that cover their ground once. None reads every point. The classifier's
        training clouds lose nothing (84 of its plan checked) and the environment's
        lawnmower next to nothing (6 of 2,000 held-out episodes changed); an adaptive cart,
        which drives back over recorded ground, loses its second coverage, about a tenth of
        its A-scans. On the 2,000 held-out scenes of ``scancloud evaluate`` it raised the
        shipped adaptive cart from 86.4 % to 87.3 % and its frontier base from 87.0 % to
        87.5 % (the lawnmower 87.1 % to 87.2 %; ``docs/adaptive.md``, "First coverage").
    """

    roi: RoiConfig = field(default_factory=RoiConfig)
    m: int = 8
    max_points: int = 4096
    attenuation_np_per_m: float = 0.0
    velocity_m_per_ns: float | None = None
    signature_scope: str = "focus"
    medium: Medium | None = None
    rotate_plan: bool = True
    migration: MigrationConfig = field(default_factory=MigrationConfig)
    focus_reach_m: float | None = None
    revisit_radius_m: float | None = 0.025

    def for_medium(self, medium: Medium) -> AnalysisConfig:
        """This configuration for a survey in ``medium``: its attenuation, velocity, layers."""
        return replace(
            self,
            attenuation_np_per_m=medium.attenuation_np_per_m,
            velocity_m_per_ns=medium.velocity_m_per_ns,
            medium=medium,
        )

    def __post_init__(self) -> None:
        if self.signature_scope not in SCOPES:
            raise ValueError(
                f"signature_scope must be one of {', '.join(SCOPES)}, not {self.signature_scope}"
            )
        if self.revisit_radius_m is not None and not self.revisit_radius_m > 0:
            raise ValueError(f"revisit_radius_m must be > 0 or None, got {self.revisit_radius_m}")


@dataclass(frozen=True)
class ObjectProperties:
    """Geometry of the object in the RoI, from its bright core (metres and degrees).

    Attributes
    ----------
    depth_m : float
        Depth of the object's top: 5th percentile of the core's depths.
    centre_m : tuple of 2 floats
        Amplitude-weighted centre of the core, ``(x, y)``.
    orientation_deg : float
        Azimuth of the core's principal horizontal axis, degrees from +x in [0, 180).
    extent_major_m, extent_minor_m : float
        5-95 percentile extent of the core along and across that axis.
    elongation : float
        ``1 - minor / major`` variance ratio of the core (0 round, 1 a line).
    n_core : int
        Points in the core.
    """

    depth_m: float
    centre_m: tuple[float, float]
    orientation_deg: float
    extent_major_m: float
    extent_minor_m: float
    elongation: float
    n_core: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "depth_m": self.depth_m,
            "centre_m": list(self.centre_m),
            "orientation_deg": self.orientation_deg,
            "size_m": self.extent_major_m,
            "extent_minor_m": self.extent_minor_m,
            "elongation": self.elongation,
            "n_core": self.n_core,
        }


class ClassifierLike(Protocol):
    """What :func:`analyse_cloud` needs of a classifier (``scancloud.classifier.Classifier``)."""

    def predict(self, signature: np.ndarray, scalars: np.ndarray | None = None) -> Any: ...


@dataclass(frozen=True, eq=False)
class CloudAnalysis:
    """The result of :func:`analyse_cloud`.

    Attributes
    ----------
    roi : RoiResult
        The region of interest.
    properties : ObjectProperties or None
        Geometry of the RoI's core; None for an empty RoI.
    signature : numpy.ndarray
        float32 (20, m, m, m).
    scalars : numpy.ndarray
        float32 (len(SCALAR_NAMES),).
    prediction : object or None
        The classifier's :class:`~scancloud.classifier.Prediction`; None without a classifier.
    described : numpy.ndarray
        float64 (k, 4): the points the signature describes and their weights, ``(x, y,
        depth, w)`` (:func:`described_signature` gives the signature of another grid side).
    analysed : numpy.ndarray or None
        bool (n,), the cloud's points the analysis read (:attr:`AnalysisConfig.revisit_radius_m`);
        None when it read every point. The RoI's ``point_mask`` and ``n_points`` are of the
        whole cloud; a point left out is in no RoI.
    """

    roi: RoiResult
    properties: ObjectProperties | None
    signature: np.ndarray
    scalars: np.ndarray
    prediction: Any = None
    described: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    analysed: np.ndarray | None = None

    @property
    def r_sc(self) -> float:
        """Classification confidence, 0 without a prediction."""
        return 0.0 if self.prediction is None else float(self.prediction.confidence)


def gain_corrected(
    amplitude: npt.ArrayLike, depth_m: npt.ArrayLike, attenuation_np_per_m: float
) -> FloatArray:
    """Amplitude with two-way spreading and loss undone: ``a (L / L_ref) exp(alpha L)``.

    Parameters
    ----------
    amplitude : array_like of float
        Normalised envelope (over the direct wave).
    depth_m : array_like of float
        Depth of each point, m; ``L = 2 depth`` is the zero-offset two-way path.
    attenuation_np_per_m : float
        Medium attenuation, Np/m.

    Returns
    -------
    ndarray of float64
        The reflection strength the forward engine put at that depth (``R`` times the
        object's divergence and pattern), so levels compare across depths and media.
    """
    path = 2.0 * np.maximum(np.asarray(depth_m, np.float64), 1e-3)
    return (
        np.asarray(amplitude, np.float64)
        * (path / SPREADING_REF_M)
        * np.exp(attenuation_np_per_m * path)
    )


def bright_core(amplitude: FloatArray) -> npt.NDArray[np.bool_]:
    """Points of at least :data:`BRIGHT_SHARE` of the 95th-percentile amplitude."""
    if amplitude.size == 0:
        return np.zeros(0, bool)
    return amplitude >= BRIGHT_SHARE * np.percentile(amplitude, 95)


def object_properties(
    x: FloatArray, y: FloatArray, depth: FloatArray, amplitude: FloatArray
) -> ObjectProperties | None:
    """Depth, centre, orientation and extent of the object whose RoI points are given.

    Parameters
    ----------
    x, y, depth, amplitude : ndarray of float64, shape (n,)
        The RoI's points.

    Returns
    -------
    ObjectProperties or None
        None without points.

    Notes
    -----
    The core (:func:`bright_core`) is the hyperbolas' apex region, where the antenna is over
    the object: its shallowest depths are the object's top, and its horizontal spread follows
    the object's plan (a pipe's core is a line along the pipe). The orientation is the
    principal axis of the core's amplitude-weighted horizontal covariance.
    """
    if x.size == 0:
        return None
    core = bright_core(amplitude)
    cx, cy, cd, w = x[core], y[core], depth[core], amplitude[core]
    if not w.sum() > 0:
        w = np.ones_like(w)
    centre = (float(np.average(cx, weights=w)), float(np.average(cy, weights=w)))
    xy = np.stack([cx - centre[0], cy - centre[1]])
    cov = (xy * w) @ xy.T / w.sum()
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    along, across = major @ xy, np.array([-major[1], major[0]]) @ xy
    angle = math.degrees(math.atan2(major[1], major[0])) % 180.0
    spread = lambda v: float(np.percentile(v, 95) - np.percentile(v, 5))  # noqa: E731
    return ObjectProperties(
        depth_m=float(np.percentile(cd, 5)),
        centre_m=centre,
        orientation_deg=angle,
        extent_major_m=spread(along),
        extent_minor_m=spread(across),
        elongation=float(1.0 - evals[0] / evals[1]) if evals[1] > 0 else 0.0,
        n_core=int(core.sum()),
    )


def principal_plan(xy: FloatArray, weights: FloatArray) -> FloatArray:
    """Plan coordinates in the weighted principal frame: ``(along, across)`` the major axis.

    Parameters
    ----------
    xy : ndarray of float64, shape (k, 2)
        Plan positions, m.
    weights : ndarray of float64, shape (k,)
        Positive weights.

    Returns
    -------
    ndarray of float64, shape (k, 2)
        Positions about the weighted centroid, rotated so the first column runs along the
        largest eigenvector of the weighted covariance (the sign of each axis is the
        eigen-solver's, which the classifier's mirror symmetry makes immaterial).
    """
    c = xy - np.average(xy, axis=0, weights=weights)
    _, evecs = np.linalg.eigh((c.T * weights) @ c / weights.sum())
    return c @ evecs[:, ::-1]


ARM_MIN_RADIUS_M = 0.15
"""Focused cells nearer than this to the focus peak do not count in :func:`arm_harmonics`."""


def arm_harmonics(points: FloatArray, weights: FloatArray) -> tuple[float, ...]:
    """Angular harmonics of the focused plan about its peak: how many arms, at what angles.

    Parameters
    ----------
    points : ndarray of float64, shape (k, 3)
        Focused cells' ``(x, y, depth)``.
    weights : ndarray of float64, shape (k,)
        Their focus; the peak (largest weight) is the centre, where a T, L or X's arms meet.

    Returns
    -------
    tuple of 4 floats
        ``|sum_j w_j exp(i n theta_j)| / sum_j w_j`` for ``n = 1..4`` over the cells at least
        :data:`ARM_MIN_RADIUS_M` from the peak (``theta`` their azimuth about it). Invariant
        to rotation. Arms of equal weight give: a straight pipe through the peak (0, 1, 0, 1),
        an L (0.71, 0, 0.71, 1), a T (0.33, 0.33, 0.33, 1), an X (0, 0, 0, 1). Zeros when no
        cell is far enough.
    """
    if points.shape[0] == 0:
        return (0.0,) * 4
    d = points[:, :2] - points[int(np.argmax(weights)), :2]
    far = np.hypot(d[:, 0], d[:, 1]) >= ARM_MIN_RADIUS_M
    if not far.any():
        return (0.0,) * 4
    theta, w = np.arctan2(d[far, 1], d[far, 0]), weights[far]
    n = np.arange(1, 5)[:, None]
    h = np.abs((w * np.exp(1j * n * theta)).sum(axis=1)) / w.sum()
    return tuple(float(v) for v in h)


def focus_shape(points: FloatArray, weights: FloatArray, cell_m: float) -> tuple[float, ...]:
    """Plan extents and fill of the focused cells of :func:`scancloud.migration.focus_points`.

    Parameters
    ----------
    points : ndarray of float64, shape (k, 3)
        Focused cells' ``(x, y, depth)``.
    weights : ndarray of float64, shape (k,)
        Their focused amplitude.
    cell_m : float
        Plan cell side, m.

    Returns
    -------
    major, minor, fill : float
        5-95 percentile extents along and across the weighted principal axis (m), and the
        cells' area over the rectangle those extents span (near 1 for a straight pipe, lower
        for the arms of a T, L or X). Zeros without cells.
    """
    if points.shape[0] == 0:
        return 0.0, 0.0, 0.0
    along, across = principal_plan(points[:, :2], weights).T
    spread = lambda v: float(np.percentile(v, 95) - np.percentile(v, 5)) + cell_m  # noqa: E731
    major, minor = spread(along), spread(across)
    return major, minor, float(points.shape[0] * cell_m**2 / (major * minor))


def scalar_features(
    depth: FloatArray,
    amplitude: FloatArray,
    properties: ObjectProperties | None,
    attenuation_np_per_m: float,
    polarity: FloatArray | None = None,
    velocity_m_per_ns: float | None = None,
    focus: tuple[float, ...] = (0.0,) * 7,
) -> np.ndarray:
    """The scalar features of :data:`SCALAR_NAMES` for the signature's points.

    Gain-corrected amplitude levels (:func:`gain_corrected`) carry the material's contrast;
    the core's amplitude-weighted mean polarity, and that of its top (:data:`TOP_WINDOW_M`),
    its sign (denser or lighter than the host, whose permittivity follows from the velocity);
    depth, extents and the points' count carry size and coverage; ``focus``
    (:func:`focus_shape`, then :func:`arm_harmonics`) the migrated plan's extents, fill and
    arms. Float32
    (len(SCALAR_NAMES),); zeros for an empty set.
    """
    out = np.zeros(len(SCALAR_NAMES), np.float32)
    if depth.size == 0:
        return out
    level = np.log10(np.maximum(gain_corrected(amplitude, depth, attenuation_np_per_m), 1e-9))
    out[0], out[1] = np.percentile(level, 50), np.percentile(level, 90)
    if properties is not None:
        out[2] = properties.depth_m
        out[3], out[4] = properties.extent_major_m, properties.extent_minor_m
    out[5] = float(np.percentile(depth, 95) - np.percentile(depth, 5))
    out[6] = math.log10(depth.size)
    if polarity is not None:
        core = bright_core(amplitude)
        out[7] = float(np.average(polarity[core], weights=amplitude[core] + 1e-12))
        top = core & (depth <= np.percentile(depth[core], 5) + TOP_WINDOW_M)
        out[12] = float(np.average(polarity[top], weights=amplitude[top] + 1e-12))
    if velocity_m_per_ns:
        out[8] = (C0_M_PER_NS / velocity_m_per_ns) ** 2
    out[9:12] = focus[:3]
    out[13:17] = focus[3:7]
    return out


def signature_points(roi: RoiResult, amplitude: np.ndarray, scope: str) -> np.ndarray:
    """Mask of the points the signature, scalars and properties are taken from.

    The RoI's points (scopes ``roi`` and ``core``; the core is chosen among them later), or
    every point for ``cloud`` and for a RoI of fewer than :data:`MIN_SIGNATURE_POINTS`.
    """
    if scope != "cloud" and roi.n_roi_points >= MIN_SIGNATURE_POINTS:
        return roi.point_mask
    return np.ones(amplitude.size, bool)


def focus_input(
    roi: RoiResult, x: FloatArray, y: FloatArray, keep: np.ndarray, reach_m: float | None
) -> np.ndarray:
    """Mask of the points the migration focus takes (:attr:`AnalysisConfig.focus_reach_m`).

    Every point when ``reach_m`` is None; else the points whose plan lies within ``reach_m``
    of the RoI's plan box, or the signature's points ``keep`` when the RoI is too small.
    """
    if reach_m is None:
        return np.ones(x.size, bool)
    if roi.box is None or roi.n_roi_points < MIN_SIGNATURE_POINTS:
        return keep
    (x0, y0, _), (x1, y1, _) = roi.box
    return (x >= x0 - reach_m) & (x <= x1 + reach_m) & (y >= y0 - reach_m) & (y <= y1 + reach_m)


def described_signature(described: FloatArray, m: int, max_points: int | None) -> np.ndarray:
    """The signature of :attr:`CloudAnalysis.described` for grid side ``m``.

    Unit weights (the RoI's and core's points) give the unweighted 3DmFV; a set without
    points gives zeros, float32 (20, m, m, m).
    """
    if described.shape[0] == 0:
        return np.zeros((20, m, m, m), np.float32)
    x, y, z, w = described.T
    weights = None if np.all(w == 1.0) else w
    return signature(x, y, z, m, weights, max_points=max_points)


def analyse_cloud(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    depth: npt.ArrayLike,
    amplitude: npt.ArrayLike,
    config: AnalysisConfig | None = None,
    classifier: ClassifierLike | None = None,
    polarity: npt.ArrayLike | None = None,
) -> CloudAnalysis:
    """RoI, properties, signature and (with a classifier) classification of one cloud.

    Parameters
    ----------
    x, y, depth, amplitude : array_like of float, shape (n,)
        The ScanCloud's points (m, m, m, normalised envelope).
    config : AnalysisConfig, optional
        Parameters (defaults when None).
    classifier : ClassifierLike, optional
        A trained classifier whose grid side is ``config.m``.
    polarity : array_like of int, shape (n,), optional
        Reflection sign of each point (0 where unknown).

    Returns
    -------
    CloudAnalysis
        The signature covers the RoI's points, or the whole cloud when the RoI holds fewer
        than :data:`MIN_SIGNATURE_POINTS` (a cloud without points gives a zero signature).
    """
    cfg = config or AnalysisConfig()
    x, y, d, a = (np.asarray(v, np.float64) for v in (x, y, depth, amplitude))
    if cfg.revisit_radius_m is not None and x.size:
        first = first_coverage(x, y, cfg.revisit_radius_m)
        if not first.all():
            sp = None if polarity is None else np.asarray(polarity)[first]
            once = replace(cfg, revisit_radius_m=None)
            part = analyse_cloud(x[first], y[first], d[first], a[first], once, classifier, sp)
            mask = np.zeros(x.size, bool)
            mask[first] = part.roi.point_mask
            roi = replace(part.roi, point_mask=mask, n_points=int(x.size))
            return replace(part, roi=roi, analysed=first)
    roi = find_roi(x, y, d, a, cfg.roi)
    keep = signature_points(roi, a, cfg.signature_scope)
    sx, sy, sd, sa = x[keep], y[keep], d[keep], a[keep]
    props = object_properties(sx, sy, sd, sa)
    if props is not None and cfg.medium is not None and cfg.medium.layers:
        props = replace(props, depth_m=float(cfg.medium.depth_from_host_depth(props.depth_m)))
    near = focus_input(roi, x, y, keep, cfg.focus_reach_m)
    fp, fw = focus_points(x[near], y[near], d[near], a[near], cfg.migration)
    focused = roi.n_roi_points >= MIN_SIGNATURE_POINTS <= fp.shape[0]
    if cfg.signature_scope == "focus" and focused:
        px, py = (principal_plan(fp[:, :2], fw) if cfg.rotate_plan else fp[:, :2]).T
        described = np.stack([px, py, fp[:, 2], fw], axis=1)
    elif sx.size:
        on = bright_core(sa) if cfg.signature_scope in ("core", "focus") else np.ones(sx.size, bool)
        if on.sum() < MIN_SIGNATURE_POINTS:
            on[:] = True
        described = np.stack([sx[on], sy[on], sd[on], np.ones(int(on.sum()))], axis=1)
    else:
        described = np.zeros((0, 4))
    sig = described_signature(described, cfg.m, cfg.max_points)
    sp = None if polarity is None else np.asarray(polarity, np.float64)[keep]
    focus = (*focus_shape(fp, fw, cfg.migration.cell_m), *arm_harmonics(fp, fw))
    scalars = scalar_features(
        sd, sa, props, cfg.attenuation_np_per_m, sp, cfg.velocity_m_per_ns, focus
    )
    prediction = None if classifier is None else classifier.predict(sig, scalars)
    return CloudAnalysis(roi, props, sig, scalars, prediction, described)


def analysis_config(extra: dict[str, Any], m: int, max_points: int | None = None) -> AnalysisConfig:
    """The :class:`AnalysisConfig` a classifier was trained with, as far as it says.

    A checkpoint whose ``extra["analysis"]`` holds ``dataclasses.asdict(AnalysisConfig)``
    (its ``roi`` a dict of :class:`RoiConfig` fields) fixes the analysis the worker runs, so
    that signatures are made as in training; fields it lacks keep their defaults. ``m`` is the
    network's grid side; ``max_points`` overrides the checkpoint's.
    """
    saved = extra.get("analysis") if isinstance(extra.get("analysis"), dict) else {}
    per_survey = {"attenuation_np_per_m", "velocity_m_per_ns", "medium"}
    names = {f.name for f in dataclasses.fields(AnalysisConfig)} - per_survey
    nested = {"roi", "migration"}
    kw: dict[str, Any] = {k: v for k, v in saved.items() if k in names and k not in nested}
    if isinstance(saved.get("migration"), dict):
        mig_names = {f.name for f in dataclasses.fields(MigrationConfig)}
        kw["migration"] = MigrationConfig(
            **{k: v for k, v in saved["migration"].items() if k in mig_names}
        )
    if isinstance(saved.get("roi"), dict):
        roi_names = {f.name for f in dataclasses.fields(RoiConfig)}
        kw["roi"] = RoiConfig(
            **{
                k: tuple(v) if isinstance(v, list) else v
                for k, v in saved["roi"].items()
                if k in roi_names
            }
        )
    kw["m"] = m
    if max_points is not None:
        kw["max_points"] = max_points
    return AnalysisConfig(**kw)
