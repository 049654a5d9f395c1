"""
The atlas's verdicts: who wins each condition and how sure, the NN claim, inert axes.

Every score is over the whole run on the testbed's plant. Comfort is the ISO 2631-1
Wk-weighted rms body acceleration over the passive car's in the same condition and road
seed (1 = passive); the unweighted ratio is kept beside it. A controller is feasible in a
condition when it kept every limit of ``config/criteria.yaml`` in every one of its runs
there (travel on its 3-sigma value: the roads are random).

Verdicts (:func:`verdicts`) form one family, corrected together by Holm-Bonferroni:

- per condition, the winner (lowest mean comfort among the feasible laws; the shared
  settings are the paper's comparison, not contenders) against the runner-up (the next
  feasible one): the paired difference of their comfort over the road seeds;
- the NN claim, per value of each uncertainty axis and per setting of TDC (fully tuned, or
  with TDANNC's Lambda_p, Lambda_d and M_bar: the paper's): TDANNC's degradation from its
  own nominal minus TDC's, paired over the road seeds (a difference in differences).

Every interval is a 95 % CI from Student's t (:mod:`suspension_sim.evaluation.paired_statistics`),
with n and the method stated.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any, Sequence

from suspension_sim.app.study_config import AXES, conditions, shared_label, StudyConfig
from suspension_sim.evaluation.paired_statistics import (ALPHA, difference_in_differences,
                                                         Estimate, holm, inert, mean_ci, paired)

#: The axes of the NN claim: the model's uncertainty and the real sensors and actuator the
#: compensator would also have to absorb.
UNCERTAINTY_AXES = ('mass_estimate_ratio', 'sprung_mass', 'parameter_spread',
                    'accel_noise_density', 'actuator_bandwidth', 'actuator_delay')


def with_comfort(rows: Sequence[dict[str, Any]],
                 scores: tuple[str, str] = ('acc_wk_rms', 'acc_rms')) -> list[dict[str, Any]]:
    """
    Rows with ``comfort`` (Wk rms over passive's) and ``comfort_unweighted`` (rms over rms).

    The passive run is the one of the same condition and replicate: the same road seed,
    plant draws and (unread) sensor noise. ``scores``: the (Wk-weighted, unweighted) rms
    columns (the model's :attr:`~.study_config.StudyModel.comfort`; the quarter car's
    body acceleration by default).
    """
    weighted, unweighted = scores
    passive = {(r['condition'], r['replicate']): r for r in rows if r['controller'] == 'passive'}
    out = []
    for r in rows:
        ref = passive.get((r['condition'], r['replicate']))
        out.append(dict(r, comfort=r[weighted] / ref[weighted] if ref else math.nan,
                        comfort_unweighted=r[unweighted] / ref[unweighted] if ref
                        else math.nan))
    return out


class Atlas:
    """The rows of a study indexed by condition, controller label and replicate."""

    def __init__(self, rows: Sequence[dict[str, Any]], config: StudyConfig) -> None:
        self.config = config
        self.conditions = conditions(config)
        self.rows = (rows if rows and 'comfort' in rows[0]
                     else with_comfort(rows, config.study_model.comfort))
        self.cells: dict[tuple[int, str], dict[int, dict]] = {}
        for r in self.rows:
            self.cells.setdefault((r['condition'], r['controller']), {})[r['replicate']] = r

    def index(self, condition: dict[str, Any]) -> int:
        """Return the number of a condition (a dict of every axis)."""
        return self.conditions.index(condition)

    def on_axis(self, axis: str, value: Any) -> int:
        """Return the condition that is the nominal point with ``axis`` at ``value``."""
        return self.index(dict(self.config.nominal, **{axis: value}))

    def values(self, condition: int, label: str, score: str) -> dict[int, float]:
        """``score`` of ``label``'s runs in ``condition``, by replicate."""
        return {k: float(r[score]) for k, r in self.cells.get((condition, label), {}).items()}

    def estimate(self, condition: int, label: str, score: str) -> Estimate:
        """Mean of ``score`` with its 95 % CI over the condition's road seeds."""
        return mean_ci(list(self.values(condition, label, score).values()))

    def feasible(self, condition: int, label: str) -> tuple[int, int]:
        """Return ``(runs that kept every limit, runs)`` of ``label`` in ``condition``."""
        runs = self.cells.get((condition, label), {})
        return sum(int(r['feasible']) for r in runs.values()), len(runs)

    def label(self, condition: int) -> str:
        """Return the condition in words: the axes it moves from the nominal point."""
        moved = [f'{a} = {_value(a, v)}' for a, v in self.conditions[condition].items()
                 if v != self.config.nominal[a]]
        return ', '.join(moved) or 'nominal'


def _value(axis: str, value: Any) -> str:
    unit = AXES[axis]
    return f'{value:g} {unit}' if isinstance(value, float) and unit != '-' else \
        (f'{value:g}' if isinstance(value, float) else str(value))


@dataclass(frozen=True)
class Answer:
    """
    Who wins one condition, by how much, how sure.

    ``winner``: the lowest mean comfort among the laws feasible in every run ('' if none);
    ``runner_up``: the next feasible law ('' if none); ``margin``: the paired comfort
    difference runner-up - winner over the road seeds (its ``p_holm`` is the verdict's
    Holm-adjusted p); ``comfort``: every law's mean comfort with its CI; ``feasible``:
    every law's (runs within every limit, runs).
    """

    condition: int
    label: str
    winner: str
    runner_up: str
    margin: Estimate
    comfort: dict[str, Estimate]
    feasible: dict[str, tuple[int, int]]

    @property
    def sure(self) -> bool:
        """Return True when the winner beats the runner-up after the Holm correction."""
        return self.margin.p_holm < ALPHA and self.margin.mean > 0.0

    def text(self) -> str:
        """One line: the winner, its margin with the CI and the adjusted p, or why none."""
        if not self.winner:
            return 'no controller kept every limit in every run'
        if not self.runner_up:
            return f'{self.winner}: the only controller within every limit'
        how = 'sure' if self.sure else 'not distinguishable from the runner-up'
        return (f'{self.winner} by {self.margin.text()} comfort over {self.runner_up} '
                f'(95 % CI, {self.margin.method}; Holm p = {self.margin.p_holm:.2g}: {how})')


@dataclass(frozen=True)
class Claim:
    """
    The NN claim at one value of one uncertainty axis, for one setting of TDC.

    ``setting``: 'tuned' (each law fully tuned) or 'shared' (TDC with TDANNC's Lambda_p,
    Lambda_d and M_bar, the paper's). ``did``: TDANNC's comfort change from its own nominal
    minus TDC's, paired over the road seeds (negative: TDANNC degrades less).
    """

    axis: str
    value: Any
    setting: str
    did: Estimate
    tdannc: Estimate
    tdc: Estimate

    @property
    def verdict(self) -> str:
        """Return the verdict after the Holm correction."""
        if not math.isfinite(self.did.p_holm):
            return 'too few runs'
        if self.did.p_holm >= ALPHA:
            return 'no significant difference'
        return 'TDANNC degrades less' if self.did.mean < 0.0 else 'TDANNC degrades more'


def _answer(atlas: Atlas, c: int) -> Answer:
    names = atlas.config.controllers
    comfort = {n: atlas.estimate(c, n, 'comfort') for n in atlas.config.labels}
    feasible = {n: atlas.feasible(c, n) for n in atlas.config.labels}
    ranked = sorted((n for n in names if feasible[n][1] and feasible[n][0] == feasible[n][1]),
                    key=lambda n: comfort[n].mean)
    winner = ranked[0] if ranked else ''
    runner_up = ranked[1] if len(ranked) > 1 else ''
    margin = (paired(atlas.values(c, runner_up, 'comfort'), atlas.values(c, winner, 'comfort'))
              if runner_up else mean_ci([]))
    return Answer(c, atlas.label(c), winner, runner_up, margin, comfort, feasible)


def _claims(atlas: Atlas) -> list[Claim]:
    config = atlas.config
    if not {'tdc', 'tdannc'} <= set(config.controllers):
        return []
    settings = [('tuned', 'tdc')] + ([('shared', shared_label('tdc'))]
                                     if 'tdc' in config.shared and not same_runs(
                                         atlas, 'tdc', shared_label('tdc')) else [])
    nominal = atlas.index(config.nominal)
    out = []
    for axis in UNCERTAINTY_AXES:
        for value in config.axes.get(axis, ()):
            if value == config.nominal[axis]:
                continue
            c = atlas.on_axis(axis, value)
            for setting, tdc in settings:
                a, a0 = (atlas.values(k, 'tdannc', 'comfort') for k in (c, nominal))
                b, b0 = (atlas.values(k, tdc, 'comfort') for k in (c, nominal))
                out.append(Claim(axis, value, setting, difference_in_differences(a, a0, b, b0),
                                 paired(a, a0), paired(b, b0)))
    return out


def same_runs(atlas: Atlas, a: str, b: str) -> bool:
    """
    Return True when labels ``a`` and ``b`` gave the same Wk rms in every run.

    So it is with the printed gains, where TDC already has TDANNC's Lambda and M_bar: the
    shared setting is then not tested a second time (nor counted twice in the family).
    """
    score = atlas.config.study_model.comfort[0]
    return all(atlas.values(c, a, score) == atlas.values(c, b, score)
               for c in range(len(atlas.conditions)))


def verdicts(rows: Sequence[dict[str, Any]],
             config: StudyConfig) -> tuple[list[Answer], list[Claim]]:
    """
    Return every condition's :class:`Answer` and every :class:`Claim`, Holm-corrected.

    The family is every winner-over-runner-up test and every difference in differences of
    the study; each estimate's ``p_holm`` is its adjusted p in that family.
    """
    atlas = Atlas(rows, config)
    found = [_answer(atlas, c) for c in range(len(atlas.conditions))]
    claims = _claims(atlas)
    adjusted = holm([a.margin.p for a in found] + [c.did.p for c in claims])
    found = [replace(a, margin=replace(a.margin, p_holm=p)) for a, p in zip(found, adjusted)]
    claims = [replace(c, did=replace(c.did, p_holm=p))
              for c, p in zip(claims, adjusted[len(found):])]
    return found, claims


def answers(rows: Sequence[dict[str, Any]], config: StudyConfig) -> list[Answer]:
    """Return per condition (``conditions`` order): who wins, by how much, how sure."""
    return verdicts(rows, config)[0]


def win_map(rows: Sequence[dict[str, Any]], config: StudyConfig,
            found: Sequence[Answer] | None = None) -> list[list[str]]:
    """
    Return the winner of every map cell, rows along the map's y axis.

    ``name``: sure (Holm-adjusted, over the runner-up); ``name?``: the lowest comfort among
    the feasible laws but not distinguishable from the runner-up; ``none``: no law kept
    every limit in every run of the cell.
    """
    found = answers(rows, config) if found is None else found
    atlas = Atlas(rows, config)
    (x, y), (xs, ys) = config.map_axes, config.map_values
    grid = []
    for vy in ys:
        line = []
        for vx in xs:
            a = found[atlas.index(dict(config.nominal, **{x: vx, y: vy}))]
            line.append(a.winner + ('' if a.sure or not a.runner_up else '?')
                        if a.winner else 'none')
        grid.append(line)
    return grid


def changes(atlas: Atlas, axis: str, score: str) -> dict[tuple[str, Any], Estimate]:
    """
    Every label's paired change of ``score`` from the nominal point along ``axis``.

    Relative to the label's nominal mean (a fraction), for each value off the nominal.
    """
    config = atlas.config
    nominal = atlas.index(config.nominal)
    out = {}
    for value in config.axes.get(axis, ()):
        if value == config.nominal[axis]:
            continue
        c = atlas.on_axis(axis, value)
        for label in config.labels:
            base = atlas.values(nominal, label, score)
            scale = abs(mean_ci(list(base.values())).mean)
            e = paired(atlas.values(c, label, score), base)
            if scale > 0.0:
                e = replace(e, mean=e.mean / scale, half=e.half / scale, std=e.std / scale)
            out[(label, value)] = e
    return out


def inert_axes(rows: Sequence[dict[str, Any]],
               config: StudyConfig) -> dict[str, tuple[bool, str]]:
    """
    Per axis: whether it is inert, and why (:func:`paired_statistics.inert`).

    An axis is inert when it moves none of the model's ``inert_scores`` of any controller
    (the quarter car's: Wk rms acceleration and rms F_dyn / F_static) beyond the 95 % CI
    of the paired change from the nominal point by at least ``relevant_change`` of the
    nominal value.
    """
    atlas = Atlas(rows, config)
    out = {}
    for axis in config.axes:
        merged = {}
        for score in config.study_model.inert_scores:
            merged.update({(f'{label} {score}', value): e
                           for (label, value), e in changes(atlas, axis, score).items()})
        out[axis] = inert(merged, config.relevant_change)
    return out


__all__ = ['Answer', 'Atlas', 'Claim', 'UNCERTAINTY_AXES', 'answers', 'changes', 'inert_axes',
           'same_runs', 'verdicts', 'win_map', 'with_comfort']
