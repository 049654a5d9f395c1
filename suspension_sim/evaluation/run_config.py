"""
A run's configuration, carried in its bag so that the bag stands alone.

The graph writes it (:func:`run_config_document`) and the recorder attaches it to the bag
(``suspension/run_config.yaml``, an MCAP attachment written before the first message): the
text of the scenario file, of the plant's parameter file (``plant.yaml``; another vehicle
model's own, such as ``half_car.yaml``, with the model's name) and of the sensor set as they
were when the run started, the mass schedule and the duration and scoring window run, the
controller and its gains. ``suspension score``, ``plot`` and ``bag info`` read it first
(:func:`read_run_config`); only an older bag without it is scored with the configuration
folder's files, and they say so.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from suspension_msgs_py.bag.attachments import attachment, RUN_CONFIG
from suspension_msgs_py.config import ConfigError
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import model_names, model_params_from_text
from suspension_sim.params import config_dir
from suspension_sim.scenario import Scenario, scenario_from_text
import yaml

#: The layout of the document; a reader refuses another.
FORMAT = 1


class _Dumper(yaml.SafeDumper):
    """Multi-line texts (the files) as YAML block scalars: readable as they were."""


def _text(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
    style = '|' if '\n' in value and not any(c in value for c in '\t\r') else None
    return dumper.represent_scalar('tag:yaml.org,2002:str', value, style=style)


_Dumper.add_representer(str, _text)


def _file(path: str | os.PathLike) -> dict[str, str]:
    """Return a file's text and where it came from: ``config/...`` for the project's own."""
    path = Path(path)
    try:
        return {'source': _source(path), 'file': path.read_text(encoding='utf-8')}
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read: {exc.strerror or exc}') from None


def _source(path: Path) -> str:
    # A project file is named as in the repository, so that a bag names no machine's folder.
    resolved = path.resolve()
    try:
        return str(Path('config') / resolved.relative_to(config_dir().resolve()))
    except ValueError:
        return str(resolved)


def run_config_document(scenario: Scenario, plant_file: str | os.PathLike,
                        mass: str | None, mass_text: str, duration: float,
                        window: Sequence[float], controller: str,
                        gains: Mapping[str, Any] | None,
                        sensors: tuple[str, str | os.PathLike] | None = None,
                        mode: str = 'lockstep', road_from: str | None = None,
                        model: str = QuarterCarModel.NAME) -> str:
    """
    Return the YAML text of a run's configuration.

    Parameters
    ----------
    scenario : Scenario
        The scenario as loaded (its ``source`` is the file whose text is kept).
    plant_file : path-like
        The parameter file the plant node reads: ``plant.yaml``, or the model's.
    mass, mass_text : str
        The mass schedule's name (None: the nominal mass) and its description.
    duration : float
        s of sim time the plant runs.
    window : (float, float)
        s, s: the scoring window of the run (the scenario's, cut at ``duration``).
    controller : str
        The law the controller node runs.
    gains : mapping or None
        The gains it runs with (None for a controller of the user's own).
    sensors : (str, path-like), optional
        The sensor set's name and file, when the sensors node runs.
    mode, road_from : str
        lockstep or realtime; the bag the road is replayed from, if any.
    model : str
        The vehicle model the plant runs: named in the document (``plant.model``) unless it
        is the quarter car, whose document is as it was before models were recorded.

    """
    plant = {**_file(plant_file), 'mass': mass, 'mass_schedule': mass_text}
    if model != QuarterCarModel.NAME:
        plant = {'model': model, **plant}
    document = {
        'format': FORMAT,
        'scenario': {'name': scenario.name, **_file(scenario.source),
                     'duration': float(duration),
                     'score_window': [float(window[0]), float(window[1])]},
        'plant': plant,
        'sensors': None if sensors is None else {'name': sensors[0], **_file(sensors[1])},
        'controller': {'name': controller,
                       'gains': None if gains is None else {str(k): _plain(v)
                                                            for k, v in gains.items()}},
        'mode': mode, 'road_from': None if road_from is None else str(road_from),
    }
    return yaml.dump(document, Dumper=_Dumper, sort_keys=False, allow_unicode=True)


def _plain(value: Any) -> Any:
    """Return a gain as YAML can hold it (numpy scalars and tuples to Python)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, 'item'):
        return value.item()
    return value


@dataclass(frozen=True)
class RunConfig:
    """
    The configuration a bag carries, parsed and validated.

    ``scenario`` and ``plant`` are built from the file texts the run used, exactly as from
    the files: ``plant`` holds the parameters of ``model`` (a
    :class:`~suspension_sim.params.PlantParams` for the quarter car, whose document names no
    model); ``document`` is the whole YAML mapping.
    """

    source: str
    document: dict
    scenario: Scenario
    plant: Any
    model: str = QuarterCarModel.NAME

    @property
    def controller(self) -> str:
        return str(self.document['controller']['name'])

    @property
    def gains(self) -> dict | None:
        return self.document['controller']['gains']

    def describe(self) -> list[str]:
        """``suspension bag info``'s lines on the configuration."""
        doc = self.document
        scene = doc['scenario']
        sensors = doc.get('sensors')
        gains = self.gains
        gain_text = ('none known (a controller of its own)' if gains is None else
                     ', '.join(f'{k} {v}' for k, v in gains.items()) or 'none')
        return [f'run configuration (in the bag, {RUN_CONFIG}):',
                f'  scenario {scene["name"]} from {scene["source"]}: {scene["duration"]:g} s, '
                f'scored {scene["score_window"][0]:g}..{scene["score_window"][1]:g} s',
                f'  {_plant_label(self.model)} from {doc["plant"]["source"]}: sprung mass '
                f'{doc["plant"]["mass_schedule"]}',
                f'  sensors: {"none (the plant state)" if not sensors else sensors["name"]}',
                f'  controller {self.controller} ({doc["mode"]}): {gain_text}']


def _plant_label(model: str) -> str:
    return 'plant' if model == QuarterCarModel.NAME else f'plant ({model})'


def read_run_config(files: Sequence[Path], bag: str | os.PathLike) -> RunConfig | None:
    """
    Return the configuration attached to a bag's MCAP ``files``; None for an older bag.

    Raises
    ------
    ConfigError
        One line naming the bag and the part that is wrong, when the attachment is there
        but cannot be used (not this format, a file text that no longer validates).

    """
    found = attachment(list(files), RUN_CONFIG)
    if found is None:
        return None
    where = f'{bag}: {RUN_CONFIG}'
    try:
        document = yaml.safe_load(found.data.decode('utf-8'))
    except (UnicodeDecodeError, yaml.YAMLError):
        raise ConfigError(f'{where}: not valid YAML') from None
    if not isinstance(document, dict) or document.get('format') != FORMAT:
        got = document.get('format') if isinstance(document, dict) else None
        raise ConfigError(f'{where}: format {got!r}, this version reads {FORMAT}')
    try:
        scene, plant = document['scenario'], document['plant']
        scenario = scenario_from_text(scene['file'], f'{where} (scenario {scene["name"]})',
                                      str(scene['name']))
        model = str(plant.get('model', QuarterCarModel.NAME))
        if model not in model_names():
            raise ConfigError(f'{where}: plant.model: unknown vehicle model {model!r} '
                              f'(known: {", ".join(model_names())})')
        params = model_params_from_text(model, plant['file'], f'{where} (plant)')
        document['controller']['name']
    except (KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(f'{where}: incomplete ({exc} missing)') from None
    return RunConfig(str(bag), document, scenario, params, model)


__all__ = ['FORMAT', 'RUN_CONFIG', 'RunConfig', 'read_run_config', 'run_config_document']
