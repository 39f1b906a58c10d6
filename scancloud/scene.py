"""Survey scenes for the simulated cart: area, medium, antenna and buried objects.

Coordinates are metres: ``x`` and ``y`` on the ground surface, ``z`` the depth below it
(positive down, the surface is ``z = 0``). A scene round-trips through JSON-compatible dicts
with :meth:`Scene.to_dict` and :meth:`Scene.from_dict`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import Enum, StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from scancloud.medium import DEFAULT_MEDIA, Medium, reflection_coefficient

SCENE_FORMAT_VERSION = 2
"""Version of the dict layout written by :meth:`Scene.to_dict`."""


@dataclass(frozen=True)
class Area:
    """Rectangular survey area on the ground surface, metres."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        if not (self.x_min_m < self.x_max_m and self.y_min_m < self.y_max_m):
            raise ValueError(f"area bounds must satisfy min < max, got {self}")


@dataclass(frozen=True)
class Antenna:
    """Ground-coupled bistatic antenna and its recording settings.

    Attributes
    ----------
    freq_hz : float
        Centre frequency of the Ricker source, Hz.
    offset_m : float
        Tx-Rx separation along the heading, m.
    n_samples : int
        Samples per trace.
    dt_ns : float
        Sampling interval, ns.
    time_zero_sample : int
        Index of the sample at ``t = 0`` (emission of the pulse centre).
    noise_std : float
        Standard deviation of the white receiver noise of one shot, in amplitude units where
        the direct wave has amplitude 1.0.
    """

    freq_hz: float = 500e6
    offset_m: float = 0.1
    n_samples: int = 512
    dt_ns: float = 0.1
    time_zero_sample: int = 32
    noise_std: float = 0.0002

    def __post_init__(self) -> None:
        if not (self.freq_hz > 0 and self.dt_ns > 0 and self.n_samples > 0):
            raise ValueError(f"freq_hz, dt_ns and n_samples must be positive, got {self}")
        if not (self.offset_m >= 0 and self.noise_std >= 0):
            raise ValueError(f"offset_m and noise_std must be >= 0, got {self}")
        if not 0 <= self.time_zero_sample < self.n_samples:
            raise ValueError(f"time_zero_sample must be in [0, n_samples), got {self}")

    @property
    def t_ns(self) -> npt.NDArray[np.float64]:
        """Time axis ``(arange(n_samples) - time_zero_sample) * dt_ns``, shape (n_samples,), ns."""
        return (np.arange(self.n_samples) - self.time_zero_sample) * self.dt_ns


class ObjectMaterial(Enum):
    """Material of a buried object; ``eps_r`` is None for a perfect conductor."""

    PEC = "pec"
    METAL = "pec"  # alias of PEC
    PVC = "pvc"
    WATER = "water"
    CONCRETE = "concrete"
    AIR = "air"

    @property
    def eps_r(self) -> float | None:
        """Relative permittivity, dimensionless; None for a perfect electric conductor."""
        return _MATERIAL_EPS_R[self]


_MATERIAL_EPS_R: dict[ObjectMaterial, float | None] = {
    ObjectMaterial.PEC: None,
    ObjectMaterial.PVC: 3.0,
    ObjectMaterial.WATER: 81.0,
    ObjectMaterial.CONCRETE: 8.0,
    ObjectMaterial.AIR: 1.0,
}


@dataclass(frozen=True)
class Sphere:
    """Buried sphere.

    Attributes
    ----------
    centre_m : tuple of 3 floats, m
        ``(x, y, z)`` of the centre, ``z`` its depth below the surface (positive down).
    radius_m : float
        Radius, m; the sphere must lie wholly below the surface (``z > radius``).
    material : ObjectMaterial
        What it is made of.
    """

    centre_m: tuple[float, float, float]
    radius_m: float
    material: ObjectMaterial

    def __post_init__(self) -> None:
        if len(self.centre_m) != 3:
            raise ValueError(f"centre_m must be (x, y, z), got {self.centre_m}")
        if not 0 < self.radius_m < self.centre_m[2]:
            raise ValueError(f"need 0 < radius_m < depth of centre, got {self}")

    def reflection_coefficient(self, medium: Medium) -> float:
        """Normal-incidence reflection coefficient of the sphere's surface seen from the medium.

        Returns -1 for a perfect conductor, else
        :func:`scancloud.medium.reflection_coefficient` ``(medium.eps_r, material.eps_r)``.
        """
        return _material_reflection(self.material, medium)


def _material_reflection(material: ObjectMaterial, medium: Medium) -> float:
    """Normal-incidence reflection coefficient of ``material`` seen from ``medium`` (-1: PEC)."""
    eps = material.eps_r
    return -1.0 if eps is None else float(reflection_coefficient(medium.eps_r, eps))


def _point(p: tuple[float, ...], what: str) -> tuple[float, float, float]:
    if len(p) != 3:
        raise ValueError(f"{what} must be (x, y, z), got {p}")
    return (float(p[0]), float(p[1]), float(p[2]))


@dataclass(frozen=True)
class Pipe:
    """A straight buried pipe: a cylinder of radius ``radius_m`` around the segment start-end.

    Attributes
    ----------
    start_m, end_m : tuple of 3 floats, m
        Axis end points ``(x, y, z)``, ``z`` the depth of the axis (positive down).
    radius_m : float
        Outer radius, m; the pipe lies wholly below the surface.
    material : ObjectMaterial
        Metal, PVC (empty plastic), water-filled, concrete, or an air void.
    """

    start_m: tuple[float, float, float]
    end_m: tuple[float, float, float]
    radius_m: float
    material: ObjectMaterial

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_m", _point(self.start_m, "start_m"))
        object.__setattr__(self, "end_m", _point(self.end_m, "end_m"))
        if not self.radius_m > 0 or min(self.start_m[2], self.end_m[2]) <= self.radius_m:
            raise ValueError(f"need radius_m > 0 and the axis deeper than the radius, got {self}")
        if self.length_m <= 0:
            raise ValueError(f"a pipe needs two distinct end points, got {self}")

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.subtract(self.end_m, self.start_m)))

    def reflection_coefficient(self, medium: Medium) -> float:
        """Normal-incidence reflection coefficient of the pipe's surface seen from the medium."""
        return _material_reflection(self.material, medium)


@dataclass(frozen=True)
class Box:
    """A buried rectangular block (a plate when thin), axis-aligned but for ``azimuth_rad``.

    Attributes
    ----------
    centre_m : tuple of 3 floats, m
        Centre ``(x, y, z)``; ``z`` is the depth of the centre.
    size_m : tuple of 3 floats, m
        Edge lengths along its own x, y and along depth.
    azimuth_rad : float
        Rotation of its x edge from the survey's +x axis, rad.
    material : ObjectMaterial
        What it is made of.
    """

    centre_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    azimuth_rad: float
    material: ObjectMaterial

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_m", _point(self.centre_m, "centre_m"))
        object.__setattr__(self, "size_m", _point(self.size_m, "size_m"))
        if min(self.size_m) <= 0 or self.top_m <= 0:
            raise ValueError(f"need positive sizes and a top below the surface, got {self}")

    @property
    def top_m(self) -> float:
        """Depth of the top face, m."""
        return self.centre_m[2] - 0.5 * self.size_m[2]

    def reflection_coefficient(self, medium: Medium) -> float:
        """Normal-incidence reflection coefficient of the box's top face seen from the medium."""
        return _material_reflection(self.material, medium)


BuriedObject = Sphere | Pipe | Box
"""Anything the forward model can bury."""


class ShapeClass(StrEnum):
    """What a scene holds, as the classifier labels it."""

    NONE = "none"
    SPHERE = "sphere"
    PIPE = "pipe"
    T = "T"
    L = "L"
    X = "X"
    BOX = "box"


_OBJECT_KINDS: dict[str, type] = {"sphere": Sphere, "pipe": Pipe, "box": Box}


def _object_to_dict(obj: BuriedObject) -> dict[str, Any]:
    kind = next(k for k, cls in _OBJECT_KINDS.items() if isinstance(obj, cls))
    fields = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(obj).items()}
    return {"shape": kind, **fields, "material": obj.material.value}


def _object_from_dict(d: dict[str, Any]) -> BuriedObject:
    fields = dict(d)
    kind = fields.pop("shape")
    if kind not in _OBJECT_KINDS:
        raise ValueError(f"unknown object shape {kind!r}; known: {sorted(_OBJECT_KINDS)}")
    fields["material"] = ObjectMaterial(fields["material"])
    return _OBJECT_KINDS[kind](
        **{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
    )


@dataclass(frozen=True)
class Scene:
    """Everything the forward model needs to simulate A-scans.

    Attributes
    ----------
    area : Area
        Survey area; clutter scatterers fill it.
    medium : Medium
        Host medium (with its layers, surface and soil).
    antenna : Antenna
        Antenna and recording settings.
    objects : tuple of Sphere, Pipe or Box
        Buried objects (may be empty); a T, L or X shape is several pipes.
    clutter_seed : int
        Seed of the fixed clutter field, so the same scene always has the same clutter.
    label : ShapeClass
        What the scene holds, for classification (``NONE`` without objects).
    """

    area: Area
    medium: Medium
    antenna: Antenna
    objects: tuple[BuriedObject, ...]
    clutter_seed: int
    label: ShapeClass | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))
        if self.label is None:
            object.__setattr__(self, "label", _infer_label(self.objects))

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible dict (str keys; floats, ints, str, lists), see :meth:`from_dict`."""
        return {
            "version": SCENE_FORMAT_VERSION,
            "area": asdict(self.area),
            "medium": self.medium.to_dict(),
            "antenna": asdict(self.antenna),
            "objects": [_object_to_dict(o) for o in self.objects],
            "clutter_seed": self.clutter_seed,
            "label": self.label.value,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """Rebuild a scene from the output of :meth:`to_dict` (also after a JSON round trip)."""
        if d.get("version") != SCENE_FORMAT_VERSION:
            raise ValueError(f"unsupported scene version {d.get('version')!r}")
        return cls(
            area=Area(**d["area"]),
            medium=Medium.from_dict(d["medium"]),
            antenna=Antenna(**d["antenna"]),
            objects=tuple(_object_from_dict(o) for o in d["objects"]),
            clutter_seed=int(d["clutter_seed"]),
            label=ShapeClass(d["label"]),
        )


def object_plan_box(objects: tuple[BuriedObject, ...]) -> tuple[float, float, float, float] | None:
    """``(x_min, y_min, x_max, y_max)`` of the objects' plan footprint, m (None without)."""
    xs: list[float] = []
    ys: list[float] = []
    for o in objects:
        if isinstance(o, Sphere):
            (cx, cy, _), r = o.centre_m, o.radius_m
            xs += [cx - r, cx + r]
            ys += [cy - r, cy + r]
        elif isinstance(o, Pipe):
            r = o.radius_m
            xs += [o.start_m[0] - r, o.start_m[0] + r, o.end_m[0] - r, o.end_m[0] + r]
            ys += [o.start_m[1] - r, o.start_m[1] + r, o.end_m[1] - r, o.end_m[1] + r]
        elif isinstance(o, Box):
            c, s = math.cos(o.azimuth_rad), math.sin(o.azimuth_rad)
            hx, hy = 0.5 * o.size_m[0], 0.5 * o.size_m[1]
            for u, v in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
                xs.append(o.centre_m[0] + c * u - s * v)
                ys.append(o.centre_m[1] + s * u + c * v)
    if not xs:
        return None
    return min(xs), min(ys), max(xs), max(ys)


def _infer_label(objects: tuple[BuriedObject, ...]) -> ShapeClass:
    """The label of a scene built by hand: its first object's kind (pipes: a straight pipe)."""
    if not objects:
        return ShapeClass.NONE
    first = objects[0]
    if isinstance(first, Sphere):
        return ShapeClass.SPHERE
    return ShapeClass.BOX if isinstance(first, Box) else ShapeClass.PIPE


def default_scene(medium: str = "dry_sand") -> Scene:
    """A 4 m x 4 m survey over one metal sphere, radius 0.15 m, centre at (2, 2) and 0.8 m deep.

    Parameters
    ----------
    medium : str
        Key of :data:`scancloud.medium.DEFAULT_MEDIA`.

    Returns
    -------
    Scene
        Default antenna, clutter seed 0.
    """
    if medium not in DEFAULT_MEDIA:
        raise ValueError(f"unknown medium {medium!r}; known: {sorted(DEFAULT_MEDIA)}")
    return Scene(
        area=Area(0.0, 4.0, 0.0, 4.0),
        medium=DEFAULT_MEDIA[medium],
        antenna=Antenna(),
        objects=(Sphere((2.0, 2.0, 0.8), 0.15, ObjectMaterial.PEC),),
        clutter_seed=0,
    )
