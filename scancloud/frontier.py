"""The frontier survey as a batched torch function of the observation (its one implementation).

An echo-seeking survey in lawnmower lines, computed from the observation alone
(:mod:`scancloud.observation`), so that the same rule serves as

* a survey policy of its own (:class:`scancloud.survey_policies.FrontierPolicy`, one
  observation at a time);
* the demonstrator DDPG learns from (:mod:`scancloud.survey_training`);
* the base of a residual actor (:class:`scancloud.ddpg.Actor` with ``base``): the actor's
  action is this survey's plus a learnt correction, so learning starts from a survey that
  already works and the critic's gradient refines it (residual policy learning, Silver et
  al. [1]_, Johannink et al. [2]_).

The rule. Each cell ``c`` of the observation's coarse map scores
``(1 - coverage_c) (base + interest_c ** exponent) / (distance_offset + d_c)``: ``interest``
is the strongest amplitude level in the cell and its 8 neighbours above the median level of
the covered cells, scaled to ``[0, 1]``; ``d_c`` is the distance from the cart in the
observation's normalised coordinates. The best cell is surveyed as a lawnmower would: along x,
on lines ``line_spacing_m`` apart (the classifier's training surveys), the lower line of the
cell's row first and the next once the cell is covered that far; between lines and rows the
cart moves along y. Full speed, ``stacks`` stacks on every A-scan (one by default).

References
----------
.. [1] T. Silver, K. Allen, J. Tenenbaum and L. Kaelbling, "Residual policy learning",
       arXiv:1812.06298, 2018.
.. [2] T. Johannink, S. Bahl, A. Nair, J. Luo, A. Kumar, M. Loskyll, J. A. Ojea, E. Solowjow
       and S. Levine, "Residual reinforcement learning for robot control", ICRA 2019.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from scancloud.observation import ObservationConfig, observation_layout


@dataclass(frozen=True)
class FrontierConfig:
    """Geometry and score of the frontier survey (plain numbers, so a checkpoint holds them).

    Attributes
    ----------
    area_width_m, area_height_m : float
        The survey area the observation's normalised coordinates span, m.
    speed_min_m_per_s, speed_max_m_per_s : float
        The action's speed range (:attr:`scancloud.env.EnvConfig.speed_m_per_s`).
    step_s : float
        Duration of one step, s.
    max_stacks : int
        Largest stack count of the action.
    stacks : int
        The survey's stack count on every move, ``1 .. max_stacks``.
    line_spacing_m : float
        Distance between survey lines, m.
    base, exponent, distance_offset : float
        The cell score's parameters (module docstring). ``distance_offset`` 0.25 was chosen
        on 100 training scenes over 0.5 and 1.0 (``docs/adaptive.md``).
    envelope_bins, max_depth_m, map_cells, coverage_traces
        The :class:`~scancloud.observation.ObservationConfig` the observations follow.
    """

    area_width_m: float = 4.0
    area_height_m: float = 4.0
    speed_min_m_per_s: float = 0.1
    speed_max_m_per_s: float = 0.5
    step_s: float = 1.0
    max_stacks: int = 8
    stacks: int = 1
    line_spacing_m: float = 0.25
    base: float = 0.05
    exponent: float = 1.0
    distance_offset: float = 0.25
    envelope_bins: int = 16
    max_depth_m: float = 2.0
    map_cells: int = 8
    coverage_traces: int = 20

    def __post_init__(self) -> None:
        if not 1 <= self.stacks <= self.max_stacks:
            raise ValueError(f"stacks must be in 1 .. {self.max_stacks}, got {self.stacks}")

    @property
    def observation(self) -> ObservationConfig:
        """The observation layout's configuration."""
        return ObservationConfig(
            self.envelope_bins, self.max_depth_m, self.map_cells, self.coverage_traces
        )

    def to_dict(self) -> dict[str, float]:
        """Plain numbers (a checkpoint's ``weights_only`` load reads them)."""
        return asdict(self)


def _median_of_covered(
    level: torch.Tensor, covered: torch.Tensor, middle_offsets: torch.Tensor
) -> torch.Tensor:
    """Per row, numpy's median of ``level`` where ``covered`` (mean of the two middle values
    of an even count), 0 where nothing is covered; ``middle_offsets`` is ``[-1, 0]`` (int64,
    on the rows' device)."""
    k = covered.sum(dim=1, keepdim=True)
    ordered = torch.sort(torch.where(covered, level, torch.inf), dim=1).values
    middle = (k + middle_offsets).clamp_min(0) // 2  # (k - 1) // 2 and k // 2; 0, 0 for k = 0
    median = ordered.gather(1, middle).mean(dim=1)
    return torch.where(k[:, 0] > 0, median, 0.0)


class FrontierSurvey(nn.Module):
    """The frontier survey's action for a batch of observations (no trainable parameters).

    Parameters
    ----------
    cfg : FrontierConfig
        Geometry and score.

    Notes
    -----
    Computed in float64 from the float32 observation (the first of equally scored cells wins,
    as ``argmax`` breaks ties); the returned actions are float32.
    """

    def __init__(self, cfg: FrontierConfig) -> None:
        super().__init__()
        self.cfg = cfg
        lay = observation_layout(cfg.observation)
        self.cart = lay["cart"]
        self.coverage = lay["coverage"]
        self.level = lay["map_amplitude"]
        n = cfg.map_cells
        centres = (torch.arange(n, dtype=torch.float64) + 0.5) / n * 2.0 - 1.0
        cy, cx = torch.meshgrid(centres, centres, indexing="ij")  # [iy, ix], as the map
        self.register_buffer("cx", cx.reshape(-1), persistent=False)
        self.register_buffer("cy", cy.reshape(-1), persistent=False)
        # cell edges in area-relative metres (float32, as ``index * size / n``), looked up
        cells = torch.arange(n + 1)
        self.register_buffer("edge_x", cells * cfg.area_width_m / n, persistent=False)
        self.register_buffer("edge_y", cells * cfg.area_height_m / n, persistent=False)
        self.register_buffer(
            "half_area",
            torch.tensor([0.5 * cfg.area_width_m, 0.5 * cfg.area_height_m], dtype=torch.float64),
            persistent=False,
        )
        self.register_buffer("middle_offsets", torch.tensor([-1, 0]), persistent=False)
        self.lines = max(1, round(cfg.area_height_m / n / cfg.line_spacing_m))  # per cell
        # the action's stacks coordinate (scancloud.env.encode_action's): -1 for one stack
        m = cfg.max_stacks
        self.stacks = 2.0 * (cfg.stacks - 1) / (m - 1) - 1.0 if m > 1 else 0.0

    def target_cells(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Column and row (int64, (batch,)) of the cell each observation's survey heads for.

        Parameters
        ----------
        obs : torch.Tensor
            Observations, (batch, observation size).
        """
        best = self._best_cell(obs.to(torch.float64))
        n = self.cfg.map_cells
        return best % n, best // n

    def _best_cell(self, o: torch.Tensor) -> torch.Tensor:
        """Flat index (row-major, as the map) of the best-scoring cell; ``o`` in float64."""
        c = self.cfg
        n = c.map_cells
        coverage = o[:, self.coverage]
        level = o[:, self.level]
        near = nn.functional.max_pool2d(level.view(-1, 1, n, n), 3, stride=1, padding=1)
        floor = _median_of_covered(level, coverage > 0, self.middle_offsets).unsqueeze(1)
        interest = ((near.view(-1, n * n) - floor) / (1.0 - floor).clamp_min(1e-6)).clamp(0, 1)
        start = self.cart.start
        d = torch.hypot(self.cx - o[:, start : start + 1], self.cy - o[:, start + 1 : start + 2])
        if c.exponent != 1.0:
            interest = interest**c.exponent
        score = (1.0 - coverage) * (c.base + interest) / (c.distance_offset + d)
        return torch.argmax(score, dim=1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Actions in ``[-1, 1]^3`` (float32, (batch, 3)): heading / pi, speed, stacks."""
        c = self.cfg
        n = c.map_cells
        o = obs.to(torch.float64)
        best = self._best_cell(o)
        ix, iy = best % n, best // n
        start = self.cart.start
        xy = (o[:, start : start + 2] + 1.0) * self.half_area  # area-relative metres
        x, y = xy[:, 0], xy[:, 1]
        x0, x1 = self.edge_x[ix], self.edge_x[ix + 1]
        coverage = o[:, self.coverage].gather(1, best.unsqueeze(1)).squeeze(1)
        k = (coverage * self.lines).floor().clamp_max(self.lines - 1)
        dy = self.edge_y[iy] + (k + 0.5) * c.line_spacing_m - y  # to the cell's current line
        lo, hi = c.speed_min_m_per_s, c.speed_max_m_per_s
        off_line = dy.abs() > 0.5 * lo * c.step_s
        # along x: east toward a cell to the east, on through the cell, turning at its far edge
        inside = (x >= x0) & (x <= x1)
        east = (x < x0) | (inside & (o[:, start + 2] >= 0))
        edge = torch.where(east, x1, x0)
        east = east ^ (inside & ((edge - x).abs() < 1e-6))
        heading = torch.where(off_line, (dy >= 0).double() - 0.5, (~east).double())
        speed = torch.where(off_line, (dy.abs() / c.step_s).clamp(lo, hi), hi)
        v = 2.0 * (speed - lo) / (hi - lo) - 1.0 if hi > lo else torch.zeros_like(speed)
        out = torch.stack([heading, v, torch.full_like(v, self.stacks)], dim=1)
        return out.clamp(-1.0, 1.0).to(torch.float32)


def frontier_action(survey: FrontierSurvey, obs: np.ndarray) -> np.ndarray:
    """The survey's action (float32, (3,)) for one observation."""
    with torch.inference_mode():
        return survey(torch.as_tensor(np.ravel(obs)).unsqueeze(0))[0].numpy()


def frontier_survey(**config: float) -> FrontierSurvey:
    """A :class:`FrontierSurvey` of ``FrontierConfig(**config)`` (the factory a residual
    actor's :attr:`scancloud.ddpg.DDPGConfig.base_policy` names)."""
    return FrontierSurvey(FrontierConfig(**config))
