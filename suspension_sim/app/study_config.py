"""
``config/study.yaml`` and the plan of a study: its conditions, runs and tasks.

A condition is one value per axis (:data:`AXES`); a run is a condition, a replicate and a
controller, numbered by :func:`plan_study` in a fixed order; a task is a batch of runs of
one controller. Run ``i`` always has the same settings and seeds, whatever runs first or
where: that is what makes a study independent of its number of workers and resumable.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from suspension_control.registry import controller_names
from suspension_msgs_py.config import (check_integer, config_dir, ConfigError, Fields, Invalid,
                                       load_yaml)
from suspension_sim.params import ACTUATOR_BANDWIDTH_MAX, ACTUATOR_DELAY_MAX, load_plant
from suspension_sim.roads import ISO_CLASSES

#: The sweep axes, with their unit; each one's effect is in ``study_runs.apply_condition``.
AXES = {
    'mass_estimate_ratio': '-',   # M_bar / nominal m_c
    'sprung_mass': 'kg',
    'parameter_spread': '-',      # +/- fraction on k_s, C_s, k_t, friction
    'road_class': 'ISO 8608',
    'speed': 'm/s',
    'sensor_noise': '-',          # x the realistic sensors' noise densities; 0 = ideal sensors
    'actuator_bandwidth': 'Hz',   # first-order lag; 0 = none (the plant's off value)
    'actuator_delay': 'samples',  # pure delay between command and actuator
}
#: The largest ``sensor_noise``: a hundred times the data sheet's density is past any part
#: a car would be fitted with.
SENSOR_NOISE_MAX = 100.0


@dataclass(frozen=True)
class StudyConfig:
    """The validated content of ``study.yaml`` (see the file for each field's meaning)."""

    controllers: tuple[str, ...]
    duration: float
    replicates: int
    seed: int
    nominal: dict[str, Any]
    axes: dict[str, tuple]
    map_axes: tuple[str, str]
    map_values: tuple[tuple, tuple]
    batch_size: int
    retries: int
    timeout: float
    source: str = ''


@dataclass(frozen=True)
class Run:
    """One run of a study: ``index``, its condition (``settings``), replicate, controller."""

    index: int
    condition: int
    replicate: int
    controller: str
    settings: tuple[tuple[str, Any], ...]


def _axis_value(fields: Fields, axis: str, name: str, value: Any) -> Any:
    """Check one value of ``axis`` (the message names ``name`` in the file)."""
    if axis == 'road_class':
        if not isinstance(value, str) or value.upper() not in ISO_CLASSES:
            raise fields.fail(name, 'road class must be one of A-H', value)
        return value.upper()
    if axis == 'actuator_delay':
        try:
            return check_integer(value, minimum=0, maximum=ACTUATOR_DELAY_MAX)
        except Invalid as exc:
            raise fields.fail(name, f'{axis} (samples): {exc.problem}', value) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fields.fail(name, f'{axis} values must be numbers', value)
    value = float(value)
    plant = load_plant()
    bounds = {'mass_estimate_ratio': (1e-3, 2.0 * plant.sprung_mass_min / plant.sprung_mass),
              'sprung_mass': (plant.sprung_mass_min, plant.sprung_mass_max),
              'parameter_spread': (0.0, 0.9), 'speed': (0.1, 100.0),
              'sensor_noise': (0.0, SENSOR_NOISE_MAX),
              'actuator_bandwidth': (0.0, ACTUATOR_BANDWIDTH_MAX)}[axis]
    if not bounds[0] <= value <= bounds[1] or (axis == 'mass_estimate_ratio'
                                               and value >= bounds[1]):
        raise fields.fail(name, f'{axis} must lie in [{bounds[0]:g}, {bounds[1]:g}]'
                                + (' (M_bar < 2 m_c)' if axis == 'mass_estimate_ratio'
                                   else ''), value)
    return value


def _values(fields: Fields, axis: str, name: str) -> tuple:
    if axis not in AXES:
        raise fields.fail(name, f'unknown axis (axes: {", ".join(AXES)})')
    values = fields.raw(name)
    if not isinstance(values, list) or not values:
        raise fields.fail(name, 'expected a non-empty list of values', values)
    return tuple(_axis_value(fields, axis, name, v) for v in values)


def _axes_and_map(fields: Fields) -> tuple[dict[str, tuple], tuple, tuple]:
    section = fields.section('axes')
    axes = {axis: _values(section, axis, axis) for axis in section.keys()}
    section.reject_unknown()
    grid = fields.section('map')
    x, y = grid.string('x', choices=AXES), grid.string('y', choices=AXES)
    if x == y:
        raise grid.fail('y', 'the map needs two different axes', y)
    values = (_values(grid, x, 'x_values'), _values(grid, y, 'y_values'))
    grid.reject_unknown()
    return axes, (x, y), values


def _sweep(fields: Fields) -> dict[str, Any]:
    """duration, replicates, axes and map of the main settings or of ``quick``."""
    axes, map_axes, map_values = _axes_and_map(fields)
    return {'duration': fields.number('duration', positive=True, maximum=3600.0),
            'replicates': fields.integer('replicates', minimum=1, maximum=100000),
            'axes': axes, 'map_axes': map_axes, 'map_values': map_values}


def parse_study(fields: Fields, quick: bool = False) -> StudyConfig:
    """Build :class:`StudyConfig` (``quick``: with the ``quick`` section's sweep)."""
    names = fields.raw('controllers')
    if (not isinstance(names, list) or not names
            or not all(n in controller_names() for n in names)):
        raise fields.fail('controllers', f'expected a list of {", ".join(controller_names())}',
                          names)
    nominal_fields = fields.section('nominal')
    nominal = {axis: _axis_value(nominal_fields, axis, axis, nominal_fields.raw(axis))
               for axis in AXES}
    nominal_fields.reject_unknown()
    main = _sweep(fields)
    quick_fields = fields.section('quick')
    short = _sweep(quick_fields)
    quick_fields.reject_unknown()
    config = StudyConfig(
        controllers=tuple(names), nominal=nominal,
        seed=fields.integer('seed', minimum=0, maximum=2**31 - 1),
        batch_size=fields.integer('batch_size', minimum=1, maximum=100000),
        retries=fields.integer('retries', minimum=0, maximum=100),
        timeout=fields.number('timeout', positive=True), source=fields.source,
        **(short if quick else main))
    fields.reject_unknown()
    return config


def load_study(path: str | os.PathLike | None = None, quick: bool = False) -> StudyConfig:
    """Load ``study.yaml`` (default: the one in :func:`config_dir`)."""
    path = Path(path) if path is not None else config_dir() / 'study.yaml'
    return parse_study(load_yaml(path), quick)


def conditions(config: StudyConfig) -> list[dict[str, Any]]:
    """Every distinct condition: each axis moved alone from the nominal, then the map grid."""
    found: list[dict[str, Any]] = []
    for axis, values in config.axes.items():
        for value in values:
            found.append(dict(config.nominal, **{axis: value}))
    (x, y), (xs, ys) = config.map_axes, config.map_values
    found += [dict(config.nominal, **{x: vx, y: vy}) for vy in ys for vx in xs]
    unique: list[dict[str, Any]] = []
    for condition in found:
        if condition not in unique:
            unique.append(condition)
    return unique


def plan_study(config: StudyConfig) -> list[Run]:
    """Every run, numbered condition-major, then replicate, then controller."""
    runs = []
    for c, condition in enumerate(conditions(config)):
        settings = tuple(condition[axis] for axis in AXES)
        for r in range(config.replicates):
            for name in config.controllers:
                runs.append(Run(len(runs), c, r, name, tuple(zip(AXES, settings))))
    return runs


def tasks(config: StudyConfig, runs: list[Run]) -> list[list[Run]]:
    """
    Return the runs split into batches of one controller, at most ``batch_size`` each.

    A controller's runs are cut into batches of equal size (within one run) rather than
    full batches and a remainder, so that no worker is left with one large batch at the
    end while the others idle; the largest batches come first. Results do not depend on
    the batching (each member of a batch is simulated on its own).
    """
    out = []
    for name in config.controllers:
        mine = [run for run in runs if run.controller == name]
        if not mine:
            continue
        count = -(-len(mine) // config.batch_size)
        size, extra = divmod(len(mine), count)
        start = 0
        for i in range(count):
            end = start + size + (1 if i < extra else 0)
            out.append(mine[start:end])
            start = end
    return sorted(out, key=len, reverse=True)


def fingerprint(config: StudyConfig) -> str:
    """Return a digest of everything that decides the runs' results (not the workers, timeout)."""
    decisive = replace(config, batch_size=0, retries=0, timeout=0.0, source='')
    text = json.dumps(decisive.__dict__, sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


__all__ = ['AXES', 'ConfigError', 'Run', 'StudyConfig', 'conditions', 'fingerprint',
           'load_study', 'parse_study', 'plan_study', 'tasks']
