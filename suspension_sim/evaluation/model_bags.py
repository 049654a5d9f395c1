"""
A recorded run of a vehicle model other than the quarter car, loaded and scored.

The plant's ``started`` event names the model of a run (``model``, with its ``channels``
and ``actuators``; the quarter car's event names none): :func:`bag_model` reads it, and
:func:`load_model_run` decodes the states (``/suspension/state``, the model's channels)
into a :class:`~suspension_sim.evaluation.record.RunRecord` of that model, which
:func:`score_model_bag` scores with :func:`~suspension_sim.evaluation.model_scores.model_scores`
(heave and pitch rms and Wk rms; per corner travel, tire load and effort). The scenario
and the model's parameters are those of the run configuration the bag carries
(:mod:`~suspension_sim.evaluation.run_config`: the scenario file's text and the model's
parameter file's, such as ``half_car.yaml``); an older bag without them is read with the
configuration folder's files, and :func:`model_config_note` says so.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from suspension_msgs_py import topics
from suspension_msgs_py.bag import BagError, BagReader
from suspension_msgs_py.cdr import decode_events, StateDecoder
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.timebase import NS_PER_S, seconds_to_ns
from suspension_sim.evaluation.analysis import NO_RUN_CONFIG_WHY
from suspension_sim.evaluation.coverage import coverage
from suspension_sim.evaluation.model_scores import model_scores
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.run_config import read_run_config, RunConfig
from suspension_sim.models.registry import load_model_params, model_class
from suspension_sim.scenario import load_scenario

STATE = topics.absolute(topics.STATE)
EVENTS = topics.absolute(topics.EVENTS)


class ModelBagError(BagError):
    """A model's bag that cannot be read or scored: one line naming the bag."""


def read_events(reader: BagReader) -> list[dict]:
    """Return every event of the bag (chunk by chunk), in log-time order."""
    return [e for m in reader.messages([EVENTS]) for e in decode_events(m.data)]


def _started(events: list[dict]) -> dict | None:
    return next((e for e in events if e['node'] == 'plant' and e['kind'] == 'started'), None)


def bag_model(path: str | os.PathLike) -> str | None:
    """Return the model the bag's plant ran when it is not the quarter car, else None."""
    try:
        reader = BagReader(Path(path))
        if EVENTS not in reader.topics():
            return None
        started = _started(read_events(reader))
    except (BagError, ValueError, UnicodeDecodeError):
        return None     # not this module's to refuse: the quarter car's reader says why
    return None if started is None else started.get('model')


def load_model_run(path: str | os.PathLike) -> RunRecord:
    """
    Read a model's recorded run: its states, events, scenario window and controller.

    The scenario and the model's parameters (``meta['params']``) come from the bag's run
    configuration (``meta['run_config']``), else from the configuration folder
    (``meta['config_note']`` says which were taken there). A :class:`ModelBagError` names
    the bag when it has no ``started`` event naming a model, no states, states of other
    channels than the model's, repeated stamps, or a run configuration that cannot be used.
    """
    path = Path(path)
    try:
        reader = BagReader(path)
        events = read_events(reader)
        decoder = StateDecoder()
        decoder.add_messages([m.data for m in reader.messages([STATE])])
        t_ns, channels = decoder.result()
        config = read_run_config(reader.files, path)
    except ConfigError as exc:      # already names the bag and the part that is wrong
        raise ModelBagError(str(exc)) from None
    except (BagError, ValueError, UnicodeDecodeError) as exc:
        raise ModelBagError(f'{path}: {exc}') from None
    started = _started(events)
    if started is None or 'model' not in started:
        raise ModelBagError(f'{path}: no plant started event naming a vehicle model')
    model = model_class(started['model'])
    if tuple(channels) != model.CHANNELS:
        raise ModelBagError(f'{path}: {STATE} has the channels {", ".join(channels) or "none"}'
                            f', not those of {model.NAME}')
    t_ns, keep = np.unique(t_ns, return_index=True)     # sample 0 may be offered twice
    channels = {name: values[keep] for name, values in channels.items()}
    if t_ns.size < 2:
        raise ModelBagError(f'{path}: fewer than two states')
    scenario, params, note = _configuration(path, config, model, started['scenario'])
    active = next((e for e in events if e['kind'] == 'controller_active'), {})
    t = t_ns / NS_PER_S
    # The samples the plant's steps promise against those present, as a quarter car's bag
    # counts them (load_run).
    steps = started.get('steps')
    covered = coverage(t_ns, seconds_to_ns(params.step),
                       None if steps is None else int(steps))
    return RunRecord(scenario.name, active.get('controller', '?'),
                     started.get('mass_schedule', '?'), t, channels,
                     (scenario.score_start, min(scenario.score_end, float(t[-1]))), str(path),
                     events=events,
                     counts={'expected_samples': covered.expected,
                             'missing_samples': covered.missing, 'gaps': covered.gaps},
                     meta={'path': path, 'started': started, 't_ns': t_ns,
                           'coverage': covered, 'run_config': config, 'params': params,
                           'config_note': note},
                     model=model.NAME)


def _configuration(path: Path, config: RunConfig | None, model, scenario_name: str):
    """Return the run's scenario, the model's parameters and the note on any taken elsewhere."""
    if config is not None and config.model == model.NAME:
        return config.scenario, config.plant, None
    if config is None:
        scenario = load_scenario(scenario_name)
        why = f'the bag carries no run configuration ({NO_RUN_CONFIG_WHY})'
        taken = f'scenario {scenario_name!r} and {model.CONFIG}'
    else:   # recorded before a model's run configuration held the model's own file
        scenario = config.scenario
        why = (f"the bag's run configuration carries no {model.CONFIG} (its plant file is "
               f"the {config.model}'s)")
        taken = model.CONFIG
    return (scenario, load_model_params(model.NAME),
            f'{path}: {why}: {taken} taken from {config_dir()}')


def refuse_gaps(run: RunRecord, consequence: str) -> None:
    """
    Refuse a model's run with samples missing between others, as a quarter car's is refused.

    Raises
    ------
    ModelBagError
        Naming the bag, the samples missing, their time ranges and ``consequence``.

    """
    gaps = run.meta['coverage'].describe_interior_gaps()
    if gaps:
        raise ModelBagError(f'{run.source}: {gaps}: {consequence}')


def score_model_bag(path: str | os.PathLike) -> RunRecord:
    """
    Return the model's run of the bag with its :attr:`RunRecord.scores` filled in.

    A bag with samples missing between others is refused (:func:`refuse_gaps`): every
    score assumes evenly spaced samples. Samples missing only at the start or the end are
    scored over, and counted in ``meta['coverage']`` for the output to say.
    """
    record = load_model_run(path)
    refuse_gaps(record, 'the scores would run across a gap')
    model = model_class(record.model)
    record.scores = model_scores(record, model, record.meta['params'])
    return record
