"""
The runs of a robustness study as batched simulations (plain numpy, no scheduler).

:func:`run_task` takes a picklable task (a list of runs of one controller and the study's
settings) and returns one row per run: its settings, seeds, drawn plant factors and scores.
Everything random in a run is derived from the study seed and the run's replicate, so a
run gives the same row on any worker, in any order, and every controller meets the same
roads, plants and sensor noise (common random numbers: a paired comparison).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np
from suspension_control.estimators import load_loop, LoopSettings
from suspension_control.registry import load_gains
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.batch_roads import road_from_spec
from suspension_sim.params import MassSchedule, PlantParams
from suspension_sim.scenario import Scenario
from suspension_sim.sensors import CHANNELS, SensorConfig

#: The sensor set whose noise densities the ``sensor_noise`` axis scales.
NOISY_SENSORS = 'realistic'

#: The plant parameters the ``parameter_spread`` axis perturbs, grouped by draw: the
#: damper's two rates move together, and so do the two friction forces.
UNCERTAIN = (('spring_linear',), ('damping_extension', 'damping_compression'),
             ('tire_stiffness',), ('friction_suspension_force', 'friction_body_force'))

#: Score columns of a row (SI units; ratios dimensionless).
SCORE_COLUMNS = ('acc_rms', 'acc_max', 'acc_min', 'defl_max', 'fdyn_rms', 'fdyn_max',
                 'travel_ratio', 'tire_ratio', 'saturated_steps', 'controller_faults')


@dataclass(frozen=True)
class Task:
    """What a worker needs to run a batch of study runs (picklable)."""

    controller: str
    runs: tuple            # of study_config.Run
    scenario: Scenario     # the random road scenario: its road spec, window, mass
    plant: PlantParams
    duration: float
    seed: int
    sensors: SensorConfig  # NOISY_SENSORS, read where the study is planned
    gains: dict | None = None  # the controller's gains; None: those of controllers.yaml


def draws(seed: int, replicate: int) -> np.ndarray:
    """Return the replicate's uniform draws in [-1, 1], one per group of :data:`UNCERTAIN`."""
    return np.random.default_rng([seed, replicate]).uniform(-1.0, 1.0, len(UNCERTAIN))


def sensing(task: Task, noise: float, seed: int) -> tuple[SensorConfig, LoopSettings]:
    """
    Return the sensors and loop of a run at ``sensor_noise`` = ``noise``.

    0: ideal sensors and the loop of ``controllers.yaml``. Otherwise the task's sensor set
    (every stage: bias, low-pass, range, resolution, delay) with each noise density times
    ``noise`` and its generators seeded with ``seed``, and the law reading its estimated
    measurement, as the experiment's ``--realistic`` runs do: behind real sensors no law
    has the true body position.
    """
    loop = load_loop(task.plant.step)
    if noise == 0.0:
        return SensorConfig(), loop
    scaled = {name: replace(getattr(task.sensors, name),
                            noise_density=noise * getattr(task.sensors, name).noise_density)
              for name in CHANNELS}
    sensors = replace(task.sensors, seed=seed, **scaled)
    return sensors, replace(loop, measurement={**loop.measurement,
                                               task.controller: 'estimated'})


def apply_condition(task: Task, settings: dict[str, Any], replicate: int):
    """``(member, factors, road seed)`` of one run: plant, mass, gains, road and sensors."""
    spread = settings['parameter_spread']
    factors = 1.0 + spread * draws(task.seed, replicate)
    changes = {name: getattr(task.plant, name) * f
               for group, f in zip(UNCERTAIN, factors) for name in group}
    # The actuator axes replace plant.yaml's values: 0 is the plant's ideal actuator.
    plant = replace(task.plant, actuator_bandwidth=settings['actuator_bandwidth'],
                    actuator_delay=settings['actuator_delay'], **changes)
    mass = settings['sprung_mass']
    gains = dict(task.gains) if task.gains is not None else load_gains(task.controller)
    if 'mass_estimate' in gains:
        gains['mass_estimate'] = settings['mass_estimate_ratio'] * task.plant.sprung_mass
    road_seed = task.seed + replicate
    road = road_from_spec(task.scenario.road_spec, road_class=settings['road_class'],
                          speed=settings['speed'], seed=road_seed)
    # The sensors' noise is seeded with the road's seed: it too is the same for every law.
    sensors, loop = sensing(task, settings['sensor_noise'], road_seed)
    member = Member(gains=gains, plant=plant, mass=MassSchedule('constant', mass, mass),
                    road=road, sensors=sensors, loop=loop)
    return member, factors, road_seed


def run_task(task: Task) -> list[dict[str, Any]]:
    """Run the task's runs as one batch; one row per run, in the task's order."""
    scenario = replace(task.scenario, duration=task.duration, score_start=0.0,
                       score_end=task.duration)
    members, extra = [], []
    for run in task.runs:
        settings = dict(run.settings)
        member, factors, road_seed = apply_condition(task, settings, run.replicate)
        members.append(member)
        extra.append((settings, factors, road_seed))
    result = run_batch(scenario, task.controller, members)
    return [_row(run, settings, factors, road_seed, result, i, task.plant)
            for i, (run, (settings, factors, road_seed)) in enumerate(zip(task.runs, extra))]


def _row(run, settings, factors, road_seed, result, i: int,
         plant: PlantParams) -> dict[str, Any]:
    scores = {name: float(result.scores[name][i]) for name in
              ('acc_rms', 'acc_max', 'acc_min', 'defl_max', 'fdyn_rms', 'fdyn_max')}
    scores['travel_ratio'] = scores['defl_max'] / plant.travel_limit
    # Eq. 9's bound is the static wheel load of the run's own sprung mass.
    static_load = (settings['sprung_mass'] + plant.unsprung_mass) * plant.gravity
    scores['tire_ratio'] = scores['fdyn_rms'] / static_load
    scores['saturated_steps'] = int(result.saturated_steps[i])
    scores['controller_faults'] = int(result.controller_faults[i])
    row = {'index': run.index, 'condition': run.condition, 'replicate': run.replicate,
           'controller': run.controller, **settings, 'road_seed': road_seed}
    row.update({f'factor_{group[0]}': float(f) for group, f in zip(UNCERTAIN, factors)})
    row.update(scores)
    return row


def columns(axes: Sequence[str]) -> list[str]:
    """Return the columns of ``results.csv``, in order."""
    return (['index', 'condition', 'replicate', 'controller', *axes, 'road_seed']
            + [f'factor_{group[0]}' for group in UNCERTAIN] + list(SCORE_COLUMNS))
