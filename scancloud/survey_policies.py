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

from scancloud.env import SurveyEnv, encode_action
from scancloud.observation import ObservationConfig, observation_layout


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


def frontier_target(
    obs: np.ndarray,
    cfg: ObservationConfig,
    base: float = 0.05,
    exponent: float = 1.0,
    distance_offset: float = 0.5,
) -> tuple[float, float]:
    """The map cell a frontier survey heads for, from the observation alone.

    Each cell ``c`` of the coarse map scores
    ``(1 - coverage_c) (base + interest_c ** exponent) / (distance_offset + d_c)``: the
    ``interest`` of a cell is the strongest amplitude level in it and its 8 neighbours, above
    the median level of the covered cells and scaled to ``[0, 1]``; ``d_c`` is the distance
    from the cart in the observation's normalised coordinates. Uncovered cells beside echoes
    come first, near ones before far ones; where nothing was seen, ``base`` makes it explore.

    Parameters
    ----------
    obs : numpy.ndarray
        An observation of :func:`scancloud.observation.build_observation`.
    cfg : ObservationConfig
        Its layout.
    base, exponent, distance_offset : float
        The score's parameters.

    Returns
    -------
    tuple of 2 floats
        The chosen cell's centre in normalised coordinates (``[-1, 1]``, as the observation's
        cart position).
    """
    lay = observation_layout(cfg)
    n = cfg.map_cells
    coverage = obs[lay["coverage"]].reshape(n, n)
    level = obs[lay["map_amplitude"]].reshape(n, n)
    padded = np.pad(level, 1)
    near = np.max([padded[i : i + n, j : j + n] for i in range(3) for j in range(3)], axis=0)
    seen = level[coverage > 0]
    floor = float(np.median(seen)) if seen.size else 0.0
    interest = np.clip((near - floor) / max(1e-6, 1.0 - floor), 0.0, 1.0)
    centres = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    cx, cy = np.meshgrid(centres, centres)  # [iy, ix], as the map
    x, y = (float(v) for v in obs[lay["cart"]][:2])
    d = np.hypot(cx - x, cy - y)
    score = (1.0 - coverage) * (base + interest**exponent) / (distance_offset + d)
    iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
    return float(cx[iy, ix]), float(cy[iy, ix])


class FrontierPolicy:
    """Echo-seeking frontier survey in lawnmower lines, a function of the observation alone.

    The cell to survey next is :func:`frontier_target`'s. The cart surveys it as a
    lawnmower would: along x, on lines ``line_spacing_m`` apart (the classifier's training
    surveys), the lower line of a cell's row first and the upper one once the cell is half
    covered; between lines and rows it moves along y. The clouds it leaves are the ones the
    classifier learnt from, only recorded where the echoes are first.

    Parameters
    ----------
    line_spacing_m : float
        Distance between survey lines, m.
    base, exponent, distance_offset : float
        :func:`frontier_target`'s score.
    """

    def __init__(
        self,
        line_spacing_m: float = 0.25,
        base: float = 0.05,
        exponent: float = 1.0,
        distance_offset: float = 0.5,
    ) -> None:
        self.line_spacing_m = line_spacing_m
        self.score = {"base": base, "exponent": exponent, "distance_offset": distance_offset}

    def reset(self, env: SurveyEnv) -> None:
        """The survey keeps no state between steps: all it needs is in the observation."""

    def act(self, env: SurveyEnv, observation: np.ndarray) -> np.ndarray:
        """The next move toward (or through) the target cell; full speed along the lines."""
        assert env.scene is not None
        cfg, area = env.cfg, env.scene.area
        lay = observation_layout(cfg.observation)
        n = cfg.observation.map_cells
        w, h = area.x_max_m - area.x_min_m, area.y_max_m - area.y_min_m
        tx, ty = frontier_target(observation, cfg.observation, **self.score)
        cart = observation[lay["cart"]]
        x = area.x_min_m + (float(cart[0]) + 1.0) / 2.0 * w
        y = area.y_min_m + (float(cart[1]) + 1.0) / 2.0 * h
        ix = min(n - 1, int((tx + 1.0) / 2.0 * n))
        iy = min(n - 1, int((ty + 1.0) / 2.0 * n))
        x0, x1 = area.x_min_m + ix * w / n, area.x_min_m + (ix + 1) * w / n
        coverage = float(observation[lay["coverage"]][iy * n + ix])
        lines = max(1, round(h / n / self.line_spacing_m))
        k = min(lines - 1, int(coverage * lines))
        line_y = area.y_min_m + iy * h / n + (k + 0.5) * self.line_spacing_m
        lo, hi = cfg.speed_m_per_s
        if abs(y - line_y) > 0.5 * lo * cfg.step_s:  # off the line: step onto it along y
            d = line_y - y
            speed = min(hi, max(lo, abs(d) / cfg.step_s))
            return encode_action(math.copysign(0.5 * math.pi, d), speed, 1, cfg)
        if x < x0:
            heading = 0.0
        elif x > x1:
            heading = math.pi
        else:  # inside the cell: carry on through it, turning at its edge
            heading = 0.0 if cart[2] >= 0 else math.pi
            if abs((x1 if heading == 0.0 else x0) - x) < 1e-6:
                heading = math.pi - heading
        return encode_action(heading, hi, 1, cfg)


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
