"""
``config/study.yaml`` and the plan of a study: its conditions, runs and tasks.

A condition is one value per axis (:data:`AXES`); a run is a condition, a replicate (a road
seed) and a controller, numbered by :func:`plan_study` in a fixed order; a task is a batch
of runs of one controller. Run ``i`` always has the same settings and seeds, whatever runs
first or where: that is what makes a study independent of its number of workers and
resumable.

A controller of a study is a law name, or a law with the gains of another law
(:func:`shared_label`: ``tdc_shared`` is TDC with TDANNC's Lambda_p, Lambda_d and M_bar, the
paper's setting of its comparison).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from suspension_control.registry import controller_names
from suspension_msgs_py.config import config_dir, ConfigError, Fields, load_yaml
from suspension_sim.params import ACTUATOR_BANDWIDTH_MAX, ACTUATOR_DELAY_MAX, load_plant
from suspension_sim.roads import ISO_CLASSES

#: The sweep axes, with their unit; each one's effect is in ``study_runs.apply_condition``.
AXES = {
    'mass_estimate_ratio': '-',   # x each law's own M_bar (its gains' mass_estimate)
    'sprung_mass': 'kg',
    'parameter_spread': '-',      # +/- fraction on k_s, C_s, k_t, friction
    'road_class': 'ISO 8608',
    'speed': 'm/s',
    'accel_noise_density': 'ug/sqrt(Hz)',  # body accelerometer; 0 = ideal sensors
    'actuator_bandwidth': 'Hz',   # first-order lag; 0 = none (the plant's off value)
    'actuator_delay': 'ms',       # pure delay between command and actuator
}
#: The largest ``accel_noise_density`` (ug/sqrt(Hz)): 10 mg/sqrt(Hz) is ten times the
#: poorest MEMS part a car would be fitted with.
ACCEL_NOISE_MAX = 1.0e4
#: The suffix of a controller run with another law's gains (:func:`shared_label`).
SHARED = '_shared'
#: The gains a shared setting takes from the law it shares with.
SHARED_GAINS = ('lp', 'ld', 'mass_estimate')


@dataclass(frozen=True)
class StudyConfig:
    """The validated content of ``study.yaml`` (see the file for each field's meaning)."""

    controllers: tuple[str, ...]
    shared: tuple[str, ...]   # laws also run with the gains of ``shared_from``
    shared_from: str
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
    relevant_change: float = 0.02
    source: str = ''

    @property
    def labels(self) -> tuple[str, ...]:
        """Every controller of the study: the laws, then the shared settings."""
        return self.controllers + tuple(shared_label(n) for n in self.shared)


def shared_label(law: str) -> str:
    """Return the label of ``law`` run with the shared gains (``tdc`` -> ``tdc_shared``)."""
    return law + SHARED


def law_of(label: str) -> str:
    """Return the law a controller label runs (``tdc_shared`` -> ``tdc``)."""
    return label[:-len(SHARED)] if label.endswith(SHARED) else label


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
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fields.fail(name, f'{axis} values must be numbers', value)
    value = float(value)
    plant = load_plant()
    bounds = {'mass_estimate_ratio': (1e-3, 2.0 * plant.sprung_mass_min / plant.sprung_mass),
              'sprung_mass': (plant.sprung_mass_min, plant.sprung_mass_max),
              'parameter_spread': (0.0, 0.9), 'speed': (0.1, 100.0),
              'accel_noise_density': (0.0, ACCEL_NOISE_MAX),
              'actuator_bandwidth': (0.0, ACTUATOR_BANDWIDTH_MAX),
              'actuator_delay': (0.0, 1e3 * ACTUATOR_DELAY_MAX * plant.step)}[axis]
    if not bounds[0] <= value <= bounds[1] or (axis == 'mass_estimate_ratio'
                                               and value >= bounds[1]):
        raise fields.fail(name, f'{axis} must lie in [{bounds[0]:g}, {bounds[1]:g}]'
                                + (' (M_bar < 2 m_c)' if axis == 'mass_estimate_ratio'
                                   else ''), value)
    if axis == 'actuator_delay':
        samples = value * 1e-3 / plant.step
        if abs(samples - round(samples)) > 1e-9:
            raise fields.fail(name, f'{axis} (ms) must be a whole number of plant steps '
                                    f'({1e3 * plant.step:g} ms)', value)
    return value


def delay_samples(delay_ms: float, step: float) -> int:
    """Return the ``actuator_delay`` axis value (ms) in samples of ``step`` (s)."""
    return int(round(delay_ms * 1e-3 / step))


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


def _laws(fields: Fields, name: str, allow_empty: bool = False) -> tuple[str, ...]:
    names = fields.raw(name)
    if (not isinstance(names, list) or (not names and not allow_empty)
            or not all(n in controller_names() for n in names) or len(set(names)) < len(names)):
        raise fields.fail(name, f'expected a list of distinct names among '
                                f'{", ".join(controller_names())}', names)
    return tuple(names)


def parse_study(fields: Fields, quick: bool = False) -> StudyConfig:
    """Build :class:`StudyConfig` (``quick``: with the ``quick`` section's sweep)."""
    names = _laws(fields, 'controllers')
    shared = _laws(fields, 'shared', allow_empty=True)
    shared_from = fields.string('shared_from', choices=controller_names())
    for law in (*shared, shared_from):
        if law not in names:
            raise fields.fail('shared' if law in shared else 'shared_from',
                              f'{law} is not among the controllers', law)
    if shared_from in shared:
        raise fields.fail('shared', f'{shared_from} cannot share its own gains', shared_from)
    nominal_fields = fields.section('nominal')
    nominal = {axis: _axis_value(nominal_fields, axis, axis, nominal_fields.raw(axis))
               for axis in AXES}
    nominal_fields.reject_unknown()
    main = _sweep(fields)
    quick_fields = fields.section('quick')
    # The quick sweep may study fewer laws (make test's time); the shared ones among them.
    quick_names = (_laws(quick_fields, 'controllers') if 'controllers' in quick_fields.keys()
                   else names)
    for law in (*shared, shared_from):
        if law not in quick_names:
            raise quick_fields.fail('controllers', f'{law} is shared: it must be among the '
                                    'quick controllers', quick_names)
    short = _sweep(quick_fields)
    quick_fields.reject_unknown()
    config = StudyConfig(
        controllers=quick_names if quick else names, shared=shared, shared_from=shared_from,
        nominal=nominal,
        relevant_change=fields.number('relevant_change', positive=True, maximum=1.0),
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
    """Every distinct condition: the nominal, each axis moved alone from it, the map grid."""
    found: list[dict[str, Any]] = [dict(config.nominal)]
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
            for name in config.labels:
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
    for name in config.labels:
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
    decisive = replace(config, batch_size=0, retries=0, timeout=0.0, relevant_change=0.0,
                       source='')
    text = json.dumps(decisive.__dict__, sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


__all__ = ['AXES', 'ConfigError', 'Run', 'SHARED', 'SHARED_GAINS', 'StudyConfig', 'conditions',
           'delay_samples', 'fingerprint', 'law_of', 'load_study', 'parse_study', 'plan_study',
           'shared_label', 'tasks']
