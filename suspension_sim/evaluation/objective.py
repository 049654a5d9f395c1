"""
Tuning objectives over a set of roads, from batched runs (plain numpy).

For candidate ``i`` and road ``r`` with weight ``w_r``, the scores of the scoring window
give the comfort term ``a_ir = rms(x_c'')_ir / rms(x_c'')_r,passive`` (dimensionless: 1 is
the passive suspension, so every road counts by its weight whatever its roughness), the
travel ratio ``d_ir = max|x_c - x_w| / travel_limit`` (eq. 10 holds when <= 1) and the
tire-load ratio ``f_ir = rms(F_dyn) / ((m_c + m_w) g)`` (eq. 9 as the paper states it, on
the rms, as :func:`~.scores.constraint_checks` reads it; ``tire_check='peak'``
uses ``max|F_dyn|``, which on the class D road even the passive suspension exceeds several
times, so that its penalty would swamp every other term). The default objective is::

    J_i = sum_r w_r a_ir / sum_r w_r + penalty * sum_r (max(0, d_ir - 1) + max(0, f_ir - 1))

and the Pareto objectives are ``(sum_r w_r a_ir / sum_r w_r, max_r d_ir, max_r f_ir)``. A
candidate whose gains are refused or whose run is not finite gets ``failure_value``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.base import GainError, PlantContext
from suspension_control.registry import controller_class
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.params import PlantParams
from suspension_sim.scenario import load_scenario, Scenario

OBJECTIVES = ('comfort', 'road_holding')
TIRE_CHECKS = ('rms', 'peak')


@dataclass(frozen=True)
class RoadSet:
    """
    The roads of an objective with their weights and the passive reference.

    ``passive_acc_rms`` (m/s^2) and ``passive_fdyn_rms`` (N) are the passive suspension's
    scores on each road; ``travel_limit`` (m) and ``static_load`` (N, ``(m_c + m_w) g`` at
    nominal mass) the limits of eqs. 9-10.
    """

    scenarios: tuple[Scenario, ...]
    weights: np.ndarray
    passive_acc_rms: np.ndarray
    passive_fdyn_rms: np.ndarray
    travel_limit: float
    static_load: float


def road_set(roads: Sequence[str | Scenario], weights: Sequence[float],
             plant: PlantParams) -> RoadSet:
    """Load the roads and run the passive suspension on each (one batch)."""
    scenarios = tuple(load_scenario(r) if isinstance(r, str) else r for r in roads)
    passive = run_batch(None, 'passive', [Member(scenario=s) for s in scenarios], plant=plant,
                        until_window_end=True)
    return RoadSet(scenarios, np.asarray(weights, dtype=float),
                   passive.scores['acc_rms'], passive.scores['fdyn_rms'],
                   plant.travel_limit, plant.static_wheel_load)


def valid_gains(controller: str, gains: Mapping[str, Any], plant: PlantParams) -> bool:
    """Return True when the controller accepts ``gains`` (its stability checks included)."""
    try:
        controller_class(controller).validate(gains, PlantContext.of(plant))
    except (GainError, ValueError):
        return False
    return True


def evaluate(controller: str, candidates: Sequence[Mapping[str, Any]], roads: RoadSet,
             plant: PlantParams, tire_check: str = 'rms') -> dict[str, np.ndarray]:
    """
    Run every candidate on every road in one batch; the per-road ratios, shape (n, R).

    Returns ``comfort`` (a), ``road_holding`` (F_dyn rms over the passive one), ``travel``
    (d) and ``tire`` (f), NaN for refused candidates, and ``valid`` (n,).
    """
    n, count = len(candidates), len(roads.scenarios)
    valid = np.array([valid_gains(controller, g, plant) for g in candidates], dtype=bool)
    out = {name: np.full((n, count), np.nan)
           for name in ('comfort', 'road_holding', 'travel', 'tire')}
    out['valid'] = valid
    chosen = np.flatnonzero(valid)
    if chosen.size == 0:
        return out
    members = [Member(scenario=s, gains=candidates[i]) for i in chosen
               for s in roads.scenarios]
    scores = run_batch(None, controller, members, plant=plant, until_window_end=True).scores
    shape = (chosen.size, count)
    out['comfort'][chosen] = scores['acc_rms'].reshape(shape) / roads.passive_acc_rms
    out['road_holding'][chosen] = scores['fdyn_rms'].reshape(shape) / roads.passive_fdyn_rms
    out['travel'][chosen] = scores['defl_max'].reshape(shape) / roads.travel_limit
    tire = scores['fdyn_rms' if tire_check == 'rms' else 'fdyn_max']
    out['tire'][chosen] = tire.reshape(shape) / roads.static_load
    return out


def objective(ratios: Mapping[str, np.ndarray], roads: RoadSet, penalty: float,
              failure_value: float, kind: str = 'comfort') -> np.ndarray:
    """Return the weighted sum of ``kind`` (comfort or road_holding) with the penalties, (n,)."""
    if kind not in OBJECTIVES:
        raise ValueError(f'unknown objective {kind!r} (valid: {", ".join(OBJECTIVES)})')
    weights = roads.weights / roads.weights.sum()
    violation = (np.maximum(ratios['travel'] - 1.0, 0.0)
                 + np.maximum(ratios['tire'] - 1.0, 0.0)).sum(axis=1)
    value = (ratios[kind] * weights).sum(axis=1) + penalty * violation
    return np.where(np.isfinite(value), value, failure_value)


def pareto_objectives(ratios: Mapping[str, np.ndarray], roads: RoadSet,
                      failure_value: float) -> np.ndarray:
    """Comfort, worst travel ratio and worst tire-load ratio, shape (n, 3)."""
    weights = roads.weights / roads.weights.sum()
    values = np.column_stack([(ratios['comfort'] * weights).sum(axis=1),
                              ratios['travel'].max(axis=1), ratios['tire'].max(axis=1)])
    return np.where(np.isfinite(values), values, failure_value)
