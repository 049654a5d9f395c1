"""
The half car in the experiment's report: a bump front then rear, and random roads.

:func:`half_car_stage` runs the half car (:mod:`suspension_sim.models.half_car`) in-process
with :func:`~suspension_sim.evaluation.model_run.run_model`, one law per corner
(decentralised, :mod:`suspension_sim.evaluation.corners`), on the bump (the front wheel
meets it first, the rear ``L / v`` later) and on the ISO 8608 random road under both
tracks with several road seeds; it scores each run by
:func:`~suspension_sim.evaluation.model_scores.model_scores` and writes ``half_car.md``,
``scores.json`` and the figures into its folder (:mod:`.half_car_report` draws them). The
random-road verdicts compare each law with passive seed by seed
(:func:`~suspension_sim.evaluation.paired_statistics.paired`, Holm-corrected); the bump is
one deterministic run per law, and says so.

``suspension half-car --out DIR [--quick]`` writes the same section alone.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field, replace
import json
import math
from pathlib import Path
import sys
import time

import numpy as np
from suspension_control.registry import controller_names
from suspension_control.vehicle_registry import VEHICLE_LAWS
from suspension_sim.app.half_car_report import (BUMP, draw_figures, draw_section, NAMED_LAWS,
                                                RANDOM, VERDICT_SCORES)
from suspension_sim.evaluation.model_run import run_model
from suspension_sim.evaluation.model_scores import model_scores
from suspension_sim.evaluation.paired_statistics import Estimate, holm, paired
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.half_car_params import load_half_car
from suspension_sim.roads import road_from_spec
from suspension_sim.scenario import load_scenario, Scenario

#: The folder of the stage under the experiment's output.
HALF_CAR_DIR = 'half_car'


@dataclass(frozen=True)
class HalfCarPlan:
    """
    What the stage runs: the laws, the roads' durations (s, None: the scenario's), seeds.

    A shortened road is scored over its whole run where the scenario's window ends later.
    """

    laws: tuple[str, ...]
    seeds: tuple[int, ...]
    bump_duration: float | None = None
    random_duration: float | None = None


#: ``--quick`` (the tests'): the named laws, a short bump and two short random roads.
QUICK_PLAN = HalfCarPlan(NAMED_LAWS, (1, 2), bump_duration=1.5, random_duration=2.0)


def full_plan() -> HalfCarPlan:
    """
    Return the full stage: every law, ten road seeds of the whole scenario.

    Every registered quarter-car law runs per corner; the vehicle laws (one law over both
    actuators, ``vehicle_controllers.yaml``) follow them.
    """
    laws = ('passive', *[name for name in controller_names() if name != 'passive'],
            *VEHICLE_LAWS)
    return HalfCarPlan(laws, tuple(range(1, 11)))


@dataclass
class HalfCarStage:
    """
    What the stage ran and found.

    ``bump``: law -> scores of its bump run; ``random``: law -> seed -> scores; ``failed``:
    ``(law, road, reason)`` of the runs with no scores (not finite, controller faults);
    ``bump_records``: law -> its bump :class:`RunRecord` (the figures' data);
    ``verdicts``: law -> score -> the paired difference from passive over the seeds.
    """

    plan: HalfCarPlan
    folder: Path
    bump: dict[str, dict[str, float]]
    random: dict[str, dict[int, dict[str, float]]]
    bump_records: dict[str, RunRecord]
    speeds: dict[str, float]
    delays: dict[str, float]
    seconds: float
    failed: list[tuple[str, str, str]] = field(default_factory=list)
    verdicts: dict[str, dict[str, Estimate]] = field(default_factory=dict)
    figures: dict[str, dict] = field(default_factory=dict)

    def section(self, doc, prefix: str = f'{HALF_CAR_DIR}/', heading: int = 2) -> None:
        """Draw the report section into ``doc``; figures are named under ``prefix``."""
        draw_section(doc, self, prefix, heading)


def scenario_for(name: str, duration: float | None, seed: int | None = None) -> Scenario:
    """
    Return scenario ``name``, shortened to ``duration`` (s), its road with another ``seed``.

    A shortened scenario is scored up to its end where its window ends later.
    """
    scenario = load_scenario(name)
    if seed is not None:
        spec = {**scenario.road_spec, 'seed': seed}
        scenario = replace(scenario, road=road_from_spec(scenario.road_spec, seed=seed),
                           road_spec=spec)
    if duration is not None:
        scenario = replace(scenario, duration=duration,
                           score_end=min(scenario.score_end, duration))
    return scenario


def run_scored(scenario: Scenario, law: str, params) -> tuple[RunRecord, dict | None, str]:
    """
    Run ``law`` per corner of the half car on ``scenario``; return the record and scores.

    The scores are None, with the reason, when a channel is not finite or a corner's law
    faulted: such a run is reported as failed, not scored.
    """
    record = run_model(HalfCarModel, scenario, law, params=params)
    bad = [name for name, values in record.channels.items() if not np.isfinite(values).all()]
    if bad:
        return record, None, f'not finite: {", ".join(bad[:3])}'
    if record.counts['controller_faults']:
        return record, None, f'{record.counts["controller_faults"]} controller faults'
    return record, model_scores(record, HalfCarModel, params), ''


def half_car_stage(folder: str | Path, quick: bool = False,
                   plan: HalfCarPlan | None = None) -> HalfCarStage:
    """
    Run the half car's plan, write ``half_car.md``, ``scores.json`` and figures to ``folder``.

    Parameters
    ----------
    folder : str or Path
        Where the files go (the experiment's ``OUT/half_car``).
    quick : bool
        :data:`QUICK_PLAN` (the tests'), else :func:`full_plan`; ``plan`` overrides both.
    plan : HalfCarPlan, optional
        The laws, seeds and durations.

    Returns
    -------
    HalfCarStage
        Its scores and verdicts; its :meth:`~HalfCarStage.section` draws the report's part.

    """
    plan = plan or (QUICK_PLAN if quick else full_plan())
    if plan.laws[0] != 'passive':
        raise ValueError(f'the half-car plan must start with passive, got {plan.laws}')
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    params = load_half_car()
    started = time.monotonic()
    bump_scenario = scenario_for(BUMP, plan.bump_duration)
    stage = HalfCarStage(plan, folder, {}, {}, {}, {}, {}, 0.0)
    for name, scenario in ((BUMP, bump_scenario),
                           (RANDOM, scenario_for(RANDOM, plan.random_duration))):
        stage.speeds[name] = float(scenario.vehicle_speed)
        stage.delays[name] = float(params.wheelbase / scenario.vehicle_speed)
    _say(f'half car: {len(plan.laws)} laws per corner on the bump and on {RANDOM} with '
         f'{len(plan.seeds)} road seeds ...')
    for law in plan.laws:
        record, scores, why = run_scored(bump_scenario, law, params)
        stage.bump_records[law] = record
        if scores is None:
            stage.failed.append((law, BUMP, why))
        else:
            stage.bump[law] = scores
        for seed in plan.seeds:
            _, scores, why = run_scored(scenario_for(RANDOM, plan.random_duration, seed),
                                        law, params)
            if scores is None:
                stage.failed.append((law, f'{RANDOM} seed {seed}', why))
            else:
                stage.random.setdefault(law, {})[seed] = scores
    stage.verdicts = random_verdicts(stage.random)
    stage.seconds = time.monotonic() - started
    write_outputs(stage)
    _say(f'half car: {len(plan.laws) * (1 + len(plan.seeds))} runs in {stage.seconds:.0f} s; '
         f'wrote {folder / "half_car.md"}')
    return stage


def write_outputs(stage: HalfCarStage) -> list[Path]:
    """Write the figures, ``half_car.md`` (the section alone) and ``scores.json``."""
    draw_figures(stage)
    doc = Document()
    draw_section(doc, stage, prefix='', heading=1)
    markdown = stage.folder / 'half_car.md'
    markdown.write_text(doc.markdown(), encoding='utf-8')
    scores = stage.folder / 'scores.json'
    scores.write_text(json.dumps(scores_document(stage), indent=1))
    return [markdown, scores, *(stage.folder / name for name in stage.figures)]


def random_verdicts(random: dict[str, dict[int, dict[str, float]]]
                    ) -> dict[str, dict[str, Estimate]]:
    """
    Return law -> score -> its paired difference from passive over the road seeds.

    Each difference is the law's score minus passive's on the same seed
    (:func:`~suspension_sim.evaluation.paired_statistics.paired`); the family of every law
    and score of :data:`VERDICT_SCORES` is Holm-corrected together (``p_holm``).
    """
    base = random.get('passive', {})
    found = {law: {name: paired({s: v[name] for s, v in seeds.items()},
                                {s: v[name] for s, v in base.items()})
                   for name in VERDICT_SCORES}
             for law, seeds in random.items() if law != 'passive'}
    flat = [(law, name) for law in found for name in VERDICT_SCORES]
    adjusted = holm([found[law][name].p for law, name in flat])
    for (law, name), p in zip(flat, adjusted):
        found[law][name] = replace(found[law][name], p_holm=p)
    return found


def plain(value):
    """Return ``value`` as JSON: numpy scalars as floats, NaN and infinities as null."""
    if isinstance(value, dict):
        return {str(key): plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    if hasattr(value, 'item'):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def scores_document(stage: HalfCarStage) -> dict:
    """Return what ``scores.json`` holds: the plan, every run's scores and the verdicts."""
    return plain({
        'model': HalfCarModel.NAME, 'laws': list(stage.plan.laws),
        'seeds': list(stage.plan.seeds), 'speeds': stage.speeds,
        'rear_delays': stage.delays, 'bump': stage.bump,
        'random': {law: {str(s): v for s, v in seeds.items()}
                   for law, seeds in stage.random.items()},
        'verdicts': {law: {name: {'mean': e.mean, 'half': e.half, 'n': e.n, 'p': e.p,
                                  'p_holm': e.p_holm, 'method': e.method}
                           for name, e in scores.items()}
                     for law, scores in stage.verdicts.items()},
        'failed': [list(f) for f in stage.failed], 'seconds': stage.seconds})


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def cmd_half_car(args: argparse.Namespace) -> int:
    """``suspension half-car``: the half car's report section alone, into ``--out``."""
    stage = half_car_stage(args.out, quick=args.quick)
    for law, road, why in stage.failed:     # a finding of the report, not a usage error
        _say(f'half car: {law} on {road}: not scored ({why})')
    return 0
