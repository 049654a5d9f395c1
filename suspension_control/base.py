"""
The controller interface, modelled on ros2_control's ``controller_interface``.

A controller is configured once with validated gains, activated with the force acting at
that moment (so that a switch mid-run is bumpless), then updated once per sample with
``update(t, dt, measurement) -> force``. ``diagnostics()`` exposes its internal state.

Gains are described by :class:`GainSpec` entries (type, description, range): the same
table validates a configuration file, declares the ROS parameters of the controller node
and refuses a bad value set at run time.

One class, one controller or a batch
------------------------------------
Each law is written once, in plain arithmetic and the operations of
:mod:`suspension_msgs_py.arrayops` (``self.ops``). :meth:`Controller.configure` makes one
controller: its gains and state are floats and ``self.ops`` is ``SCALAR``, so a single run
keeps the speed and the exact rounding of float code. :meth:`Controller.configure_batch`
makes N controllers of the same law at once: each gain is a float when every member has
the same value and an ``(N,)`` array otherwise, the state becomes ``(N,)`` arrays, the
measurement's fields are ``(N,)`` arrays and ``self.ops`` is ``ARRAY``. This is the simplest
form that serves both: the law's lines are the same, a member of a batch runs exactly the
arithmetic of one controller (up to the rounding of ``exp`` and of sums), and the per-member
differences (gains, faults, the transfer) are masks rather than code.

A law proposes its new state and commits it with :func:`store` under a mask (a bool for
one controller, one flag per member for a batch): a member whose measurement or result is
not finite keeps its state, gets the passive force and counts a fault, as one controller
does.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, fields
import math
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.measurement import Measurement
from suspension_msgs_py.arrayops import ARRAY, SCALAR, shared_or_array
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
    ``force_limit`` is the actuator saturation (N); ``step`` the sample period (s). The
    model-based laws also read the nominal suspension: ``spring`` k_s (N/m) and
    ``damping``, the mean of extension and compression (N s/m); and the linear quarter
    car's wheel: ``unsprung_mass`` m_w (kg), ``tire_stiffness`` k_t (N/m) and
    ``tire_damping`` C_t (N s/m); ``travel_limit`` the allowed suspension travel (m, the
    constrained laws keep within it). The defaults are ``config/plant.yaml``'s; :meth:`of`
    reads the plant actually run.
    """

    mass_nominal: float = 94.38
    mass_min: float = 94.38
    mass_max: float = 154.3
    force_limit: float = 2000.0
    step: float = 0.001
    spring: float = 8400.0
    damping: float = 700.0
    unsprung_mass: float = 23.92
    tire_stiffness: float = 152186.0
    tire_damping: float = 50.0
    travel_limit: float = 0.05

    @classmethod
    def of(cls, params) -> 'PlantContext':
        """
        Return the context of validated plant parameters (a ``suspension_sim.params.PlantParams``).

        Read by attribute, so the laws need not import the physics.
        """
        return cls(params.sprung_mass, params.sprung_mass_min, params.sprung_mass_max,
                   params.actuator_force_limit, params.step, params.spring_linear,
                   0.5 * (params.damping_extension + params.damping_compression),
                   params.unsprung_mass, params.tire_stiffness, params.tire_damping,
                   params.travel_limit)


def store(target: Any, mask, state: Mapping[str, Any]) -> None:
    """
    Set the attributes ``state`` (name -> proposed value) of ``target`` where ``mask`` holds.

    ``mask`` is a bool for one controller (all or nothing) or an ``(N,)`` array for a batch:
    a member where it is false keeps its value. A value may carry axes in front of the batch
    axis (the RBF weights, ``(nodes, N)``).
    """
    if mask is True:  # one controller, the common case
        target.__dict__.update(state)
    elif isinstance(mask, np.ndarray):
        if mask.all():
            target.__dict__.update(state)
        else:
            for name, value in state.items():
                setattr(target, name, np.where(mask, value, getattr(target, name)))
    elif mask:
        target.__dict__.update(state)


def _column(name: str, values: Sequence[Any]):
    """
    One gain of every member: the value all members share, else an ``(N,)`` array.

    A list gain gives a tuple of such columns, one per element.
    """
    first = values[0]
    if isinstance(first, tuple):
        lengths = sorted({len(v) for v in values})
        if len(lengths) != 1:
            raise GainError(f'{name}: every member of a batch needs the same number of '
                            f'values (got {", ".join(map(str, lengths))})')
        return tuple(_column(name, [v[i] for v in values]) for i in range(len(first)))
    return shared_or_array(values, None)


class Controller(abc.ABC):
    """
    Base class of every controller, and of a batch of controllers of one law.

    Subclasses set ``NAME`` and ``GAINS`` and implement :meth:`_configure`, :meth:`_reset`
    and :meth:`_compute`, in the arithmetic of ``self.ops`` (see the module docstring). The
    base class validates gains against ``GAINS``, guards against non-finite measurements
    and outputs (reporting a fault and returning the passive force without touching the
    internal state; per member in a batch), and gives stateless laws a bumpless transfer:
    on activation, the difference between the previous force and the new law's first
    output is faded out linearly over ``transfer_time`` seconds.
    """

    NAME: str = ''
    #: The display name of the law in tables and figures (PID, TDANNC, ...).
    LABEL: str = ''
    GAINS: tuple[GainSpec, ...] = ()
    #: False: the law cannot run on arrays (an optimiser per member, MPC), so a batch of it
    #: runs its members one by one in a loop, each exactly its single run.
    VECTORISED: bool = True
    #: Stateful controllers seed their delayed terms in :meth:`_reset` instead of fading.
    FADE_ON_ACTIVATE: bool = True
    TRANSFER_TIME = 0.05  # s

    def __init__(self) -> None:
        #: The arithmetic: SCALAR for one controller, ARRAY for a batch.
        self.ops = SCALAR
        #: Members of a batch (None for one controller).
        self.size: int | None = None
        #: Gain name -> value; for a batch, the value every member shares or an array.
        self.gains: dict[str, Any] = {}
        #: The validated gains of each member of a batch (equal sets are one object).
        self.member_gains: list[dict[str, Any]] = []
        #: The plant context of each member of a batch.
        self.member_contexts: list[PlantContext] = []
        self.context = PlantContext()
        self.faults = 0
        self.last_fault = ''
        self._passive = PASSIVE_FORCE
        #: Where the measurement is finite, during an update: commit where this and the
        #: law's own values are (``store(self, self._ok & valid, state)``).
        self._ok = True
        self._fading = False  # per member in a batch
        self._fade_pending = False  # some member is fading
        self._fade_offset = 0.0
        self._fade_remaining = 0.0
        self._configured = False
        self._active = False
        #: The road heights (m) at the coming plant samples ``k + 1 .. k + P``, set by the
        #: control loop before each update of a law with preview (:meth:`preview_steps`).
        self.road_ahead = None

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

    def configure_batch(self, gains: Sequence[Mapping[str, Any]],
                        contexts: Sequence[PlantContext]) -> None:
        """
        Become a batch of ``len(gains)`` controllers, member ``i`` with ``gains[i]``.

        Each set is validated as :meth:`configure` does, against its member's context
        (the same message for the same refusal); equal sets, the common case, once.
        """
        if len(gains) != len(contexts):
            raise ValueError(f'{len(gains)} gain sets for {len(contexts)} contexts')
        if not gains:
            raise ValueError('a batch needs at least one member')
        checked: dict[str, dict[str, Any]] = {}
        members = []
        last = None     # (gains, context, validated) of the member before
        for member, context in zip(gains, contexts):
            # Members usually share one gains object and equal contexts: the identity test
            # and the equality of frozen contexts are far cheaper than the text key.
            if last is not None and member is last[0] and context == last[1]:
                members.append(last[2])
                continue
            key = repr((sorted(member.items()), context))
            if key not in checked:
                checked[key] = self.validate(member, context)
            members.append(checked[key])
            last = (member, context, checked[key])
        self.ops = ARRAY
        self.size = len(members)
        self.member_gains = members
        self.member_contexts = list(contexts)
        self.gains = {spec.name: _column(spec.name, [m[spec.name] for m in members])
                      for spec in self.GAINS}
        # Each field the value every member shares, else an (N,) array: a law that reads
        # its plant's context at run time (the sliding mode's spring) reads its member's.
        self.context = PlantContext(**{f.name: _column(f.name, [getattr(c, f.name)
                                                                for c in contexts])
                                       for f in fields(PlantContext)})
        self.faults = np.zeros(self.size, dtype=np.int64)
        self._passive = np.full(self.size, PASSIVE_FORCE)
        self._configure()
        self._configured = True
        self._active = False

    def per_member(self, function, with_context: bool = False):
        """
        ``function(gains)``: of this controller's gains, or of every member's, as a column.

        For derived constants (a Lyapunov solution, an LQR gain, ...) that need a whole
        gain set; a function returning a tuple gives a tuple of columns. ``with_context``:
        ``function(gains, context)`` with the member's own :class:`PlantContext` (a design
        on the member's plant).
        """
        if self.size is None:
            return function(self.gains, self.context) if with_context else function(self.gains)
        results: dict[Any, Any] = {}
        values = []
        for gains, context in zip(self.member_gains, self.member_contexts):
            key = (id(gains), context) if with_context else id(gains)
            if key not in results:
                results[key] = function(gains, context) if with_context else function(gains)
            values.append(results[key])
        if isinstance(values[0], tuple):
            return tuple(_column(function.__name__, [v[i] for v in values])
                         for i in range(len(values[0])))
        return _column(function.__name__, values)

    def activate(self, previous_force=PASSIVE_FORCE) -> None:
        """Reset internal state to the present; ``previous_force`` (N) is acting now."""
        if not self._configured:
            raise RuntimeError(f'controller {self.NAME!r} activated before configure()')
        ops = self.ops
        if ops.batch:
            previous_force = np.broadcast_to(np.asarray(previous_force, dtype=float),
                                             (self.size,))
        else:
            previous_force = float(previous_force)
        previous_force = ops.where(ops.isfinite(previous_force), previous_force, PASSIVE_FORCE)
        self._reset(previous_force)
        self._fading = self._fade_pending = self.FADE_ON_ACTIVATE
        self._fade_offset = previous_force
        self._fade_remaining = self.TRANSFER_TIME
        self._active = True

    def deactivate(self) -> None:
        self._active = False

    @property
    def active(self) -> bool:
        return self._active

    def preview_steps(self) -> int:
        """
        Plant steps of road ahead this law reads before each update (0: no preview).

        A law with preview overrides it (from its gains and ``self.context.step``); the
        loop then sets ``road_ahead`` (:mod:`suspension_control.preview`).
        """
        return 0

    # -- real-time update --------------------------------------------------------------
    def update(self, t: float, dt: float, measurement: Measurement):
        """Force command (N) from the measurement at sim time ``t`` (s), step ``dt`` (s)."""
        if not self._active:
            raise RuntimeError(f'controller {self.NAME!r} updated while inactive')
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0.0):
            return self._fault(f'bad time or step (t={t!r}, dt={dt!r})')
        if self.ops.batch:
            with np.errstate(all='ignore'):  # a member's NaN is its fault, not a warning
                return self._guarded(t, dt, measurement)
        return self._guarded(t, dt, measurement)

    def _guarded(self, t: float, dt: float, measurement: Measurement):
        ops = self.ops
        ok = measurement.is_finite()
        if not ops.any(ok):
            return self._fault('non-finite measurement')
        self._ok = ok
        force = self._compute(t, dt, measurement)
        good = ok & ops.isfinite(force)
        if not ops.all(good):
            if not ops.any(good):
                return self._fault('non-finite force computed' if ops.all(ok)
                                   else 'non-finite measurement')
            self.faults = self.faults + ops.where(good, 0, 1)
            self.last_fault = 'non-finite measurement' if not ops.all(ok) else \
                'non-finite force computed'
            force = ops.where(good, force, PASSIVE_FORCE)
        elif ops.batch and np.ndim(force) == 0:
            force = np.full(self.size, force)  # a law of constants (passive)
        if self._fade_pending:
            return self._fade(force, good, dt)
        return force

    def _fade(self, force, good, dt: float):
        """Return the bumpless transfer of stateless laws, on the members with a good update."""
        ops = self.ops
        active = good & self._fading
        remaining = self._fade_remaining
        # The first output fixes the offset: the previous force minus the law's force.
        self._fade_offset = ops.where(active & (remaining == self.TRANSFER_TIME),
                                      self._fade_offset - force, self._fade_offset)
        weight = ops.maximum(remaining, 0.0) / self.TRANSFER_TIME
        output = ops.where(active, force + weight * self._fade_offset, force)
        remaining = ops.where(active, remaining - dt, remaining)
        self._fade_remaining = remaining
        self._fading = ops.where(active, remaining > 0.0, self._fading)
        self._fade_pending = bool(ops.any(self._fading))
        return output

    def _fault(self, reason: str):
        """Count a fault on every member and return the passive force."""
        self.faults = self.faults + 1
        self.last_fault = reason
        return self._passive if self.size is None else self._passive.copy()

    def diagnostics(self) -> dict[str, Any]:
        """Return the internal state as named numbers (what ``simulate`` records when asked)."""
        values = {'faults': self.faults * 1.0}
        values.update(self._diagnostics())
        return values

    # -- for subclasses ----------------------------------------------------------------
    def _configure(self) -> None:
        """Derive constants from ``self.gains`` (called once per configure)."""

    @abc.abstractmethod
    def _reset(self, previous_force) -> None:
        """Reset state; seed delayed terms with ``previous_force`` (N)."""

    @abc.abstractmethod
    def _compute(self, t: float, dt: float, m: Measurement):
        """
        Return the control law: force (N) from a finite measurement (of some members).

        Commit the new state with ``store(self, self._ok & valid, state)``, ``valid``
        false where the law's own values are not finite, and return NaN there.
        """

    def _diagnostics(self) -> dict[str, Any]:
        return {}
