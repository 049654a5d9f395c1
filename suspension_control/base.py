"""
The controller interface, modelled on ros2_control's ``controller_interface``.

A controller is configured once with validated gains, activated with the force acting at
that moment (so that a switch mid-run is bumpless), then updated once per sample with
``update(t, dt, measurement) -> force``. ``diagnostics()`` exposes its internal state.

Gains are described by :class:`GainSpec` entries (type, description, range): the same
table validates a configuration file, declares the ROS parameters of the controller node
and refuses a bad value set at run time.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

from suspension_control.measurement import Measurement
from suspension_msgs_py.config import (check_boolean, check_integer, check_number, check_string,
                                       Invalid)
from suspension_msgs_py.topics import PASSIVE_FORCE


class GainError(ValueError):
    """A gain was refused; the message says which and why, in one line."""


@dataclass(frozen=True)
class GainSpec:
    """
    Type, description and admissible range of one gain.

    ``kind`` is ``float``, ``int``, ``bool``, ``str`` or ``float_list``; ``minimum`` and
    ``maximum`` bound numbers (and every element of a list); ``choices`` bounds strings;
    ``length`` fixes a list's length; ``exclusive_minimum`` makes the lower bound strict.
    """

    name: str
    kind: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this gain's type, or raise :class:`GainError`."""
        try:
            if self.kind == 'bool':
                return check_boolean(value)
            if self.kind == 'str':
                return check_string(value, self.choices or None)
            if self.kind == 'float_list':
                if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
                    raise Invalid('expected a list of numbers', value)
                if self.length is not None and len(value) != self.length:
                    raise Invalid(f'expected {self.length} numbers', len(value))
                return tuple(self._number(v) for v in value)
            if self.kind == 'int':
                return int(self._number(check_integer(value)))
            return self._number(value)
        except Invalid as exc:
            raise GainError(f'{self.name}: {exc}') from None

    def _number(self, value: Any) -> float:
        return check_number(value, minimum=self.minimum, maximum=self.maximum,
                            exclusive_minimum=self.exclusive_minimum)


@dataclass(frozen=True)
class PlantContext:
    """
    What a controller may know of the plant without a model: for stability checks.

    ``mass_nominal``, ``mass_min`` and ``mass_max`` bound the sprung mass (kg);
    ``force_limit`` is the actuator saturation (N); ``step`` the sample period (s).
    """

    mass_nominal: float = 94.38
    mass_min: float = 94.38
    mass_max: float = 154.3
    force_limit: float = 2000.0
    step: float = 0.001

    @classmethod
    def of(cls, params) -> 'PlantContext':
        """
        Return the context of validated plant parameters (a ``suspension_sim.params.PlantParams``).

        Read by attribute, so the laws need not import the physics.
        """
        return cls(params.sprung_mass, params.sprung_mass_min, params.sprung_mass_max,
                   params.actuator_force_limit, params.step)


class Controller(abc.ABC):
    """
    Base class of every controller.

    Subclasses set ``NAME`` and ``GAINS`` and implement :meth:`_configure`, :meth:`_reset`
    and :meth:`_compute`. The base class validates gains against ``GAINS``, guards against
    non-finite measurements and outputs (reporting a fault and returning the passive force
    without touching the internal state), and gives stateless laws a bumpless transfer: on
    activation, the difference between the previous force and the new law's first output
    is faded out linearly over ``transfer_time`` seconds.
    """

    NAME: str = ''
    GAINS: tuple[GainSpec, ...] = ()
    #: Stateful controllers seed their delayed terms in :meth:`_reset` instead of fading.
    FADE_ON_ACTIVATE: bool = True
    TRANSFER_TIME = 0.05  # s

    def __init__(self) -> None:
        self.gains: dict[str, Any] = {}
        self.context = PlantContext()
        self.faults = 0
        self.last_fault = ''
        self._fade_offset: float | None = None
        self._fade_remaining = 0.0
        self._configured = False
        self._active = False

    # -- lifecycle ---------------------------------------------------------------------
    @classmethod
    def validate(cls, gains: Mapping[str, Any], context: PlantContext) -> dict[str, Any]:
        """Check a full set of gains; return them typed, or raise :class:`GainError`."""
        specs = {spec.name: spec for spec in cls.GAINS}
        unknown = sorted(set(gains) - set(specs))
        if unknown:
            raise GainError(f'{unknown[0]}: unknown gain for controller {cls.NAME!r} '
                            f'(known: {", ".join(specs) or "none"})')
        missing = [name for name in specs if name not in gains]
        if missing:
            raise GainError(f'{missing[0]}: missing gain for controller {cls.NAME!r}')
        typed = {name: specs[name].check(gains[name]) for name in specs}
        cls._check_stability(typed, context)
        return typed

    @classmethod
    def _check_stability(cls, gains: dict[str, Any], context: PlantContext) -> None:
        """Cross-gain checks (M_bar range, positive-definite P, ...); raise GainError."""

    def configure(self, gains: Mapping[str, Any], context: PlantContext | None = None) -> None:
        """Validate and take a full set of gains (the controller becomes inactive)."""
        context = context or PlantContext()
        self.gains = self.validate(gains, context)
        self.context = context
        self._configure()
        self._configured = True
        self._active = False

    def activate(self, previous_force: float = PASSIVE_FORCE) -> None:
        """Reset internal state to the present; ``previous_force`` (N) is acting now."""
        if not self._configured:
            raise RuntimeError(f'controller {self.NAME!r} activated before configure()')
        if not math.isfinite(previous_force):
            previous_force = PASSIVE_FORCE
        self._reset(float(previous_force))
        self._fade_offset = float(previous_force) if self.FADE_ON_ACTIVATE else None
        self._fade_remaining = self.TRANSFER_TIME
        self._active = True

    def deactivate(self) -> None:
        self._active = False

    @property
    def active(self) -> bool:
        return self._active

    # -- real-time update --------------------------------------------------------------
    def update(self, t: float, dt: float, measurement: Measurement) -> float:
        """Force command (N) from the measurement at sim time ``t`` (s), step ``dt`` (s)."""
        if not self._active:
            raise RuntimeError(f'controller {self.NAME!r} updated while inactive')
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0.0):
            return self._fault(f'bad time or step (t={t!r}, dt={dt!r})')
        if not measurement.is_finite():
            return self._fault('non-finite measurement')
        force = float(self._compute(t, dt, measurement))
        if not math.isfinite(force):
            return self._fault('non-finite force computed')
        if self._fade_offset is not None:
            # Bumpless transfer for stateless laws: start from the previous force.
            if self._fade_remaining == self.TRANSFER_TIME:
                self._fade_offset -= force
            weight = max(self._fade_remaining, 0.0) / self.TRANSFER_TIME
            output = force + weight * self._fade_offset
            self._fade_remaining -= dt
            if self._fade_remaining <= 0.0:
                self._fade_offset = None
            return output
        return force

    def _fault(self, reason: str) -> float:
        self.faults += 1
        self.last_fault = reason
        return PASSIVE_FORCE

    def diagnostics(self) -> dict[str, float]:
        """Return the internal state as named numbers: what ``simulate`` records when asked and tests read."""
        values = {'faults': float(self.faults)}
        values.update(self._diagnostics())
        return values

    # -- for subclasses ----------------------------------------------------------------
    def _configure(self) -> None:
        """Derive constants from ``self.gains`` (called once per configure)."""

    @abc.abstractmethod
    def _reset(self, previous_force: float) -> None:
        """Reset state; seed delayed terms with ``previous_force`` (N)."""

    @abc.abstractmethod
    def _compute(self, t: float, dt: float, m: Measurement) -> float:
        """Return the control law: force (N) from a finite measurement."""

    def _diagnostics(self) -> dict[str, float]:
        return {}
