"""
Every controller of :mod:`suspension_control`, vectorised along a batch axis.

Each class here runs N instances of one control law at once, each with its own gains, on
arrays of shape ``(N,)``. The arithmetic is that of the scalar class, operation for
operation (same order, same rounding), so that a member of a batch follows the scalar
controller to the last bits (``exp`` and sums may differ by an ulp), with one deliberate
exception: the RBF argument is expanded (:class:`BatchAdaptiveTerm`), which halves the work
on the ``(nodes, N)`` arrays and moves ``h`` by about 1e-15. The scalar
base class's guards are kept per member: a member whose measurement is not finite, or
whose law gives a non-finite value, gets the passive force, a fault, and keeps its state.

Gains are validated by the scalar class (:meth:`Controller.validate`), so a batch refuses
exactly what the controller node refuses, with the same message.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from suspension_control.base import Controller, PlantContext
from suspension_control.nnc import nn_design
from suspension_control.registry import controller_class
from suspension_msgs_py.topics import PASSIVE_FORCE

Arrays = Mapping[str, np.ndarray]

#: The measured fields, in the order :meth:`Measurement.is_finite` adds them.
MEASURED = ('body_position', 'body_velocity', 'body_acceleration', 'wheel_position',
            'wheel_velocity', 'wheel_acceleration', 'deflection', 'deflection_rate',
            'applied_force')


def _commit(old: np.ndarray, new: np.ndarray, mask: np.ndarray, every: bool) -> np.ndarray:
    """Take ``new`` where ``mask`` (``every``: mask is all true), else ``old``."""
    return new if every else np.where(mask, new, old)


def shared_or_array(values: Sequence[float]):
    """
    ``values[0]`` as a float if every value is equal, else the array of them.

    Broadcasting a float is cheaper than reading an array and gives the same products.
    """
    first = float(values[0])
    if all(float(v) == first for v in values):
        return first
    return np.array(values, dtype=float)


class BatchLaw:
    """
    Base of the batched laws: validation, the finite guards and the stateless fade.

    Parameters
    ----------
    gains : sequence of mappings
        One full set of gains per member.
    contexts : sequence of PlantContext
        What each member's controller knows of its plant (for the stability checks).

    """

    NAME = ''
    FADE_ON_ACTIVATE = True
    TRANSFER_TIME = Controller.TRANSFER_TIME

    def __init__(self, gains: Sequence[Mapping[str, Any]],
                 contexts: Sequence[PlantContext]) -> None:
        scalar = controller_class(self.NAME)
        if scalar.FADE_ON_ACTIVATE != self.FADE_ON_ACTIVATE:
            raise TypeError(f'{type(self).__name__} does not match {scalar.__name__}')
        # Members often share their gains (a study, a benchmark): validate each set once.
        checked: dict[str, dict[str, Any]] = {}
        self.gains = []
        for g, c in zip(gains, contexts):
            key = repr((sorted(g.items()), c))
            if key not in checked:
                checked[key] = scalar.validate(g, c)
            self.gains.append(checked[key])
        self.size = len(self.gains)
        self.faults = np.zeros(self.size, dtype=np.int64)
        self._fading = np.full(self.size, self.FADE_ON_ACTIVATE)
        self._fade_offset = np.zeros(self.size)
        self._fade_remaining = np.full(self.size, self.TRANSFER_TIME)
        self._configure()

    def column(self, name: str):
        """Return a numeric gain of every member, shape ``(N,)``, or a float all members share."""
        return shared_or_array([float(g[name]) for g in self.gains])

    def _configure(self) -> None:
        """Per-member constants and initial state."""

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        """Compute the forces (N), NaN where the law refuses; commit where ``ok`` and valid."""
        return np.zeros(self.size)

    def update(self, t: float, dt: float, m: Arrays) -> np.ndarray:
        """Force commands (N) of every member from its measurement at ``t`` (s)."""
        with np.errstate(all='ignore'):
            total = m[MEASURED[0]]
            for name in MEASURED[1:]:
                total = total + m[name]
            ok = np.isfinite(total)
            every = bool(ok.all())
            force = self._compute(dt, m, ok, every)
            good = ok & np.isfinite(force)
            if not every or not good.all():
                self.faults += ~good
                force = np.where(good, force, PASSIVE_FORCE)
            if self.FADE_ON_ACTIVATE and self._fading.any():
                force = self._fade(force, good, dt)
        return force

    def _fade(self, force: np.ndarray, good: np.ndarray, dt: float) -> np.ndarray:
        """Return the base class's bumpless transfer, per member (only on good updates)."""
        active = good & self._fading
        first = active & (self._fade_remaining == self.TRANSFER_TIME)
        self._fade_offset = np.where(first, self._fade_offset - force, self._fade_offset)
        weight = np.maximum(self._fade_remaining, 0.0) / self.TRANSFER_TIME
        output = np.where(active, force + weight * self._fade_offset, force)
        self._fade_remaining = np.where(active, self._fade_remaining - dt,
                                        self._fade_remaining)
        self._fading = self._fading & ~(active & (self._fade_remaining <= 0.0))
        return output


class BatchPassive(BatchLaw):
    """``F = 0`` (:class:`~suspension_control.passive.PassiveController`)."""

    NAME = 'passive'


class BatchSkyhook(BatchLaw):
    """``F = -c_sky x_c'`` (:class:`~suspension_control.skyhook.SkyhookController`)."""

    NAME = 'skyhook'

    def _configure(self) -> None:
        self._c_sky = self.column('c_sky')

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        return -self._c_sky * m['body_velocity']


class BatchPID(BatchLaw):
    """PID at acceleration level (:class:`~suspension_control.pid.PIDController`)."""

    NAME = 'pid'
    FADE_ON_ACTIVATE = False

    def _configure(self) -> None:
        mass = self.column('mass_estimate')
        self._kp = mass * self.column('kp')
        self._ki = mass * self.column('ki')
        self._kd = mass * self.column('kd')
        self._limit = self.column('output_limit')
        self._velocity = np.array([g['error_signal'] == 'velocity' for g in self.gains])
        # Activated with 0 N acting: the seed force is clamp(0) = 0.
        self._seed = np.maximum(-self._limit, np.minimum(self._limit, 0.0))
        self._first = np.ones(self.size, dtype=bool)
        self._integral = np.zeros(self.size)

    def _clamp(self, value: np.ndarray) -> np.ndarray:
        return np.maximum(-self._limit, np.minimum(self._limit, value))

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        error = np.where(self._velocity, -m['body_velocity'], -m['body_position'])
        rate = np.where(self._velocity, -m['body_acceleration'], -m['body_velocity'])
        p = self._kp * error
        d = self._kd * rate
        integral = np.where(self._first, self._seed - p - d,
                            self._integral + self._ki * error * dt)
        valid = np.isfinite(p) & np.isfinite(d) & np.isfinite(integral)
        integral = self._clamp(integral)
        output = self._clamp(p + integral + d)
        commit = ok & valid
        every = every and bool(valid.all())
        self._integral = _commit(self._integral, integral, commit, every)
        self._first = self._first & ~commit
        return np.where(valid, output, np.nan)


class BatchTDC(BatchLaw):
    """Time-delay control, paper eq. 20 (:class:`~suspension_control.tdc.TDCController`)."""

    NAME = 'tdc'
    FADE_ON_ACTIVATE = False

    def _configure(self) -> None:
        self._lp = self.column('lp')
        self._ld = self.column('ld')
        self._mass = self.column('mass_estimate')
        self._seed = np.zeros(self.size)  # activated with 0 N acting
        self._first = np.ones(self.size, dtype=bool)
        self._offset_start = np.zeros(self.size)
        self._offset_remaining = np.zeros(self.size)
        self._transferring = True  # some member's transfer offset is not yet zero

    def _law(self, dt: float, m: Arrays, extra) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Return the forces (N) and the state to commit, ``extra`` added to ``u`` (m/s^2)."""
        e = -m['body_position']
        de = -m['body_velocity']
        u0 = self._ld * de + self._lp * e
        tde = m['body_acceleration'] - m['applied_force'] / self._mass
        base = u0 - tde + extra
        if self._transferring:
            remaining = self._offset_remaining - dt
            done = remaining <= 0.0
            later = np.where(done, 0.0, self._offset_start * remaining / self.TRANSFER_TIME)
            offset = np.where(self._first, self._seed / self._mass - base, later)
            remaining = np.where(self._first, self.TRANSFER_TIME,
                                 np.where(done, 0.0, remaining))
            u = base + offset
        else:  # every offset is zero: u = base + 0.0, as the scalar law computes it
            offset = remaining = None
            u = base + 0.0
        return self._mass * u, {'u0': u0, 'tde': tde, 'u': u, 'offset': offset,
                                'remaining': remaining}

    def _commit_transfer(self, state: dict, commit: np.ndarray, every: bool) -> None:
        if state['offset'] is None:
            return
        self._offset_start = np.where(self._first & commit, state['offset'],
                                      self._offset_start)
        self._first = self._first & ~commit
        self._offset_remaining = _commit(self._offset_remaining, state['remaining'], commit,
                                         every)
        self._transferring = bool(self._first.any() or (self._offset_remaining > 0.0).any())

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        force, state = self._law(dt, m, 0.0)
        valid = np.isfinite(force)
        self._commit_transfer(state, ok & valid, every and bool(valid.all()))
        return force


class BatchAdaptiveTerm:
    """
    The RBF compensator ``W^T h(E)`` and its adaptation, per member.

    Weights are stored as ``(nodes, N)``; every member must have the same number of nodes.
    """

    def __init__(self, gains: Sequence[dict[str, Any]]) -> None:
        counts = {len(g['centres']) for g in gains}
        if len(counts) != 1:
            raise ValueError(f'every member of a batch needs the same number of RBF centres '
                             f'(got {sorted(counts)})')
        by_id: dict[int, Any] = {}  # validated gain sets are shared between members
        for g in gains:
            if id(g) not in by_id:
                by_id[id(g)] = nn_design(g)
        designs = [by_id[id(g)] for g in gains]
        self.pb0 = shared_or_array([float(d.pb[0]) for d in designs])
        self.pb1 = shared_or_array([float(d.pb[1]) for d in designs])
        self.rate = shared_or_array([float(d.rate) for d in designs])
        self.limit = shared_or_array([float(g['weight_limit']) for g in gains])
        self.bounded = np.asarray(self.limit) > 0.0
        centres = np.array([[float(c) for c in g['centres']] for g in gains]).T
        if (centres == centres[:, :1]).all():
            centres = centres[:, :1]  # shared: (nodes, 1), broadcast along the batch
        self.centres = centres
        width = shared_or_array([float(g['width']) for g in gains])
        self.scale = -0.5 / (width * width)
        # The node at (c, c): scale ((e - c)^2 + (de - c)^2) = scale q + a p + b with
        # q = e^2 + de^2, p = e + de, a = -2 scale c, b = 2 scale c^2. Three operations on
        # the (nodes, N) arrays instead of seven; the argument differs from the scalar one
        # by a few ulps of its size (h by ~1e-15), no cancellation: p and q are tiny
        # when the node's term matters.
        self._a = -2.0 * self.scale * centres
        self._b = 2.0 * self.scale * centres * centres
        self.weights = np.zeros((centres.shape[0], len(gains)))

    def evaluate(self, e: np.ndarray, de: np.ndarray, dt: float):
        """``(W^T h, E^T P B, next weights)`` of every member; nothing is stored."""
        q = self.scale * (e * e + de * de)
        h = self._a * (e + de)
        h += q
        h += self._b
        np.exp(h, out=h)
        output = (self.weights * h).sum(axis=0)
        s = self.pb0 * e + self.pb1 * de
        weights = self.weights + (self.rate * s * dt) * h
        norm = np.sqrt((weights * weights).sum(axis=0))
        project = self.bounded & (norm > self.limit)
        if project.any():
            weights = np.where(project, weights * (self.limit / norm), weights)
        self._norm = norm
        return output, s, weights

    def finite(self, weights: np.ndarray) -> np.ndarray:
        """Tell which members' proposed weights are all finite, one flag per member."""
        finite = np.isfinite(self._norm)  # a finite norm means finite weights
        if finite.all():
            return finite
        return np.isfinite(weights).all(axis=0)

    def commit(self, weights: np.ndarray, mask: np.ndarray, every: bool) -> None:
        self.weights = _commit(self.weights, weights, mask, every)


class BatchNNC(BatchLaw):
    """Adaptive RBF control (:class:`~suspension_control.nnc.NNCController`)."""

    NAME = 'nnc'

    def _configure(self) -> None:
        self._lp = self.column('lp')
        self._ld = self.column('ld')
        self._mass = self.column('mass_estimate')
        self._nn = BatchAdaptiveTerm(self.gains)

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        e = -m['body_position']
        de = -m['body_velocity']
        u0 = self._ld * de + self._lp * e
        nn, s, weights = self._nn.evaluate(e, de, dt)
        force = self._mass * (u0 + nn)
        valid = np.isfinite(force) & np.isfinite(s) & self._nn.finite(weights)
        self._nn.commit(weights, ok & valid, every and bool(valid.all()))
        return np.where(valid, force, np.nan)


class BatchTDANNC(BatchTDC):
    """TDC plus the adaptive RBF term (:class:`~suspension_control.tdannc.TDANNCController`)."""

    NAME = 'tdannc'

    def _configure(self) -> None:
        super()._configure()
        self._nn = BatchAdaptiveTerm(self.gains)

    def _compute(self, dt: float, m: Arrays, ok: np.ndarray, every: bool) -> np.ndarray:
        e = -m['body_position']
        de = -m['body_velocity']
        nn, s, weights = self._nn.evaluate(e, de, dt)
        force, state = self._law(dt, m, nn)
        valid = np.isfinite(force)
        if not valid.all():  # u0, tde, u, offset enter force: only then can they fail
            for value in state.values():
                if value is not None:
                    valid &= np.isfinite(value)
        valid &= np.isfinite(s) & self._nn.finite(weights)
        every = every and bool(valid.all())
        self._commit_transfer(state, ok & valid, every)
        self._nn.commit(weights, ok & valid, every)
        return force if every else np.where(valid, force, np.nan)


BATCH_LAWS: dict[str, type[BatchLaw]] = {
    cls.NAME: cls for cls in (BatchPassive, BatchPID, BatchTDC, BatchNNC, BatchTDANNC,
                              BatchSkyhook)
}


def batch_law(name: str, gains: Sequence[Mapping[str, Any]],
              contexts: Sequence[PlantContext]) -> BatchLaw:
    """Return the batched controller ``name`` for one gain set per member (validated)."""
    controller_class(name)  # an unknown name lists the valid ones
    if name not in BATCH_LAWS:
        raise ValueError(f'controller {name!r} has no batched implementation')
    return BATCH_LAWS[name](gains, contexts)
