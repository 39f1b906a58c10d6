"""Electromagnetic properties of the host medium: velocity, attenuation, reflection.

The functions take floats or numpy arrays (any shape, broadcast together) and return the same
kind: a float in gives a numpy float64 out, an array in gives a float64 array out.

A :class:`Medium` is a homogeneous host with a clutter level, optionally under thin layers
(:class:`Layer`, e.g. a pavement) and with a ground surface kind (:class:`Surface`, whose
effect the forward model approximates with the parameters of :class:`SurfaceModel`). It may
record the heterogeneous soil it was derived from (:class:`scancloud.peplinski.PeplinskiSoil`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.constants import epsilon_0, mu_0

from scancloud.peplinski import WATER_GPRMAX_3, PeplinskiSoil

C0_M_PER_NS = 0.299792458
"""Speed of light in vacuum, m/ns."""

ETA0_OHM = float(np.sqrt(mu_0 / epsilon_0))
"""Impedance of free space ``sqrt(mu0 / eps0)``, ohm (≈ 376.73)."""

FloatOrArray = float | npt.NDArray[np.float64]


def velocity_m_per_ns(eps_r: FloatOrArray) -> FloatOrArray:
    """Propagation velocity in a low-loss, non-magnetic medium.

    Parameters
    ----------
    eps_r : float or ndarray of float64, any shape
        Relative permittivity, dimensionless, >= 1.

    Returns
    -------
    float or ndarray of float64, shape of ``eps_r``, m/ns
        ``c0 / sqrt(eps_r)``.

    Examples
    --------
    >>> float(velocity_m_per_ns(4.0))
    0.149896229
    """
    return C0_M_PER_NS / np.sqrt(eps_r)


def attenuation_np_per_m(eps_r: FloatOrArray, sigma_s_per_m: FloatOrArray) -> FloatOrArray:
    """Amplitude attenuation constant in the low-loss approximation.

    Parameters
    ----------
    eps_r : float or ndarray of float64, any shape
        Relative permittivity, dimensionless.
    sigma_s_per_m : float or ndarray of float64, broadcastable with ``eps_r``
        Conductivity, S/m.

    Returns
    -------
    float or ndarray of float64, broadcast shape, Np/m
        Field amplitude decays as ``exp(-alpha * distance)``.

    Notes
    -----
    .. math:: \\alpha = \\frac{\\sigma}{2} \\sqrt{\\frac{\\mu_0}{\\varepsilon_0 \\varepsilon_r}}
              = \\frac{\\sigma \\eta_0}{2 \\sqrt{\\varepsilon_r}}

    valid when ``sigma << omega eps0 eps_r`` (loss tangent << 1); frequency-independent.

    Examples
    --------
    >>> round(float(attenuation_np_per_m(4.0, 0.001)), 5)
    0.09418
    """
    return 0.5 * sigma_s_per_m * ETA0_OHM / np.sqrt(eps_r)


def reflection_coefficient(eps1: FloatOrArray, eps2: FloatOrArray) -> FloatOrArray:
    """Normal-incidence amplitude reflection coefficient from medium 1 into medium 2.

    Parameters
    ----------
    eps1 : float or ndarray of float64, any shape
        Relative permittivity of the medium the wave travels in.
    eps2 : float or ndarray of float64, broadcastable with ``eps1``
        Relative permittivity of the medium it meets.

    Returns
    -------
    float or ndarray of float64, broadcast shape, dimensionless in [-1, 1]
        Negative when the wave meets a denser (slower) medium: the pulse flips polarity.

    Notes
    -----
    .. math:: R = \\frac{\\sqrt{\\varepsilon_1} - \\sqrt{\\varepsilon_2}}
                       {\\sqrt{\\varepsilon_1} + \\sqrt{\\varepsilon_2}}

    (electric field, lossless, non-magnetic). A perfect conductor is the limit
    ``eps2 -> inf``, ``R = -1``; callers use -1 directly for metal.

    Examples
    --------
    >>> float(reflection_coefficient(4.0, 1.0))
    0.3333333333333333
    """
    n1, n2 = np.sqrt(eps1), np.sqrt(eps2)
    return (n1 - n2) / (n1 + n2)


def roughness_coherent_loss(
    roughness_std_m: FloatOrArray, freq_hz: FloatOrArray, ground_eps_r: FloatOrArray = 9.0
) -> FloatOrArray:
    """Coherent amplitude factor of a wave that crosses a rough ground surface down and back up.

    Parameters
    ----------
    roughness_std_m : float or ndarray of float64, any shape
        Rms height of the surface, m, >= 0 (Gaussian heights).
    freq_hz : float or ndarray of float64, broadcastable
        Frequency, Hz.
    ground_eps_r : float or ndarray of float64, broadcastable
        Relative permittivity of the ground below the surface, dimensionless (default 9).

    Returns
    -------
    float or ndarray of float64, broadcast shape, dimensionless in (0, 1]
        ``exp(-(k0 (sqrt(eps) - 1) sigma_h)**2)``.

    Notes
    -----
    Phase-screen (Rayleigh / Ament) model: a height ``h`` of the surface shifts the phase of the
    transmitted wave by ``(k - k0) h`` with ``k = k0 sqrt(eps)``, so each crossing keeps the
    coherent fraction :math:`\\langle e^{j \\Delta k h} \\rangle = e^{-(\\Delta k \\sigma_h)^2/2}`;
    two crossings give

    .. math:: L = \\exp\\left[-\\left(k_0 (\\sqrt{\\varepsilon_r} - 1) \\sigma_h\\right)^2\\right]

    which for the default ``eps_r = 9`` is :math:`\\exp[-(2 k_0 \\sigma_h)^2]`. The rest of the
    energy is scattered incoherently, not lost.

    Examples
    --------
    >>> round(float(roughness_coherent_loss(0.02, 500e6)), 4)
    0.8389
    """
    k0 = 2.0 * np.pi * np.asarray(freq_hz, dtype=np.float64) / (C0_M_PER_NS * 1e9)
    return np.exp(-((k0 * (np.sqrt(ground_eps_r) - 1.0) * roughness_std_m) ** 2))


def _thin_film_reflection(
    film_eps_r: float, film_thickness_m: float, ground_eps_r: float, freq_hz: float
) -> complex:
    """Normal-incidence reflection of air / lossless film / ground (Airy sum), complex."""
    n1, n2, n3 = 1.0, np.sqrt(film_eps_r), np.sqrt(ground_eps_r)
    r12, r23 = (n1 - n2) / (n1 + n2), (n2 - n3) / (n2 + n3)
    phase = np.exp(-2j * 2.0 * np.pi * freq_hz / (C0_M_PER_NS * 1e9) * n2 * film_thickness_m)
    return complex((r12 + r23 * phase) / (1.0 + r12 * r23 * phase))


class Surface(StrEnum):
    """Kind of ground surface over the medium; see :data:`SURFACE_MODELS`."""

    SMOOTH = "smooth"
    ROUGH = "rough"
    WATER = "water"
    GRASS = "grass"


@dataclass(frozen=True)
class SurfaceModel:
    """How the forward model approximates a ground surface.

    These are approximations of what the forward model does with a surface, not a full-wave
    solution: one extra reflection, a timing jitter, one loss factor and a shallow clutter
    level (see :data:`SURFACE_MODELS` for the values and the formulas behind them).

    Attributes
    ----------
    ground_reflection : float
        Extra normal-incidence reflection at the air/ground interface, added to the direct wave;
        amplitude units where the direct wave is 1, in [-1, 1] (negative: polarity flips).
    roughness_std_m : float
        Rms height of the surface, m, >= 0. It jitters the arrival times of the ground
        reflection (by about ``2 sigma_h / c0``) and scatters energy out of the coherent wave.
    coherent_loss : float
        Factor in (0, 1] on every subsurface arrival (two crossings of the surface), e.g.
        :func:`roughness_coherent_loss` at 500 MHz.
    shallow_clutter : float
        Extra clutter level (as :attr:`Medium.clutter`) in the top 0.1 m, e.g. grass roots and
        leaves; in [0, 1].
    """

    ground_reflection: float
    roughness_std_m: float
    coherent_loss: float
    shallow_clutter: float

    def __post_init__(self) -> None:
        if not -1.0 <= self.ground_reflection <= 1.0:
            raise ValueError(f"ground_reflection must be in [-1, 1], got {self.ground_reflection}")
        if not self.roughness_std_m >= 0.0:
            raise ValueError(f"roughness_std_m must be >= 0, got {self.roughness_std_m}")
        if not 0.0 < self.coherent_loss <= 1.0:
            raise ValueError(f"coherent_loss must be in (0, 1], got {self.coherent_loss}")
        if not 0.0 <= self.shallow_clutter <= 1.0:
            raise ValueError(f"shallow_clutter must be in [0, 1], got {self.shallow_clutter}")


SURFACE_REF_FREQ_HZ = 500e6
"""Frequency at which the surface losses and reflections are evaluated, Hz."""
SURFACE_REF_GROUND_EPS_R = 9.0
"""Ground permittivity the surface values assume, dimensionless (about that of the soils)."""
SHALLOW_CLUTTER_DEPTH_M = 0.1
"""Depth of the layer :attr:`SurfaceModel.shallow_clutter` applies to, m."""

ROUGH_STD_M = 0.02
"""Rms height of a rough (tilled, uneven) bare surface, m."""
WATER_FILM_THICKNESS_M = 0.002
"""Thickness of the water film of :attr:`Surface.WATER`, m."""
WATER_FILM_EPS_R = float(WATER_GPRMAX_3.eps_real(SURFACE_REF_FREQ_HZ))
"""Fresh water at 500 MHz (Debye 4.9 + 75.2 / (1 + (omega tau)^2), tau 9.231 ps), ≈ 80.0."""
GRASS_STD_M = 0.01
"""Rms height of turf-covered ground, m."""
GRASS_EPS_R = 18.5087
"""Static permittivity of grass blades and roots (gprMax's grass Debye model), dimensionless."""
GRASS_CANOPY_FRACTION = 0.01
"""Volume fraction of grass in the canopy just above the ground, dimensionless."""
GRASS_ROOT_CLUTTER = 0.1
"""Clutter level of the root zone: about half the contrast of a fully root-filled cell."""


def _surface_models() -> dict[Surface, SurfaceModel]:
    """The values of :data:`SURFACE_MODELS`, computed from the constants above."""
    f, eps_g = SURFACE_REF_FREQ_HZ, SURFACE_REF_GROUND_EPS_R
    bare = float(reflection_coefficient(1.0, eps_g))
    film = abs(_thin_film_reflection(WATER_FILM_EPS_R, WATER_FILM_THICKNESS_M, eps_g, f))
    canopy_eps = (1.0 - GRASS_CANOPY_FRACTION + GRASS_CANOPY_FRACTION * GRASS_EPS_R**0.5) ** 2
    return {
        Surface.SMOOTH: SurfaceModel(0.0, 0.0, 1.0, 0.0),
        Surface.ROUGH: SurfaceModel(
            0.0, ROUGH_STD_M, float(roughness_coherent_loss(ROUGH_STD_M, f, eps_g)), 0.0
        ),
        Surface.WATER: SurfaceModel(-film, 0.0, (1.0 - film**2) / (1.0 - bare**2), 0.0),
        Surface.GRASS: SurfaceModel(
            float(reflection_coefficient(1.0, canopy_eps)),
            GRASS_STD_M,
            float(roughness_coherent_loss(GRASS_STD_M, f, eps_g)),
            GRASS_ROOT_CLUTTER,
        ),
    }


SURFACE_MODELS: dict[Surface, SurfaceModel] = _surface_models()
"""Approximation parameters per surface, at 500 MHz over ground of eps_r 9.

- ``SMOOTH``: flat bare ground: no extra reflection, no roughness, no loss, no clutter.
- ``ROUGH``: 2 cm rms heights (tilled or uneven bare ground; agricultural fields range about
  0.5-3 cm). ``coherent_loss = exp(-(2 k0 sigma_h)^2) = 0.839``
  (:func:`roughness_coherent_loss`); no extra reflection (roughness only weakens the coherent
  ground reflection).
- ``WATER``: a 2 mm film of fresh water (eps 80) on the ground. Its reflection is the Airy sum
  ``r = (r12 + r23 e^{-2j delta}) / (1 + r12 r23 e^{-2j delta})``, ``delta = k0 sqrt(eps_w) d``,
  ``|r| = 0.591``, taken as ``ground_reflection = -|r|`` (the phase is close to pi). The energy
  it reflects no longer reaches the ground: ``coherent_loss = (1 - |r|^2) / (1 - R0^2) = 0.868``
  relative to bare ground (``R0 = -0.5``; lossless stack, two-way). Water smooths the surface.
- ``GRASS``: a canopy of 1 % grass (eps 18.5) by CRIM, ``sqrt(eps_c) = 0.99 + 0.01 sqrt(18.5)``,
  reflects ``R(1, eps_c) = -0.016``; turf-covered ground of 1 cm rms heights,
  ``coherent_loss = exp(-(2 k0 0.01)^2) = 0.957``; roots in the top 0.1 m (a root-filled cell
  has ``R(9, 18.5) = -0.18``; thin roots fill about half a clutter sphere) give clutter 0.1.
"""


@dataclass(frozen=True)
class Layer:
    """A horizontal layer of uniform thickness under the surface (e.g. a pavement course).

    Attributes
    ----------
    name : str
        Label, e.g. ``"asphalt"``.
    thickness_m : float
        Thickness, m, > 0.
    eps_r : float
        Relative permittivity, dimensionless, >= 1.
    sigma_s_per_m : float
        Conductivity, S/m, >= 0.
    """

    name: str
    thickness_m: float
    eps_r: float
    sigma_s_per_m: float

    def __post_init__(self) -> None:
        if not (self.thickness_m > 0.0 and np.isfinite(self.thickness_m)):
            raise ValueError(f"layer thickness_m must be finite and > 0, got {self.thickness_m}")
        if not self.eps_r >= 1.0:
            raise ValueError(f"layer eps_r must be >= 1, got {self.eps_r}")
        if not self.sigma_s_per_m >= 0.0:
            raise ValueError(f"layer sigma_s_per_m must be >= 0, got {self.sigma_s_per_m}")

    @property
    def velocity_m_per_ns(self) -> float:
        """Propagation velocity in the layer, m/ns."""
        return float(velocity_m_per_ns(self.eps_r))

    @property
    def two_way_time_ns(self) -> float:
        """Time to cross the layer down and back up at normal incidence, ns."""
        return 2.0 * self.thickness_m / self.velocity_m_per_ns


class Interfaces(NamedTuple):
    """The horizontal interfaces below the surface of a layered medium, top down.

    Every field is an ndarray of float64 of shape (n_layers,): interface ``i`` is the bottom of
    layer ``i``; below the last one lies the host. The air/ground surface is not included.
    """

    depth_m: npt.NDArray[np.float64]
    """Depth of each interface below the surface, m, increasing."""
    eps_above: npt.NDArray[np.float64]
    """Relative permittivity of the layer above each interface."""
    eps_below: npt.NDArray[np.float64]
    """Relative permittivity below it (the next layer, or the host)."""
    sigma_above_s_per_m: npt.NDArray[np.float64]
    """Conductivity of the layer above each interface, S/m."""

    @property
    def reflection(self) -> npt.NDArray[np.float64]:
        """Normal-incidence reflection coefficient from above, shape (n_layers,)."""
        return np.asarray(reflection_coefficient(self.eps_above, self.eps_below))

    @property
    def two_way_time_ns(self) -> npt.NDArray[np.float64]:
        """Normal-incidence two-way time from the surface to each interface, ns, (n_layers,)."""
        thickness_m = np.diff(self.depth_m, prepend=0.0)
        return np.cumsum(2.0 * thickness_m / velocity_m_per_ns(self.eps_above))


@dataclass(frozen=True)
class Medium:
    """Host medium with a statistical clutter level, optional layers and a surface kind.

    Attributes
    ----------
    name : str
        Label, e.g. ``"dry_sand"``.
    eps_r : float
        Relative permittivity of the host, dimensionless, >= 1.
    sigma_s_per_m : float
        Conductivity of the host, S/m, >= 0.
    clutter : float
        Heterogeneity level in [0, 1], dimensionless. The forward model turns it into point
        scatterers whose density and rms reflection coefficient both grow with it
        (see :func:`scancloud.forward.clutter_scatterers`).
    layers : tuple of Layer
        Keyword only. Layers from the surface down; the host lies below the last one. Empty for
        a homogeneous medium.
    surface : Surface
        Keyword only. Kind of ground surface, see :data:`SURFACE_MODELS`.
    soil : PeplinskiSoil or None
        Keyword only. The heterogeneous soil the host values were derived from, if any.

    Notes
    -----
    ``__post_init__`` also accepts the dict / str forms of the keyword fields (as
    :func:`dataclasses.asdict` and a JSON round trip leave them) and converts them back.
    """

    name: str
    eps_r: float
    sigma_s_per_m: float
    clutter: float
    layers: tuple[Layer, ...] = field(default=(), kw_only=True)
    surface: Surface = field(default=Surface.SMOOTH, kw_only=True)
    soil: PeplinskiSoil | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        if not self.eps_r >= 1.0:
            raise ValueError(f"eps_r must be >= 1, got {self.eps_r}")
        if not self.sigma_s_per_m >= 0.0:
            raise ValueError(f"sigma_s_per_m must be >= 0, got {self.sigma_s_per_m}")
        if not 0.0 <= self.clutter <= 1.0:
            raise ValueError(f"clutter must be in [0, 1], got {self.clutter}")
        layers = tuple(Layer(**x) if isinstance(x, dict) else x for x in self.layers)
        if not all(isinstance(x, Layer) for x in layers):
            raise TypeError(f"layers must be Layer instances, got {self.layers!r}")
        object.__setattr__(self, "layers", layers)
        object.__setattr__(self, "surface", Surface(self.surface))
        if isinstance(self.soil, dict):
            object.__setattr__(self, "soil", PeplinskiSoil.from_dict(self.soil))
        if not (self.soil is None or isinstance(self.soil, PeplinskiSoil)):
            raise TypeError(f"soil must be a PeplinskiSoil or None, got {self.soil!r}")

    @property
    def velocity_m_per_ns(self) -> float:
        """Propagation velocity in the host, m/ns."""
        return float(velocity_m_per_ns(self.eps_r))

    @property
    def attenuation_np_per_m(self) -> float:
        """Low-loss amplitude attenuation constant of the host, Np/m."""
        return float(attenuation_np_per_m(self.eps_r, self.sigma_s_per_m))

    @property
    def surface_model(self) -> SurfaceModel:
        """Approximation parameters of the surface, :data:`SURFACE_MODELS` ``[surface]``."""
        return SURFACE_MODELS[self.surface]

    def interfaces(self) -> Interfaces:
        """Interfaces below the surface, top down; empty arrays for a homogeneous medium.

        Returns
        -------
        Interfaces
            ``(depth_m, eps_above, eps_below, sigma_above_s_per_m)``, each of shape
            (len(layers),), float64.

        Examples
        --------
        >>> m = Medium("x", 9.0, 0.01, 0.0, layers=(Layer("a", 0.1, 4.0, 0.0),))
        >>> m.interfaces().depth_m.tolist(), m.interfaces().eps_below.tolist()
        ([0.1], [9.0])
        """
        thickness = np.array([x.thickness_m for x in self.layers], dtype=np.float64)
        eps = np.array([x.eps_r for x in self.layers] + [self.eps_r], dtype=np.float64)
        sigma = np.array([x.sigma_s_per_m for x in self.layers], dtype=np.float64)
        return Interfaces(np.cumsum(thickness), eps[:-1], eps[1:], sigma)

    def depth_from_host_depth(self, depth_m: FloatOrArray) -> FloatOrArray:
        """True depth of a reflector whose depth was converted with the host's velocity alone.

        Parameters
        ----------
        depth_m : float or ndarray of float64
            ``v_host t / 2`` for a normal-incidence two-way time ``t`` (what the ingest stores
            when a survey declares one velocity), m.

        Returns
        -------
        float or ndarray of float64, shape of ``depth_m``
            The depth after crossing the layers at their own velocities, m: unchanged for a
            homogeneous medium; inside layer ``i`` the remaining time at that layer's velocity.

        Examples
        --------
        >>> m = Medium("x", 9.0, 0.0, 0.0, layers=(Layer("a", 0.1, 4.0, 0.0),))
        >>> round(float(m.depth_from_host_depth(0.1 * 2 / 3 + 0.2)), 6)  # 0.1 m at v = c0 / 2
        0.3
        """
        if not self.layers:
            return depth_m
        t = 2.0 * np.asarray(depth_m, np.float64) / self.velocity_m_per_ns
        out = np.zeros_like(t)
        left = t.copy()
        for layer in self.layers:
            dt = np.minimum(left, layer.two_way_time_ns)
            out += 0.5 * dt * layer.velocity_m_per_ns
            left -= dt
        out += 0.5 * left * self.velocity_m_per_ns
        return float(out) if np.ndim(depth_m) == 0 else out

    def to_dict(self) -> dict[str, Any]:
        """JSON-compatible dict: the surface as its value, layers as a list of dicts, the soil
        as a dict or None; see :meth:`from_dict`."""
        return {
            "name": self.name,
            "eps_r": float(self.eps_r),
            "sigma_s_per_m": float(self.sigma_s_per_m),
            "clutter": float(self.clutter),
            "layers": [asdict(x) for x in self.layers],
            "surface": self.surface.value,
            "soil": None if self.soil is None else self.soil.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Medium:
        """Rebuild a medium from :meth:`to_dict` output (also after JSON); the keyword fields
        may be absent (a homogeneous, smooth medium)."""
        soil = d.get("soil")
        return cls(
            d["name"],
            float(d["eps_r"]),
            float(d["sigma_s_per_m"]),
            float(d["clutter"]),
            layers=tuple(Layer(**x) for x in d.get("layers", ())),
            surface=Surface(d.get("surface", Surface.SMOOTH)),
            soil=None if soil is None else PeplinskiSoil.from_dict(soil),
        )


HETEROGENEOUS_SOIL = PeplinskiSoil(0.5, 0.5, 2.0, 2.66, 0.05, 0.15, n_materials=10)
"""The paper's heterogeneous soil: S = C = 0.5, rho_b 2.0, rho_s 2.66 g/cm^3, water 5-15 %."""
MEDIUM_REF_FREQ_HZ = 500e6
"""Frequency at which soil-derived media are evaluated, Hz (the antenna's centre frequency)."""


def soil_medium(name: str, soil: PeplinskiSoil, surface: Surface) -> Medium:
    """A medium whose host values are ``soil``'s effective pair at :data:`MEDIUM_REF_FREQ_HZ`
    and whose clutter is its contrast there (how ``peplinski_soil`` is made)."""
    eps_r, sigma = soil.effective(MEDIUM_REF_FREQ_HZ)
    clutter = soil.clutter_contrast(MEDIUM_REF_FREQ_HZ)
    return Medium(name, eps_r, sigma, clutter, surface=surface, soil=soil)


DEFAULT_MEDIA: dict[str, Medium] = {
    m.name: m
    for m in (
        # Dry sand eps 3-5 (Davis & Annan 1989); low loss.
        Medium("dry_sand", eps_r=4.0, sigma_s_per_m=0.001, clutter=0.05),
        # Saturated sand eps 20-30 (Davis & Annan 1989); Peplinski for a sandy soil
        # (S 0.95, C 0.02, rho_b 1.7, rho_s 2.66) at 20 % water gives eps 21.4, 0.012 S/m.
        Medium("wet_sand", eps_r=20.0, sigma_s_per_m=0.01, clutter=0.05),
        # Typical literature values (Saarenketo & Scullion 2000; Al-Qadi & Lahouar 2005):
        # asphalt eps 4-8, unbound granular base 6-9, fine-grained subgrade 9 and up.
        Medium(
            "pavement",
            eps_r=9.0,
            sigma_s_per_m=0.01,
            clutter=0.03,
            layers=(
                Layer("asphalt", thickness_m=0.08, eps_r=5.5, sigma_s_per_m=0.001),
                Layer("granular_base", thickness_m=0.25, eps_r=7.5, sigma_s_per_m=0.005),
            ),
        ),
        soil_medium("peplinski_soil", HETEROGENEOUS_SOIL, Surface.ROUGH),
    )
}
"""The media of the paper's evaluation (Sec. V), keyed by name.

- ``dry_sand``: eps 4, 1 mS/m, smooth.
- ``wet_sand``: eps 20, 10 mS/m, smooth.
- ``pavement``: 0.08 m asphalt (eps 5.5) over 0.25 m granular base (eps 7.5) over a
  subgrade host (eps 9, 10 mS/m), smooth.
- ``peplinski_soil``: :data:`HETEROGENEOUS_SOIL`; host ``soil.effective(500e6)``, clutter
  ``soil.clutter_contrast(500e6)``, rough surface.

References
----------
J. L. Davis, A. P. Annan, "Ground-penetrating radar for high-resolution mapping of soil and
rock stratigraphy", Geophysical Prospecting 37(5), 531-551, 1989.
T. Saarenketo, T. Scullion, "Road evaluation with ground penetrating radar", Journal of
Applied Geophysics 43(2-4), 119-138, 2000.
I. L. Al-Qadi, S. Lahouar, "Measuring layer thicknesses with GPR - Theory to practice",
Construction and Building Materials 19(10), 763-772, 2005.
"""


def medium_by_name(name: str) -> Medium:
    """The default medium called ``name``.

    Parameters
    ----------
    name : str
        Key of :data:`DEFAULT_MEDIA`.

    Returns
    -------
    Medium

    Raises
    ------
    ValueError
        For an unknown name; the message lists the known ones.
    """
    try:
        return DEFAULT_MEDIA[name]
    except KeyError:
        raise ValueError(f"unknown medium {name!r}; known: {sorted(DEFAULT_MEDIA)}") from None
