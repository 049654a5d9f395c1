"""
The experiment's answers, first: which controller to use where, by how much, how sure.

From the held-out check of the tune stage (:class:`~suspension_sim.evaluation.holdout.
Holdout`): every controller with its tuned gains, on roads the tuner never saw, on the
testbed plant. Roads that differ only in their seed form one condition (the class B road's
ten seeds); there the comfort ratios are paired by seed (every controller meets the same
roads), so the margin of the winner over the runner-up is a paired mean with its 95 %
Student-t confidence interval over the seeds. A condition of one road (the +25 % bump, the
sine) is one deterministic run: its margin has no spread, and the answer says so.

The winner is the controller with the lowest mean comfort ratio among those that keep every
limit on every road of the condition; where the passive car itself breaks a limit, no
suspension is judged there.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import re
from typing import Any, Callable, Sequence

import numpy as np
from suspension_sim.evaluation.paired_statistics import mean_ci
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import controller_label, SCENARIO_TITLES


@dataclass
class Answer:
    """The answer for one condition."""

    condition: str
    roads: int
    winner: str | None
    runner_up: str | None
    winner_comfort: float
    margin: float          # runner-up's comfort ratio minus the winner's
    margin_ci: float       # 95 % CI half-width of the paired margin (NaN for one road)
    feasible: list[str]
    infeasible: list[str]
    passive_feasible: bool

    @property
    def sure(self) -> str:
        """Say how sure the answer is."""
        if self.winner is None:
            return 'no suspension is judged here'
        if self.runner_up is None:
            return 'the only controller within the limits'
        if self.roads < 2 or not math.isfinite(self.margin_ci):
            return 'one deterministic run: no spread to test'
        if self.margin - self.margin_ci > 0:
            return f'sure: the 95 % CI of the margin excludes 0, n = {self.roads} seeds'
        return f'not sure: the 95 % CI of the margin includes 0, n = {self.roads} seeds'


def condition_of(road: str) -> str:
    """Return the condition of a road: its name without a trailing ``_s<seed>``."""
    return re.sub(r'_s\d+$', '', road)


def condition_title(condition: str) -> str:
    """Return a readable title of a condition."""
    match = re.fullmatch(r'iso_([A-H])_([0-9.]+)ms', condition)
    if match:
        return f'ISO 8608 class {match.group(1)} road at {match.group(2)} m/s'
    return SCENARIO_TITLES.get(condition, condition)


def holdout_answers(holdout: Any) -> list[Answer]:
    """Return one :class:`Answer` per condition of the held-out roads, in road order."""
    names = holdout.roads.names
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        groups.setdefault(condition_of(name), []).append(i)
    answers = []
    for condition, rows in groups.items():
        passive_ok = bool(holdout.passive_feasible[rows].all())
        comfort = {c: holdout.comfort(c, 'tuned')[rows] for c in holdout.results}
        keeps = {c: bool(holdout.feasible(c, 'tuned')[rows].all()) for c in holdout.results}
        feasible = sorted((c for c in holdout.results if keeps[c]),
                          key=lambda c: float(np.mean(comfort[c])))
        infeasible = [c for c in holdout.results if not keeps[c]]
        winner = feasible[0] if passive_ok and feasible else None
        runner = feasible[1] if winner and len(feasible) > 1 else None
        margin, ci = math.nan, math.nan
        if runner is not None:
            estimate = mean_ci(list(comfort[runner] - comfort[winner]))
            margin, ci = estimate.mean, estimate.half
        answers.append(Answer(condition, len(rows), winner, runner,
                              float(np.mean(comfort[winner])) if winner else math.nan,
                              margin, ci, feasible, infeasible, passive_ok))
    return answers


Draw = Callable[[Document], None]


def answers_section(answers: Sequence[Answer], more: Draw | None = None) -> Draw:
    """Return the report's opening section: one short block per condition."""

    def draw(doc: Document) -> None:
        doc.heading(2, 'The answers')
        if answers:
            doc.heading(3, 'Every controller tuned, on roads the tuner never saw')
            doc.para('Which controller to use, on roads the tuner never saw, with every '
                     'controller tuned the same way (Part 2 below); comfort is the '
                     "Wk-weighted rms body acceleration over the passive car's (lower is "
                     'better), and only controllers that keep every limit on every road of a '
                     'condition can win. ± is a 95 % confidence interval (Student t over '
                     'paired road seeds).')
        for a in answers:
            title = f'{condition_title(a.condition)} ({a.roads} road'
            title += 's)' if a.roads > 1 else ')'
            if not a.passive_feasible:
                doc.para(f'**{title}:** the passive car itself breaks the limits here, so no '
                         'suspension is judged (the model is outside its validity).')
                continue
            if a.winner is None:
                doc.para(f'**{title}:** no controller keeps every limit.')
                continue
            text = (f'**{title}:** {controller_label(a.winner)} wins, comfort '
                    f'{a.winner_comfort:.3f} of passive')
            if a.runner_up is not None:
                spread = (f' ± {a.margin_ci:.3f}' if math.isfinite(a.margin_ci) else '')
                text += (f', ahead of {controller_label(a.runner_up)} by {a.margin:.3f}'
                         f'{spread} ({a.sure})')
            else:
                text += f' ({a.sure})'
            if a.infeasible:
                text += ('; outside a limit: '
                         + ', '.join(controller_label(c) for c in a.infeasible))
            doc.para(text + '.')
        if more is not None:
            more(doc)

    return draw


__all__ = ['Answer', 'answers_section', 'condition_of', 'condition_title', 'holdout_answers']
