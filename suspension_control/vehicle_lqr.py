"""
Multi-input LQR (beyond the paper): one full-state feedback over every actuator of a vehicle.

The law is ``u = -K x`` on the vehicle's linear model (:class:`~.vehicle.VehicleContext`;
for the half car the state is ``x = (d_f, d_r, z', theta', z_wf - z_gf, z_wr - z_gr,
z_wf', z_wr')``, docs/half-car.md), measured every update: the travels, the body's heave
and pitch velocities, the tire deflections (the road height under each wheel, a
road-profile sensor) and the wheel velocities. ``K`` (m x n) minimises::

    J = int q_z a_z^2 + q_p a_p^2 + q_t (d_f^2 + d_r^2) + q_d (e_f^2 + e_r^2)
            + r (u_f^2 + u_r^2) dt

(:func:`~.vehicle.vehicle_cost`: the accelerations' dependence on ``u`` gives the cross
term N) on the model linearised at its nominal mass; python-control's ``lqr`` solves the
Riccati equation. A gain set whose closed loop is unstable at the nominal, lowest or
highest sprung mass is refused. Unlike an LQR per corner, the front and rear forces each
read the whole state: the law coordinates them on the body's heave and pitch.

Reference: M. Hrovat, "Survey of advanced suspension developments and related optimal
control applications", Automatica 33(10), 1997, pp. 1781-1817 (LQR on the half car and its
weights, section 4).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from suspension_control.statespace import times
from suspension_control.vehicle import (checked_stable, member_columns, vehicle_cost,
                                        VEHICLE_WEIGHT_GAINS, VehicleContext, VehicleController)


def vehicle_lqr_gain(gains: dict[str, Any], context: VehicleContext) -> np.ndarray:
    """Return ``K`` (m x n) of ``u = -K x`` for the weights ``gains`` at the nominal mass."""
    import control  # python-control: imported on use

    model = context.nominal
    q, r, n = vehicle_cost(model, gains)
    # scipy's Riccati solver, as the quarter car's LQR (linear_design.lqr_gain).
    gain, _, _ = control.lqr(model.a, model.b, q, r, n, method='scipy')
    return np.asarray(gain, dtype=float)


class VehicleLQRController(VehicleController):
    """
    ``u = -K x`` over every actuator (see the module docstring).

    Gains
    -----
    weight_heave : float
        q_z (1/(m/s^2)^2). Default 1.
    weight_pitch : float
        q_p (1/(rad/s^2)^2). Default 1: 1 rad/s^2 of pitch, about 1.3-1.5 m/s^2 at the
        axles, weighs as 1 m/s^2 of heave.
    weight_travel : float
        q_t (1/m^2). Default 2e3: 2.2 cm of travel weighs as 1 m/s^2.
    weight_tire : float
        q_d (1/m^2). Default 1e4: 1 cm of tire deflection (2 kN of tire load) as 1 m/s^2.
    weight_force : float
        r (1/N^2). Default 1e-7: 3 kN as 1 m/s^2.

    """

    NAME = 'vehicle_lqr'
    LABEL = 'LQR (multi-input)'
    GAINS = VEHICLE_WEIGHT_GAINS

    @classmethod
    def _check_stability(cls, gains: dict[str, Any], context: VehicleContext) -> None:
        checked_stable(vehicle_lqr_gain(gains, context), context, cls.NAME)

    def _configure(self) -> None:
        members = [vehicle_lqr_gain(g, c)
                   for g, c in zip(self.member_gains, self.member_contexts)]
        #: K, each entry the members' shared float or an (N,) array.
        self.gain = [[member_columns([float(k[i, j]) for k in members])
                      for j in range(members[0].shape[1])] for i in range(members[0].shape[0])]

    def _compute(self, t: float, dt: float, x: list, ok) -> list:
        return [-force for force in times(self.gain, x)]
