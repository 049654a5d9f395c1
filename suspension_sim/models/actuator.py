"""
The actuator between the commanded and the applied force, written once for a run and a batch.

A command passes a pure delay (passive before the first delayed command arrives), the
saturation and the non-finite guard (a NaN or infinite command becomes the passive force:
no NaN ever reaches the integrator), then a first-order lag and a rate limit. One
:class:`Actuator` serves one run (floats, :data:`~suspension_msgs_py.arrayops.SCALAR`) or
every member of a batch (``(N,)`` arrays, one set of options per member).

With ``actuator_kind: semi_active`` the actuator is a controllable damper beside the
plant's passive one (:func:`damper_force`): after the delay and the saturation the command
becomes the damping ``c`` in ``[c_min, c_max]`` that comes nearest to it at the present
travel rate ``d' = x_c' - x_w'``, ``c`` follows that target with the damper's first-order
response, and the force is ``-c d'``: it always opposes the travel, so the damper never
gives the suspension energy. Either kind per member of a batch.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from suspension_msgs_py.arrayops import ARRAY, ops_for, SCALAR, shared_or_array
from suspension_msgs_py.topics import PASSIVE_FORCE
from suspension_sim.params import PlantParams


@dataclass(frozen=True)
class ForceCommand:
    """
    What the actuator did with a commanded force (floats, or arrays for a batch).

    ``applied`` is the force used over the step (N); ``saturated`` says it was clipped to the
    limit; ``rejected`` says the command was not finite and the passive force (0 N) was used;
    ``clipped`` says a semi-active damper could not give it at the travel rate (wrong
    quadrant, or beyond ``[c_min, c_max]``): always False for an active actuator.
    """

    commanded: float
    applied: float
    saturated: bool
    rejected: bool
    clipped: bool = False


@dataclass(frozen=True)
class ActuatorSettings:
    """
    One actuator's settings where no :class:`~suspension_sim.params.PlantParams` holds them.

    The fields (and their meaning) are those :class:`Actuator` reads from a plant: the
    force limit (N) and the plant's step (s); by default an ideal active actuator (no delay,
    lag or rate limit), as each corner of a half car has.
    """

    actuator_force_limit: float
    step: float
    actuator_bandwidth: float = 0.0
    actuator_rate_limit: float = 0.0
    actuator_delay: int = 0
    actuator_kind: str = 'active'
    damper_response_time: float = 0.0
    damper_damping_min: float = 0.0
    damper_damping_max: float = 0.0


def saturate(command, limit, ops):
    """
    Return ``(applied, saturated, rejected)``: ``command`` (N) clipped to ``+/- limit``.

    A non-finite command is rejected and becomes the passive force.
    """
    finite = ops.isfinite(command)
    applied = ops.clip(command, -limit, limit)
    if not ops.all(finite):
        applied = ops.where(finite, applied, PASSIVE_FORCE)
    saturated = finite & ((command > limit) | (command < -limit))
    return applied, saturated, ops.logical_not(finite)


def actuate(command, limit) -> ForceCommand:
    """
    Saturate a commanded force to ``+/- limit``; a non-finite command becomes passive.

    This is the only way a force reaches the integrator in the project's runners, so a NaN
    or infinite command never reaches it. Floats, or arrays of one command per member.
    """
    ops = ops_for(command)
    if not ops.batch:
        command = float(command)
    return ForceCommand(command, *saturate(command, limit, ops))


def actuator_response(previous, target, alpha, max_change, ops=None):
    """
    Return the force (N) held over the next step, from the one held over the last.

    A first-order lag ``y_k = y_{k-1} + alpha (u_k - y_{k-1})`` with ``alpha = 1 -
    exp(-h / tau)`` (``alpha = 1``: no lag), exact for a step input, then a rate limit:
    ``|y_k - y_{k-1}| <= max_change`` (N per step; ``inf``: none).
    """
    ops = ops or ops_for(previous)
    change = alpha * (target - previous)
    return previous + ops.clip(change, -max_change, max_change)


def damper_force(target, travel_rate, previous, damping_min, damping_max, beta, limit,
                 ops=None):
    """
    Return a semi-active damper's ``(force, clipped, damping, over)`` for a target force.

    Parameters
    ----------
    target : float or ndarray
        The force asked for (N), already saturated and finite.
    travel_rate : float or ndarray
        d' = x_c' - x_w' (m/s) at the sample: the force the damper gives is ``-c d'``.
    previous : float or ndarray
        The damping held over the last step (N s/m).
    damping_min, damping_max : float or ndarray
        c_min and c_max (N s/m), the damper's range.
    beta : float or ndarray
        ``1 - exp(-h / tau)`` of the response time tau (1: none).
    limit : float or ndarray
        The actuator's force limit (N): the damper's force is clipped to it as well.
    ops : namespace, optional
        :data:`~suspension_msgs_py.arrayops.SCALAR` or ``ARRAY``; default from ``target``.

    Returns
    -------
    tuple
        ``force`` (N, ``force * travel_rate <= 0``), ``clipped`` (the damping the target
        asks for, ``-target / d'``, is outside ``[c_min, c_max]``, or ``d' = 0`` and the
        target is not 0), ``damping`` (N s/m, ``c_k = c_{k-1} + beta (c* - c_{k-1})``, in
        the range since both ends are) and ``over`` (the force limit clipped the force).

    """
    ops = ops or ops_for(target)
    moving = travel_rate != 0.0
    # At d' = 0 any damping gives 0 N: the valve goes to its soft end.
    wanted = ops.where(moving, -target / ops.where(moving, travel_rate, 1.0), damping_min)
    clipped = ops.where(moving, (wanted < damping_min) | (wanted > damping_max),
                        target != 0.0)
    damping = previous + beta * (ops.clip(wanted, damping_min, damping_max) - previous)
    force = -damping * travel_rate
    over = ops.abs(force) > limit
    return ops.clip(force, -limit, limit), clipped, damping, over


def _constants(params: PlantParams | ActuatorSettings) -> tuple:
    """
    Return one actuator's constants.

    Its limit (N), lag alpha, change per step (N), dynamic, delay, and the semi-active
    damper's: semi (bool), c_min, c_max (N s/m) and response beta.
    """
    bandwidth = params.actuator_bandwidth
    alpha = 1.0 - math.exp(-2.0 * math.pi * bandwidth * params.step) \
        if bandwidth > 0.0 else 1.0
    rate = params.actuator_rate_limit
    max_change = rate * params.step if rate > 0.0 else math.inf
    dynamic = alpha < 1.0 or rate > 0.0
    semi = params.actuator_kind == 'semi_active'
    if semi and dynamic:
        raise ValueError('a semi-active damper needs actuator bandwidth and rate_limit 0 '
                         '(its own lag is response_time)')
    tau = params.damper_response_time
    beta = 1.0 - math.exp(-params.step / tau) if tau > 0.0 else 1.0
    return (params.actuator_force_limit, alpha, max_change, dynamic, params.actuator_delay,
            semi, params.damper_damping_min, params.damper_damping_max, beta)


class Actuator:
    """
    The actuator of one run, or of every member of a batch.

    A command passes a pure delay of ``actuator_delay`` samples (passive before the first
    delayed command arrives), the saturation and non-finite guard of :func:`saturate`, then
    :func:`actuator_response` (lag and rate limit). With every option off it is exactly
    :func:`actuate`. A semi-active member (``actuator_kind``) passes :func:`damper_force`
    instead of the lag: it needs the travel rate of the sample.

    Parameters
    ----------
    params : PlantParams or ActuatorSettings, or a sequence of them
        The plant of one run (floats), or one per member of a batch (arrays of shape
        ``(N,)``; a value every member shares stays a float).

    """

    def __init__(self, params: PlantParams | ActuatorSettings
                 | Sequence[PlantParams | ActuatorSettings]) -> None:
        single = isinstance(params, (PlantParams, ActuatorSettings))
        members = [params] if single else list(params)
        self.ops = SCALAR if single else ARRAY
        pick = (lambda values, kind=float: values[0]) if single else shared_or_array
        (limit, alpha, max_change, dynamic, delay, semi, damping_min, damping_max,
         beta) = zip(*map(_constants, members))
        self.limit, self.alpha, self.max_change = pick(limit), pick(alpha), pick(max_change)
        self.dynamic = pick(dynamic, bool)
        self.semi = pick(semi, bool)
        self.damping_min, self.damping_max = pick(damping_min), pick(damping_max)
        self.beta = pick(beta)
        #: The semi-active damper's damping held over the last step (N s/m): starts soft.
        self.damping = self.damping_min
        # The delay line, newest first: _history[j - 1] is the command of j steps ago and
        # _taps[j - 1] says (per member) that its delay is j.
        self._taps = [pick([d == j for d in delay], bool) for j in range(1, max(delay) + 1)]
        self._history = [PASSIVE_FORCE] * len(self._taps)
        self.held = PASSIVE_FORCE if single else np.full(len(members), PASSIVE_FORCE)

    def apply(self, command, commit: bool = True, travel_rate=0.0) -> ForceCommand:
        """
        Return what the actuator applies over the next step for ``command`` (N).

        ``commanded`` is the command as received; ``commit=False`` leaves the state alone
        (to report what would be applied at the end of a run). A batch calls it once per
        step with one command per member. ``travel_rate`` (m/s, x_c' - x_w' at the sample)
        is read by a semi-active damper only.
        """
        ops = self.ops
        # As received, and a copy of a batch's array: the delay line keeps it for later.
        command = np.array(command, dtype=float) if ops.batch else float(command)
        delayed = command
        for tap, past in zip(self._taps, self._history):
            delayed = ops.where(tap, past, delayed)
        if commit and self._history:
            self._history = [command] + self._history[:-1]
        applied, saturated, rejected = saturate(delayed, self.limit, ops)
        if ops.any(self.dynamic):
            applied = ops.where(self.dynamic, actuator_response(
                self.held, applied, self.alpha, self.max_change, ops), applied)
        clipped = False
        if ops.any(self.semi):
            # A batch's d' near 0 asks for a damping beyond the float range: it is clipped.
            with np.errstate(over='ignore') if ops.batch else nullcontext():
                force, clipped, damping, over = damper_force(
                    applied, travel_rate, self.damping, self.damping_min, self.damping_max,
                    self.beta, self.limit, ops)
            applied = ops.where(self.semi, force, applied)
            clipped = self.semi & clipped
            saturated = saturated | (self.semi & over)
            if commit:
                self.damping = ops.where(self.semi, damping, self.damping)
        if commit:
            self.held = applied
        return ForceCommand(command, applied, saturated, rejected, clipped)
