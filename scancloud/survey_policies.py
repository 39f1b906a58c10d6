"""What a GPR crew does without learning, as policies of :class:`scancloud.env.SurveyEnv`.

Both act through the environment's action space, so they are scored by the same simulation,
picking, periodic analysis and early end as the learned cart:

* :class:`LawnmowerPolicy`: a boustrophedon survey at a standard line spacing (lines along x,
  stepped in y), at full speed and a fixed stack count, from the area's corner nearest the
  cart's start;
* :class:`RandomWalkPolicy`: a heading that turns by a random amount each step, at a random
  speed and stack count;
* :class:`FrontierPolicy`: an echo-seeking frontier survey in lawnmower lines, a function of
  the observation alone: it surveys the least covered map cell near the strongest echoes so
  far first, and the rest of the area where no echo was seen after (the demonstrator DDPG
  learns from, see :mod:`scancloud.survey_training`);

and the learned cart, :class:`ActorPolicy`: a DDPG actor's deterministic action for the
observation (no exploration noise).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import torch

from scancloud.env import SurveyEnv, encode_action
from scancloud.frontier import FrontierConfig, FrontierSurvey, frontier_action
from scancloud.observation import ObservationConfig
from scancloud.scene import Area


class Actor(Protocol):
    """What :class:`ActorPolicy` needs of :class:`scancloud.ddpg.DDPGAgent`."""

    def act(self, obs: np.ndarray) -> np.ndarray: ...


class SurveyPolicy(Protocol):
    """Chooses the next action of a running :class:`SurveyEnv` episode."""

    def reset(self, env: SurveyEnv) -> None: ...

    def act(self, env: SurveyEnv, observation: np.ndarray) -> np.ndarray: ...


def lawnmower_waypoints(env: SurveyEnv, line_spacing_m: float) -> list[tuple[float, float]]:
    """Line ends of a boustrophedon over the env's area from the corner nearest the cart.

    Parameters
    ----------
    env : SurveyEnv
        A reset environment (its scene's area and the cart's position).
    line_spacing_m : float
        Distance between lines, m.

    Returns
    -------
    list of (x, y)
        The start of the first line, then alternately the far and near ends of each line.
    """
    assert env.scene is not None
    a = env.scene.area
    x, y = env.xy
    n_lines = math.floor((a.y_max_m - a.y_min_m) / line_spacing_m + 1e-9) + 1
    ys = a.y_min_m + line_spacing_m * np.arange(n_lines)
    if abs(y - a.y_max_m) < abs(y - a.y_min_m):
        ys = ys[::-1]
    ends = (a.x_min_m, a.x_max_m)
    if abs(x - a.x_max_m) < abs(x - a.x_min_m):
        ends = ends[::-1]
    points = []
    for i, yl in enumerate(ys):
        first, second = ends if i % 2 == 0 else ends[::-1]
        points += [(first, float(yl)), (second, float(yl))]
    return points


class LawnmowerPolicy:
    """Boustrophedon survey through :class:`SurveyEnv`'s actions (see the module docstring).

    Parameters
    ----------
    line_spacing_m : float
        Line spacing, m (0.25 m: the classifier's training surveys).
    stacks : int
        Stacks per A-scan.
    """

    def __init__(self, line_spacing_m: float = 0.25, stacks: int = 1) -> None:
        self.line_spacing_m = line_spacing_m
        self.stacks = stacks
        self.waypoints: list[tuple[float, float]] = []

    def reset(self, env: SurveyEnv) -> None:
        """Plan the lines from the cart's start."""
        self.waypoints = lawnmower_waypoints(env, self.line_spacing_m)

    def act(self, env: SurveyEnv, observation: np.ndarray | None = None) -> np.ndarray:
        """Head for the next line end at full speed (slower when it is nearer than one step)."""
        lo, hi = env.cfg.speed_m_per_s
        while self.waypoints and math.dist(env.xy, self.waypoints[0]) < 1e-6:
            self.waypoints.pop(0)
        if not self.waypoints:
            return encode_action(env.heading, lo, self.stacks, env.cfg)
        tx, ty = self.waypoints[0]
        heading = math.atan2(ty - env.xy[1], tx - env.xy[0])
        speed = min(hi, max(lo, math.dist(env.xy, (tx, ty)) / env.cfg.step_s))
        return encode_action(heading, speed, self.stacks, env.cfg)


class RandomWalkPolicy:
    """Random heading changes (uniform up to ``max_turn_rad``), speeds and stacks.

    Parameters
    ----------
    seed : int
        Seed of the walk.
    max_turn_rad : float
        Largest heading change per step, rad.
    """

    def __init__(self, seed: int = 0, max_turn_rad: float = 0.5 * math.pi) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.max_turn_rad = max_turn_rad

    def reset(self, env: SurveyEnv) -> None:
        """Seed the walk from ``seed`` and the episode's scene: an episode's walk does not
        depend on the episodes before it (so evaluations split over processes agree)."""
        self.rng = np.random.default_rng((self.seed, env.scene_seed))

    def act(self, env: SurveyEnv, observation: np.ndarray | None = None) -> np.ndarray:
        """Turn by a random angle; random speed and stacks."""
        heading = env.heading + float(self.rng.uniform(-1.0, 1.0)) * self.max_turn_rad
        a = encode_action(heading, env.cfg.speed_m_per_s[0], 1, env.cfg)
        a[1:] = self.rng.uniform(-1.0, 1.0, 2)
        return a


def frontier_config(
    env: SurveyEnv, line_spacing_m: float = FrontierConfig.line_spacing_m, **score: float
) -> FrontierConfig:
    """The :class:`~scancloud.frontier.FrontierConfig` of ``env`` (its scene's area, once
    reset, else its scene distribution's; its speeds, step, largest stack count and
    observation layout), with the survey's line spacing, score and stack count."""
    c, o = env.cfg, env.cfg.observation
    if env.scene is not None:
        a = env.scene.area
    else:
        a = Area(0.0, c.scenes.area_m, 0.0, c.scenes.area_m)
    return FrontierConfig(
        area_width_m=a.x_max_m - a.x_min_m,
        area_height_m=a.y_max_m - a.y_min_m,
        speed_min_m_per_s=c.speed_m_per_s[0],
        speed_max_m_per_s=c.speed_m_per_s[1],
        step_s=c.step_s,
        max_stacks=c.max_stacks,
        line_spacing_m=line_spacing_m,
        envelope_bins=o.envelope_bins,
        max_depth_m=o.max_depth_m,
        map_cells=o.map_cells,
        coverage_traces=o.coverage_traces,
        **score,
    )


def frontier_target(
    obs: np.ndarray,
    cfg: ObservationConfig,
    base: float = FrontierConfig.base,
    exponent: float = FrontierConfig.exponent,
    distance_offset: float = FrontierConfig.distance_offset,
) -> tuple[float, float]:
    """The map cell the frontier survey heads for, from the observation alone.

    Parameters
    ----------
    obs : numpy.ndarray
        An observation of :func:`scancloud.observation.build_observation`.
    cfg : ObservationConfig
        Its layout.
    base, exponent, distance_offset : float
        The score's parameters (:mod:`scancloud.frontier`).

    Returns
    -------
    tuple of 2 floats
        The chosen cell's centre in normalised coordinates (``[-1, 1]``, as the observation's
        cart position).
    """
    survey = FrontierSurvey(
        FrontierConfig(
            base=base,
            exponent=exponent,
            distance_offset=distance_offset,
            envelope_bins=cfg.envelope_bins,
            max_depth_m=cfg.max_depth_m,
            map_cells=cfg.map_cells,
            coverage_traces=cfg.coverage_traces,
        )
    )
    with torch.no_grad():
        ix, iy = survey.target_cells(torch.as_tensor(np.ravel(obs)).unsqueeze(0))
    cell = int(iy[0]) * cfg.map_cells + int(ix[0])
    return float(survey.cx[cell]), float(survey.cy[cell])


class FrontierPolicy:
    """Echo-seeking frontier survey in lawnmower lines, a function of the observation alone.

    The rule is :class:`scancloud.frontier.FrontierSurvey`'s (its module docstring): the
    least covered map cell near the strongest echoes so far first, surveyed in lawnmower lines
    ``line_spacing_m`` apart (the classifier's training surveys), the rest of the area after.
    The clouds it leaves are the ones the classifier learnt from, only recorded where the
    echoes are first.

    Parameters
    ----------
    line_spacing_m : float
        Distance between survey lines, m.
    base, exponent, distance_offset : float
        The cell score's parameters.
    stacks : int
        Stacks of every A-scan.
    """

    def __init__(
        self,
        line_spacing_m: float = FrontierConfig.line_spacing_m,
        base: float = FrontierConfig.base,
        exponent: float = FrontierConfig.exponent,
        distance_offset: float = FrontierConfig.distance_offset,
        stacks: int = FrontierConfig.stacks,
    ) -> None:
        self.line_spacing_m = line_spacing_m
        self.score = {
            "base": base,
            "exponent": exponent,
            "distance_offset": distance_offset,
            "stacks": stacks,
        }
        self.survey: FrontierSurvey | None = None

    def reset(self, env: SurveyEnv) -> None:
        """Take the episode's geometry; the survey keeps no other state between steps."""
        cfg = frontier_config(env, self.line_spacing_m, **self.score)
        if self.survey is None or self.survey.cfg != cfg:
            self.survey = FrontierSurvey(cfg)

    def act(self, env: SurveyEnv, observation: np.ndarray) -> np.ndarray:
        """The next move toward (or through) the target cell; full speed along the lines."""
        self.reset(env)  # the geometry is the env's: cheap to check, and never stale
        assert self.survey is not None
        return frontier_action(self.survey, observation)


class ActorPolicy:
    """A trained actor's deterministic action for each observation.

    Parameters
    ----------
    agent : Actor
        Anything with ``act(obs) -> action`` (a :class:`scancloud.ddpg.DDPGAgent`).
    """

    def __init__(self, agent: Actor) -> None:
        self.agent = agent

    def reset(self, env: SurveyEnv) -> None:
        """The actor keeps no state between steps."""

    def act(self, env: SurveyEnv, observation: np.ndarray) -> np.ndarray:
        """The actor's action for ``observation``."""
        return self.agent.act(observation)
