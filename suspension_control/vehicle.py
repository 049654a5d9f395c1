"""
Vehicle laws: one controller over every actuator of a vehicle model, from its whole state.

A quarter-car law runs per corner (``suspension_sim/evaluation/corners.py``); a vehicle
law reads the whole model's measurement (every channel of one sample) and returns one
force per actuator, so that it can coordinate them (a multi-input LQR or MPC of the half
car's heave and pitch). The laws know nothing of the physics: what they need of the model
comes as data, a :class:`VehicleContext` built by the runner (``suspension_sim``) from the
model's parameters.

The linear model of a context (:class:`LinearVehicle`) is ``x' = A x + B u + E w`` with
the state ``x`` (n), the forces ``u`` (m, N, one per actuator) and the road velocities
``w`` (q, m/s, one per road track); its comfort outputs ``y = C x + D u`` (the body's
accelerations), its travels ``d = C_d x`` (m) and its tire deflections ``e = C_e x`` (m).
The context says how each state is read from the model's channels (a sum of channels with
coefficients), so the law reads them without knowing the model.

One law, one vehicle or a batch: :meth:`VehicleController.configure` makes one (floats),
:meth:`VehicleController.configure_batch` N members (``(N,)`` arrays); a law that cannot
run on arrays (an optimiser per member) sets ``VECTORISED = False`` and loops over its
members, each exactly its single run.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.base import Controller, GainError, GainSpec
from suspension_msgs_py.arrayops import ARRAY, SCALAR


@dataclass(frozen=True, eq=False)
class LinearVehicle:
    """
    A vehicle model linearised at one sprung mass (SI units; see the module docstring).

    ``a`` (n x n), ``b`` (n x m), ``e`` (n x q); ``comfort`` (C, D) of the body's
    accelerations (r x n, r x m); ``travel`` C_d (m x n); ``tire`` C_e (m x n).
    """

    a: np.ndarray
    b: np.ndarray
    e: np.ndarray
    comfort: tuple[np.ndarray, np.ndarray]
    travel: np.ndarray
    tire: np.ndarray


@dataclass(frozen=True, eq=False)
class VehicleContext:
    """
    What a vehicle law knows of its model: the linear model, the limits, the tracks.

    Attributes
    ----------
    channels : tuple of str
        The model's measured channels, in the order of a sample.
    states : tuple of str
        The linear model's state names.
    state_channels : tuple
        Per state, its ``((channel, coefficient), ...)``: ``x_i = sum c v[channel]``.
    nominal, lightest, heaviest : LinearVehicle
        The model linearised at the nominal, lowest and highest sprung mass.
    masses : tuple of float
        Those three masses (kg).
    actuators : tuple of str
        The force channels, in the order of ``u``.
    force_limits, travel_limits : tuple of float
        Each actuator's ``|u_i|`` limit (N) and each travel's ``|d_i|`` limit (m).
    step : float
        The plant's sample period (s).
    road_channels : tuple of str
        Each track's measured road height channel (m), in the order of ``w``.
    track_delays : tuple of float
        Each track's delay behind the first (s): the rear wheel meets the front's road that
        much later (the wheelbase over the speed).

    """

    channels: tuple[str, ...]
    states: tuple[str, ...]
    state_channels: tuple
    nominal: LinearVehicle
    lightest: LinearVehicle
    heaviest: LinearVehicle
    masses: tuple[float, float, float]
    actuators: tuple[str, ...]
    force_limits: tuple[float, ...]
    travel_limits: tuple[float, ...]
    step: float
    road_channels: tuple[str, ...]
    track_delays: tuple[float, ...]

    def models(self) -> tuple[tuple[float, LinearVehicle], ...]:
        """Return ``(mass, linear model)`` at the nominal, lowest and highest mass."""
        return tuple(zip((self.masses[0], self.masses[1], self.masses[2]),
                         (self.nominal, self.lightest, self.heaviest)))


#: The weights of a vehicle's quadratic cost, as gains.
VEHICLE_WEIGHT_GAINS = (
    GainSpec('weight_heave', 'float', 'q_z, weight of the heave acceleration squared, '
             '1/(m/s^2)^2', minimum=0.0, maximum=1.0e12),
    GainSpec('weight_pitch', 'float', 'q_p, weight of the pitch acceleration squared, '
             '1/(rad/s^2)^2', minimum=0.0, maximum=1.0e12),
    GainSpec('weight_travel', 'float', 'q_t, weight of each travel squared, 1/m^2',
             minimum=0.0, maximum=1.0e12),
    GainSpec('weight_tire', 'float', 'q_d, weight of each tire deflection squared, 1/m^2',
             minimum=0.0, maximum=1.0e12),
    GainSpec('weight_force', 'float', 'r, weight of each actuator force squared, 1/N^2',
             minimum=0.0, exclusive_minimum=True, maximum=1.0e12),
)


def vehicle_cost(model: LinearVehicle,
                 gains: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return ``(Q, R, N)`` of ``J = int x'Qx + u'Ru + 2 x'Nu dt`` for a vehicle's weights.

    ``J = int q_z a_z^2 + q_p a_p^2 + q_t |d|^2 + q_d |e|^2 + r |u|^2 dt`` with the comfort
    outputs ``(a_z, a_p) = C x + D u`` (heave, pitch acceleration), the travels ``d`` and
    the tire deflections ``e``: ``W = diag(q_z, q_p)`` puts ``C' W C`` in Q, ``D' W D`` in R
    and the cross term ``C' W D`` in N (the accelerations depend on ``u``).
    """
    c, d = model.comfort
    weight = np.diag([gains['weight_heave'], gains['weight_pitch']])
    q = c.T @ weight @ c + gains['weight_travel'] * model.travel.T @ model.travel \
        + gains['weight_tire'] * model.tire.T @ model.tire
    r = gains['weight_force'] * np.eye(model.b.shape[1]) + d.T @ weight @ d
    n = c.T @ weight @ d
    # Symmetric to the last bit (the rounding of C' W C is not; the Riccati solvers check).
    return 0.5 * (q + q.T), 0.5 * (r + r.T), n


def member_columns(values: Sequence[Any]):
    """One number of every member: the shared float, else an ``(N,)`` array."""
    first = values[0]
    if all(v == first for v in values[1:]):
        return float(first)
    return np.array(values, dtype=float)


class VehicleController:
    """
    Base class of the vehicle laws (see the module docstring).

    Subclasses set ``NAME``, ``LABEL``, ``GAINS`` and ``DEFAULTS`` (every gain's default:
    the laws have no section in ``controllers.yaml``, which holds the quarter car's) and
    implement :meth:`_configure` and :meth:`_compute`. :meth:`update` guards the law: a
    member whose state or forces are not finite gets 0 N on every actuator (the passive
    car) and counts a fault.
    """

    NAME: str = ''
    LABEL: str = ''
    GAINS: tuple[GainSpec, ...] = ()
    #: False: the law runs its members one by one (an optimiser per member).
    VECTORISED: bool = True

    #: The quarter-car laws' validation: unknown, missing, mistyped gains, then the law's
    #: cross-gain checks (:meth:`_check_stability`), with the same messages.
    validate = classmethod(Controller.validate.__func__)

    def __init__(self) -> None:
        self.ops = SCALAR
        self.size: int | None = None
        self.gains: dict[str, Any] = {}
        self.member_gains: list[dict[str, Any]] = []
        self.member_contexts: list[VehicleContext] = []
        self.context: VehicleContext | None = None
        self.faults = 0
        self.last_fault = ''
        #: The first track's road heights (m) at plant steps ``k + 1 .. k + P``, set by
        #: the loop before each update of a law with preview (:meth:`preview_steps`).
        self.road_ahead = None

    @classmethod
    def _check_stability(cls, gains: dict[str, Any], context: VehicleContext) -> None:
        """Cross-gain checks (the closed loop's stability); raise GainError."""

    def configure(self, gains: Mapping[str, Any], context: VehicleContext) -> None:
        """Validate and take a full set of gains on the model of ``context``."""
        self.gains = self.validate(gains, context)
        self.context = context
        self.member_gains, self.member_contexts = [self.gains], [context]
        self._prepare(context)
        self._configure()

    def configure_batch(self, gains: Sequence[Mapping[str, Any]],
                        contexts: Sequence[VehicleContext]) -> None:
        """Become ``len(gains)`` members, member ``i`` with ``gains[i]`` on ``contexts[i]``."""
        if len(gains) != len(contexts) or not gains:
            raise ValueError(f'{len(gains)} gain sets for {len(contexts)} contexts')
        self.member_gains = [self.validate(g, c) for g, c in zip(gains, contexts)]
        self.member_contexts = list(contexts)
        self.ops, self.size = ARRAY, len(contexts)
        self.context = contexts[0]
        self.faults = np.zeros(self.size, dtype=np.int64)
        self._prepare(contexts[0])
        self._configure()

    def _prepare(self, context: VehicleContext) -> None:
        """Find each state's channels (every member's model has the same channels)."""
        index = {name: i for i, name in enumerate(context.channels)}
        try:
            self._state_terms = [[(index[name], float(c)) for name, c in terms]
                                 for terms in context.state_channels]
        except KeyError as exc:
            raise GainError(f'{self.NAME}: the model has no channel {exc.args[0]!r}') \
                from None
        self._forces = len(context.actuators)

    def preview_steps(self) -> int:
        """Plant steps of the first track's road ahead read before each update (0: none)."""
        return 0

    def state(self, values: Sequence[Any]) -> list[Any]:
        """Return the linear model's state from one sample of every channel."""
        state = []
        for terms in self._state_terms:
            total = None
            for i, coefficient in terms:
                term = values[i] if coefficient == 1.0 else coefficient * values[i]
                total = term if total is None else total + term
            state.append(total)
        return state

    def update(self, t: float, dt: float, values: Sequence[Any]) -> tuple:
        """Return one force (N) per actuator from one sample of every channel at ``t`` (s)."""
        ops = self.ops
        if self.size is not None:
            with np.errstate(all='ignore'):  # a member's NaN is its fault, not a warning
                return self._guarded(ops, t, dt, values)
        return self._guarded(ops, t, dt, values)

    def _guarded(self, ops, t: float, dt: float, values: Sequence[Any]) -> tuple:
        x = self.state(values)
        ok = ops.isfinite(sum(x[1:], x[0]))
        if self.size is None and not ok:
            self.faults += 1
            self.last_fault = 'non-finite measurement'
            return (0.0,) * self._forces
        self._values = values
        forces = self._compute(t, dt, x, ok)
        good = ok
        for force in forces:
            good = good & ops.isfinite(force)
        if self.size is None:
            if good:
                return tuple(forces)
            self.faults += 1
            self.last_fault = 'non-finite force computed'
            return (0.0,) * self._forces
        if not np.all(good):
            self.faults = self.faults + np.where(good, 0, 1)
            self.last_fault = 'non-finite measurement or force'
        return tuple(np.where(good, force, 0.0) for force in forces)

    def _configure(self) -> None:
        """Derive the law's constants from ``member_gains`` and ``member_contexts``."""

    def _compute(self, t: float, dt: float, x: list, ok) -> list:
        """Return the forces (N), one per actuator, from the state ``x`` (some members ok)."""
        raise NotImplementedError


def checked_stable(gain: np.ndarray, context: VehicleContext, law: str) -> None:
    """Refuse ``u = -K x`` whose closed loop is unstable at any of the context's masses."""
    for mass, model in context.models():
        worst = float(np.max(np.linalg.eigvals(model.a - model.b @ gain).real))
        if not (math.isfinite(worst) and worst < 0.0):
            raise GainError(f'{law}: the closed loop of these weights is unstable at the '
                            f'sprung mass {mass:g} kg (eigenvalue real part {worst:.3g} 1/s)')
