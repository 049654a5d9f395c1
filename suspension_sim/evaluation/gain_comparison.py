"""
Printed against tuned gains: every controller on every road, both ways, in-process.

The tuned comparison of the experiment's report: each controller runs each road once with
the gains of ``controllers.yaml`` (the paper's printed gains) and once with the gains a
tune chose, in :func:`suspension_sim.evaluation.simulate.run` (the reference the node graph
equals bit for bit), and both runs get every score of
:func:`~suspension_sim.evaluation.scores.full_score_result`: comfort, travel, tire load and
the actuator's effort side by side, so that what a tuning costs shows with what it gains.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

from suspension_control.registry import load_gains
from suspension_sim.evaluation.scores import full_score_result
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.params import load_plant, PlantParams
from suspension_sim.scenario import Scenario


@dataclass(frozen=True)
class GainPair:
    """One controller on one road: its scores with the printed and with the tuned gains."""

    controller: str
    scenario: str
    printed: dict[str, float]
    tuned: dict[str, float]
    changed: bool           # False when the tune kept the printed gains (passive)

    def within_limits(self, which: str) -> bool:
        """Return whether the run kept the travel (eq. 10) and tire-load (eq. 9) limits."""
        scores = self.printed if which == 'printed' else self.tuned
        return bool(scores['travel_ok']) and bool(scores['tire_load_ok'])


def compare_gains(scenarios: Sequence[Scenario], tuned: Mapping[str, Mapping[str, Any]],
                  controllers: Sequence[str], plant: PlantParams | None = None,
                  ) -> dict[str, list[GainPair]]:
    """
    Score every controller on every road with its printed and its tuned gains.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The roads, each with its duration and scoring window.
    tuned : mapping
        Controller name -> its tuned gains (a complete gain set, as ``tune`` chose it).
        A controller without an entry keeps its printed gains in both columns.
    controllers : sequence of str
        The controllers compared, in table order (``passive`` is the reference row).
    plant : PlantParams, optional
        Default ``plant.yaml``.

    Returns
    -------
    dict
        Scenario name -> one :class:`GainPair` per controller, in ``controllers`` order.

    """
    plant = plant or load_plant()
    out: dict[str, list[GainPair]] = {}
    for scenario in scenarios:
        pairs = []
        for name in controllers:
            printed_gains = load_gains(name)
            tuned_gains = dict(tuned.get(name, printed_gains))
            printed = full_score_result(simulate(scenario, name, printed_gains, plant), plant)
            changed = tuned_gains != printed_gains
            scores = (full_score_result(simulate(scenario, name, tuned_gains, plant), plant)
                      if changed else printed)
            pairs.append(GainPair(name, scenario.name, printed, scores, changed))
        out[scenario.name] = pairs
    return out


def comfort_ranking(pairs: Sequence[GainPair], which: str) -> list[str]:
    """
    Return the controllers within both limits, best rms body acceleration first.

    ``which`` is ``'printed'`` or ``'tuned'``; runs outside a limit, or whose score is not
    finite, are left out (a ranking of comfort bought with a broken limit is no ranking).
    """
    kept = [p for p in pairs if p.within_limits(which)
            and math.isfinite((p.printed if which == 'printed' else p.tuned)['acc_rms'])]
    return [p.controller for p in sorted(
        kept, key=lambda p: (p.printed if which == 'printed' else p.tuned)['acc_rms'])]


__all__ = ['GainPair', 'compare_gains', 'comfort_ranking']
