"""
N closed loops at once: :func:`suspension_sim.evaluation.simulate.run` vectorised on a batch axis.

Every member of a batch runs one controller law with the same step, sub-steps and
controller rate, and may differ in its scenario (duration, scoring window), gains, plant
parameters (the actuator's delay, lag and rate limit, the bump stop and tire lift-off
included), sprung-mass schedule, road (another seed, class or speed), sensors and
measurement mode. The loop is that of ``simulate.run``, operation for operation on arrays
of shape ``(N,)``: measure at ``t_k``, read the sensors, compute the force (from the
complementary filter's estimates where a member's law reads them), pass it through the
actuator (a non-finite command becomes the passive 0 N), integrate ``[t_k, t_k + step)``
with RK4 on the road grid with that force held. The quarter car, its integrator, the
actuator, the sensors, the control loop and the law are those of the single run, on
arrays (:class:`suspension_sim.plant.QuarterCar`, :class:`~suspension_sim.plant.Actuator`,
:class:`suspension_sim.sensors.SensorSet`, the controller class configured as a batch by
:meth:`suspension_control.base.Controller.configure_batch`). A member therefore equals the
scalar run with the same settings up to rounding (numpy's ``tanh``, ``exp``, sums): within
1e-9, as the tests check.
``simulate.run`` stays the reference.

Scores are accumulated on the fly over the scoring window (the signals of a long batch
would not fit in memory); ``record=True`` keeps the full signals too, and a tuple of channel
names keeps only those (the whole-run scores of :mod:`.criteria` need three).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from suspension_control.base import PlantContext
from suspension_control.estimators import ControlLoop, load_loop, LoopSettings
from suspension_control.measurement import Measurement
from suspension_control.preview import RoadAhead
from suspension_control.registry import create_controller_batch, load_gains
from suspension_msgs_py.timebase import grid_interval
from suspension_msgs_py.topics import STATE_CHANNELS
from suspension_sim.evaluation.scores import window_mask
from suspension_sim.evaluation.streaming import BasicScores, StepBlocks
from suspension_sim.params import load_plant, MassSchedule, PlantParams
from suspension_sim.plant import Actuator, QuarterCar, SAMPLE_CHANNELS
from suspension_sim.roads import Road, road_table
from suspension_sim.scenario import load_scenario, Scenario
from suspension_sim.sensors import load_sensors, SensorConfig, SensorSet

#: The loop's estimates, recorded beside the state channels as ``simulate`` records them.
ESTIMATES = ('estimated_position', 'estimated_velocity')
#: Every signal a batch can record.
RECORDABLE = STATE_CHANNELS + ('command', 'force') + ESTIMATES


@dataclass(frozen=True)
class Member:
    """
    The settings of one member of a batch; ``None`` takes the default of ``run``.

    ``scenario``: its scenario (default the batch's); ``gains``: the controller's gains
    (default ``controllers.yaml``); ``plant``: plant parameters (default ``plant.yaml``);
    ``mass``: a schedule or its name (default the scenario's, else nominal); ``road``: a
    road (default the scenario's); ``sensors``: a sensor set or its name in
    ``config/sensors`` (default the batch's, else ideal); ``loop``: the controller loop's
    settings, its measurement mode among them (default the batch's, else the ``loop``
    section of ``controllers.yaml``), as ``simulate.run`` takes them.
    """

    scenario: Scenario | None = None
    gains: Mapping[str, Any] | None = None
    plant: PlantParams | None = None
    mass: MassSchedule | str | None = None
    road: Road | None = None
    sensors: SensorConfig | str | None = None
    loop: LoopSettings | None = None


@dataclass
class BatchResult:
    """
    Scores of every member over its scenario's window, arrays of shape ``(N,)``.

    ``scores`` has the keys of :data:`suspension_sim.evaluation.scores.BASIC_SCORES` (SI units);
    ``saturated_steps``, ``rejected_steps``, ``controller_faults`` and ``clipped_steps``
    (a semi-active damper could not give the command) count per member.
    With ``record=True``, ``signals`` maps each state channel of the contract (the truth,
    not the sensors' readings) and ``command``, ``force``, ``estimated_position`` and
    ``estimated_velocity``, as :mod:`~suspension_sim.evaluation.record` names them, to an
    ``(N, steps + 1)`` array. ``vectorised`` is False for a law that cannot run on arrays
    (``Controller.VECTORISED``, the MPC): its members ran one by one in a loop, the plant
    still on arrays.
    """

    scenarios: list[Scenario]
    controller: str
    steps: np.ndarray
    scores: dict[str, np.ndarray]
    saturated_steps: np.ndarray
    rejected_steps: np.ndarray
    controller_faults: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    vectorised: bool = True
    clipped_steps: np.ndarray | None = None


class RoadTables:
    """
    The road of every member on the whole road grid, shared between equal roads.

    ``at(i)`` gives the heights (m) and velocities (m/s), shape ``(N,)`` or a scalar row
    broadcast to all, at grid index ``i``.
    """

    def __init__(self, roads: Sequence[Road], count: int, interval: float) -> None:
        unique: dict[int, int] = {}
        rows = []
        for road in roads:
            if id(road) not in unique:
                unique[id(road)] = len(unique)
                rows.append(road_table(road, count, interval))
        self._heights = np.ascontiguousarray(np.array([r[0] for r in rows]).T)
        self._velocities = np.ascontiguousarray(np.array([r[1] for r in rows]).T)
        index = np.array([unique[id(road)] for road in roads])
        self._members = len(roads)
        self._index = None if np.array_equal(index, np.arange(len(rows))) else index
        self._shared = len(rows) == 1

    def heights_by_member(self) -> np.ndarray:
        """Return the heights (m) of every member on the whole grid, shape ``(count, N)``."""
        if self._index is None and not self._shared:
            return self._heights
        return self._heights[:, self._index if self._index is not None else
                             np.zeros(self._members, dtype=int)]

    def at(self, i: int):
        if self._shared:
            return self._heights[i, 0], self._velocities[i, 0]
        if self._index is None:
            return self._heights[i], self._velocities[i]
        return self._heights[i][self._index], self._velocities[i][self._index]


def _resolve(scenario: Scenario | None, controller: str, members: Sequence[Member],
             plant: PlantParams | None, sensors: SensorConfig | str | None,
             loop: LoopSettings | None):
    """Per-member scenario, gains, plant, mass, road, sensors and loop, with ``run``'s defaults."""
    default_plant = plant or load_plant()
    default_gains = None
    named: dict[str, SensorConfig] = {}  # each sensors file is read once
    out: dict[str, list] = {'scenarios': [], 'gains': [], 'plants': [], 'masses': [],
                            'roads': [], 'sensors': [], 'loops': []}
    for member in members:
        sc = member.scenario or scenario
        if sc is None:
            raise ValueError('a member without a scenario in a batch without one')
        p = member.plant or default_plant
        mass = member.mass if member.mass is not None else sc.mass
        if mass is None or isinstance(mass, str):
            mass = p.mass_schedule(mass)
        if member.gains is None and default_gains is None:
            default_gains = load_gains(controller)
        chosen = member.sensors if member.sensors is not None else sensors
        if chosen is None or isinstance(chosen, str):
            name = chosen or 'ideal'
            if name not in named:
                named[name] = load_sensors(name)
            chosen = named[name]
        out['scenarios'].append(sc)
        out['gains'].append(default_gains if member.gains is None else member.gains)
        out['plants'].append(p)
        out['masses'].append(mass)
        out['roads'].append(member.road or sc.road)
        out['sensors'].append(chosen)
        out['loops'].append(member.loop if member.loop is not None else loop)
    if any(settings is None for settings in out['loops']):
        default_loop = load_loop(out['plants'][0].step)
        out['loops'] = [default_loop if s is None else s for s in out['loops']]
    return out


def _windows(scenarios: Sequence[Scenario], step: float, until_window_end: bool):
    """Each member's last step, and the first and last step index of its scoring window."""
    steps, windows = [], []
    found: dict[tuple, tuple[int, int, int]] = {}  # members mostly share a few timings
    for sc in scenarios:
        timing = (sc.duration, sc.score_start, sc.score_end)
        if timing not in found:
            total = int(round(sc.duration / step))
            inside = np.flatnonzero(window_mask(np.arange(total + 1) * step,
                                                (sc.score_start, sc.score_end)))
            if inside.size == 0:
                raise ValueError(f'scenario {sc.name!r}: no samples in the scoring window')
            found[timing] = (total, int(inside[0]), int(inside[-1]))
        total, first, last = found[timing]
        windows.append((first, last))
        steps.append(last if until_window_end else total)
    return np.array(steps), np.array(windows)


def _measure(plant: QuarterCar, state, held, height, velocity, mass) -> dict[str, np.ndarray]:
    """Return the plant sample of every member (the channels of PlantSample) at one instant."""
    sample = dict(zip(SAMPLE_CHANNELS, plant.measure(state, held, height, velocity, mass)))
    sample['deflection_rate'] = state[1] - state[3]
    return sample


@dataclass
class ClosedLoop:
    """The parts of a batch's loop: plant, actuator, sensors, control loop, law and road."""

    car: QuarterCar
    actuator: Actuator
    sensors: SensorSet
    control: ControlLoop
    law: Any
    road: RoadTables


def run_batch(scenario: Scenario | str | None, controller: str, members: Sequence[Member],
              plant: PlantParams | None = None, record: bool | Sequence[str] = False,
              until_window_end: bool = False,
              progress: Callable[[float], None] | None = None,
              sensors: SensorConfig | str | None = None,
              loop: LoopSettings | None = None) -> BatchResult:
    """
    Run every member in closed loop at once and score it over its scoring window.

    Parameters
    ----------
    scenario : Scenario or str or None
        The scenario of members that give none (duration, window, road and mass).
    controller : str
        A registered controller name; all members run this law with their own gains.
    members : sequence of Member
        The settings of each member (at least one).
    plant : PlantParams, optional
        The plant of members that give none; default ``plant.yaml``.
    record : bool or sequence of str
        Keep every signal as an ``(N, steps + 1)`` array (memory: 17 N (steps + 1) floats),
        or only the signals named (among :data:`RECORDABLE`).
    until_window_end : bool
        Stop each member at the end of its scoring window rather than of its scenario: the
        scores are the same (the loop is causal) for less work.
    progress : callable, optional
        Called with the fraction done, about every 10 % of the run.
    sensors : SensorConfig or str, optional
        The sensors of members that give none, or a name in ``config/sensors``; default
        ideal.
    loop : LoopSettings, optional
        The loop of members that give none; default the ``loop`` section of
        ``controllers.yaml``. Every member needs the same controller rate (a ValueError
        says so otherwise); crossover and measurement mode may differ.

    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if not members:
        raise ValueError('a batch needs at least one member')
    names = _recorded(record)
    setup = _resolve(scenario, controller, members, plant, sensors, loop)
    car = QuarterCar.members(setup['plants'], setup['masses'])
    steps, windows = _windows(setup['scenarios'], car.step_size, until_window_end)
    per_step = 2 * car.substeps
    law = create_controller_batch(controller, setup['gains'],
                                  [PlantContext.of(p) for p in setup['plants']])
    parts = ClosedLoop(
        car, Actuator(setup['plants']), SensorSet(setup['sensors'], car.step_size),
        ControlLoop(law, setup['loops'], car.step_size,
                    keep=any(name in ESTIMATES for name in names)),
        law, RoadTables(setup['roads'], per_step * int(steps.max()) + 1,
                        grid_interval(car.step_size, car.substeps)))
    if parts.control.preview:
        parts.control.road = _road_ahead(parts.road, steps, per_step)
    scores = StepBlocks(BasicScores((len(windows),)), windows, signals=3)
    counts, signals = _loop(parts, steps, scores, names, progress)
    return BatchResult(setup['scenarios'], controller, steps, scores.scores(),
                       counts['saturated'], counts['rejected'], parts.law.faults.copy(),
                       signals, vectorised=parts.law.VECTORISED,
                       clipped_steps=counts['clipped'])


def _recorded(record: bool | Sequence[str]) -> tuple[str, ...]:
    """Return the signal names ``record`` asks for (a ValueError names an unknown one)."""
    if record is True:
        return RECORDABLE
    if not record:
        return ()
    unknown = sorted(set(record) - set(RECORDABLE))
    if unknown:
        raise ValueError(f'cannot record {", ".join(unknown)} (recordable: '
                         f'{", ".join(RECORDABLE)})')
    return tuple(record)


def _road_ahead(road: RoadTables, steps: np.ndarray, per_step: int) -> RoadAhead:
    """
    Return the road ahead of a law with preview: each member's heights at its steps.

    Past a member's own last step its last height is held, as its single run holds it.
    """
    ahead = RoadAhead.of_table(road.heights_by_member(), per_step)
    for member, last in enumerate(steps):
        ahead.heights[last + 1:, member] = ahead.heights[last, member]
    return ahead


def _loop(parts: ClosedLoop, steps: np.ndarray, scores: StepBlocks,
          names: tuple[str, ...], progress):
    """Return the closed loop of ``simulate.run`` on arrays: ``(counts, signals)``."""
    car, actuator, control, road = parts.car, parts.actuator, parts.control, parts.road
    step, n, last = car.step_size, car.size, int(steps.max())
    per_step = 2 * car.substeps
    signals = {name: np.full((n, last + 1), np.nan) for name in names}
    state = (np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
    counts = {name: np.zeros(n, dtype=np.int64) for name in ('saturated', 'rejected', 'clipped')}
    report_every = max(last // 10, 1)
    for k in range(last + 1):
        t = k * step
        first = per_step * k
        height, velocity = road.at(first)
        mass = car.mass(t)
        sample = _measure(car, state, actuator.held, height, velocity, mass)
        if control.due(k):  # else the force of the last update is held, as ControlLoop does
            measured = parts.sensors.measured(sample)
            view = control.view(Measurement.from_fields(measured))
            control.hand_road(k)
            command = parts.law.update(t, control.period, view)
        else:
            parts.sensors.measured(sample)  # the sensors advance at every plant sample
        force = actuator.apply(command, travel_rate=sample['deflection_rate'])
        applied, saturated, rejected = force.applied, force.saturated, force.rejected
        live = k <= steps  # members past their last step keep running, uncounted
        counts['saturated'] += saturated & live
        counts['rejected'] += rejected & live
        if force.clipped is not False:      # only a semi-active damper clips
            counts['clipped'] += force.clipped & live
        scores.add(k, sample['body_acceleration'], sample['deflection'], sample['tire_load'])
        if signals:
            values = dict(sample, road_height=height, road_velocity=velocity,
                          sprung_mass=mass, command=command, force=applied,
                          **dict(zip(ESTIMATES, control.estimates())))
            _keep(signals, k, values, live)
        if k < last:
            grid = [road.at(first + i) for i in range(per_step + 1)]
            state = car.step(state, t, applied, [g[0] for g in grid], [g[1] for g in grid])
        if progress is not None and k % report_every == 0:
            progress(k / max(last, 1))
    return counts, signals


def _keep(signals, k, values, live) -> None:
    """Store sample ``k`` of every recorded signal of the live members."""
    for name, column in signals.items():
        column[:, k] = np.where(live, values[name], np.nan)
