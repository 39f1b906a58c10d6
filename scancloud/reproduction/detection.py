"""Fig. 5: detection rate against the Peplinski soil's bulk density and volumetric water.

The paper's heterogeneous soil (:data:`scancloud.medium.HETEROGENEOUS_SOIL`, sand and clay
0.5, particle density 2.66 g/cm^3) with one parameter varied at a time: the bulk density at a
fixed water fraction, then the water fraction at a fixed bulk density. Each value makes a
medium (:func:`scancloud.medium.soil_medium`: host permittivity and conductivity from the
Peplinski model at 500 MHz, clutter from the spread of its ten water bins, rough surface).
In each medium the same object scenes (shape, size, material and position drawn from the
same seeds; no empty scenes) are surveyed with the full lawnmower and analysed with the
shipped classifier.

Two rates per point: *detected* (the classifier names an object, any class but ``none``) and
*echoes* (the object made at least :data:`scancloud.shape_data.MIN_DETECTED_POINTS` picked
points: what the data set calls detected). The soil's attenuation at 500 MHz is reported
beside them, since it is what makes the rates fall.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from scancloud.analysis import AnalysisConfig, ClassifierLike, analyse_cloud
from scancloud.clouds import survey_cloud
from scancloud.medium import HETEROGENEOUS_SOIL, Medium, Surface, soil_medium
from scancloud.scene import ShapeClass
from scancloud.shape_data import DEPTH_BY_MEDIUM, MIN_DETECTED_POINTS
from scancloud.shapes import SceneDistribution, random_scene
from scancloud.trajectory import lawnmower

LINE_SPACING_M = 0.25
TRACE_SPACING_M = 0.05
OBJECT_SHAPES = tuple(s for s in ShapeClass if s is not ShapeClass.NONE)


@dataclass(frozen=True)
class DetectionPoint:
    """One point of a Fig. 5 curve."""

    parameter: str  # "bulk_density" or "water"
    value: float
    bulk_density_g_cm3: float
    water_fraction: float
    eps_r: float
    sigma_s_per_m: float
    attenuation_db_per_m: float
    scenes: int
    detected: float  # share of scenes where the classifier named an object
    echoes: float  # share of scenes whose object made enough picked points


def sweep_medium(bulk_density: float, water: float) -> Medium:
    """The heterogeneous soil at ``bulk_density`` g/cm^3 and ``water`` volumetric fraction.

    The water range of the ten bins is ``water`` +- 0.05 (clipped at 0), as the paper's
    5-15 % around 10 %.
    """
    soil = replace(
        HETEROGENEOUS_SOIL,
        bulk_density_g_cm3=bulk_density,
        water_fraction_low=max(0.0, water - 0.05),
        water_fraction_high=water + 0.05,
    )
    return soil_medium(f"soil_rho{bulk_density:g}_mu{water:g}", soil, Surface.ROUGH)


def detection_rate(
    medium: Medium,
    classifier: ClassifierLike,
    analysis: AnalysisConfig,
    scene_seeds: list[int],
) -> tuple[float, float]:
    """(detected, echoes) shares over the object scenes of ``scene_seeds`` in ``medium``."""
    dist = replace(SceneDistribution(), depth_m=DEPTH_BY_MEDIUM["peplinski_soil"])
    cfg = analysis.for_medium(medium)
    named = echoed = 0
    for seed in scene_seeds:
        rng = np.random.default_rng([seed, 5])
        shape = OBJECT_SHAPES[seed % len(OBJECT_SHAPES)]
        scene = replace(
            random_scene(rng, dist, shape=shape, medium="peplinski_soil"), medium=medium
        )
        path = lawnmower(scene.area, LINE_SPACING_M, TRACE_SPACING_M)
        cloud = survey_cloud(scene, path, rng)
        result = analyse_cloud(
            cloud.x_m,
            cloud.y_m,
            cloud.depth_m,
            cloud.amplitude,
            cfg,
            classifier,
            polarity=cloud.polarity,
        )
        named += result.prediction is not None and str(result.prediction.label) != str(
            ShapeClass.NONE
        )
        n_obj = 0 if cloud.is_object is None else int(cloud.is_object.sum())
        echoed += n_obj >= MIN_DETECTED_POINTS
    n = len(scene_seeds)
    return named / n, echoed / n


def detection_curves(
    bulk_densities: tuple[float, ...],
    water_fractions: tuple[float, ...],
    fixed_bulk_density: float,
    fixed_water: float,
    scenes: int,
    classifier: ClassifierLike,
    analysis: AnalysisConfig,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[DetectionPoint]:
    """Both sweeps of Fig. 5 (see the module docstring); the same scenes at every point.

    Parameters
    ----------
    bulk_densities, water_fractions : tuple of float
        The values of each sweep.
    fixed_bulk_density, fixed_water : float
        The parameter held fixed in the other sweep.
    scenes : int
        Object scenes per point.
    classifier, analysis : ClassifierLike, AnalysisConfig
        What classifies the clouds (the shipped classifier and its analysis).
    seed : int
        Scene seeds are ``seed * 100_003 + k`` for ``k < scenes``.
    progress : callable, optional
        ``progress(done, total)`` after each point.

    Returns
    -------
    list of DetectionPoint
        The bulk-density sweep, then the water sweep.
    """
    seeds = [seed * 100_003 + k for k in range(scenes)]
    plan = [("bulk_density", v, v, fixed_water) for v in bulk_densities]
    plan += [("water", v, fixed_bulk_density, v) for v in water_fractions]
    out = []
    for k, (param, value, rho, mu) in enumerate(plan):
        medium = sweep_medium(rho, mu)
        detected, echoes = detection_rate(medium, classifier, analysis, seeds)
        out.append(
            DetectionPoint(
                parameter=param,
                value=value,
                bulk_density_g_cm3=rho,
                water_fraction=mu,
                eps_r=medium.eps_r,
                sigma_s_per_m=medium.sigma_s_per_m,
                attenuation_db_per_m=medium.attenuation_np_per_m * 20.0 / np.log(10.0),
                scenes=scenes,
                detected=detected,
                echoes=echoes,
            )
        )
        if progress:
            progress(k + 1, len(plan))
    return out
