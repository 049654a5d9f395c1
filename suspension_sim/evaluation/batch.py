"""
N closed loops at once: :func:`suspension_sim.evaluation.simulate.run` vectorised on a batch axis.

Every member of a batch runs one controller law with the same step and sub-steps, and may
differ in its scenario (duration, scoring window), gains, plant parameters, sprung-mass
schedule and road (another seed, class or speed). The loop is that of ``simulate.run``,
operation for operation on arrays of shape ``(N,)``: measure at ``t_k``, compute the
force, saturate it (a non-finite command becomes the passive 0 N), integrate
``[t_k, t_k + step)`` with RK4 on the road grid with that force held. A member therefore
equals the scalar run with the same settings up to rounding (``tanh``, ``exp``, sums, the
RBF argument of :mod:`.batch_controllers`): within 1e-9, as the tests check.
``simulate.run`` stays the reference.

Scores are accumulated on the fly over the scoring window (the signals of a long batch
would not fit in memory); ``record=True`` keeps the full signals too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from suspension_control.base import PlantContext
from suspension_control.registry import load_gains
from suspension_msgs_py.timebase import grid_interval
from suspension_msgs_py.topics import STATE_CHANNELS
from suspension_sim.evaluation.batch_controllers import batch_law
from suspension_sim.evaluation.batch_roads import road_table
from suspension_sim.evaluation.scores import window_mask
from suspension_sim.params import load_plant, MassSchedule, PlantParams
from suspension_sim.plant import QuarterCar
from suspension_sim.roads import Road
from suspension_sim.scenario import load_scenario, Scenario

#: The plant parameters that may differ per member (PlantParams field names).
PLANT_ARRAYS = ('unsprung_mass', 'spring_linear', 'spring_cubic', 'damping_extension',
                'damping_compression', 'tire_stiffness', 'tire_damping',
                'friction_suspension_force', 'friction_suspension_scaling',
                'friction_body_force', 'friction_body_scaling', 'actuator_force_limit')


@dataclass(frozen=True)
class Member:
    """
    The settings of one member of a batch; ``None`` takes the default of ``run``.

    ``scenario``: its scenario (default the batch's); ``gains``: the controller's gains
    (default ``controllers.yaml``); ``plant``: plant parameters (default ``plant.yaml``);
    ``mass``: a schedule or its name (default the scenario's, else nominal); ``road``: a
    road (default the scenario's).
    """

    scenario: Scenario | None = None
    gains: Mapping[str, Any] | None = None
    plant: PlantParams | None = None
    mass: MassSchedule | str | None = None
    road: Road | None = None


@dataclass
class BatchResult:
    """
    Scores of every member over its scenario's window, arrays of shape ``(N,)``.

    ``scores`` has the keys of :data:`suspension_sim.evaluation.scores.BASIC_SCORES` (SI units);
    ``saturated_steps``, ``rejected_steps`` and ``controller_faults`` count per member.
    With ``record=True``, ``signals`` maps each state channel of the contract (and
    ``command``, ``force``, as :mod:`~suspension_sim.evaluation.record` names them) to an
    ``(N, steps + 1)`` array.
    """

    scenarios: list[Scenario]
    controller: str
    steps: np.ndarray
    scores: dict[str, np.ndarray]
    saturated_steps: np.ndarray
    rejected_steps: np.ndarray
    controller_faults: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)


def _shared_or_array(values: Sequence[float]):
    """``values[0]`` as a float if every value is equal, else the array of them."""
    first = float(values[0])
    if all(float(v) == first for v in values):
        return first
    return np.array(values, dtype=float)


class BatchPlant:
    """
    The quarter car of :mod:`suspension_sim.plant` with per-member parameters.

    Parameters
    ----------
    params : sequence of PlantParams
        One per member; ``step`` and ``substeps`` must be the same for all.
    masses : sequence of MassSchedule
        One sprung-mass schedule per member (checked against its plant's bounds).

    """

    def __init__(self, params: Sequence[PlantParams], masses: Sequence[MassSchedule]) -> None:
        for p, mass in zip(params, masses):
            QuarterCar(p, mass)  # refuses a schedule outside the plant's mass bounds
        if len({(p.step, p.substeps) for p in params}) != 1:
            raise ValueError('every member of a batch needs the same step and substeps')
        self.step = params[0].step
        self.substeps = params[0].substeps
        # A value all members share stays a float: broadcasting a scalar is cheaper than
        # reading an array, and gives the same products.
        self.p = {name: _shared_or_array([getattr(q, name) for q in params])
                  for name in PLANT_ARRAYS}
        self._constant = all(m.kind == 'constant' for m in masses)
        self._kind = np.array([m.kind for m in masses])
        self._mass = {name: np.array([getattr(m, name) for m in masses])
                      for name in ('mass_start', 'mass_end', 't_start', 't_end')}
        self.size = len(params)

    def mass(self, t: float) -> np.ndarray:
        """Return every member's sprung mass at ``t`` (s) in kg, as a MassSchedule does."""
        m = self._mass
        if self._constant:
            return m['mass_start']
        with np.errstate(all='ignore'):  # a ramp's fraction is only used inside the ramp
            frac = (t - m['t_start']) / (m['t_end'] - m['t_start'])
            ramp = np.where(t <= m['t_start'], m['mass_start'], np.where(
                t >= m['t_end'], m['mass_end'],
                m['mass_start'] + frac * (m['mass_end'] - m['mass_start'])))
        step = np.where(t >= m['t_start'], m['mass_end'], m['mass_start'])
        return np.where(self._kind == 'constant', m['mass_start'],
                        np.where(self._kind == 'step', step, ramp))

    def accelerations(self, x_c, v_c, x_w, v_w, force, height, velocity, mass):
        """``(x_c'', x_w'')`` in m/s^2, :func:`suspension_sim.plant.accelerations` per member."""
        p = self.p
        defl = x_c - x_w
        rate = v_c - v_w
        spring = p['spring_linear'] * defl + p['spring_cubic'] * defl * defl * defl
        damping = np.where(rate > 0.0, p['damping_extension'], p['damping_compression']) * rate
        damping += p['friction_suspension_force'] * np.tanh(
            p['friction_suspension_scaling'] * rate)
        guide = p['friction_body_force'] * np.tanh(p['friction_body_scaling'] * v_c)
        tire = p['tire_stiffness'] * (x_w - height) + p['tire_damping'] * (v_w - velocity)
        # -spring - damping is -(spring + damping) exactly: one sum serves both bodies.
        total = spring + damping
        acc_c = (-total - guide + force) / mass
        acc_w = (total - tire - force) / p['unsprung_mass']
        return acc_c, acc_w

    def tire_load(self, x_w, v_w, height, velocity):
        """Dynamic tire load F_dyn (N), eq. 8."""
        return (self.p['tire_stiffness'] * (x_w - height)
                + self.p['tire_damping'] * (v_w - velocity))

    def step_rk4(self, state, t: float, force, heights, velocities):
        """
        One step from ``t`` (s) with ``substeps`` RK4 sub-steps, :func:`rk4_step` per member.

        ``heights[i]``, ``velocities[i]`` are the road (N,) at the step's i-th grid instant.
        """
        h = self.step / self.substeps
        half = 0.5 * h
        sixth = h / 6.0
        x_c, v_c, x_w, v_w = state
        acc = self.accelerations
        for j in range(self.substeps):
            t0 = t + j * h
            i = 2 * j
            m0, m1, m2 = self.mass(t0), self.mass(t0 + 0.5 * h), self.mass(t0 + h)
            a1c, a1w = acc(x_c, v_c, x_w, v_w, force, heights[i], velocities[i], m0)
            s2 = (x_c + half * v_c, v_c + half * a1c, x_w + half * v_w, v_w + half * a1w)
            a2c, a2w = acc(*s2, force, heights[i + 1], velocities[i + 1], m1)
            s3 = (x_c + half * s2[1], v_c + half * a2c, x_w + half * s2[3], v_w + half * a2w)
            a3c, a3w = acc(*s3, force, heights[i + 1], velocities[i + 1], m1)
            s4 = (x_c + h * s3[1], v_c + h * a3c, x_w + h * s3[3], v_w + h * a3w)
            a4c, a4w = acc(*s4, force, heights[i + 2], velocities[i + 2], m2)
            x_c = x_c + sixth * (v_c + 2.0 * s2[1] + 2.0 * s3[1] + s4[1])
            v_c = v_c + sixth * (a1c + 2.0 * a2c + 2.0 * a3c + a4c)
            x_w = x_w + sixth * (v_w + 2.0 * s2[3] + 2.0 * s3[3] + s4[3])
            v_w = v_w + sixth * (a1w + 2.0 * a2w + 2.0 * a3w + a4w)
        return x_c, v_c, x_w, v_w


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
        self._index = None if np.array_equal(index, np.arange(len(rows))) else index
        self._shared = len(rows) == 1

    def at(self, i: int):
        if self._shared:
            return self._heights[i, 0], self._velocities[i, 0]
        if self._index is None:
            return self._heights[i], self._velocities[i]
        return self._heights[i][self._index], self._velocities[i][self._index]


class ScoreAccumulator:
    """
    The basic scores (:func:`~.scores.basic_scores`) of each member, streamed.

    Sums of squares give the rms values; the deflection's spread is summed about its first
    windowed value (a shift that keeps the variance free of cancellation). ``windows`` are
    each member's first and last step index in its scoring window.
    """

    def __init__(self, windows: np.ndarray) -> None:
        size = windows.shape[0]
        self.first, self.last = windows[:, 0], windows[:, 1]
        self.shared = bool((self.first == self.first[0]).all()
                           and (self.last == self.last[0]).all())
        self.count = np.zeros(size)
        self.acc_sq = np.zeros(size)
        self.acc_max = np.full(size, -np.inf)
        self.acc_min = np.full(size, np.inf)
        self.defl_abs = np.zeros(size)
        self.defl_shift = np.zeros(size)
        self.defl_sum = np.zeros(size)
        self.defl_sq = np.zeros(size)
        self.fdyn_abs = np.zeros(size)
        self.fdyn_sq = np.zeros(size)

    def add(self, k: int, acc: np.ndarray, defl: np.ndarray, fdyn: np.ndarray) -> None:
        """Add sample ``k`` of the members whose window holds it."""
        if self.shared:
            if not self.first[0] <= k <= self.last[0]:
                return
            inside = None
            if k == self.first[0]:
                self.defl_shift = defl.copy()
        else:
            inside = (self.first <= k) & (k <= self.last)
            if not inside.any():
                return
            self.defl_shift = np.where(self.first == k, defl, self.defl_shift)
        shifted = defl - self.defl_shift
        values = {'count': 1.0, 'acc_sq': acc * acc, 'defl_sum': shifted,
                  'defl_sq': shifted * shifted, 'fdyn_sq': fdyn * fdyn}
        extremes = {'acc_max': (np.maximum, acc), 'acc_min': (np.minimum, acc),
                    'defl_abs': (np.maximum, np.abs(defl)),
                    'fdyn_abs': (np.maximum, np.abs(fdyn))}
        for name, value in values.items():
            total = getattr(self, name)
            total += value if inside is None else np.where(inside, value, 0.0)
        for name, (combine, value) in extremes.items():
            # np.maximum propagates NaN, as np.max does in basic_scores.
            new = combine(getattr(self, name), value)
            setattr(self, name, new if inside is None else
                    np.where(inside, new, getattr(self, name)))

    def scores(self) -> dict[str, np.ndarray]:
        n = self.count
        if not (n > 0).all():
            raise ValueError('no samples in the scoring window')
        mean = self.defl_sum / n
        return {
            'acc_max': self.acc_max, 'acc_min': self.acc_min,
            'acc_rms': np.sqrt(self.acc_sq / n),
            'defl_max': self.defl_abs,
            'defl_std': np.sqrt(np.maximum(self.defl_sq / n - mean * mean, 0.0)),
            'fdyn_max': self.fdyn_abs, 'fdyn_rms': np.sqrt(self.fdyn_sq / n),
        }


def _resolve(scenario: Scenario | None, controller: str, members: Sequence[Member],
             plant: PlantParams | None):
    """Per-member scenario, gains, plant, mass schedule and road, with ``run``'s defaults."""
    default_plant = plant or load_plant()
    default_gains = None
    out: dict[str, list] = {'scenarios': [], 'gains': [], 'plants': [], 'masses': [],
                            'roads': []}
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
        out['scenarios'].append(sc)
        out['gains'].append(default_gains if member.gains is None else member.gains)
        out['plants'].append(p)
        out['masses'].append(mass)
        out['roads'].append(member.road or sc.road)
    return out


def _windows(scenarios: Sequence[Scenario], step: float, until_window_end: bool):
    """Each member's last step, and the first and last step index of its scoring window."""
    steps, windows = [], []
    for sc in scenarios:
        total = int(round(sc.duration / step))
        inside = np.flatnonzero(window_mask(np.arange(total + 1) * step,
                                            (sc.score_start, sc.score_end)))
        if inside.size == 0:
            raise ValueError(f'scenario {sc.name!r}: no samples in the scoring window')
        windows.append((int(inside[0]), int(inside[-1])))
        steps.append(int(inside[-1]) if until_window_end else total)
    return np.array(steps), np.array(windows)


def _measure(plant: BatchPlant, state, held, height, velocity, mass) -> dict[str, np.ndarray]:
    """Return the plant sample of every member (the channels of PlantSample) at one instant."""
    x_c, v_c, x_w, v_w = state
    acc_c, acc_w = plant.accelerations(x_c, v_c, x_w, v_w, held, height, velocity, mass)
    return {'body_position': x_c, 'body_velocity': v_c, 'body_acceleration': acc_c,
            'wheel_position': x_w, 'wheel_velocity': v_w, 'wheel_acceleration': acc_w,
            'deflection': x_c - x_w, 'deflection_rate': v_c - v_w,
            'tire_load': plant.tire_load(x_w, v_w, height, velocity),
            'applied_force': held}


def _actuate(command: np.ndarray, limit):
    """:func:`suspension_sim.plant.actuate` per member: ``(applied, saturated, rejected)``."""
    with np.errstate(invalid='ignore'):
        rejected = ~np.isfinite(command)
        applied = np.minimum(np.maximum(command, -limit), limit)
        saturated = (command > limit) | (command < -limit)
        if rejected.any():
            applied = np.where(rejected, 0.0, applied)
    return applied, saturated, rejected


#: Plant options the batched loop does not model yet, with the value that turns each off.
UNMODELLED = {'actuator_bandwidth': 0.0, 'actuator_rate_limit': 0.0, 'actuator_delay': 0,
              'bump_stop': False, 'tire_liftoff': False}


def _refuse_unmodelled(params: PlantParams) -> None:
    """Refuse a plant option the batch would silently ignore (it would not equal simulate)."""
    on = [name for name, off in UNMODELLED.items() if getattr(params, name) != off]
    if on:
        raise ValueError(f'the batched simulator does not model {", ".join(on)} yet: use '
                         f'simulate for such a plant')


def run_batch(scenario: Scenario | str | None, controller: str, members: Sequence[Member],
              plant: PlantParams | None = None, record: bool = False,
              until_window_end: bool = False,
              progress: Callable[[float], None] | None = None) -> BatchResult:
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
    record : bool
        Keep every signal as an ``(N, steps + 1)`` array (memory: 15 N (steps + 1) floats).
    until_window_end : bool
        Stop each member at the end of its scoring window rather than of its scenario: the
        scores are the same (the loop is causal) for less work.
    progress : callable, optional
        Called with the fraction done, about every 10 % of the run.

    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if not members:
        raise ValueError('a batch needs at least one member')
    setup = _resolve(scenario, controller, members, plant)
    for params in setup['plants']:
        _refuse_unmodelled(params)
    car = BatchPlant(setup['plants'], setup['masses'])
    law = batch_law(controller, setup['gains'], [PlantContext.of(p) for p in setup['plants']])
    steps, windows = _windows(setup['scenarios'], car.step, until_window_end)
    per_step = 2 * car.substeps
    road = RoadTables(setup['roads'], per_step * int(steps.max()) + 1,
                      grid_interval(car.step, car.substeps))
    scores = ScoreAccumulator(windows)
    counts, signals = _loop(car, law, road, steps, scores, record, progress)
    return BatchResult(setup['scenarios'], controller, steps, scores.scores(),
                       counts['saturated'], counts['rejected'], law.faults.copy(), signals)


def _loop(car: BatchPlant, law, road: RoadTables, steps: np.ndarray,
          scores: ScoreAccumulator, record: bool, progress):
    """Return the closed loop of ``simulate.run`` on arrays: ``(counts, signals)``."""
    step, n, last = car.step, car.size, int(steps.max())
    per_step = 2 * car.substeps
    names = STATE_CHANNELS + ('command', 'force')
    signals = {name: np.full((n, last + 1), np.nan) for name in names} if record else {}
    state = (np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
    held = np.zeros(n)
    limit = car.p['actuator_force_limit']
    counts = {'saturated': np.zeros(n, dtype=np.int64), 'rejected': np.zeros(n, dtype=np.int64)}
    report_every = max(last // 10, 1)
    for k in range(last + 1):
        t = k * step
        first = per_step * k
        height, velocity = road.at(first)
        sample = _measure(car, state, held, height, velocity, car.mass(t))
        command = law.update(t, step, sample)
        applied, saturated, rejected = _actuate(command, limit)
        live = k <= steps  # members past their last step keep running, uncounted
        counts['saturated'] += saturated & live
        counts['rejected'] += rejected & live
        scores.add(k, sample['body_acceleration'], sample['deflection'], sample['tire_load'])
        if record:
            _keep(signals, k, sample, height, velocity, car.mass(t), command, applied, live)
        if k < last:
            grid = [road.at(first + i) for i in range(per_step + 1)]
            state = car.step_rk4(state, t, applied, [g[0] for g in grid],
                                 [g[1] for g in grid])
            held = applied
        if progress is not None and k % report_every == 0:
            progress(k / max(last, 1))
    return counts, signals


def _keep(signals, k, sample, height, velocity, mass, command, applied, live) -> None:
    """Store sample ``k`` of every signal of the live members (``record=True``)."""
    values = dict(sample, road_height=height, road_velocity=velocity, sprung_mass=mass,
                  command=command, force=applied)
    for name, column in signals.items():
        column[:, k] = np.where(live, values[name], np.nan)
