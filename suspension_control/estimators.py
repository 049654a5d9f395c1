"""
Body position and velocity from the car's sensors, and the loop a controller runs in.

No car measures its absolute body position. :class:`ComplementaryFilter` estimates it from
the body accelerometer and the suspension deflection sensor: the acceleration integrated
twice above the crossover, the deflection below it, and the accelerometer's bias learnt
from their difference. As an observer with the innovation ``e = d - x_hat`` and a triple
pole at ``-omega_c`` (``omega_c = 2 pi f_c``)::

    x_hat' = v_hat + k2 e,   v_hat' = a - b_hat + k1 e,   b_hat' = -k0 e
    k2 = 3 omega_c,   k1 = 3 omega_c^2,   k0 = omega_c^3

so ``x_hat = H(s) x_c + (1 - H(s)) d`` with ``H = s^3 / (s + omega_c)^3``: the estimate is
the body position at high frequency and the deflection (body relative to wheel) at low
frequency, where the absolute position cannot be observed. Its error is ``-(1 - H(s)) x_w``
(the low-passed wheel position) plus the sensor errors; a constant accelerometer bias is
estimated (``b_hat -> b``) and leaves no error at rest. Integrated by explicit Euler at
the loop's period.

:class:`ControlLoop` is what ``simulate`` and the controller node run at every plant
sample: the law, its measurement mode (``ideal``: the plant's true position and velocity;
``estimated``: the filter's) and its rate (one update every ``divider`` samples, the force
held in between; the law's step, and so the time-delay estimate's delay L, is the loop
period). ``loop.estimator: kalman`` gives the laws of the estimated mode the Kalman
filter's velocities instead (:mod:`suspension_control.kalman`, its default design on the
law's plant at the loop period): the body and wheel velocities and the deflection rate
from the car's model, the accelerometer, the travel sensor and the applied force. The
position stays the complementary filter's, which runs beside it: from these sensors the
absolute body position is not observable (the Kalman filter has no position state), and
the deflection is what anchors it below the crossover.

Both serve a batch too: given one crossover (one :class:`LoopSettings`) per member, the
filter's gains and state and the loop's modes are ``(N,)`` arrays, and member ``i`` is the
single run with its settings, operation for operation (:mod:`suspension_msgs_py.arrayops`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np
from suspension_control.base import Controller
from suspension_control.kalman import KalmanDesign, KalmanFilter
from suspension_control.linear_design import LinearQuarterCar
from suspension_control.measurement import Measurement
from suspension_control.registry import CONTROLLERS
from suspension_msgs_py.arrayops import ARRAY, per_member, SCALAR
from suspension_msgs_py.config import config_dir, ConfigError, load_yaml
from suspension_msgs_py.topics import PASSIVE_FORCE

MODES = ('ideal', 'estimated')
#: The velocity estimators of the estimated mode.
ESTIMATORS = ('complementary', 'kalman')


class ComplementaryFilter:
    """
    Body position (m) and velocity (m/s) from acceleration (m/s^2) and deflection (m).

    Parameters
    ----------
    crossover : float or sequence of float
        f_c (Hz) between the integrated acceleration and the deflection; one per member of
        a batch: the gains and the state are then ``(N,)`` arrays (or floats all share).
    step : float
        Update period h (s).

    """

    def __init__(self, crossover: float | Sequence[float], step: float) -> None:
        batch = not isinstance(crossover, (int, float))
        crossovers = list(crossover) if batch else [crossover]
        ops = ARRAY if batch else SCALAR
        gains = [self.gains(c) for c in crossovers]
        self.k0 = per_member([g[0] for g in gains], ops)
        self.k1 = per_member([g[1] for g in gains], ops)
        self.k2 = per_member([g[2] for g in gains], ops)
        self.ops = ops
        self.step = step
        self.position = 0.0
        self.velocity = 0.0
        self.bias = 0.0

    @staticmethod
    def gains(crossover: float) -> tuple[float, float, float]:
        """Return ``(k0, k1, k2)`` of the triple pole at ``-2 pi crossover``."""
        omega = 2.0 * math.pi * crossover
        return omega ** 3, 3.0 * omega * omega, 3.0 * omega

    def update(self, acceleration, deflection, ok=True) -> tuple:
        """
        Advance one period with this sample's readings; the new ``(x_hat, x_hat')``.

        In a batch, only the members where ``ok`` advance; the others keep their state.
        """
        innovation = deflection - self.position
        h = self.step
        position = self.position + h * (self.velocity + self.k2 * innovation)
        velocity = self.velocity + h * (acceleration - self.bias + self.k1 * innovation)
        bias = self.bias - h * self.k0 * innovation
        if ok is True or self.ops.all(ok):
            self.position, self.velocity, self.bias = position, velocity, bias
        else:
            where = self.ops.where
            self.position = where(ok, position, self.position)
            self.velocity = where(ok, velocity, self.velocity)
            self.bias = where(ok, bias, self.bias)
        return self.position, self.velocity


@dataclass(frozen=True)
class LoopSettings:
    """
    The ``loop`` section of ``controllers.yaml``.

    ``divider``: plant samples per controller update (1: the plant's rate); ``crossover``:
    the complementary filter's f_c (Hz); ``measurement``: controller name -> mode;
    ``estimator``: the velocities of the estimated mode, ``complementary`` or ``kalman``.
    """

    divider: int = 1
    crossover: float = 0.3
    measurement: dict = field(default_factory=dict, compare=False, hash=False)
    estimator: str = 'complementary'

    def mode(self, controller: str) -> str:
        return self.measurement.get(controller, 'ideal')


def load_loop(step: float, path: str | os.PathLike | None = None) -> LoopSettings:
    """
    Read the ``loop`` section of ``controllers.yaml`` for a plant of period ``step`` (s).

    Absent: the paper's loop (every sample, ideal measurement).
    """
    path = Path(path) if path is not None else config_dir() / 'controllers.yaml'
    fields = load_yaml(path)
    if not fields.has('loop'):
        return LoopSettings()
    loop = fields.section('loop')
    rate = loop.number('rate', 1.0 / step, positive=True)
    divider = round(1.0 / (rate * step))
    if divider < 1 or abs(divider * rate * step - 1.0) > 1e-9:
        raise loop.fail('rate', f'must divide the plant rate {1.0 / step:g} Hz', rate)
    crossover = loop.number('crossover', LoopSettings.crossover, positive=True,
                            maximum=0.1 / (divider * step))
    modes = loop.section('measurement', {})
    for name in modes.keys():
        if name not in CONTROLLERS:
            raise modes.fail(name, f'unknown controller (valid: {", ".join(CONTROLLERS)})')
    measurement = {name: modes.string(name, choices=MODES) for name in modes.keys()}
    estimator = loop.string('estimator', LoopSettings.estimator, choices=ESTIMATORS)
    loop.reject_unknown()
    return LoopSettings(divider, crossover, measurement, estimator)


def loop_settings(divider: int = 1, crossover: float = LoopSettings.crossover,
                  measurement: dict | None = None,
                  estimator: str = LoopSettings.estimator) -> LoopSettings:
    """Build settings from values (a node's parameters, a test), checked as the file's are."""
    if divider < 1:
        raise ConfigError(f'loop.rate: the divider must be >= 1 (got {divider!r})')
    if not crossover > 0.0:
        raise ConfigError(f'loop.crossover: must be positive (got {crossover!r})')
    for name, mode in (measurement or {}).items():
        if mode not in MODES:
            raise ConfigError(f'loop.measurement.{name}: one of {", ".join(MODES)} '
                              f'(got {mode!r})')
    if estimator not in ESTIMATORS:
        raise ConfigError(f'loop.estimator: one of {", ".join(ESTIMATORS)} '
                          f'(got {estimator!r})')
    return LoopSettings(divider, crossover, dict(measurement or {}), estimator)


class ControlLoop:
    """
    A law with its measurement mode and rate, updated at every plant sample.

    Parameters
    ----------
    law : Controller
        The active, configured law (for a batch: the law of every member).
    settings : LoopSettings or sequence of LoopSettings
        Rate, crossover and measurement modes; one per member of a batch, which then reads
        measurements of ``(N,)`` arrays. All members need the same rate (the law updates
        them at once).
    step : float
        The plant's sample period (s).
    keep : bool
        Run the filter in the ideal mode too (a switch finds it settled; its estimates are
        recorded); a batch passes False to skip it when no member reads it.

    """

    def __init__(self, law: Controller, settings: LoopSettings | Sequence[LoopSettings],
                 step: float, keep: bool = True) -> None:
        batch = not isinstance(settings, LoopSettings)
        members = list(settings) if batch else [settings]
        dividers = sorted({s.divider for s in members})
        if len(dividers) != 1:
            raise ValueError(f'every member of a batch needs the same controller rate: '
                             f'loop dividers {dividers} cannot share one batched law')
        self.ops = ARRAY if batch else SCALAR
        self.settings = settings
        self.members = members
        self.divider = dividers[0]
        self.period = self.divider * step
        self.filter = ComplementaryFilter(
            [s.crossover for s in members] if batch else settings.crossover, self.period)
        self.kalman_members = per_member([s.estimator == 'kalman' for s in members], self.ops)
        self.kalman = self._kalman(law) if self.ops.any(self.kalman_members) else None
        self.keep = keep
        self.force = PASSIVE_FORCE
        self.last_deflection = 0.0
        self.seen = False   # last_deflection holds a reading
        #: The road ahead (a :class:`~suspension_control.preview.RoadAhead`) for laws with
        #: preview; the runner sets it.
        self.road = None
        self.switch(law)

    def _kalman(self, law: Controller) -> KalmanFilter:
        """Return the Kalman filter of every member, designed on its plant at the loop period."""
        contexts = law.member_contexts if self.ops.batch else [law.context]
        designs: dict = {}
        for context in contexts:
            if context not in designs:
                designs[context] = KalmanDesign().matrices(
                    LinearQuarterCar.of_context(context), self.period)
        columns = [per_member([designs[c][i] for c in contexts], self.ops)
                   for i in range(len(designs[contexts[0]]))]
        return KalmanFilter(columns, self.ops)

    def estimates(self) -> tuple:
        """Return the body position (m) and velocity (m/s) the estimated mode reads now."""
        if self.kalman is None:
            return self.filter.position, self.filter.velocity
        return self.filter.position, self.ops.where(self.kalman_members,
                                                    self.kalman.state[1], self.filter.velocity)

    def switch(self, law: Controller) -> None:
        """Run ``law`` from the next update on, in its own measurement mode."""
        self.law = law
        self.estimated = per_member([s.mode(law.NAME) == 'estimated' for s in self.members],
                                    self.ops)
        self.estimate_some = self.ops.any(self.estimated)
        self.estimate_all = self.ops.all(self.estimated)
        self.running = self.keep or self.estimate_some
        self.preview = law.preview_steps()

    def due(self, k: int) -> bool:
        """Tell whether plant sample ``k`` updates the law (else the force is held)."""
        return k % self.divider == 0

    def update(self, k: int, t: float, measurement: Measurement):
        """Return the force (N) for plant sample ``k`` at ``t`` (s), new every divider samples."""
        if not self.due(k):
            return self.force
        self.hand_road(k)
        self.force = self.law.update(t, self.period, self.view(measurement))
        return self.force

    def hand_road(self, k: int) -> None:
        """Give a law with preview the road ahead of plant sample ``k`` (before its update)."""
        if self.preview:
            if self.road is None:
                raise RuntimeError(f'controller {self.law.NAME!r} reads the road ahead, and '
                                   'its runner gives none')
            self.law.road_ahead = self.road.ahead(k, self.preview)

    def view(self, m: Measurement) -> Measurement:
        """
        Return what the law reads: ``m``, with the estimates for the truth when estimated.

        The filter runs at every update in both modes, so a switch finds it settled. A
        member whose measurement is not finite reads it unchanged (its law reports the
        fault) and its filter keeps its state.
        """
        if not self.ops.batch:
            return self._view(m)
        with np.errstate(invalid='ignore', over='ignore'):
            return self._view(m)

    def _view(self, m: Measurement) -> Measurement:
        if not self.running:
            # Neither estimated nor kept: the law reads the measurement as it is, and checks
            # it itself (a second sum of the fields here would be spent on nothing).
            return m
        ops = self.ops
        ok = m.is_finite()
        # True: every member's measurement is finite (the batch skips its per-member paths).
        every = True if ops.all(ok) else ok
        if not (every is True or ops.any(ok)):
            return m
        position, velocity = self.filter.update(m.body_acceleration, m.deflection, every)
        if self.kalman is not None:
            self.kalman.update(m.body_acceleration, m.deflection, m.applied_force, every)
        previous = self.last_deflection if self.seen is True else \
            ops.where(self.seen, self.last_deflection, m.deflection)
        if every is True:
            self.last_deflection, self.seen = m.deflection, True
            use, use_some, use_all = self.estimated, self.estimate_some, self.estimate_all
        else:
            self.last_deflection = ops.where(ok, m.deflection, self.last_deflection)
            self.seen = self.seen | ok
            use = self.estimated & ok
            use_some, use_all = ops.any(use), ops.all(use)
        if not use_some:
            return m
        rate = (m.deflection - previous) / self.period
        wheel_velocity = velocity - rate
        if self.kalman is not None:
            state, where, kalman = self.kalman.state, ops.where, self.kalman_members
            velocity = where(kalman, state[1], velocity)
            wheel_velocity = where(kalman, state[3], wheel_velocity)
            rate = where(kalman, state[1] - state[3], rate)
        estimates = {'body_position': position, 'body_velocity': velocity,
                     'wheel_position': position - m.deflection,
                     'wheel_velocity': wheel_velocity, 'deflection_rate': rate}
        if not use_all:
            estimates = {name: ops.where(use, value, getattr(m, name))
                         for name, value in estimates.items()}
        return replace(m, **estimates)
