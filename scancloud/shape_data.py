"""Labelled ScanClouds for the classifier: scenes drawn per medium and shape, surveyed, analysed.

Each sample is one scene of :func:`scancloud.shapes.random_scene` (medium and shape fixed by
the plan, material, size, depth, orientation and clutter drawn), surveyed by a lawnmower over
the whole area (full coverage) or a contiguous stretch of it (partial coverage, a short
trajectory), picked as the ingest does (:func:`scancloud.clouds.survey_cloud`) and analysed
(:func:`scancloud.analysis.analyse_cloud`): signatures for every requested grid side, scalar
features, and the ground truth next to the estimates (RoI recall and precision, the object's
top depth and orientation). No torch here.

Depths are drawn per medium from :data:`DEPTH_BY_MEDIUM`, the range in which the default
500 MHz antenna sees a metal object above the ingest's threshold in that medium; weaker
materials may still leave no point ("not detected", reported separately from accuracy).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np

from scancloud.analysis import AnalysisConfig, analyse_cloud, described_signature
from scancloud.clouds import ScanCloud, block_path, partial_path, survey_cloud
from scancloud.labels import MATERIALS, SHAPES
from scancloud.medium import DEFAULT_MEDIA
from scancloud.parallel import single_threaded
from scancloud.scene import Box, BuriedObject, Pipe, Scene, ShapeClass, Sphere, object_plan_box
from scancloud.shapes import SceneDistribution, random_scene
from scancloud.trajectory import lawnmower

DEPTH_BY_MEDIUM: dict[str, tuple[float, float]] = {
    "dry_sand": (0.3, 1.2),
    "wet_sand": (0.3, 1.0),
    "pavement": (0.25, 0.8),
    "peplinski_soil": (0.25, 0.5),
}
"""Depth range of the object's centre per medium, m (500 MHz: where metal clears h = 0.002).

The lossy Peplinski soil (3.2 Np/m) starts at 0.25 m: shallower tops lie inside the ingest's
direct-wave mute (1.5 periods after the direct wave, 0.16 m in this soil), where neither the
top's depth nor its polarity can be read; at 0.1-0.3 m (the earlier range) the median depth
error in this soil was 58 %, at 0.25-0.5 m it is 7 % (and 80 % of PVC, 20 % of concrete
objects, whose contrast with this soil is low, are still detected)."""
MIN_DETECTED_POINTS = 8
"""An object counts as detected when at least this many of its echo points were picked."""
CORE_REACH_M = 0.25
"""An object point is in the object's core when its trace is within this of the object's plan."""


@dataclass(frozen=True)
class DataConfig:
    """What :func:`make_dataset` draws.

    Attributes
    ----------
    per_cell : int
        Samples per (medium, shape) cell.
    partial_share : float
        Share of samples surveyed along a partial path.
    partial_fraction : tuple of 2 floats
        Range of the share of the full path a partial survey covers.
    block_share : float
        Share of samples surveyed over a block of cells around the object instead
        (:func:`scancloud.clouds.block_path`: the clouds an echo-seeking adaptive survey
        leaves); counted as partial coverage. 0 draws nothing for it, so the data of a
        configuration without blocks stay what they were.
    block_cells : tuple of 2 ints
        Smallest and largest side of a block, in cells of ``block_cell_m``.
    block_cell_m : float
        Side of a block's cell, m (the observation's map cell).
    frontier_share : float
        Share of samples surveyed along the path the frontier survey drives over the scene
        (:func:`scancloud.adaptive_paths.frontier_path`: the adaptive cart's clouds, on the
        survey lines it recorded); counted as partial coverage. 0 draws nothing.
    frontier_steps : tuple of 2 ints
        Range of the frontier survey's steps (drawn uniformly).
    line_spacing_m, trace_spacing_m : float
        Lawnmower of the full-coverage survey.
    max_stacks : int
        Largest stack count of a survey: each scene is surveyed with a count drawn uniformly
        from ``1 .. max_stacks`` on all its traces, each picked against the threshold of its
        stacks (:meth:`scancloud.amplitude.AmplitudeConfig.trace_thresholds`). 1 draws
        nothing, so the data of a configuration without it stay what they were.
    stacks : int or None
        Every survey at this stack count instead (no count is drawn): the same scenes, paths
        and noise draws as the plan of one stack, the noise scaled by ``1 / sqrt(stacks)``
        and each trace picked against its stacked threshold, so two plans that differ only
        in it survey each scene twice at two signal-to-noise ratios. None: ``max_stacks``.
    ms : tuple of int
        Grid sides of the signatures computed.
    media : tuple of str
        Media drawn (keys of :data:`scancloud.medium.DEFAULT_MEDIA`).
    shapes : tuple of ShapeClass
        Shapes drawn.
    seed : int
        Seed of the whole data set (sample ``i`` uses ``seed`` and ``i``).
    """

    per_cell: int = 40
    partial_share: float = 0.3
    partial_fraction: tuple[float, float] = (0.3, 0.7)
    block_share: float = 0.0
    block_cells: tuple[int, int] = (1, 4)
    block_cell_m: float = 0.5
    frontier_share: float = 0.0
    frontier_steps: tuple[int, int] = (20, 170)
    line_spacing_m: float = 0.25
    trace_spacing_m: float = 0.05
    max_stacks: int = 1
    stacks: int | None = None
    ms: tuple[int, ...] = (3, 4, 5, 8, 11)
    media: tuple[str, ...] = tuple(DEPTH_BY_MEDIUM)
    shapes: tuple[ShapeClass, ...] = SHAPES
    seed: int = 0
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)

    def __post_init__(self) -> None:
        if self.max_stacks < 1:
            raise ValueError(f"max_stacks must be >= 1, got {self.max_stacks}")
        if self.stacks is not None and self.stacks < 1:
            raise ValueError(f"stacks must be >= 1 or None, got {self.stacks}")
        shares = (self.partial_share, self.block_share, self.frontier_share)
        if min(shares) < 0 or sum(shares) > 1:
            raise ValueError(
                f"partial_share {self.partial_share}, block_share {self.block_share} and "
                f"frontier_share {self.frontier_share} must be non-negative with a sum of at most 1"
            )


@dataclass
class Dataset:
    """Samples as columns (numpy arrays, one row per sample)."""

    signatures: dict[int, np.ndarray]  # m -> float32 (n, 20, m, m, m)
    scalars: np.ndarray  # float32 (n, k)
    shape: np.ndarray  # int64 index into SHAPES
    material: np.ndarray  # int64 index into MATERIALS, -1 without an object
    medium: np.ndarray  # int64 index into DataConfig.media
    partial: np.ndarray  # bool
    detected: np.ndarray  # bool
    n_points: np.ndarray  # int64
    roi_recall: np.ndarray  # float64, NaN without object points
    roi_precision: np.ndarray
    roi_core_recall: np.ndarray
    roi_energy_recall: np.ndarray
    depth_true: np.ndarray  # top of the object, m (NaN without)
    depth_est: np.ndarray
    azimuth_true: np.ndarray  # degrees in [0, 180) for straight pipes, NaN otherwise
    azimuth_est: np.ndarray
    media: tuple[str, ...] = ()
    stacks: np.ndarray | None = None  # int64 stack count of each survey (None: one, not kept)

    def __len__(self) -> int:
        return int(self.shape.shape[0])

    def save(self, path: str) -> None:
        """Write to one ``.npz``."""
        cols = {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}
        cols |= {f"signature_{m}": s for m, s in self.signatures.items()}
        with open(path, "wb") as f:  # a file object: numpy adds no ".npz" to the name
            np.savez_compressed(f, media=np.array(self.media), **cols)

    @classmethod
    def concat(cls, parts: Sequence[Dataset]) -> Dataset:
        """The samples of ``parts`` one after the other (same media and grid sides).

        Raises
        ------
        ValueError
            When there are no parts, or their media or grid sides differ.
        """
        if not parts:
            raise ValueError("nothing to join: no data sets given")
        first = parts[0]
        for p in parts[1:]:
            if p.media != first.media or set(p.signatures) != set(first.signatures):
                raise ValueError(
                    f"cannot join data sets of media {p.media} and grid sides "
                    f"{sorted(p.signatures)} to media {first.media} and grid sides "
                    f"{sorted(first.signatures)}"
                )
        cols = {  # an optional column (``stacks``) only when every part has it
            k: np.concatenate([getattr(p, k) for p in parts])
            for k in vars(first)
            if all(isinstance(getattr(p, k), np.ndarray) for p in parts)
        }
        sigs = {m: np.concatenate([p.signatures[m] for p in parts]) for m in first.signatures}
        return cls(signatures=sigs, media=first.media, **cols)

    @classmethod
    def load(cls, path: str) -> Dataset:
        """Read a file of :meth:`save`."""
        z = np.load(path)
        sigs = {int(k.split("_")[1]): z[k] for k in z.files if k.startswith("signature_")}
        names = [f for f in cls.__dataclass_fields__ if f not in ("signatures", "media")]
        cols = {n: z[n] for n in names if n in z.files}  # files before ``stacks`` lack it
        return cls(signatures=sigs, media=tuple(str(s) for s in z["media"]), **cols)


def object_top_m(objects: Iterable[BuriedObject]) -> float:
    """Depth of the shallowest point of the objects, m."""
    tops = []
    for o in objects:
        if isinstance(o, Sphere):
            tops.append(o.centre_m[2] - o.radius_m)
        elif isinstance(o, Pipe):
            tops.append(min(o.start_m[2], o.end_m[2]) - o.radius_m)
        elif isinstance(o, Box):
            tops.append(o.top_m)
    return float(min(tops)) if tops else math.nan


def plan_distance_m(objects: tuple[BuriedObject, ...], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Horizontal distance from each ``(x, y)`` to the nearest object's plan (axis or centre)."""
    d = np.full(x.shape, np.inf)
    p = np.stack([x, y], axis=1)
    for o in objects:
        if isinstance(o, Pipe):
            a, b = np.asarray(o.start_m[:2]), np.asarray(o.end_m[:2])
            ab = b - a
            t = np.clip((p - a) @ ab / max(ab @ ab, 1e-12), 0.0, 1.0)
            dist = np.linalg.norm(p - (a + t[:, None] * ab), axis=1) - o.radius_m
        elif isinstance(o, Sphere):
            dist = np.linalg.norm(p - np.asarray(o.centre_m[:2]), axis=1) - o.radius_m
        else:
            c, (sx, sy, _) = np.asarray(o.centre_m[:2]), o.size_m
            ca, sa = math.cos(o.azimuth_rad), math.sin(o.azimuth_rad)
            local = (p - c) @ np.array([[ca, -sa], [sa, ca]])
            gap = np.maximum(np.abs(local) - np.array([sx, sy]) / 2, 0.0)
            dist = np.linalg.norm(gap, axis=1)
        d = np.minimum(d, np.maximum(dist, 0.0))
    return d


def roi_truth(cloud: ScanCloud, scene: Scene, roi_mask: np.ndarray) -> tuple[float, ...]:
    """RoI recall and precision of the object's points; core recall; energy recall.

    Recall counts every point the objects made (hyperbola tails included); core recall only
    those within :data:`CORE_REACH_M` of the object's plan; energy recall weighs the object's
    points by amplitude squared. NaN without object points.
    """
    obj = cloud.is_object
    if obj is None or not obj.any():
        return (math.nan,) * 4
    hit = roi_mask & obj
    recall = hit.sum() / obj.sum()
    precision = hit.sum() / roi_mask.sum() if roi_mask.any() else 0.0
    core = obj & (plan_distance_m(scene.objects, cloud.x_m, cloud.y_m) <= CORE_REACH_M)
    core_recall = (roi_mask & core).sum() / core.sum() if core.any() else math.nan
    e = cloud.amplitude**2
    energy = e[hit].sum() / e[obj].sum()
    return float(recall), float(precision), float(core_recall), float(energy)


def _plan(cfg: DataConfig) -> list[tuple[int, str, ShapeClass]]:
    return [
        (i, medium, shape)
        for i, (medium, shape) in enumerate(
            (m, s) for m in cfg.media for s in cfg.shapes for _ in range(cfg.per_cell)
        )
    ]


def make_sample(cfg: DataConfig, index: int, medium: str, shape: ShapeClass) -> dict:
    """One sample of the plan (deterministic in ``cfg.seed`` and ``index``)."""
    rng = np.random.default_rng([cfg.seed, index])
    dist = replace(SceneDistribution(), depth_m=DEPTH_BY_MEDIUM.get(medium, (0.3, 1.2)))
    scene = random_scene(rng, dist, shape=shape, medium=medium)
    path = lawnmower(scene.area, cfg.line_spacing_m, cfg.trace_spacing_m)
    partial = bool(rng.random() < cfg.partial_share)
    if partial:
        path = partial_path(path, float(rng.uniform(*cfg.partial_fraction)), rng)
    elif cfg.block_share + cfg.frontier_share > 0:
        # one more draw, only when asked for, so the data without them stay what they were
        kind = rng.random() * (1 - cfg.partial_share)
        if kind < cfg.block_share:
            partial = True
            path = block_path(
                scene.area,
                _block_centre(scene, rng),
                cfg.block_cells,
                rng,
                cfg.block_cell_m,
                cfg.line_spacing_m,
                cfg.trace_spacing_m,
            )
        elif kind < cfg.block_share + cfg.frontier_share:
            from scancloud.adaptive_paths import frontier_path  # torch: only when asked for

            partial = True
            lo, hi = cfg.frontier_steps
            path = frontier_path(scene, int(rng.integers(lo, hi + 1)), rng)
    if cfg.stacks is not None:
        stacks = cfg.stacks
    else:
        stacks = 1 if cfg.max_stacks == 1 else int(rng.integers(1, cfg.max_stacks + 1))
    cloud = survey_cloud(scene, path, rng, stacks=stacks)
    acfg = cfg.analysis.for_medium(scene.medium)
    an = analyse_cloud(
        cloud.x_m, cloud.y_m, cloud.depth_m, cloud.amplitude, acfg, polarity=cloud.polarity
    )
    sigs = {
        m: an.signature if m == acfg.m else described_signature(an.described, m, acfg.max_points)
        for m in cfg.ms
    }
    n_obj = int(cloud.is_object.sum()) if cloud.is_object is not None else 0
    azimuth = math.nan
    if shape is ShapeClass.PIPE:
        (p,) = scene.objects
        azimuth = math.degrees(math.atan2(p.end_m[1] - p.start_m[1], p.end_m[0] - p.start_m[0]))
        azimuth %= 180.0
    material = scene.objects[0].material if scene.objects else None
    props = an.properties
    return {
        "signatures": sigs,
        "scalars": an.scalars,
        "shape": SHAPES.index(shape),
        "material": -1 if material is None else MATERIALS.index(material),
        "medium": cfg.media.index(medium),
        "partial": partial,
        "detected": shape is ShapeClass.NONE or n_obj >= MIN_DETECTED_POINTS,
        "n_points": len(cloud),
        "roi": roi_truth(cloud, scene, an.roi.point_mask),
        "depth_true": object_top_m(scene.objects),
        "depth_est": math.nan if props is None else props.depth_m,
        "azimuth_true": azimuth,
        "azimuth_est": math.nan if props is None else props.orientation_deg,
        "stacks": stacks,
    }


def _block_centre(scene: Scene, rng: np.random.Generator) -> tuple[float, float]:
    """The centre of the objects' plan footprint; a random point of the area without one."""
    box = object_plan_box(scene.objects)
    if box is None:
        a = scene.area
        return float(rng.uniform(a.x_min_m, a.x_max_m)), float(rng.uniform(a.y_min_m, a.y_max_m))
    return 0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])


def _sample_star(args: tuple) -> dict:
    return make_sample(*args)


def make_dataset(
    cfg: DataConfig,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    one_thread_each: bool = True,
) -> Dataset:
    """Draw, survey and analyse every sample of the plan (``workers`` processes).

    Parameters
    ----------
    cfg : DataConfig
        What to draw.
    workers : int
        Processes (1 runs in this one).
    progress : callable, optional
        Called with the number of samples finished, after each.
    one_thread_each : bool
        Run each worker's native libraries on one thread
        (:func:`scancloud.parallel.single_threaded`); False keeps their default threads, a
        thread per core in every worker (``scancloud bench clouds``'s baseline).

    Returns
    -------
    Dataset
        Samples in plan order (medium-major, then shape).
    """
    jobs = [(cfg, i, medium, shape) for i, medium, shape in _plan(cfg)]
    out: list[dict] = []
    if workers <= 1:
        for job in jobs:
            out.append(_sample_star(job))
            if progress:
                progress(len(out))
    else:
        initializer = single_threaded if one_thread_each else None
        with ProcessPoolExecutor(workers, initializer=initializer) as pool:
            for s in pool.map(_sample_star, jobs, chunksize=4):
                out.append(s)
                if progress:
                    progress(len(out))
    roi = np.array([s["roi"] for s in out], np.float64).reshape(-1, 4)
    col = lambda k, dt: np.array([s[k] for s in out], dt)  # noqa: E731
    return Dataset(
        signatures={m: np.stack([s["signatures"][m] for s in out]) for m in cfg.ms},
        scalars=np.stack([s["scalars"] for s in out]).astype(np.float32),
        shape=col("shape", np.int64),
        material=col("material", np.int64),
        medium=col("medium", np.int64),
        partial=col("partial", bool),
        detected=col("detected", bool),
        n_points=col("n_points", np.int64),
        roi_recall=roi[:, 0],
        roi_precision=roi[:, 1],
        roi_core_recall=roi[:, 2],
        roi_energy_recall=roi[:, 3],
        depth_true=col("depth_true", np.float64),
        depth_est=col("depth_est", np.float64),
        azimuth_true=col("azimuth_true", np.float64),
        azimuth_est=col("azimuth_est", np.float64),
        media=cfg.media,
        stacks=col("stacks", np.int64),
    )


def medium_names() -> tuple[str, ...]:
    """The media with a depth range (all of :data:`scancloud.medium.DEFAULT_MEDIA`)."""
    return tuple(m for m in DEFAULT_MEDIA if m in DEPTH_BY_MEDIUM)
