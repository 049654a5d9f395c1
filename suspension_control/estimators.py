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
period).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path

from suspension_control.base import Controller
from suspension_control.measurement import Measurement
from suspension_control.registry import CONTROLLERS
from suspension_msgs_py.config import config_dir, ConfigError, load_yaml
from suspension_msgs_py.topics import PASSIVE_FORCE

MODES = ('ideal', 'estimated')


class ComplementaryFilter:
    """
    Body position (m) and velocity (m/s) from acceleration (m/s^2) and deflection (m).

    Parameters
    ----------
    crossover : float
        f_c (Hz) between the integrated acceleration and the deflection.
    step : float
        Update period h (s).

    """

    def __init__(self, crossover: float, step: float) -> None:
        omega = 2.0 * math.pi * crossover
        self.k0 = omega ** 3
        self.k1 = 3.0 * omega * omega
        self.k2 = 3.0 * omega
        self.step = step
        self.position = 0.0
        self.velocity = 0.0
        self.bias = 0.0

    def update(self, acceleration: float, deflection: float) -> tuple[float, float]:
        """Advance one period with this sample's readings; the new ``(x_hat, x_hat')``."""
        innovation = deflection - self.position
        h = self.step
        self.position += h * (self.velocity + self.k2 * innovation)
        self.velocity += h * (acceleration - self.bias + self.k1 * innovation)
        self.bias -= h * self.k0 * innovation
        return self.position, self.velocity


@dataclass(frozen=True)
class LoopSettings:
    """
    The ``loop`` section of ``controllers.yaml``.

    ``divider``: plant samples per controller update (1: the plant's rate); ``crossover``:
    the complementary filter's f_c (Hz); ``measurement``: controller name -> mode.
    """

    divider: int = 1
    crossover: float = 0.3
    measurement: dict = field(default_factory=dict, compare=False, hash=False)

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
    loop.reject_unknown()
    return LoopSettings(divider, crossover, measurement)


def loop_settings(divider: int = 1, crossover: float = LoopSettings.crossover,
                  measurement: dict | None = None) -> LoopSettings:
    """Build settings from values (a node's parameters, a test), checked as the file's are."""
    if divider < 1:
        raise ConfigError(f'loop.rate: the divider must be >= 1 (got {divider!r})')
    if not crossover > 0.0:
        raise ConfigError(f'loop.crossover: must be positive (got {crossover!r})')
    for name, mode in (measurement or {}).items():
        if mode not in MODES:
            raise ConfigError(f'loop.measurement.{name}: one of {", ".join(MODES)} '
                              f'(got {mode!r})')
    return LoopSettings(divider, crossover, dict(measurement or {}))


class ControlLoop:
    """
    A law with its measurement mode and rate, updated at every plant sample.

    Parameters
    ----------
    law : Controller
        The active, configured law.
    settings : LoopSettings
        Rate, crossover and measurement modes.
    step : float
        The plant's sample period (s).

    """

    def __init__(self, law: Controller, settings: LoopSettings, step: float) -> None:
        self.law = law
        self.settings = settings
        self.period = settings.divider * step
        self.mode = settings.mode(law.NAME)
        self.filter = ComplementaryFilter(settings.crossover, self.period)
        self.force = PASSIVE_FORCE
        self.last_deflection: float | None = None

    def switch(self, law: Controller) -> None:
        """Run ``law`` from the next update on, in its own measurement mode."""
        self.law = law
        self.mode = self.settings.mode(law.NAME)

    def update(self, k: int, t: float, measurement: Measurement) -> float:
        """Return the force (N) for plant sample ``k`` at ``t`` (s), new every divider samples."""
        if k % self.settings.divider:
            return self.force
        self.force = self.law.update(t, self.period, self.view(measurement))
        return self.force

    def view(self, m: Measurement) -> Measurement:
        """
        Return what the law reads: ``m``, with the estimates for the truth when estimated.

        The filter runs at every update in both modes, so a switch finds it settled.
        """
        if not m.is_finite():
            return m    # the law reports the fault; the filter keeps its state
        position, velocity = self.filter.update(m.body_acceleration, m.deflection)
        previous = m.deflection if self.last_deflection is None else self.last_deflection
        self.last_deflection = m.deflection
        if self.mode != 'estimated':
            return m
        rate = (m.deflection - previous) / self.period
        return replace(m, body_position=position, body_velocity=velocity,
                       wheel_position=position - m.deflection,
                       wheel_velocity=velocity - rate, deflection_rate=rate)
