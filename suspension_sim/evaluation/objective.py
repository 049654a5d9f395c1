"""
The tuner's objective and constraints over a set of roads, from batched runs (plain numpy).

Every candidate gain set runs every tuning road on the testbed's plant
(:mod:`~suspension_sim.evaluation.criteria`), scored over the whole run. For candidate
``i`` on road ``r``, the comfort term is the Wk-weighted rms body acceleration over the
passive suspension's on the same road, ``a_ir = a_w,ir / a_w,r,passive`` (1 is passive).
The objective is their mean over the roads,

    J_i = (1 / R) sum_r a_ir,

and the constraints are those of :func:`~.criteria.constraints` (road holding, lift-off,
travel, actuator), each the worst over the roads, ``G_ij = max_r g_ijr`` (feasible when
every ``G_ij <= 0``). They are constraints, not penalties: the search ranks candidates
feasibility first (any feasible candidate beats any infeasible one; infeasible ones rank
by their total violation ``sum_j max(0, G_ij)``), which pymoo's PSO and NSGA-II do with
the constraints given as ``G``. A candidate whose gains are refused or whose run is not
finite gets ``failure_value`` in J and in every constraint.

A road on which the passive car itself breaks a limit tells nothing about a controller's
trade-offs (every candidate is infeasible there, and the violation rules the search), so
:func:`road_set` refuses it, naming the road and the limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.base import GainError, PlantContext
from suspension_control.registry import controller_class
from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.criteria import (batch_scores, CONSTRAINTS, constraints,
                                                Criteria, describe_broken, is_random,
                                                RECORDED, violation)
from suspension_sim.params import PlantParams
from suspension_sim.scenario import Scenario


@dataclass(frozen=True)
class RoadSet:
    """
    The roads of an objective, the testbed's plant and criteria, and the passive reference.

    ``passive`` holds the passive suspension's whole-run scores on each road (arrays of
    shape ``(R,)``); ``random`` marks the roads whose travel is judged on its rms.
    """

    scenarios: tuple[Scenario, ...]
    plant: PlantParams
    criteria: Criteria
    passive: dict[str, np.ndarray]
    random: np.ndarray
    margin: float = 0.0
    tuning: bool = True

    @property
    def names(self) -> list[str]:
        """Return the roads' names."""
        return [s.name for s in self.scenarios]


def road_set(scenarios: Sequence[Scenario], plant: PlantParams, criteria: Criteria,
             margin: float = 0.0, require_feasible: bool = True,
             source: str = 'tune.yaml', tuning: bool = True) -> RoadSet:
    """
    Run the passive suspension on every road (one batch) and keep its scores.

    ``plant`` is the paper's plant; the roads run on ``criteria.plant(plant)``. With
    ``require_feasible``, a road where the passive car breaks a limit is refused with a
    :class:`ConfigError` naming ``source``, the road and the limit. ``tuning``: the roads
    judge lift-off by the tuner's limit (none at all), else by the verdict's.
    """
    testbed = criteria.plant(plant)
    random = np.array([is_random(s.road_spec.get('kind', '')) for s in scenarios])
    passive = _scores(run_batch(None, 'passive', [Member(scenario=s) for s in scenarios],
                                plant=testbed, record=RECORDED), testbed, criteria)
    if require_feasible:
        g = constraints(passive, random, criteria, tuning=tuning)
        for r, scenario in enumerate(scenarios):
            one = {name: float(v[r]) for name, v in g.items()}
            if violation(one) > 0:
                scores = {name: float(v[r]) for name, v in passive.items()}
                raise ConfigError(
                    f'{source}: road {scenario.name!r}: the passive car breaks the limits '
                    f'there ({describe_broken(scores, one, bool(random[r]), criteria)}); tune '
                    'only on roads where the passive car is feasible')
    return RoadSet(tuple(scenarios), testbed, criteria, passive, random, margin, tuning)


def _scores(result, plant: PlantParams, criteria: Criteria) -> dict[str, np.ndarray]:
    return batch_scores(result, plant.step, plant.static_wheel_load, plant.travel_limit,
                        criteria)


def valid_gains(controller: str, gains: Mapping[str, Any], plant: PlantParams) -> bool:
    """Return True when the controller accepts ``gains`` (its stability checks included)."""
    try:
        controller_class(controller).validate(gains, PlantContext.of(plant))
    except (GainError, ValueError):
        return False
    return True


def evaluate(controller: str, candidates: Sequence[Mapping[str, Any]],
             roads: RoadSet) -> dict[str, Any]:
    """
    Run every candidate on every road in one batch.

    Returns
    -------
    dict
        ``comfort``: ``a_ir``, shape ``(n, R)``; ``scores``: every whole-run score, each
        ``(n, R)``; ``g``: every constraint of :data:`~.criteria.CONSTRAINTS` (with the
        road set's margin), each ``(n, R)``; ``valid``: ``(n,)``, False for refused gains
        (NaN in every other array).

    """
    n, count = len(candidates), len(roads.scenarios)
    valid = np.array([valid_gains(controller, g, roads.plant) for g in candidates], dtype=bool)
    scores = {name: np.full((n, count), np.nan) for name in roads.passive}
    chosen = np.flatnonzero(valid)
    if chosen.size:
        members = [Member(scenario=s, gains=candidates[i]) for i in chosen
                   for s in roads.scenarios]
        result = run_batch(None, controller, members, plant=roads.plant, record=RECORDED)
        for name, values in _scores(result, roads.plant, roads.criteria).items():
            scores[name][chosen] = values.reshape(chosen.size, count)
    comfort = scores['acc_wk_rms'] / roads.passive['acc_wk_rms']
    g = constraints(scores, roads.random[None, :], roads.criteria, roads.margin, roads.tuning)
    return {'comfort': comfort, 'scores': scores, 'g': g, 'valid': valid}


def objective(evaluation: Mapping[str, Any],
              failure_value: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``J``, shape ``(n,)``, and the constraints ``G``, shape ``(n, 4)``.

    ``G``'s columns follow :data:`~.criteria.CONSTRAINTS`. A non-finite J or constraint
    (refused gains, a run that blew up) becomes ``failure_value``.
    """
    value = np.mean(evaluation['comfort'], axis=1)
    limits = np.column_stack([np.max(evaluation['g'][name], axis=1) for name in CONSTRAINTS])
    bad = ~np.isfinite(value) | ~np.isfinite(limits).all(axis=1)
    value = np.where(bad, failure_value, value)
    limits = np.where(bad[:, None], failure_value, limits)
    return value, limits


def total_violation(limits: np.ndarray) -> np.ndarray:
    """Return ``sum_j max(0, G_ij)`` per candidate, as pymoo's CV (shape ``(n,)``)."""
    return np.maximum(np.asarray(limits, dtype=float), 0.0).sum(axis=-1)


def better(value_a: float, cv_a: float, value_b: float, cv_b: float) -> bool:
    """Return True when ``a`` ranks above ``b``, feasibility first (Deb's rules)."""
    if cv_a <= 0.0 and cv_b <= 0.0:
        return value_a < value_b
    if cv_a <= 0.0 or cv_b <= 0.0:
        return cv_a <= 0.0
    return cv_a < cv_b


def rank(values: Sequence[float], limits: np.ndarray) -> np.ndarray:
    """Return the candidates' indices, best first, feasibility first."""
    cv = total_violation(limits)
    values = np.asarray(values, dtype=float)
    return np.lexsort((np.where(cv > 0, cv, values), cv > 0))


def pareto_objectives(evaluation: Mapping[str, Any],
                      failure_value: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the two objectives of the trade and the other constraints.

    Objectives, shape ``(n, 2)``: J (comfort) and the mean over the roads of
    ``rms F_dyn / F_static`` (road holding). Constraints, shape ``(n, 3)``: lift-off,
    travel and actuator (road holding is an objective here, not a limit).
    """
    value, limits = objective(evaluation, failure_value)
    holding = np.mean(evaluation['scores']['fdyn_rms_ratio'], axis=1)
    holding = np.where(np.isfinite(holding) & (value != failure_value), holding,
                       failure_value)
    return np.column_stack([value, holding]), limits[:, 1:]


__all__ = ['RoadSet', 'better', 'evaluate', 'objective', 'pareto_objectives', 'rank',
           'road_set', 'total_violation', 'valid_gains']
