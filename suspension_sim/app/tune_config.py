"""``config/tune.yaml``: the roads, budget, swarm and search box of ``suspension tune``."""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path

from suspension_control.base import GainSpec
from suspension_control.registry import controller_class, controller_names
from suspension_msgs_py.config import config_dir, ConfigError, Fields, load_yaml
from suspension_sim.evaluation.objective import TIRE_CHECKS
from suspension_sim.scenario import scenario_names

SCALES = ('log', 'linear')


@dataclass(frozen=True)
class GainRange:
    """One searched gain: ``[low, high]`` in the gain's unit, searched on ``scale``."""

    name: str
    low: float
    high: float
    scale: str

    def value(self, u: float) -> float:
        """Return the gain at ``u`` in [0, 1] (0 is ``low``, 1 is ``high``)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.scale == 'log':
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def position(self, value: float) -> float:
        """Return the inverse of :meth:`value`, clipped into [0, 1]."""
        value = min(max(float(value), self.low), self.high)
        if self.scale == 'log':
            return (math.log(value) - math.log(self.low)) / (math.log(self.high)
                                                             - math.log(self.low))
        return (value - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class TuneConfig:
    """The validated content of ``tune.yaml`` (see the file for each field's meaning)."""

    roads: tuple[str, ...]
    road_weights: tuple[float, ...]
    budget: int
    population: int
    seed: int
    penalty: float
    tire_check: str
    failure_value: float
    pso: dict
    space: dict[str, tuple[GainRange, ...]]
    source: str = ''


def _gain_range(fields: Fields, controller: str, name: str) -> GainRange:
    specs: dict[str, GainSpec] = {s.name: s for s in controller_class(controller).GAINS}
    value = fields.raw(name)
    if name not in specs or specs[name].kind != 'float':
        floats = [s.name for s in specs.values() if s.kind == 'float']
        raise fields.fail(name, f'not a numeric gain of {controller} (numeric gains: '
                                f'{", ".join(floats) or "none"})')
    if (not isinstance(value, list) or len(value) != 3 or value[2] not in SCALES
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value[:2])):
        raise fields.fail(name, 'expected [low, high, log|linear]', value)
    low, high = float(value[0]), float(value[1])
    if not low < high:
        raise fields.fail(name, 'low must be below high', value)
    if value[2] == 'log' and low <= 0.0:
        raise fields.fail(name, 'a log scale needs low > 0', value)
    spec = specs[name]
    for bound in (low, high):
        try:
            spec.check(bound)
        except ValueError as exc:
            raise fields.fail(name, f"outside the gain's range: {exc}", value) from None
    return GainRange(name, low, high, value[2])


def _roads(fields: Fields) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """Return the roads and their weights of ``fields`` (the main settings or ``quick``)."""
    roads = fields.raw('roads')
    known = scenario_names()
    if (not isinstance(roads, list) or not roads
            or not all(isinstance(r, str) and r in known for r in roads)):
        raise fields.fail('roads', f'expected a list of scenario names ({", ".join(known)})',
                          roads)
    weights = fields.raw('road_weights')
    if (not isinstance(weights, list) or len(weights) != len(roads)
            or not all(isinstance(w, (int, float)) and not isinstance(w, bool)
                       and math.isfinite(w) and w >= 0 for w in weights)
            or not sum(weights) > 0):
        raise fields.fail('road_weights', f'expected {len(roads)} non-negative numbers, '
                                          'not all zero', weights)
    return tuple(roads), tuple(float(w) for w in weights)


def _effort(fields: Fields) -> tuple[int, int]:
    """Return the budget and population of ``fields`` (the main settings or ``quick``)."""
    return (fields.integer('budget', minimum=1, maximum=10_000_000),
            fields.integer('population', minimum=4, maximum=100000))


def parse_tune(fields: Fields, quick: bool = False) -> TuneConfig:
    """
    Build :class:`TuneConfig` from the fields of a tune file (refusing bad values).

    ``quick``: with the roads, budget and swarm size of the file's ``quick`` section (the
    experiment's ``--quick``); both sections are checked either way.
    """
    roads, weights = _roads(fields)
    budget, population = _effort(fields)
    quick_fields = fields.section('quick')
    short = (*_roads(quick_fields), *_effort(quick_fields))
    quick_fields.reject_unknown()
    if quick:
        roads, weights, budget, population = short
    pso_fields = fields.section('pso')
    pso = {'w': pso_fields.number('w', nonnegative=True, maximum=10.0),
           'c1': pso_fields.number('c1', nonnegative=True, maximum=10.0),
           'c2': pso_fields.number('c2', nonnegative=True, maximum=10.0),
           'adaptive': pso_fields.boolean('adaptive')}
    pso_fields.reject_unknown()
    space_fields = fields.section('space')
    space = {}
    for controller in controller_names():
        section = space_fields.section(controller, {})
        space[controller] = tuple(_gain_range(section, controller, name)
                                  for name in section.keys())
        section.reject_unknown()
    space_fields.reject_unknown()
    config = TuneConfig(
        roads, weights, budget, population,
        fields.integer('seed', minimum=0, maximum=2**32 - 1),
        fields.number('penalty', nonnegative=True),
        fields.string('tire_check', choices=TIRE_CHECKS),
        fields.number('failure_value', positive=True), pso, space, fields.source)
    fields.reject_unknown()
    return config


def load_tune(path: str | os.PathLike | None = None, quick: bool = False) -> TuneConfig:
    """Load ``tune.yaml`` (default: the one in :func:`config_dir`); ``quick``: its short tune."""
    path = Path(path) if path is not None else config_dir() / 'tune.yaml'
    return parse_tune(load_yaml(path), quick)


__all__ = ['ConfigError', 'GainRange', 'TuneConfig', 'load_tune', 'parse_tune']
