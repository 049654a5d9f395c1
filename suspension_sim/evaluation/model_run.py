"""
The closed loop of any vehicle model, one run or a batch, with a law per corner.

:func:`run_model` runs a model of :mod:`suspension_sim.models` (the half car, or the
quarter car) over a scenario, and :func:`run_model_batch` runs N members with their own
parameters, mass schedules and gains at once on ``(N,)`` arrays, through the same loop.
The loop is that of :func:`suspension_sim.evaluation.simulate.run`: at each sample ``t_k``
the model is measured (the accelerations under the forces held over the previous step),
each corner's law computes its force from its corner's quarter-car measurement
(:mod:`.corners`), each actuator passes its command (delay, saturation at the corner's
limit, non-finite guard: :class:`~suspension_sim.models.actuator.Actuator`), and the
model is integrated over ``[t_k, t_k + step)`` by the one RK4
(:func:`~suspension_sim.models.integrate.rk4_step`) with those forces held.

Road tracks: track ``i`` lies ``offset_i`` (m) behind the first
(:meth:`~suspension_sim.models.base.VehicleModel.track_offsets`, the half car's rear the
wheelbase), so its wheel meets each road point ``offset_i / v`` seconds later at the
scenario's speed ``v`` (:attr:`~suspension_sim.scenario.Scenario.vehicle_speed`): the
road's height at ``t - offset_i / v``. The roads are evaluated on the whole road grid once
(:func:`~suspension_sim.roads.road_table`), the same for a run and a batch.

A vehicle law (:mod:`.vehicle_laws`: one law over every actuator, from the whole sample)
runs in place of the laws per corner: its forces go to the actuators as theirs would.

Sensors are ideal (every corner reads the model's own channels); the quarter car's
``simulate.run`` remains its reference runner (it has the sensor models and switches).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.estimators import LoopSettings
from suspension_control.preview import RoadAhead
from suspension_msgs_py.timebase import grid_interval
from suspension_sim.evaluation.corners import corner_laws, CornerView
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.vehicle_laws import is_vehicle_law, vehicle_loop
from suspension_sim.models.actuator import Actuator
from suspension_sim.models.base import stack_members, VehicleModel
from suspension_sim.models.integrate import rk4_step
from suspension_sim.models.registry import load_model_params, model_class
from suspension_sim.models.tracks import (  # noqa: F401 (the runner's public names)
    DelayedRoad, track_delays, track_road)
from suspension_sim.params import MassSchedule, MemberMasses
from suspension_sim.roads import Road, road_table
from suspension_sim.scenario import load_scenario, Scenario


def command_column(actuator: str) -> str:
    """
    Return the record's column of an actuator's command: ``force_front`` -> ``command_front``.

    The actuator's own name is the column of the force it applied over ``[t, t + step)``;
    the quarter car's (``force``) are ``simulate``'s ``command`` and ``force``.
    """
    if not actuator.startswith('force'):
        raise ValueError(f'actuator {actuator!r}: its name must start with force')
    return 'command' + actuator[len('force'):]


@dataclass(frozen=True)
class ModelMember:
    """
    One member of a batch; ``None`` takes the default of :func:`run_model`.

    ``params``: the model's parameters (default its file in ``config/``); ``mass``: a
    schedule or its name in that file (default the scenario's, else nominal); ``gains``:
    overrides of every corner's gains, or one mapping per corner; ``road`` and ``speed``
    (m/s): the member's own road and speed (a study's road seed, class and speed), default
    the scenario's.
    """

    params: Any = None
    mass: MassSchedule | str | None = None
    gains: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None
    road: Road | None = None
    speed: float | None = None


@dataclass
class ModelBatch:
    """
    The members of a batch: their records' columns as ``(N, steps + 1)`` arrays.

    ``records()`` splits it into one :class:`RunRecord` per member, as :func:`run_model`
    returns for that member alone.
    """

    model: type[VehicleModel]
    scenario: Scenario
    controller: str
    t: np.ndarray
    columns: dict[str, np.ndarray]
    masses: list[MassSchedule]
    params: list
    counts: dict[str, np.ndarray] = field(default_factory=dict)
    meta: list[dict] = field(default_factory=list)

    @property
    def size(self) -> int:
        return len(self.params)

    def records(self) -> list[RunRecord]:
        """Return each member's record."""
        return [_record(self.model, self.scenario, self.controller, self.t,
                        {name: column[i] for name, column in self.columns.items()},
                        self.masses[i], {k: int(v[i]) for k, v in self.counts.items()},
                        self.meta[i]) for i in range(self.size)]


def run_model(model: type[VehicleModel] | str, scenario: Scenario | str,
              controller: str = 'passive', gains=None, params=None,
              mass: MassSchedule | str | None = None, speed: float | None = None,
              loop: LoopSettings | None = None) -> RunRecord:
    """
    Run ``scenario`` in closed loop on ``model`` with one ``controller`` per corner.

    Parameters
    ----------
    model : VehicleModel subclass or str
        The model, or its name (``half_car``).
    scenario : Scenario or str
        A scenario or its name.
    controller : str
        A registered law, each corner running its own instance (:mod:`.corners`); or a
        vehicle law, one over every actuator (:mod:`.vehicle_laws`).
    gains : mapping, or sequence of mappings, optional
        Overrides of every corner's gains, or one mapping per corner.
    params : optional
        The model's parameters; default its file in ``config/``.
    mass : MassSchedule or str, optional
        A sprung-mass schedule or its name in the model's file; default the scenario's,
        else the nominal mass.
    speed : float, optional
        The vehicle's speed (m/s); default the scenario's.
    loop : LoopSettings, optional
        Every corner's loop (rate, measurement mode); default ``controllers.yaml``'s.

    Returns
    -------
    RunRecord
        The model's channels, and per actuator its command and applied force
        (:func:`command_column`), at every sample; counts per actuator.

    """
    return _run(model, scenario, controller, [ModelMember(params, mass, gains)], speed, loop,
                single=True).records()[0]


def run_model_batch(model: type[VehicleModel] | str, scenario: Scenario | str,
                    controller: str, members: Sequence[ModelMember],
                    speed: float | None = None,
                    loop: LoopSettings | None = None) -> ModelBatch:
    """
    Run every member at once on ``(N,)`` arrays; see :func:`run_model` for the arguments.

    The members share the scenario and law, and need the same step and sub-steps; each may
    differ in parameters (and so in its rear track's delay), mass schedule and gains.
    """
    return _run(model, scenario, controller, members, speed, loop, single=False)


def _run(model: type[VehicleModel] | str, scenario: Scenario | str, controller: str,
         members: Sequence[ModelMember], speed: float | None, loop: LoopSettings | None,
         single: bool) -> ModelBatch:
    """Run the members: on floats (``single``, one member) or on ``(N,)`` arrays."""
    model = model_class(model) if isinstance(model, str) else model
    scenario = load_scenario(scenario) if isinstance(scenario, str) else scenario
    if not members:
        raise ValueError('a batch needs at least one member')
    default = None
    params, masses = [], []
    for member in members:
        if member.params is None and default is None:
            default = load_model_params(model.NAME)
        p = default if member.params is None else member.params
        params.append(p)
        masses.append(_mass(p, member.mass if member.mass is not None else scenario.mass))
    if len({(p.step, p.substeps) for p in params}) != 1:
        raise ValueError('every member of a batch needs the same step and substeps')
    speed = scenario.vehicle_speed if speed is None else speed
    speeds = [speed if m.speed is None else m.speed for m in members]
    roads = [scenario.road if m.road is None else m.road for m in members]
    delays = [track_delays(model, p, v) for p, v in zip(params, speeds)]
    step, substeps = params[0].step, params[0].substeps
    steps = int(round(scenario.duration / step))
    per_step = 2 * substeps
    interval = grid_interval(step, substeps)
    tables = _tables(roads, delays, per_step * steps + 1, interval, single)
    corners = [model.corners(p) for p in params]
    vehicle = None
    if is_vehicle_law(controller):  # one law over every actuator, from the whole sample
        vehicle = vehicle_loop(controller, model, params, [m.gains for m in members], delays,
                               loop, batch=not single)
        loops = []
        if vehicle.preview:  # the road ahead of the first track's wheel
            vehicle.road = _road_ahead(tables[0][0], len(params), single, per_step)
    else:
        loops = corner_laws(controller, corners, params, [m.gains for m in members], loop,
                            batch=not single)
    for i, control in enumerate(loops):
        if control.preview:  # the road ahead of the corner's own wheel
            control.road = _road_ahead(tables[i][0], len(params), single, per_step)
    settings = [model.actuator_settings(p) for p in params]
    actuators = [Actuator(s[0] if single else list(s))
                 for s in zip(*settings)]
    size = None if single else len(params)
    loop_parts = _Parts(model, params[0] if single else stack_members(params),
                        masses[0] if single else MemberMasses(masses), tables,
                        [CornerView(model.CHANNELS, c) for c in corners[0]], loops, actuators,
                        step, substeps, vehicle)
    columns, counts = _loop(loop_parts, steps, size)
    meta = [{'model': model.NAME, 'speed': member_speed,
             'track_delays': [float(d) for d in member_delays],
             'corners': [c.name for c in corners[0]]}
            for member_speed, member_delays in zip(speeds, delays)]
    return ModelBatch(model, scenario, controller, np.arange(steps + 1) * step,
                      {name: np.atleast_2d(column) for name, column in columns.items()},
                      masses, params, {k: np.atleast_1d(v) for k, v in counts.items()}, meta)


def _road_ahead(heights, size: int, single: bool, per_step: int) -> RoadAhead:
    """Return a track's road ahead for a law with preview: the track's grid, per member."""
    heights = np.asarray(heights)
    if not single and heights.ndim == 1:
        heights = np.repeat(heights[:, None], size, axis=1)
    return RoadAhead.of_table(heights, per_step)


def _mass(params, mass: MassSchedule | str | None) -> MassSchedule:
    """Return a member's schedule, refusing one outside the model's sprung-mass bounds."""
    schedule = mass if isinstance(mass, MassSchedule) else params.mass_schedule(mass)
    low, high = schedule.extremes
    if low < params.sprung_mass_min or high > params.sprung_mass_max:
        raise ValueError(f'mass schedule {schedule.describe()} outside '
                         f'[{params.sprung_mass_min:g}, {params.sprung_mass_max:g}] kg')
    return schedule


def _tables(roads: Sequence[Road], delays: Sequence[tuple], count: int, interval: float,
            single: bool) -> list[tuple]:
    """
    Return each track's heights (m) and velocities (m/s) on the road grid.

    Lists of floats for one run; for a batch ``(count,)`` arrays where the members share a
    track's road and delay, else ``(count, N)`` arrays. ``roads``: each member's road.
    """
    tables = []
    for track in range(len(delays[0])):
        # Each road object is evaluated once per delay (``roads`` keeps the objects alive).
        rows: dict[tuple[int, float], tuple] = {}
        keys = [(id(road), float(member[track])) for road, member in zip(roads, delays)]
        for road, key in zip(roads, keys):
            if key not in rows:
                rows[key] = road_table(track_road(road, key[1]), count, interval)
        if single:
            heights, velocities = rows[keys[0]]
            tables.append((heights.tolist(), velocities.tolist()))
        elif len(rows) == 1:
            tables.append(next(iter(rows.values())))
        else:
            picked = [rows[key] for key in keys]
            tables.append((np.stack([r[0] for r in picked], axis=1),
                           np.stack([r[1] for r in picked], axis=1)))
    return tables


@dataclass
class _Parts:
    """What the loop runs: the model, its parameters, mass, roads, corners and actuators."""

    model: type[VehicleModel]
    params: Any
    mass: Any
    tables: list
    views: list[CornerView]
    loops: list
    actuators: list[Actuator]
    step: float
    substeps: int
    #: A vehicle law's loop (one law over every actuator), or None: a law per corner.
    vehicle: Any = None


def _loop(parts: _Parts, steps: int, size: int | None) -> tuple[dict, dict]:
    """Return the closed loop's ``(columns, counts)``: ``simulate.run``'s, for any model."""
    model, params, mass, tables = parts.model, parts.params, parts.mass, parts.tables
    step, substeps, per_step = parts.step, parts.substeps, 2 * parts.substeps
    shape = (steps + 1,) if size is None else (size, steps + 1)
    channel_columns = [np.empty(shape) for _ in model.CHANNELS]
    commands = [np.empty(shape) for _ in model.ACTUATORS]
    forces = [np.empty(shape) for _ in model.ACTUATORS]
    counts = {f'{name}_{kind}': 0 if size is None else np.zeros(size, dtype=np.int64)
              for name in model.ACTUATORS
              for kind in ('saturated_steps', 'rejected_steps', 'clipped_steps')}
    state = model.rest() if size is None else tuple(np.zeros(size) for _ in model.STATES)
    held = tuple(actuator.held for actuator in parts.actuators)
    outputs, dynamics = model.outputs, model.dynamics
    corners = list(zip(parts.views, parts.loops or [None] * len(model.ACTUATORS),
                       parts.actuators, model.ACTUATORS, commands, forces))
    vehicle = parts.vehicle
    for k in range(steps + 1):
        t = k * step
        first = per_step * k
        values = outputs(state, held, tuple((h[first], v[first]) for h, v in tables), params,
                         mass(t))
        for column, value in zip(channel_columns, values):
            column[..., k] = value
        applied = []
        vehicle_commands = None if vehicle is None else vehicle.update(k, t, values)
        for i, (view, control, actuator, name, command_column_, force_column) in \
                enumerate(corners):
            command = control.update(k, t, view.measurement(values)) if vehicle is None \
                else vehicle_commands[i]
            result = actuator.apply(command, commit=k < steps,
                                    travel_rate=view.travel_rate(values))
            command_column_[..., k] = result.commanded
            force_column[..., k] = result.applied
            counts[f'{name}_saturated_steps'] += result.saturated
            counts[f'{name}_rejected_steps'] += result.rejected
            counts[f'{name}_clipped_steps'] += result.clipped
            applied.append(result.applied)
        if k < steps:
            held = tuple(applied)
            stages = [tuple((h[i], v[i]) for h, v in tables)
                      for i in range(first, first + per_step + 1)]
            state = rk4_step(dynamics, state, t, step, substeps, held, stages, mass, params)
    columns = dict(zip(model.CHANNELS, channel_columns))
    for name, command, force in zip(model.ACTUATORS, commands, forces):
        columns[command_column(name)] = command
        columns[name] = force
    for name, control in zip(model.ACTUATORS, parts.loops):
        counts[f'{name}_controller_faults'] = control.law.faults
    if vehicle is not None:  # one law's faults, counted once (on the first actuator)
        for i, name in enumerate(model.ACTUATORS):
            counts[f'{name}_controller_faults'] = vehicle.law.faults * (i == 0)
    return columns, counts


def _record(model: type[VehicleModel], scenario: Scenario, controller: str, t: np.ndarray,
            columns: dict, mass: MassSchedule, counts: dict, meta: dict) -> RunRecord:
    """Return one member's :class:`RunRecord`, with its counts summed over the actuators."""
    for kind in ('saturated_steps', 'rejected_steps', 'clipped_steps', 'controller_faults'):
        counts[kind] = sum(counts[f'{name}_{kind}'] for name in model.ACTUATORS)
    return RunRecord(scenario.name, controller, mass.describe(), t, columns,
                     (scenario.score_start, scenario.score_end), 'simulate', counts=counts,
                     meta=dict(meta), model=model.NAME)
