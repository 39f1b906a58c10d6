"""Sizes of the reproduction: the full protocol (docs/results) and the quick one (tests).

Every experiment draws its scenes from the seeds it is given, so a protocol and its seed fix
the whole run. The quick protocol runs every step of the full one, on sizes too small for
its numbers to mean anything: it checks that the pipeline runs end to end and that its
outputs have the right shape.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Protocol:
    """What ``scancloud reproduce`` runs.

    Attributes
    ----------
    name : str
        ``"full"`` or ``"quick"``.
    per_cell : int
        Simulated clouds per (medium, shape) of the Fig. 6 classifiers' data set.
    ms : tuple of int
        Grid sides of Fig. 6 and Table III.
    classifier_epochs : int
        Training epochs of each Fig. 6 classifier.
    ddpg_steps : int
        Learning steps of each DDPG run (Tables II and III), after the demonstrations.
    demo_steps, pretrain_updates : int
        Demonstration steps of the frontier survey and behaviour-cloning updates before
        learning (:data:`scancloud.survey_training.POLICY_CONFIG` uses 20,000 of each).
    eval_every : int
        Steps between two evaluations of a Table III run.
    eval_episodes : int
        Episodes per medium of each Table III evaluation (training scenes).
    max_steps : int
        Steps per episode (``EnvConfig.max_steps``).
    heldout_scenes : int
        Held-out scenes per medium of Table II.
    bulk_densities : tuple of float
        Fig. 5(a): bulk densities, g/cm^3, at ``fig5_water``.
    water_fractions : tuple of float
        Fig. 5(b): volumetric water fractions, at ``fig5_bulk_density``.
    fig5_bulk_density, fig5_water : float
        The other parameter held fixed in each sweep.
    fig5_scenes : int
        Object scenes per point of Fig. 5.
    workers : int
        Processes that simulate clouds.
    seed : int
        Seed of the whole run.
    """

    name: str
    per_cell: int
    ms: tuple[int, ...]
    classifier_epochs: int
    ddpg_steps: int
    demo_steps: int
    pretrain_updates: int
    eval_every: int
    eval_episodes: int
    max_steps: int
    heldout_scenes: int
    bulk_densities: tuple[float, ...]
    water_fractions: tuple[float, ...]
    fig5_bulk_density: float
    fig5_water: float
    fig5_scenes: int
    workers: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.eval_every < 1 or self.ddpg_steps < self.eval_every:
            raise ValueError("ddpg_steps must hold at least one evaluation (eval_every >= 1)")
        if not self.ms or any(m < 2 for m in self.ms):
            raise ValueError(f"grid sides must be >= 2, got {self.ms}")


FULL = Protocol(
    name="full",
    per_cell=60,
    ms=(3, 4, 5, 8, 11),
    classifier_epochs=20,
    ddpg_steps=6_000,
    demo_steps=10_000,
    pretrain_updates=10_000,
    eval_every=500,
    eval_episodes=4,
    max_steps=200,
    heldout_scenes=25,
    bulk_densities=(1.3, 1.45, 1.6, 1.75, 1.9, 2.05),
    water_fractions=(0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3),
    fig5_bulk_density=1.6,
    fig5_water=0.1,
    fig5_scenes=40,
)

QUICK = Protocol(
    name="quick",
    per_cell=2,
    ms=(3, 8),
    classifier_epochs=2,
    ddpg_steps=60,
    demo_steps=60,
    pretrain_updates=20,
    eval_every=30,
    eval_episodes=1,
    max_steps=20,
    heldout_scenes=1,
    bulk_densities=(1.4, 2.0),
    water_fractions=(0.05, 0.25),
    fig5_bulk_density=1.6,
    fig5_water=0.1,
    fig5_scenes=2,
)
