"""
The runs of a robustness study on a vehicle model other than the quarter car (the half car).

The quarter car's study runs (:mod:`.study_runs`) run on the testbed's plant with its
sensors and criteria; a model's runs go through the model runner
(:func:`~suspension_sim.evaluation.model_run.run_model_batch`: ideal sensors, a law per
corner or a vehicle law) and are scored by :func:`~.model_scores.model_scores`. A task is a
batch of runs of one law; each member has its own road (the replicate's seed, the
condition's ISO class and speed) and sprung mass, so a run gives the same row on any worker,
in any order and batch, and every law meets the same roads (paired comparisons).

A run keeps every limit (``feasible``) when every channel stayed finite, no corner's
deflection reached its travel limit and no tire's dynamic load reached its static load
(the wheel would leave the road: the model's linear tire pulls instead).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any, Sequence

import numpy as np
from suspension_sim.evaluation.corners import corner_context, MASS_GAIN
from suspension_sim.evaluation.model_run import ModelMember, run_model_batch
from suspension_sim.evaluation.model_scores import model_scores, score_units
from suspension_sim.models.registry import model_class
from suspension_sim.params import MassSchedule
from suspension_sim.roads import road_from_spec
from suspension_sim.scenario import Scenario

#: Columns after a model's scores: ``feasible`` (1: every limit kept) and the law's faults.
STATUS_COLUMNS = ('feasible', 'controller_faults')


@dataclass(frozen=True)
class ModelTask:
    """What a worker needs to run a batch of study runs on a model (picklable)."""

    controller: str     # the label of the runs (a law per corner, or a vehicle law)
    runs: tuple         # of study_config.Run
    model: str          # the model's registered name
    params: Any         # its parameters (one for every run)
    scenario: Scenario  # the random road scenario: its road spec
    duration: float
    seed: int
    gains: dict | None = None  # the law's printed gains (does it have an M_bar?)


def score_columns(model_name: str, params) -> tuple[str, ...]:
    """Return a model's score columns of ``results.csv``: its scores, then the status."""
    return tuple(score_units(model_class(model_name), params)) + STATUS_COLUMNS


def model_columns(model_name: str, params, axes: Sequence[str]) -> list[str]:
    """Return the columns of a model study's ``results.csv``, in order."""
    return (['index', 'condition', 'replicate', 'controller', *axes, 'road_seed']
            + list(score_columns(model_name, params)))


def study_scenario(task: ModelTask) -> Scenario:
    """Return the scenario of the task's runs: the base one, scored over the whole run."""
    return replace(task.scenario, duration=task.duration, score_start=0.0,
                   score_end=task.duration)


def mass_estimates(task: ModelTask, ratio: float) -> list[dict[str, float]] | None:
    """
    Return each corner's gains at ``mass_estimate_ratio`` = ``ratio``, None for the defaults.

    A corner's own M_bar is its nominal share of the sprung mass
    (:func:`~suspension_sim.evaluation.corners.corner_gains`); the axis multiplies it, as
    it multiplies the quarter car's. A law without an M_bar (skyhook, a vehicle law) keeps
    its gains.
    """
    if task.gains is None or MASS_GAIN not in task.gains:
        return None
    return [{MASS_GAIN: ratio * corner_context(corner, task.params).mass_nominal}
            for corner in model_class(task.model).corners(task.params)]


def model_member(task: ModelTask, settings: dict[str, Any],
                 replicate: int) -> tuple[ModelMember, int]:
    """``(member, road seed)`` of one run: its load, M_bar, road class, speed and seed."""
    road_seed = task.seed + replicate
    speed = settings['speed']
    road = road_from_spec(task.scenario.road_spec, road_class=settings['road_class'],
                          speed=speed, seed=road_seed)
    mass = settings['sprung_mass']
    gains = mass_estimates(task, settings.get('mass_estimate_ratio', 1.0))
    return ModelMember(task.params, MassSchedule('constant', mass, mass), gains, road,
                       speed), road_seed


def feasible(scores: dict[str, float], corners: Sequence[str]) -> bool:
    """Return True when the run kept every limit (see the module's docstring)."""
    if not all(math.isfinite(v) for v in scores.values()):
        return False
    return all(scores[f'{c}_travel_margin'] > 0.0 and scores[f'{c}_fdyn_max_ratio'] < 1.0
               for c in corners)


def run_model_task(task: ModelTask) -> list[dict[str, Any]]:
    """Run the task's runs as one batch; one row per run, in the task's order."""
    model = model_class(task.model)
    corners = [c.name for c in model.corners(task.params)]
    heads, members = [], []
    for run in task.runs:
        settings = dict(run.settings)
        member, road_seed = model_member(task, settings, run.replicate)
        members.append(member)
        heads.append({'index': run.index, 'condition': run.condition,
                      'replicate': run.replicate, 'controller': run.controller, **settings,
                      'road_seed': road_seed})
    batch = run_model_batch(model, study_scenario(task), task.controller, members)
    rows = []
    with np.errstate(all='ignore'):  # a diverged run scores NaN and is infeasible
        for head, record in zip(heads, batch.records()):
            scores = model_scores(record, model, task.params)
            row = dict(head, **scores)
            row['feasible'] = int(feasible(scores, corners))
            row['controller_faults'] = int(record.counts['controller_faults'])
            rows.append(row)
    return rows


__all__ = ['ModelTask', 'STATUS_COLUMNS', 'feasible', 'mass_estimates', 'model_columns',
           'model_member',
           'run_model_task', 'score_columns', 'study_scenario']
