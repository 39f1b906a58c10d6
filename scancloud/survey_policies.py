"""What a GPR crew does without learning, as policies of :class:`scancloud.env.SurveyEnv`.

Both act through the environment's action space, so they are scored by the same simulation,
picking, periodic analysis and early end as the learned cart:

* :class:`LawnmowerPolicy`: a boustrophedon survey at a standard line spacing (lines along x,
  stepped in y), at full speed and a fixed stack count, from the area's corner nearest the
  cart's start;
* :class:`RandomWalkPolicy`: a heading that turns by a random amount each step, at a random
  speed and stack count;

and the learned cart, :class:`ActorPolicy`: a DDPG actor's deterministic action for the
observation (no exploration noise).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from scancloud.env import SurveyEnv, encode_action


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
        self.rng = np.random.default_rng(seed)
        self.max_turn_rad = max_turn_rad

    def reset(self, env: SurveyEnv) -> None:
        """Nothing to plan."""

    def act(self, env: SurveyEnv, observation: np.ndarray | None = None) -> np.ndarray:
        """Turn by a random angle; random speed and stacks."""
        heading = env.heading + float(self.rng.uniform(-1.0, 1.0)) * self.max_turn_rad
        a = encode_action(heading, env.cfg.speed_m_per_s[0], 1, env.cfg)
        a[1:] = self.rng.uniform(-1.0, 1.0, 2)
        return a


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
