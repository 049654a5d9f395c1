"""
``suspension simulate --model NAME``: a vehicle model other than the quarter car, in-process.

Each corner runs its own instance of the controller
(:mod:`suspension_sim.evaluation.corners`); the scores are those of
:mod:`suspension_sim.evaluation.model_scores`. The quarter car's options that the model
runner does not have (sensor models, the estimated measurement, the testbed plant) are
refused rather than ignored.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from suspension_control.registry import load_gains
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.cli_common import parse_assignment
from suspension_sim.evaluation.model_bags import score_model_bag
from suspension_sim.evaluation.model_run import run_model
from suspension_sim.evaluation.model_scores import model_scores, score_units
from suspension_sim.evaluation.score_output import coverage_document
from suspension_sim.evaluation.vehicle_laws import is_vehicle_law
from suspension_sim.models.registry import load_model_params, model_class
from suspension_sim.scenario import load_scenario

#: The quarter car's simulate options the model runner does not take: option -> its attribute.
QUARTER_CAR_ONLY = {'--sensors': 'sensors', '--estimated': 'estimated', '--testbed': 'testbed'}


def simulate_model(args: argparse.Namespace) -> int:
    """Run ``args.scenario`` on ``args.model``, ``args.controller`` per corner; print scores."""
    model = model_class(args.model)
    given = [option for option, name in QUARTER_CAR_ONLY.items() if getattr(args, name)]
    if given:
        raise ConfigError(f'--model {model.NAME}: {", ".join(given)} only run on the quarter '
                          'car (the model runner reads ideal sensors)')
    scenario = load_scenario(args.scenario)
    params = load_model_params(model.NAME, args.plant)
    overrides = load_gains(args.controller, args.gains) if args.gains else {}
    overrides.update(parse_assignment(item) for item in args.set)
    mass = args.mass or scenario.mass
    try:
        record = run_model(model, scenario, args.controller, overrides, params, mass)
    except ValueError as exc:  # a mass or speed the model cannot run with
        raise ConfigError(f'--model {model.NAME}: {exc}') from None
    bad = [name for name, values in record.channels.items() if not np.isfinite(values).all()]
    if bad:
        print(f'suspension simulate: error: {model.NAME} / {args.controller}: channels '
              f'{", ".join(bad)} are not finite (the loop diverged)', file=sys.stderr)
        return 1
    scores = model_scores(record, model, params)
    units = score_units(model, params)
    if args.json:
        print(json.dumps({'model': model.NAME, 'scenario': scenario.name,
                          'controller': args.controller, 'mass': record.mass,
                          'score_window': list(record.window), **record.meta,
                          'counts': record.counts, 'scores': scores}, indent=2))
        return 0
    scope = 'over every actuator' if is_vehicle_law(args.controller) else 'per corner'
    title = (f'{model.NAME} / {scenario.name} / {args.controller} {scope} (mass '
             f'{record.mass}, {record.meta["speed"]:g} m/s, scored over '
             f'{record.window[0]:g}..{record.window[1]:g} s)')
    print(title)
    print('-' * len(title))
    for name, value in scores.items():
        unit, description = units[name]
        print(f'{name:<28} {value:>12.5g} {unit:<8} {description}')
    if record.counts['saturated_steps']:
        print(f"actuators saturated on {record.counts['saturated_steps']} actuator-steps "
              f'of {record.t.size - 1} steps')
    return 0


def format_model_scores(title: str, scores: dict[str, float], model, *notes: str) -> str:
    """
    Return a model's scores as a table under ``title``: name, value, unit, description.

    ``notes``: lines between the title and the table (a bag's samples present of expected).
    """
    units = score_units(model, load_model_params(model.NAME))
    lines = [title, '-' * len(title), *notes]
    for name, value in scores.items():
        unit, description = units[name]
        lines.append(f'{name:<28} {value:>12.5g} {unit:<8} {description}')
    return '\n'.join(lines)


def score_model_bags(paths, args: argparse.Namespace) -> int:
    """
    ``suspension score`` of bags of a model other than the quarter car: print their scores.

    Each bag's plant names its model (:mod:`suspension_sim.evaluation.model_bags`); the
    quarter car's options the model's scoring does not have are refused. As for a quarter
    car's bag, the samples present of those expected are printed (JSON: ``coverage``), and
    a bag with samples missing between others is refused.
    """
    given = [option for option, name in (('--out', 'out'), ('--window', 'window'),
                                         ('--salvage', 'salvage')) if getattr(args, name)]
    if given:
        raise ConfigError(f'{", ".join(given)}: for quarter-car bags only (a bag of another '
                          'model is scored over its scenario window)')
    documents = []
    for path in paths:
        record = score_model_bag(path)
        model = model_class(record.model)
        if record.meta['config_note']:  # an older bag: scored with today's configuration
            print(f"suspension score: note: {record.meta['config_note']}", file=sys.stderr)
        covered = record.meta['coverage']
        if args.json:
            documents.append({'bag': str(path), 'model': model.NAME,
                              'scenario': record.scenario, 'controller': record.controller,
                              'mass': record.mass, 'score_window': list(record.window),
                              'scores': record.scores,
                              'coverage': coverage_document(covered)})
            continue
        print(format_model_scores(
            f'{path}: {model.NAME} / {record.scenario} / {record.controller} (mass '
            f'{record.mass}, scored over {record.window[0]:g}..{record.window[1]:g} s)',
            record.scores, model, f'recording: {covered.describe()}'))
    if args.json:
        print(json.dumps(documents, indent=2))
    return 0
