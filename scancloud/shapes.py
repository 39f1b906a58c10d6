"""Buried object shapes of the paper (sphere, T, L, X, straight pipe) and a seeded scene source.

T, L and X shapes are unions of straight :class:`~scancloud.scene.Pipe` segments at one depth,
as utility junctions are. :func:`random_scene` draws scenes from a documented distribution
over media, shapes, sizes, depths, orientations and materials, for the classifier's data and
the learning environment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from scancloud.medium import DEFAULT_MEDIA
from scancloud.scene import (
    Antenna,
    Area,
    Box,
    BuriedObject,
    ObjectMaterial,
    Pipe,
    Scene,
    ShapeClass,
    Sphere,
)


def _arm(centre: np.ndarray, azimuth_rad: float, start: float, stop: float) -> np.ndarray:
    """Two points at distances ``start`` and ``stop`` from ``centre`` along ``azimuth_rad``."""
    direction = np.array([math.cos(azimuth_rad), math.sin(azimuth_rad), 0.0])
    return np.stack([centre + start * direction, centre + stop * direction])


def pipe_shape(
    shape: ShapeClass,
    centre_m: tuple[float, float, float],
    length_m: float,
    azimuth_rad: float,
    radius_m: float,
    material: ObjectMaterial,
) -> tuple[Pipe, ...]:
    """The pipes of a straight pipe, T, L or X shape centred at ``centre_m``.

    Parameters
    ----------
    shape : ShapeClass
        PIPE, T, L or X.
    centre_m : tuple of 3 floats, m
        ``(x, y, depth)`` of the shape's centre (the crossing of X, the junction of T, the
        corner of L, the middle of a straight pipe).
    length_m : float
        Length of the main pipe (each arm of L and the T's branch are half of it), m.
    azimuth_rad : float
        Direction of the main pipe from +x, rad.
    radius_m : float
        Pipe radius, m.
    material : ObjectMaterial
        Pipe material.

    Returns
    -------
    tuple of Pipe
        1 (PIPE), 2 (T, L, X) segments.
    """
    c = np.asarray(centre_m, dtype=np.float64)
    half = 0.5 * length_m
    perp = azimuth_rad + 0.5 * math.pi
    arms = {
        ShapeClass.PIPE: [_arm(c, azimuth_rad, -half, half)],
        ShapeClass.T: [_arm(c, azimuth_rad, -half, half), _arm(c, perp, 0.0, half)],
        ShapeClass.L: [_arm(c, azimuth_rad, 0.0, half), _arm(c, perp, 0.0, half)],
        ShapeClass.X: [_arm(c, azimuth_rad, -half, half), _arm(c, perp, -half, half)],
    }
    if shape not in arms:
        raise ValueError(f"{shape} is not a pipe shape; use PIPE, T, L or X")
    return tuple(Pipe(tuple(a[0]), tuple(a[1]), radius_m, material) for a in arms[shape])


@dataclass(frozen=True)
class SceneDistribution:
    """Ranges :func:`random_scene` draws from (uniform unless stated).

    Attributes
    ----------
    area_m : float
        Side of the square survey area, m.
    depth_m : tuple of 2 floats
        Depth of the object's centre, m.
    size_m : tuple of 2 floats
        Sphere diameter, main pipe length, or box edge, m.
    pipe_radius_m : tuple of 2 floats
        Pipe radius, m.
    margin_m : float
        The object's centre stays this far inside the area, m.
    shapes : tuple of ShapeClass
        Drawn with equal probability.
    materials : tuple of ObjectMaterial
        Drawn with equal probability.
    media : tuple of str
        Keys of :data:`scancloud.medium.DEFAULT_MEDIA`, equal probability.
    """

    area_m: float = 4.0
    depth_m: tuple[float, float] = (0.4, 1.2)
    size_m: tuple[float, float] = (1.0, 2.0)
    sphere_diameter_m: tuple[float, float] = (0.15, 0.5)
    pipe_radius_m: tuple[float, float] = (0.03, 0.1)
    margin_m: float = 1.0
    shapes: tuple[ShapeClass, ...] = tuple(ShapeClass)
    materials: tuple[ObjectMaterial, ...] = (
        ObjectMaterial.PEC,
        ObjectMaterial.PVC,
        ObjectMaterial.WATER,
        ObjectMaterial.CONCRETE,
        ObjectMaterial.AIR,
    )
    media: tuple[str, ...] = tuple(DEFAULT_MEDIA)


def random_scene(
    rng: np.random.Generator,
    dist: SceneDistribution | None = None,
    *,
    shape: ShapeClass | None = None,
    medium: str | None = None,
) -> Scene:
    """Draw one scene: a medium, one object of one shape (or none), a clutter seed.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    dist : SceneDistribution, optional
        Ranges to draw from (defaults documented there).
    shape, medium : optional
        Fix the shape class or the medium instead of drawing them.

    Returns
    -------
    Scene
        ``label`` is the drawn shape class.
    """
    d = dist or SceneDistribution()
    shape = shape or d.shapes[int(rng.integers(len(d.shapes)))]
    medium_name = medium or d.media[int(rng.integers(len(d.media)))]
    material = d.materials[int(rng.integers(len(d.materials)))]
    lo, hi = d.margin_m, d.area_m - d.margin_m
    x, y = rng.uniform(lo, hi, size=2)
    depth = float(rng.uniform(*d.depth_m))
    azimuth = float(rng.uniform(0.0, math.pi))
    objects: tuple[BuriedObject, ...]
    if shape is ShapeClass.NONE:
        objects = ()
    elif shape is ShapeClass.SPHERE:
        radius = 0.5 * float(rng.uniform(*d.sphere_diameter_m))
        objects = (Sphere((x, y, max(depth, radius + 0.05)), radius, material),)
    elif shape is ShapeClass.BOX:
        edge = float(rng.uniform(*d.size_m)) / 2
        thick = float(rng.uniform(0.05, 0.3))
        objects = (Box((x, y, max(depth, thick)), (edge, edge * 0.6, thick), azimuth, material),)
    else:
        radius = float(rng.uniform(*d.pipe_radius_m))
        length = float(rng.uniform(*d.size_m))
        objects = pipe_shape(
            shape, (x, y, max(depth, radius + 0.05)), length, azimuth, radius, material
        )
    return Scene(
        area=Area(0.0, d.area_m, 0.0, d.area_m),
        medium=DEFAULT_MEDIA[medium_name],
        antenna=Antenna(),
        objects=objects,
        clutter_seed=int(rng.integers(2**31)),
        label=shape,
    )


def with_objects(scene: Scene, objects: tuple[BuriedObject, ...]) -> Scene:
    """The same scene (medium, antenna, clutter) holding other objects."""
    return replace(scene, objects=objects, label=None)
