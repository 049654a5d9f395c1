"""
Scenarios: a road, a duration, a scoring window and a sprung-mass schedule.

One YAML file per paper scenario lives in ``config/scenarios/`` (``bump``, ``bump_plus25``,
``sine``, ``random_d``); :func:`load_scenario` takes a name or a path.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path

from suspension_msgs_py.config import config_dir, ConfigError, Fields, load_yaml, parse_yaml
from suspension_sim.roads import parse_road, Road


@dataclass(frozen=True)
class Scenario:
    """
    A paper scenario.

    ``duration`` (s) is how long the plant runs; scores are taken over
    ``[score_start, score_end]`` (s). ``mass`` names a schedule of ``plant.yaml``
    (None: the nominal mass). ``road_spec`` keeps the road's mapping so a node in another
    process can build the identical road. ``speed`` (m/s) is the vehicle's speed along the
    road where the road's own parameters do not give it (a sine in time): a model with
    several tracks needs it to delay its rear track (:attr:`vehicle_speed`).
    """

    name: str
    description: str
    road: Road
    road_spec: dict
    duration: float
    score_start: float
    score_end: float
    mass: str | None = None
    source: str = ''
    speed: float | None = None

    @property
    def vehicle_speed(self) -> float | None:
        """Return the vehicle's speed (m/s): the road's ``speed``, else the scenario's."""
        return self.road_spec.get('speed', self.speed)


def scenario_names(directory: str | os.PathLike | None = None) -> list[str]:
    """Names of the scenario files available in the configuration directory."""
    folder = config_dir(directory) / 'scenarios'
    return sorted(p.stem for p in folder.glob('*.yaml'))


def scenario_path(name_or_path: str, directory: str | os.PathLike | None = None) -> Path:
    """Resolve a scenario name (``bump``) or a file path to the file."""
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') or os.sep in name_or_path:
        if not candidate.is_file():
            raise ConfigError(f'{candidate}: scenario file not found')
        return candidate
    path = config_dir(directory) / 'scenarios' / f'{name_or_path}.yaml'
    if not path.is_file():
        known = ', '.join(scenario_names(directory))
        raise ConfigError(f'unknown scenario {name_or_path!r} (known: {known})')
    return path


def load_scenario(name_or_path: str, directory: str | os.PathLike | None = None) -> Scenario:
    """Load and validate a scenario by name or path."""
    path = scenario_path(name_or_path, directory)
    return parse_scenario(load_yaml(path), path.stem, str(path))


def scenario_from_text(text: str, source: str, stem: str) -> Scenario:
    """
    Parse and validate a scenario file's ``text`` (one a bag carries), as :func:`load_scenario`.

    ``source`` names it in errors; ``stem`` is the name when the file gives none.
    """
    return parse_scenario(parse_yaml(text, source), stem, source)


def parse_scenario(fields: Fields, stem: str, source: str) -> Scenario:
    """Build the :class:`Scenario` of a scenario file's fields (ConfigError naming the field)."""
    name = fields.string('name', stem)
    description = fields.string('description', '')
    road_fields = fields.section('road')
    road_spec = dict(road_fields._data)
    road = parse_road(road_fields)
    duration = fields.number('duration', positive=True)
    window = fields.raw('score_window', None)
    if window is None:
        start, end = 0.0, duration
    else:
        if (not isinstance(window, list) or len(window) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           for v in window)):
            raise fields.fail('score_window', 'expected [start, end] in seconds', window)
        start, end = float(window[0]), float(window[1])
        if not 0.0 <= start < end <= duration:
            raise fields.fail('score_window', f'must satisfy 0 <= start < end <= duration '
                                              f'({duration:g} s)', window)
    mass = fields.raw('mass', None)
    if mass is not None and not isinstance(mass, str):
        raise fields.fail('mass', 'expected the name of a mass schedule in plant.yaml', mass)
    speed = fields.number('speed', None, positive=True) if fields.has('speed') else None
    if speed is not None and 'speed' in road_spec and speed != road_spec['speed']:
        raise fields.fail('speed', f"differs from the road's speed ({road_spec['speed']!r} "
                                   'm/s); give it once', speed)
    fields.reject_unknown()
    return Scenario(name, description, road, road_spec, duration, start, end, mass, source,
                    speed)
