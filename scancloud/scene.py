"""Survey scenes for the simulated cart: area, medium, antenna and buried objects.

Coordinates are metres: ``x`` and ``y`` on the ground surface, ``z`` the depth below it
(positive down, the surface is ``z = 0``). A scene round-trips through JSON-compatible dicts
with :meth:`Scene.to_dict` and :meth:`Scene.from_dict`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from scancloud.medium import DEFAULT_MEDIA, Medium, reflection_coefficient

SCENE_FORMAT_VERSION = 1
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
    noise_std: float = 0.002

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
        eps = self.material.eps_r
        return -1.0 if eps is None else float(reflection_coefficient(medium.eps_r, eps))


@dataclass(frozen=True)
class Scene:
    """Everything the forward model needs to simulate A-scans.

    Attributes
    ----------
    area : Area
        Survey area; clutter scatterers fill it.
    medium : Medium
        Homogeneous host medium.
    antenna : Antenna
        Antenna and recording settings.
    objects : tuple of Sphere
        Buried objects (may be empty).
    clutter_seed : int
        Seed of the fixed clutter field, so the same scene always has the same clutter.
    """

    area: Area
    medium: Medium
    antenna: Antenna
    objects: tuple[Sphere, ...]
    clutter_seed: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "objects", tuple(self.objects))

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible dict (str keys; floats, ints, str, lists), see :meth:`from_dict`."""
        return {
            "version": SCENE_FORMAT_VERSION,
            "area": asdict(self.area),
            "medium": asdict(self.medium),
            "antenna": asdict(self.antenna),
            "objects": [
                {
                    "shape": "sphere",
                    "centre_m": list(o.centre_m),
                    "radius_m": o.radius_m,
                    "material": o.material.value,
                }
                for o in self.objects
            ],
            "clutter_seed": self.clutter_seed,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scene:
        """Rebuild a scene from the output of :meth:`to_dict` (also after a JSON round trip)."""
        if d.get("version") != SCENE_FORMAT_VERSION:
            raise ValueError(f"unsupported scene version {d.get('version')!r}")
        objects = []
        for o in d["objects"]:
            if o["shape"] != "sphere":
                raise ValueError(f"unknown object shape {o['shape']!r}")
            x, y, z = (float(c) for c in o["centre_m"])
            objects.append(Sphere((x, y, z), float(o["radius_m"]), ObjectMaterial(o["material"])))
        return cls(
            area=Area(**d["area"]),
            medium=Medium(**d["medium"]),
            antenna=Antenna(**d["antenna"]),
            objects=tuple(objects),
            clutter_seed=int(d["clutter_seed"]),
        )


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
