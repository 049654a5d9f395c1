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
from suspension_control.vehicle_registry import VEHICLE_LAWS
from suspension_msgs_py.config import config_dir, ConfigError, Fields, load_yaml
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params, model_names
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
#: The model of a study without a ``model`` field.
QUARTER_CAR = QuarterCarModel.NAME


@dataclass(frozen=True)
class StudyModel:
    """
    What differs by vehicle model in a study: its axes, laws, comfort and reported scores.

    ``comfort``: the (Wk-weighted, unweighted) rms scores whose ratio to passive's is the
    comfort (and its unweighted twin); ``inert_scores``: the scores an axis must move not
    to be inert; ``comfort_label``: the comfort figure's axis label; ``road_holding``:
    (score, title) of the road-holding figure, and ``road_holding_limited`` whether the
    testbed's limit on it (criteria.yaml's ``fdyn_rms_ratio_max``) is drawn there;
    ``nominal_scores``: (column, title, digits) of the nominal table; ``vehicle_laws``:
    whether the laws over every actuator run too; ``shared``: whether the shared settings
    (a quarter-car law with another's gains) apply; ``describe``: the vehicle in words.
    """

    name: str
    axes: tuple[str, ...]
    comfort: tuple[str, str]
    inert_scores: tuple[str, ...]
    comfort_label: str
    road_holding: tuple[str, str]
    road_holding_limited: bool
    nominal_scores: tuple[tuple[str, str, int], ...]
    vehicle_laws: bool
    shared: bool
    describe: str


_COMFORT_COLUMNS = (('comfort', 'comfort Wk (/ passive)', 3),
                    ('comfort_unweighted', 'comfort unweighted (/ passive)', 3))
#: Every model a study runs on, by name.
STUDY_MODELS = {
    QUARTER_CAR: StudyModel(
        QUARTER_CAR, tuple(AXES), ('acc_wk_rms', 'acc_rms'), ('acc_wk_rms', 'fdyn_rms_ratio'),
        'Wk rms acc / passive', ('fdyn_rms_ratio', 'rms F_dyn / F_static'), True,
        _COMFORT_COLUMNS + (('acc_wk_rms', 'Wk rms acc (m/s^2)', 3),
                            ('fdyn_rms_ratio', 'rms F_dyn / F_static', 3),
                            ('travel_sigma_ratio', '3 sigma travel / limit', 3),
                            ('airborne_percent', 'lift-off (% of samples)', 2),
                            ('stop_contacts', 'stop contacts', 1),
                            ('saturated_fraction', 'saturated fraction', 4)),
        False, True, "the testbed's plant (tire lift-off and bump stops)"),
    # The model runner reads ideal sensors and has no parameter draws nor actuator axes:
    # the half car sweeps each corner's M_bar, its load, the road and the speed.
    HalfCarModel.NAME: StudyModel(
        HalfCarModel.NAME, ('mass_estimate_ratio', 'sprung_mass', 'road_class', 'speed'),
        ('heave_acceleration_wk_rms', 'heave_acceleration_rms'),
        ('heave_acceleration_wk_rms', 'pitch_acceleration_wk_rms', 'front_fdyn_rms_ratio',
         'rear_fdyn_rms_ratio'),
        'heave_acceleration_wk_rms / passive',
        ('front_fdyn_rms_ratio', 'front rms F_dyn / F_static'), False,
        _COMFORT_COLUMNS + (('heave_acceleration_wk_rms', 'Wk rms heave acc (m/s^2)', 3),
                            ('pitch_acceleration_wk_rms', 'Wk rms pitch acc (rad/s^2)', 3),
                            ('front_travel_max', 'front max travel (m)', 4),
                            ('rear_travel_max', 'rear max travel (m)', 4),
                            ('front_fdyn_rms_ratio', 'front rms F_dyn / F_static', 3),
                            ('rear_fdyn_rms_ratio', 'rear rms F_dyn / F_static', 3),
                            ('front_force_rms', 'front rms force (N)', 1),
                            ('rear_force_rms', 'rear rms force (N)', 1)),
        True, False, 'the half car (config/half_car.yaml: heave, pitch, front and rear '
                     'wheel hop, an actuator per corner, ideal sensors), comfort on the '
                     'heave acceleration'),
}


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
    model: str = QUARTER_CAR

    @property
    def labels(self) -> tuple[str, ...]:
        """Every controller of the study: the laws, then the shared settings."""
        return self.controllers + tuple(shared_label(n) for n in self.shared)

    @property
    def study_model(self) -> StudyModel:
        """Return what the study's vehicle model decides (:data:`STUDY_MODELS`)."""
        return STUDY_MODELS[self.model]

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Return the model's axes, in :data:`AXES` order (every axis: the quarter car)."""
        return self.study_model.axes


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


def _axis_value(fields: Fields, axis: str, name: str, value: Any,
                model: str = QUARTER_CAR) -> Any:
    """Check one value of ``axis`` (the message names ``name`` in the file) of ``model``."""
    if axis == 'road_class':
        if not isinstance(value, str) or value.upper() not in ISO_CLASSES:
            raise fields.fail(name, 'road class must be one of A-H', value)
        return value.upper()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fields.fail(name, f'{axis} values must be numbers', value)
    value = float(value)
    plant = load_plant()
    if axis in ('sprung_mass', 'mass_estimate_ratio') and model != QUARTER_CAR:
        plant = load_model_params(model)        # the model's own load bounds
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


def _check_axis(fields: Fields, axis: str, name: str, model: str) -> None:
    """Refuse an unknown axis, or one the model does not have (naming its axes)."""
    if axis not in AXES:
        raise fields.fail(name, f'unknown axis (axes: {", ".join(AXES)})')
    axes = STUDY_MODELS[model].axes
    if axis not in axes:
        raise fields.fail(name, f'the {model} has no {axis} axis (its axes: '
                                f'{", ".join(axes)})')


def _values(fields: Fields, axis: str, name: str, model: str = QUARTER_CAR) -> tuple:
    _check_axis(fields, axis, name, model)
    values = fields.raw(name)
    if not isinstance(values, list) or not values:
        raise fields.fail(name, 'expected a non-empty list of values', values)
    return tuple(_axis_value(fields, axis, name, v, model) for v in values)


def _axes_and_map(fields: Fields, model: str) -> tuple[dict[str, tuple], tuple, tuple]:
    section = fields.section('axes')
    axes = {axis: _values(section, axis, axis, model) for axis in section.keys()}
    section.reject_unknown()
    grid = fields.section('map')
    x, y = grid.string('x', choices=AXES), grid.string('y', choices=AXES)
    _check_axis(grid, x, 'x', model)
    _check_axis(grid, y, 'y', model)
    if x == y:
        raise grid.fail('y', 'the map needs two different axes', y)
    values = (_values(grid, x, 'x_values', model), _values(grid, y, 'y_values', model))
    grid.reject_unknown()
    return axes, (x, y), values


def _sweep(fields: Fields, model: str) -> dict[str, Any]:
    """duration, replicates, axes and map of the main settings or of ``quick``."""
    axes, map_axes, map_values = _axes_and_map(fields, model)
    return {'duration': fields.number('duration', positive=True, maximum=3600.0),
            'replicates': fields.integer('replicates', minimum=1, maximum=100000),
            'axes': axes, 'map_axes': map_axes, 'map_values': map_values}


def _laws(fields: Fields, name: str, allow_empty: bool = False,
          model: str = QUARTER_CAR) -> tuple[str, ...]:
    known = controller_names() + (list(VEHICLE_LAWS) if STUDY_MODELS[model].vehicle_laws
                                  else [])
    names = fields.raw(name)
    if (not isinstance(names, list) or (not names and not allow_empty)
            or not all(n in known for n in names) or len(set(names)) < len(names)):
        raise fields.fail(name, f'expected a list of distinct names among '
                                f'{", ".join(known)}', names)
    return tuple(names)


def _model(fields: Fields) -> str:
    """Return the study's model (``model``, default the quarter car)."""
    if 'model' not in fields.keys():
        return QUARTER_CAR
    model = fields.string('model', choices=model_names())
    if model not in STUDY_MODELS:
        raise fields.fail('model', f'no study runs on {model} (studies: '
                                   f'{", ".join(STUDY_MODELS)})', model)
    return model


def _shared(fields: Fields, names: tuple[str, ...], model: str) -> tuple[tuple, str]:
    """Return ``(shared, shared_from)``: the shared settings (the quarter car's only)."""
    if not STUDY_MODELS[model].shared:
        for name in ('shared', 'shared_from'):
            if name in fields.keys():
                raise fields.fail(name, f'the {model} has no shared settings: its corners '
                                        'take their own share of M_bar, the shared gains are '
                                        "the quarter car's comparison", fields.raw(name))
        return (), ''
    shared = _laws(fields, 'shared', allow_empty=True)
    shared_from = fields.string('shared_from', choices=controller_names())
    for law in (*shared, shared_from):
        if law not in names:
            raise fields.fail('shared' if law in shared else 'shared_from',
                              f'{law} is not among the controllers', law)
    if shared_from in shared:
        raise fields.fail('shared', f'{shared_from} cannot share its own gains', shared_from)
    return shared, shared_from


def _nominal(fields: Fields, model: str) -> dict[str, Any]:
    """Return the nominal point: a value for each of the model's axes, no other."""
    section = fields.section('nominal')
    for axis in section.keys():
        if axis in AXES:
            _check_axis(section, axis, axis, model)
    nominal = {axis: _axis_value(section, axis, axis, section.raw(axis), model)
               for axis in STUDY_MODELS[model].axes}
    section.reject_unknown()
    return nominal


def parse_study(fields: Fields, quick: bool = False) -> StudyConfig:
    """Build :class:`StudyConfig` (``quick``: with the ``quick`` section's sweep)."""
    model = _model(fields)
    names = _laws(fields, 'controllers', model=model)
    shared, shared_from = _shared(fields, names, model)
    nominal = _nominal(fields, model)
    main = _sweep(fields, model)
    quick_fields = fields.section('quick')
    # The quick sweep may study fewer laws (make test's time); the shared ones among them.
    quick_names = (_laws(quick_fields, 'controllers', model=model)
                   if 'controllers' in quick_fields.keys() else names)
    for law in (*shared, *([shared_from] if shared_from else [])):
        if law not in quick_names:
            raise quick_fields.fail('controllers', f'{law} is shared: it must be among the '
                                    'quick controllers', quick_names)
    short = _sweep(quick_fields, model)
    quick_fields.reject_unknown()
    config = StudyConfig(
        controllers=quick_names if quick else names, shared=shared, shared_from=shared_from,
        nominal=nominal,
        relevant_change=fields.number('relevant_change', positive=True, maximum=1.0),
        seed=fields.integer('seed', minimum=0, maximum=2**31 - 1),
        batch_size=fields.integer('batch_size', minimum=1, maximum=100000),
        retries=fields.integer('retries', minimum=0, maximum=100),
        timeout=fields.number('timeout', positive=True), source=fields.source, model=model,
        **(short if quick else main))
    fields.reject_unknown()
    return config


def load_study(path: str | os.PathLike | None = None, quick: bool = False,
               model: str | None = None) -> StudyConfig:
    """
    Load ``study.yaml`` (default: the one in :func:`config_dir`).

    ``model`` (``--model``): the vehicle model the study must run on; without ``path`` its
    own file, ``study_<model>.yaml`` (``study.yaml`` for the quarter car). A file of
    another model is refused.
    """
    if model is not None and model not in STUDY_MODELS:
        raise ConfigError(f'--model {model}: no study runs on it (studies: '
                          f'{", ".join(STUDY_MODELS)})')
    if path is None:
        name = 'study.yaml' if model in (None, QUARTER_CAR) else f'study_{model}.yaml'
        path = config_dir() / name
    config = parse_study(load_yaml(Path(path)), quick)
    if model is not None and config.model != model:
        raise ConfigError(f'{path}: model: the file studies the {config.model}, not the '
                          f'{model} of --model')
    return config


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
        axes = config.axis_names
        settings = tuple(condition[axis] for axis in axes)
        for r in range(config.replicates):
            for name in config.labels:
                runs.append(Run(len(runs), c, r, name, tuple(zip(axes, settings))))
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
                       source='').__dict__
    if config.model == QUARTER_CAR:
        del decisive['model']   # a quarter-car study keeps the fingerprint it had
    text = json.dumps(decisive, sort_keys=True, default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


__all__ = ['AXES', 'ConfigError', 'QUARTER_CAR', 'Run', 'SHARED', 'SHARED_GAINS', 'STUDY_MODELS',
           'StudyConfig', 'StudyModel', 'conditions',
           'delay_samples', 'fingerprint', 'law_of', 'load_study', 'parse_study', 'plan_study',
           'shared_label', 'tasks']
