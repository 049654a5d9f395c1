"""
Multi-input MPC (beyond the paper): the constrained MPC over every actuator of a vehicle.

The quarter car's MPC (``mpc.py``) on the vehicle's linear model (:mod:`.vehicle`): every
``n``-th update it solves, from the measured state (the multi-input LQR's,
``vehicle_lqr.py``), the QP of :class:`~.mpc_design.MpcProblem` built on the model's
matrices (:meth:`~.mpc_design.MpcProblem.of_matrices`)::

    min  sum_{k<H} (q_z a_z,k^2 + q_p a_p,k^2 + q_t |d_k|^2 + q_d |e_k|^2 + r |u_k|^2) T
         + x_H' P x_H + rho sum_k |s_k|^2
    s.t. x_{k+1} = Ad x_k + Bd u_k + Ed w_k,  |u_i,k| <= F_max,i,
         |d_i,k| <= d_max,i + s_i,k,  s >= 0

with the forces held over ``T = 1 / rate``, ``P`` the discrete Riccati solution of the
same cost (unconstrained, the law is the discrete multi-input LQR), the travel limits soft.
OSQP solves it, set up once per member and warm-started. The rate, the hold between solves,
the fallback on a failed solve (``u = -K_d x`` clipped to the limits) and the batch (one
problem per member, solved in a loop: ``VECTORISED = False``) are the quarter-car MPC's
(:class:`~.mpc.MemberMpc`).

Preview (``vehicle_mpc_preview``). The road velocities ``w`` over the horizon, zero for the
plain MPC, come from two sources:

- the first track (the front wheel): the road ahead over the first ``Hp = min(H,
  round(preview_time * rate))`` steps, as the quarter car's ``mpc_preview`` reads it (a
  look-ahead sensor; ``preview_time = 0``: none);
- each later track (the rear wheel, ``wheelbase_preview``): the first track's road
  *measured* under the front wheel, delayed by the track's delay ``L / v`` (the wheelbase
  over the speed): the rear wheel meets at ``t + j T`` what the front wheel met at
  ``t + j T - L / v``. Where that instant is past, the law reads its record of the front
  road; where it is ahead (a horizon longer than ``L / v``), the front preview if it
  reaches, else the road velocity is taken as zero. This needs no look-ahead sensor, only
  the road under the front wheel (the tire deflection the state already reads).

References: the quarter-car MPC's (``mpc.py``); the wheelbase preview: A. G. Thompson and
C. E. M. Pearce, "Performance index for a preview active suspension applied to a
quarter-car model", Vehicle System Dynamics 35(1), 2001, and A. Hac, "Optimal linear
preview control of active vehicle suspension", Vehicle System Dynamics 21(1), 1992, pp.
167-195 (the rear wheel's preview from the front wheel).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from suspension_control.base import GainError, GainSpec
from suspension_control.linear_design import discretise_matrices
from suspension_control.mpc import divider, MemberMpc, MPC_GAINS
from suspension_control.mpc_design import discrete_lqr_of, MpcProblem, MpcSettings
from suspension_control.mpc_preview import PREVIEW_GAINS, preview_periods
from suspension_control.vehicle import (vehicle_cost, VEHICLE_WEIGHT_GAINS, VehicleContext,
                                        VehicleController)

WHEELBASE_GAINS = (
    GainSpec('wheelbase_preview', 'bool', "the rear road from the front wheel's measured "
             'road, delayed by the wheelbase over the speed'),
)


class VehicleMpcMember(MemberMpc):
    """
    One member's QP, warm start, hold and road record (floats); see the module docstring.

    The hold and the reset are the quarter-car MPC's (:class:`~.mpc.MemberMpc`).
    """

    def __init__(self, gains: dict[str, Any], context: VehicleContext, preview: bool) -> None:
        model = context.nominal
        period = 1.0 / gains['rate']
        q, r, n = vehicle_cost(model, gains)
        settings = MpcSettings(gains['horizon'], period, max(context.force_limits),
                               max(context.travel_limits), gains['slack_weight'],
                               gains['max_iterations'])
        self.problem = MpcProblem.of_matrices(
            discretise_matrices(model.a, model.b, model.e, period),
            (q * period, r * period, n * period), model.travel, context.force_limits,
            context.travel_limits, settings)
        self.rate = gains['rate']
        self.limits = np.array(context.force_limits)
        self.fallback = self.problem.terminal_gain
        self.updates_per_solve, self.loop_period = 1, 0.0
        self.solves = self.failures = self.iterations = 0
        self.forces = len(context.actuators)
        self.roads = model.e.shape[1]
        self.per = divider(gains['rate'], context.step)
        self.step = context.step
        self.front_periods = preview_periods(gains) if preview else 0
        self.delays = context.track_delays if preview and gains['wheelbase_preview'] else ()
        self.reset()

    def reset(self) -> None:
        """Solve at the next update, from a cold start, with no road recorded."""
        super().reset()
        self.force = np.zeros(self.forces)
        self.times: list[float] = []
        self.heights: list[float] = []

    def record(self, t: float, height: float) -> None:
        """Keep the first track's road height (m) measured at ``t`` (s), for the later tracks."""
        if not self.delays:
            return
        self.times.append(t)
        self.heights.append(height)
        keep = int(max(self.delays) / self.step) + 4 * self.per + 4
        if len(self.times) > 2 * keep:
            del self.times[:-keep], self.heights[:-keep]

    def road_velocities(self, t: float, now: float, ahead) -> np.ndarray | None:
        """
        Return ``w`` over the horizon (each step's tracks in turn), or None (zeros).

        ``now`` is the first track's road height (m) measured at ``t`` (s), ``ahead`` its
        heights at the coming plant steps (None without a front preview).
        """
        if not (self.front_periods or self.delays):
            return None
        horizon, period = self.problem.settings.horizon, 1.0 / self.rate
        w = np.zeros((horizon, self.roads))
        seen = len(ahead) if ahead is not None else 0

        def front(instant: float) -> float:
            """Return the first track's height at ``instant`` (s): recorded, seen ahead, or NaN."""
            if instant <= t:
                return float(np.interp(instant, self.times, self.heights))
            index = round((instant - t) / self.step)
            return float(ahead[index - 1]) if 1 <= index <= seen else math.nan

        if self.front_periods:
            heights = np.concatenate(([now], ahead[self.per - 1:self.front_periods * self.per:
                                                   self.per]))
            w[:self.front_periods, 0] = np.diff(heights) * self.rate
        for track, delay in enumerate(self.delays[1:], start=1):
            for j in range(horizon):
                start = t + j * period - delay
                velocity = (front(start + period) - front(start)) * self.rate
                w[j, track] = velocity if math.isfinite(velocity) else 0.0
        return w.ravel()

    def solve(self, state, preview) -> None:
        """Solve from ``state`` with the road velocities ahead (None: zero); hold ``u_0``."""
        x = np.array(state)
        try:
            forces = self.problem.solve(x, preview)[:self.forces]
        except RuntimeError:  # not solved: status in self.problem.last_status
            forces = np.full(self.forces, np.nan)
        self.solves += 1
        self.iterations = self.problem.last_iterations
        if not np.all(np.isfinite(forces)):  # OSQP failed, or its iterate was not finite
            self.failures += 1
            forces = -(self.fallback @ x)
        self.force = np.clip(forces, -self.limits, self.limits)


class VehicleMPCController(VehicleController):
    """
    The constrained MPC over every actuator, solved by OSQP at the gain ``rate``.

    Reads the multi-input LQR's state at the solves. A batch runs its members one by one in
    a loop (``VECTORISED = False``).

    Gains
    -----
    weight_heave, weight_pitch, weight_travel, weight_tire, weight_force : float
        The stage cost: the multi-input LQR's weights (``vehicle_lqr.py``, its defaults).
    horizon, rate, slack_weight, max_iterations
        The quarter-car MPC's (``mpc.py``; defaults 40 steps, 200 Hz, 1e8 1/m^2, 4000).

    """

    NAME = 'vehicle_mpc'
    LABEL = 'MPC (multi-input)'
    GAINS = VEHICLE_WEIGHT_GAINS + MPC_GAINS
    VECTORISED = False
    PREVIEW = False

    @classmethod
    def _check_stability(cls, gains: dict[str, Any], context: VehicleContext) -> None:
        if divider(gains['rate'], context.step) is None:
            raise GainError(f'rate: {gains["rate"]:g} Hz must divide the plant rate '
                            f'{1.0 / context.step:g} Hz')
        period = 1.0 / gains['rate']
        nominal = context.nominal
        a_d, b_d, _ = discretise_matrices(nominal.a, nominal.b, nominal.e, period)
        _, gain = discrete_lqr_of(a_d, b_d, *(m * period for m in vehicle_cost(nominal, gains)))
        for mass, model in context.models():
            a_d, b_d, _ = discretise_matrices(model.a, model.b, model.e, period)
            radius = float(np.max(np.abs(np.linalg.eigvals(a_d - b_d @ gain))))
            if not radius < 1.0:
                raise GainError(f'{cls.NAME}: the unconstrained closed loop of these weights '
                                f'is unstable at the sprung mass {mass:g} kg (spectral '
                                f'radius {radius:.4g})')

    def _configure(self) -> None:
        # One OSQP problem per member, each with its own warm start and road record.
        self._members = [VehicleMpcMember(g, c, self.PREVIEW)
                         for g, c in zip(self.member_gains, self.member_contexts)]
        self._road = self.context.channels.index(self.context.road_channels[0])

    def preview_steps(self) -> int:
        """Return the plant steps of the first track's road ahead the members read."""
        return max(m.front_periods * m.per for m in self._members)

    def _compute(self, t: float, dt: float, x: list, ok) -> list:
        road = self._values[self._road]
        if self.size is None:
            return list(self._member_force(self._members[0], t, dt, x, road, self.road_ahead))
        size = self.size
        columns = [np.broadcast_to(v, (size,)) for v in x]
        road, ok = np.broadcast_to(road, (size,)), np.broadcast_to(ok, (size,))
        forces = np.full((len(self.context.actuators), size), np.nan)  # not ok: a fault
        for i, member in enumerate(self._members):
            if ok[i]:
                ahead = None if self.road_ahead is None else self.road_ahead[:, i]
                forces[:, i] = self._member_force(member, t, dt, [float(c[i]) for c in columns],
                                                  float(road[i]), ahead)
        return list(forces)

    @staticmethod
    def _member_force(member: VehicleMpcMember, t: float, dt: float, x, road: float, ahead):
        member.record(t, road)
        if member.due(dt):
            member.solve(x, member.road_velocities(t, road, ahead))
        return member.force


class VehicleMPCPreviewController(VehicleMPCController):
    """
    The multi-input MPC with the front road ahead and the rear's wheelbase preview.

    Gains
    -----
    weight_heave, ..., max_iterations
        The multi-input MPC's (the same defaults).
    preview_time : float
        s of the front road seen ahead (a look-ahead sensor). Default 0.2 s; 0: none, the
        wheelbase preview alone.
    wheelbase_preview : bool
        The rear road from the front wheel's, delayed by the wheelbase over the speed.
        Default true.

    """

    NAME = 'vehicle_mpc_preview'
    LABEL = 'MPC with preview (multi-input)'
    GAINS = VehicleMPCController.GAINS + PREVIEW_GAINS + WHEELBASE_GAINS
    PREVIEW = True
