"""
Checks of a graph run's inputs, before any node starts: gains, road bags, the scenario.

Each refusal is one line (a ConfigError or GainError) naming the file and what is wrong,
so that ``suspension graph`` never starts nodes it would have to stop with a long report.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from suspension_control.base import GainError, PlantContext
from suspension_control.registry import controller_class, load_gains
from suspension_control.vehicle_registry import is_vehicle_law, load_vehicle_gains
from suspension_msgs_py import timebase, topics
from suspension_msgs_py.bag import BagError, BagReader
from suspension_msgs_py.cdr import decode_events
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.road_layout import decode_road
from suspension_sim.evaluation.run_config import read_run_config, run_config_document, RunConfig
from suspension_sim.models.base import VehicleModel
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import model_class, model_names
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import sensors_path


def check_road_bag(path: str, duration: float, step: float, substeps: int,
                   model: type[VehicleModel] = QuarterCarModel) -> None:
    """
    Refuse a road bag that cannot drive ``duration`` s of ``model``'s steps (one line).

    Its chunks must carry the model's road tracks (``model.TRACKS``, in order): a quarter
    car's road cannot drive a half car, nor the reverse.
    """
    tracks = tuple(track.name for track in model.TRACKS)
    try:
        reader = BagReader(path)
        road = topics.absolute(topics.ROAD)
        if road not in reader.topics():
            raise ConfigError(f'{path}: the bag has no {road} topic to replay')
        last = 0
        grid_ns = timebase.seconds_to_ns(timebase.grid_interval(step, substeps))
        type_name = reader.topics()[road]       # the older JointState chunks read too
        for message in reader.messages(topics=[road]):
            chunk = decode_road(message.data, grid_ns, type_name)
            if chunk.tracks != tracks:
                raise ConfigError(f'{path}: {_tracks_refusal(chunk.tracks, model)}')
            last = max(last, chunk.last_index)
    except ConfigError:
        raise
    except BagError as exc:
        raise ConfigError(str(exc)) from None
    except ValueError as exc:       # a chunk off the plant's grid
        raise ConfigError(f'{path}: {exc}') from None
    needed = int(round(duration / step)) * 2 * substeps
    if last < needed:
        covered = last / (2 * substeps) * step
        raise ConfigError(f'{path}: the recorded road covers {covered:g} s, the run needs '
                          f'{duration:g} s')


def _tracks_refusal(recorded: tuple[str, ...], model: type[VehicleModel]) -> str:
    """Say why a road of tracks ``recorded`` cannot drive ``model``, and which model it can."""
    fits = [name for name in model_names()
            if tuple(track.name for track in model_class(name).TRACKS) == recorded]
    return (f'the recorded road has the tracks {", ".join(recorded)}, the {model.NAME} runs '
            f'on {", ".join(track.name for track in model.TRACKS)}'
            + (f' (run it with --model {fits[0]})' if fits else ''))


def resolve_scenario(scenario: str | None, road_from: str | None,
                     folder: str | os.PathLike | None = None) -> str:
    """
    Return the scenario to run: ``scenario``, or the road bag's when left out (else bump).

    A road bag recorded under another scenario than ``scenario`` is refused: its road is
    not the scenario's, and the run would be labelled and scored as what it is not. A road
    bag that carries its run configuration gives its own scenario file (written into
    ``folder``, and its path returned), so that it replays with that file gone.
    """
    recorded = None if road_from is None else road_bag_scenario(road_from)
    if road_from is not None and folder is not None and (scenario in (None, recorded)):
        config = road_bag_config(road_from)
        if config is not None:
            path = Path(folder) / f'{config.scenario.name}.yaml'
            path.write_text(config.document['scenario']['file'], encoding='utf-8')
            return str(path)
    if scenario is None:
        return recorded or 'bump'
    if recorded is not None and load_scenario(scenario).name != recorded:
        raise ConfigError(f'{road_from}: the road was recorded for scenario {recorded!r}, '
                          f'not {scenario!r}; leave --scenario out to run {recorded!r}')
    return scenario


def road_bag_config(path: str) -> RunConfig | None:
    """Return the run configuration a road bag carries (None: an older bag); ConfigError."""
    try:
        return read_run_config(BagReader(path).files, path)
    except BagError as exc:
        raise ConfigError(str(exc)) from None


def road_bag_scenario(path: str) -> str | None:
    """Return the scenario the plant's ``started`` event in a bag names (None: no event)."""
    try:
        reader = BagReader(path)
        events = topics.absolute(topics.EVENTS)
        if events not in reader.topics():
            return None
        for message in reader.messages(topics=[events]):
            for event in decode_events(message.data):
                if event['kind'] == 'started' and event['node'] == 'plant':
                    return event.get('scenario')
    except (BagError, ValueError) as exc:
        raise ConfigError(f'{path}: {exc}') from None
    return None


def check_gains(controller: str, plant) -> None:
    """Refuse the controller's gains in ``controllers.yaml`` as its node would, in one line."""
    law = controller_class(controller)
    try:
        law.validate(load_gains(controller), PlantContext.of(plant))
    except GainError as exc:
        raise GainError(f"{config_dir() / 'controllers.yaml'}: {controller}.{exc}") from None


def preview_steps(controller: str, plant) -> int:
    """Return the plant steps of road ahead the controller's law reads (0: no preview)."""
    law = controller_class(controller)()
    law.configure(load_gains(controller), PlantContext.of(plant))
    return law.preview_steps()


def run_config_text(plan, params: Mapping[str, Mapping[str, Any]]) -> str:
    """Return the YAML of a graph run's configuration (``plan``: its GraphPlan), for the bag."""
    gains = None
    if plan.external is None:
        prefix = f'{plan.controller}.'
        # A vehicle law (the half car's) has its own file, and no node parameters.
        gains = dict(load_vehicle_gains(plan.controller) if is_vehicle_law(plan.controller)
                     else load_gains(plan.controller))
        gains.update({k[len(prefix):]: v for k, v in params['controller'].items()
                      if k.startswith(prefix)})
    sensors = None if plan.sensors is None else (plan.sensors, sensors_path(plan.sensors))
    # The parameter file the plant node reads: plant.yaml, or another model's own.
    return run_config_document(
        plan.scenario, config_dir() / model_class(plan.model).CONFIG,
        plan.mass_name or plan.scenario.mass, plan.mass_text, plan.duration, plan.window,
        plan.controller, gains, sensors, plan.mode, plan.road_from, plan.model)
