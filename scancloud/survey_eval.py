"""Score survey policies on held-out scenes: detection, accuracy, A-scans to a correct class.

:func:`run_episode` drives one :class:`~scancloud.env.SurveyEnv` episode with a policy and
records when the periodic analysis first named the scene's true class; :func:`evaluate_policies`
runs every policy on the same held-out scene seeds (``split="test"``: seeds no training run
drew) and :func:`summarise` makes the table ``scancloud evaluate`` prints.

Choices between trained carts (seeds, configurations) are made on *validation* scenes
(:func:`validation_seeds`): scenes of the training split that the runs' own draws among
2**31 seeds all but never meet, so that the held-out scenes score a cart once it is chosen.

Definitions (per episode; object scenes are those with a buried object):

* *detected*: an object scene whose last analysis named an object (any class but ``none``);
* *correct*: the last analysis named the scene's true class (``none`` for an empty scene);
* *A-scans to correct*: A-scans recorded when an analysis first named the true class (NaN
  when none did); likewise the shots (A-scans times their stacks: what a stacking cart
  spends in the field) and the distance driven.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from scancloud.env import EnvConfig, SurveyEnv, is_test_seed
from scancloud.parallel import single_threaded
from scancloud.survey_policies import (
    ActorPolicy,
    FrontierPolicy,
    LawnmowerPolicy,
    RandomWalkPolicy,
    SurveyPolicy,
)


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode's outcome (see the module docstring)."""

    policy: str
    scene_seed: int
    medium: str
    label: str
    predicted: str | None
    correct: bool
    detected: bool
    ascans: int
    distance_m: float
    ascans_to_correct: float
    distance_to_correct_m: float
    shots: int
    shots_to_correct: float
    steps: int
    episode_return: float

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return asdict(self)


def run_episode(
    env: SurveyEnv, policy: SurveyPolicy, name: str, scene_seed: int, seed: int = 0
) -> EpisodeRecord:
    """Run ``policy`` on the scene of ``scene_seed`` until the episode ends.

    Parameters
    ----------
    env : SurveyEnv
        The environment (its configuration fixes the step limit, analysis period, early end).
    policy : SurveyPolicy
        What chooses each action.
    name : str
        The policy's name in the record.
    scene_seed : int
        The scene.
    seed : int
        Seed of the episode's receiver noise and start position.

    Returns
    -------
    EpisodeRecord
    """
    obs, info = env.reset(seed=seed, options={"scene_seed": scene_seed})
    policy.reset(env)
    first_ascans = first_distance = first_shots = math.nan
    total = 0.0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.act(env, obs))
        total += reward
        done = terminated or truncated
        if info["analysed"] and info["class_correct"] and math.isnan(first_ascans):
            first_ascans, first_distance = float(info["ascans"]), float(info["distance_m"])
            first_shots = float(info["shots"])
    label = info["label"]
    return EpisodeRecord(
        policy=name,
        scene_seed=scene_seed,
        medium=info["medium"],
        label=label,
        predicted=info["predicted"],
        correct=bool(info["class_correct"]),
        detected=label != "none" and info["predicted"] not in (None, "none"),
        ascans=int(info["ascans"]),
        distance_m=float(info["distance_m"]),
        ascans_to_correct=first_ascans,
        distance_to_correct_m=first_distance,
        shots=int(info["shots"]),
        shots_to_correct=first_shots,
        steps=int(info["steps"]),
        episode_return=total,
    )


SPLITS = ("test", "validation")
"""What ``scancloud evaluate`` scores on: held-out scenes, or validation scenes."""

VALIDATION_START = 188
"""The first validation scene seed (the training split's seeds from here on; the 150 below it
served in the choices of ``docs/adaptive.md`` made before the validation scenes)."""


def _first_seeds(n: int, start: int, held_out: bool) -> list[int]:
    """The first ``n`` scene seeds from ``start`` that are held-out ones (or training ones)."""
    seeds, s = [], start
    while len(seeds) < n:
        if is_test_seed(s) == held_out:
            seeds.append(s)
        s += 1
    return seeds


def held_out_seeds(n: int, start: int = 0) -> list[int]:
    """The first ``n`` held-out scene seeds from ``start`` (multiples of the test stride)."""
    return _first_seeds(n, start, held_out=True)


def validation_seeds(n: int, start: int = VALIDATION_START) -> list[int]:
    """The first ``n`` training-split scene seeds from ``start``: the validation scenes."""
    return _first_seeds(n, start, held_out=False)


def scene_seeds(split: str, n: int) -> list[int]:
    """The first ``n`` scene seeds of ``split`` (:data:`SPLITS`)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return held_out_seeds(n) if split == "test" else validation_seeds(n)


def _of_split(scene_seeds: Iterable[int], env_split: str) -> list[int]:
    """The seeds as a list; a ValueError names the first that is not of the environment's
    split (``test``: held-out seeds; ``train``: training seeds, the validation scenes)."""
    seeds = list(scene_seeds)
    for s in seeds:
        if env_split == "test" and not is_test_seed(s):
            raise ValueError(f"scene seed {s} is a training seed, not a held-out one")
        if env_split != "test" and is_test_seed(s):
            raise ValueError(f"scene seed {s} is a held-out seed, not a training one")
    return seeds


def evaluate_policies(
    env: SurveyEnv,
    policies: Mapping[str, SurveyPolicy],
    scene_seeds: Iterable[int],
    progress: Callable[[int], None] | None = None,
) -> list[EpisodeRecord]:
    """Every policy on every scene (same noise seed per scene), in scene order.

    Raises
    ------
    ValueError
        When a scene seed is not of ``env``'s split (held-out seeds for ``split="test"``,
        training seeds otherwise).
    """
    seeds = _of_split(scene_seeds, env.cfg.split)
    records = []
    for k, scene_seed in enumerate(seeds):
        for name, policy in policies.items():
            records.append(run_episode(env, policy, name, scene_seed, seed=k))
            if progress:
                progress(len(records))
    return records


PolicySetup = Callable[[], tuple[SurveyEnv, Mapping[str, SurveyPolicy]]]
"""Builds the environment and the policies one process evaluates with (picklable: a
module-level function or a :func:`functools.partial` of one)."""

_WORKER: dict[str, tuple[SurveyEnv, Mapping[str, SurveyPolicy]]] = {}
"""A worker process's environment and policies (``"setup"``), built once when it starts."""


def held_out_policies(
    checkpoint: str | None,
    line_spacing_m: float = 0.25,
    env_config: EnvConfig | None = None,
    validation: bool = False,
) -> tuple[SurveyEnv, dict[str, SurveyPolicy]]:
    """The environment on held-out (or validation) scenes and the policies ``scancloud
    evaluate`` compares.

    Parameters
    ----------
    checkpoint : str or None
        The DDPG actor (``ddpg``, first); None leaves it out.
    line_spacing_m : float
        The lawnmower's and the frontier survey's line spacing, m.
    env_config : EnvConfig, optional
        The environment (``EnvConfig(split="test")``, or ``split="train"`` with
        ``validation``, when None); its split must be ``test``, or ``train`` with
        ``validation``.
    validation : bool
        Score on validation scenes (:func:`validation_seeds`, of the training split).

    Returns
    -------
    env, policies
        ``ddpg`` (with a checkpoint), ``lawnmower``, ``random_walk``, ``frontier``.
    """
    from scancloud.ddpg import DDPGAgent

    split = "train" if validation else "test"
    cfg = env_config or EnvConfig(split=split)
    if cfg.split != split:
        what = "validation" if validation else "held-out evaluation"
        raise ValueError(f"{what} needs split={split!r}, not {cfg.split!r}")
    policies: dict[str, SurveyPolicy] = {}
    if checkpoint is not None:
        agent = DDPGAgent.load(Path(checkpoint), device="cpu", actor_only=True)
        policies["ddpg"] = ActorPolicy(agent)
    policies["lawnmower"] = LawnmowerPolicy(line_spacing_m)
    policies["random_walk"] = RandomWalkPolicy(seed=0)
    policies["frontier"] = FrontierPolicy(line_spacing_m)
    return SurveyEnv(cfg), policies


def _start_worker(setup: PolicySetup) -> None:
    import torch  # noqa: F401  (loaded first, so that its threads are limited too)

    single_threaded()
    _WORKER["setup"] = setup()


def _scene_records(index: int, scene_seed: int) -> list[EpisodeRecord]:
    env, policies = _WORKER["setup"]
    return [run_episode(env, p, name, scene_seed, seed=index) for name, p in policies.items()]


def evaluate_in_processes(
    setup: PolicySetup,
    scene_seeds: Iterable[int],
    workers: int,
    progress: Callable[[int], None] | None = None,
    split: str = "test",
) -> list[EpisodeRecord]:
    """:func:`evaluate_policies` with the scenes shared among ``workers`` processes.

    Each process builds its environment and policies once with ``setup``; every scene keeps
    the episode seed it has in the serial run (its index), so the records are the serial
    run's, in the same order, as long as no policy carries state from one episode to the
    next (the shipped ones do not).

    Parameters
    ----------
    setup : callable
        ``() -> (env, policies)``, see :data:`PolicySetup`.
    scene_seeds : iterable of int
        Scene seeds of ``split``.
    workers : int
        Processes (1: in this process).
    progress : callable, optional
        Called with the number of records so far.

    split : str
        The environment's split that the seeds must be of (``test``: held-out seeds;
        ``train``: validation scenes).

    Raises
    ------
    ValueError
        When a scene seed is not of ``split``, or ``workers < 1``.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    seeds = _of_split(scene_seeds, split)
    if workers == 1:
        env, policies = setup()
        return evaluate_policies(env, policies, seeds, progress)
    by_scene: dict[int, list[EpisodeRecord]] = {}
    done = 0
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, context, _start_worker, (setup,)) as pool:
        futures = {pool.submit(_scene_records, k, s): k for k, s in enumerate(seeds)}
        for future in as_completed(futures):
            by_scene[futures[future]] = future.result()
            done += len(by_scene[futures[future]])
            if progress:
                progress(done)
    return [r for k in range(len(seeds)) for r in by_scene[k]]


def _median(values: list[float]) -> float:
    v = np.asarray([x for x in values if not math.isnan(x)], np.float64)
    return float(np.median(v)) if v.size else math.nan


def _paired_ratios(
    rs: list[EpisodeRecord], ref: Mapping[int, EpisodeRecord], field: str
) -> list[float]:
    """``field`` of each record over the reference's on the same scene, where both are set."""
    return [
        getattr(r, field) / getattr(ref[r.scene_seed], field)
        for r in rs
        if r.scene_seed in ref
        and not math.isnan(getattr(r, field))
        and not math.isnan(getattr(ref[r.scene_seed], field))
    ]


def summarise(records: list[EpisodeRecord], reference: str = "lawnmower") -> dict[str, dict]:
    """Per policy: episodes, detection rate, accuracy, medians to a correct class, and the
    paired ratios of A-scans and of shots to a correct class against ``reference`` (scenes
    both got right).
    """
    by_policy: dict[str, list[EpisodeRecord]] = {}
    for r in records:
        by_policy.setdefault(r.policy, []).append(r)
    ref = {r.scene_seed: r for r in by_policy.get(reference, [])}
    out = {}
    for name, rs in by_policy.items():
        objects = [r for r in rs if r.label != "none"]
        paired = _paired_ratios(rs, ref, "ascans_to_correct")
        out[name] = {
            "episodes": len(rs),
            "detection_rate": float(np.mean([r.detected for r in objects]))
            if objects
            else math.nan,
            "accuracy": float(np.mean([r.correct for r in rs])),
            "ascans_median": _median([float(r.ascans) for r in rs]),
            "ascans_to_correct_median": _median([r.ascans_to_correct for r in rs]),
            "distance_to_correct_median_m": _median([r.distance_to_correct_m for r in rs]),
            "ascans_to_correct_ratio_median": _median(paired),
            "shots_to_correct_median": _median([r.shots_to_correct for r in rs]),
            "shots_to_correct_ratio_median": _median(_paired_ratios(rs, ref, "shots_to_correct")),
            "paired_scenes": len(paired),
        }
    return out
