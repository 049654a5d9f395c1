"""
Tuned gains against printed ones on roads the tuner never saw (plain numpy).

A tune is only worth its gains if they hold on other roads. :func:`validate` runs every
controller's printed and tuned gains on the held-out roads of ``tune.yaml`` (other seeds of
the tuning road, and the paper's other roads), on the testbed's plant, scored over the
whole run with the testbed's limits themselves (no tuning margin). The judgement is the
tuner's own ranking, feasibility first, applied to the held-out set: on the roads where
the passive car keeps every limit (the judged roads),

- the tuned gains must keep every limit on every judged road;
- where the printed gains keep every limit on every judged road too, the tuned gains'
  objective over the judged roads (the mean comfort ratio, Wk-weighted rms over passive)
  must be at most the printed gains'; where the printed gains break a limit on a judged
  road, the tuned ones rank above them by feasibility.

:meth:`Holdout.failures` names every case where the tune did not generalise. Where the
passive car itself breaks a limit (the class D road) the comparison is shown but not
judged: no suspension is feasible there. The per-road comfort of both gain sets is shown
either way, so that a road where the printed gains are the more comfortable (a smooth
road, where the printed law's road holding costs nothing) is visible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_sim.evaluation.criteria import (broken, constraints, Criteria, violation)
from suspension_sim.evaluation.objective import evaluate, road_set, RoadSet
from suspension_sim.params import PlantParams
from suspension_sim.scenario import Scenario

#: The two gain sets of every controller, in table order.
WHICH = ('printed', 'tuned')


@dataclass
class Holdout:
    """
    The held-out comparison.

    ``roads``: the road set (passive scores included); ``passive_feasible``: per road;
    ``results[controller][which]``: :func:`~.objective.evaluate` of that gain set (one
    candidate), ``which`` in :data:`WHICH`.
    """

    roads: RoadSet
    passive_feasible: np.ndarray
    results: dict[str, dict[str, dict[str, Any]]]

    def feasible(self, controller: str, which: str) -> np.ndarray:
        """Return, per road, whether that gain set keeps every limit."""
        g = self.results[controller][which]['g']
        return violation({k: v[0] for k, v in g.items()}) <= 0

    def broken(self, controller: str, which: str, road: int) -> list[str]:
        """Return the limits that gain set breaks on road ``road``."""
        g = self.results[controller][which]['g']
        return broken({k: v[0, road] for k, v in g.items()})

    def comfort(self, controller: str, which: str) -> np.ndarray:
        """Return the comfort ratio (Wk rms over passive) per road."""
        return self.results[controller][which]['comfort'][0]

    def judged(self, controller: str) -> np.ndarray:
        """Return the roads where both gain sets keep every limit, as well as passive."""
        return (self.passive_feasible & self.feasible(controller, 'printed')
                & self.feasible(controller, 'tuned'))

    def printed_feasible_throughout(self, controller: str) -> bool:
        """Return True when the printed gains keep every limit on every judged road."""
        return bool(self.feasible(controller, 'printed')[self.passive_feasible].all())

    def failures(self) -> list[str]:
        """Return one line per way the tuned gains did not generalise."""
        out = []
        names = self.roads.names
        for controller in self.results:
            tuned_ok = self.feasible(controller, 'tuned')
            for r in np.flatnonzero(self.passive_feasible & ~tuned_ok):
                out.append(f'{controller}: the tuned gains break '
                           f'{", ".join(self.broken(controller, "tuned", r))} on {names[r]}, '
                           'where the passive car keeps every limit')
            if not tuned_ok[self.passive_feasible].all():
                continue
            if not self.printed_feasible_throughout(controller):
                continue        # the tuned gains rank above by feasibility
            mean = self.summary(controller)
            if mean['tuned_mean_comfort'] > mean['printed_mean_comfort']:
                out.append(f'{controller}: over the {mean["judged_roads"]} judged roads the '
                           f'tuned gains\' mean comfort {mean["tuned_mean_comfort"]:.4f} is '
                           f'worse than the printed {mean["printed_mean_comfort"]:.4f}')
        return out

    def names_where_printed_is_better(self, controller: str) -> list[str]:
        """Return the roads where both keep every limit and the printed gains are better."""
        better = self.judged(controller) & (self.comfort(controller, 'printed')
                                            < self.comfort(controller, 'tuned'))
        return [self.roads.names[r] for r in np.flatnonzero(better)]

    def summary(self, controller: str) -> dict[str, Any]:
        """Return the mean comfort ratios over the roads both keep and the feasible counts."""
        judged = self.judged(controller)
        mean = {which: float(np.mean(self.comfort(controller, which)[judged]))
                if judged.any() else float('nan') for which in WHICH}
        return {'judged_roads': int(judged.sum()),
                'passive_feasible_roads': int(self.passive_feasible.sum()),
                **{f'{which}_feasible': int((self.feasible(controller, which)
                                             & self.passive_feasible).sum())
                   for which in WHICH},
                **{f'{which}_mean_comfort': mean[which] for which in WHICH}}


def validate(gains: Mapping[str, Mapping[str, Mapping[str, Any]]], roads: Sequence[Scenario],
             plant: PlantParams, criteria: Criteria) -> Holdout:
    """
    Run each controller's printed and tuned gains on ``roads``.

    ``gains[controller]`` maps ``'printed'`` and ``'tuned'`` to a gain set; ``plant`` is
    the paper's plant (the runs use ``criteria.plant(plant)``).
    """
    held_out = road_set(roads, plant, criteria, margin=0.0, require_feasible=False,
                        tuning=False)
    g = constraints(held_out.passive, held_out.random, criteria)
    passive_ok = violation(g) <= 0
    results = {}
    for controller, sets in gains.items():
        both = evaluate(controller, [sets[which] for which in WHICH], held_out)
        results[controller] = {
            which: {'comfort': both['comfort'][i:i + 1],
                    'scores': {k: v[i:i + 1] for k, v in both['scores'].items()},
                    'g': {k: v[i:i + 1] for k, v in both['g'].items()}}
            for i, which in enumerate(WHICH)}
    return Holdout(held_out, passive_ok, results)


__all__ = ['Holdout', 'WHICH', 'validate']
