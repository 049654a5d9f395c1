"""
The half car linearised at its nominal point, in the standard form the vehicle laws use.

No friction, the linear springs, each corner's mean damping ``c_i = (c_ext,i + c_comp,i) /
2``; the sprung mass given (the pitch inertia follows it,
:meth:`~suspension_sim.models.half_car_params.HalfCarParams.pitch_inertia_at`). State::

    x = (d_f, d_r, z', theta', e_f, e_r, z_wf', z_wr')

the travels ``d_f = z - a theta - z_wf``, ``d_r = z + b theta - z_wr`` (m), the heave and
pitch velocities (m/s, rad/s), the tire deflections ``e_i = z_wi - z_gi`` (m) and the wheel
velocities (m/s); forces ``u = (u_f, u_r)`` (N); road velocities ``w = (z_gf', z_gr')``
(m/s). With ``S_i = k_i d_i + c_i d_i'`` (``d_f' = z' - a theta' - z_wf'``, ``d_r' = z' +
b theta' - z_wr'``) and ``T_i = k_ti e_i + c_ti (z_wi' - z_gi')``::

    d_i'     = d_i'  (above)
    z''      = (u_f - S_f + u_r - S_r) / m_s
    theta''  = (-a (u_f - S_f) + b (u_r - S_r)) / I_p
    e_i'     = z_wi' - z_gi'
    z_wi''   = (S_i - T_i - u_i) / m_wi

The model's own equations (:mod:`.half_car`) at these values; ``tests/test_half_car_laws.py``
checks one against the other.
"""

from __future__ import annotations

import numpy as np

#: The state of the standard form, in order.
STATES = ('front_travel', 'rear_travel', 'heave_velocity', 'pitch_rate', 'front_tire_deflection',
          'rear_tire_deflection', 'front_wheel_velocity', 'rear_wheel_velocity')

#: How each state is read from the half car's channels: ``((channel, coefficient), ...)``.
STATE_CHANNELS = (
    (('front_deflection', 1.0),), (('rear_deflection', 1.0),), (('heave_velocity', 1.0),),
    (('pitch_rate', 1.0),), (('front_wheel_position', 1.0), ('front_road_height', -1.0)),
    (('rear_wheel_position', 1.0), ('rear_road_height', -1.0)),
    (('front_wheel_velocity', 1.0),), (('rear_wheel_velocity', 1.0),))


def linear_half_car(params, sprung_mass: float) -> dict[str, np.ndarray]:
    """
    Return the matrices of the linear half car at ``sprung_mass`` (kg).

    ``a`` (8x8), ``b`` (8x2), ``e`` (8x2) of ``x' = A x + B u + E w``; ``comfort_c``
    (2x8) and ``comfort_d`` (2x2) of the heave and pitch accelerations; ``travel`` and
    ``tire`` (2x8), the rows of the travels and the tire deflections.
    """
    a_cg, b_cg = params.cg_to_front, params.cg_to_rear
    inertia = params.pitch_inertia_at(sprung_mass)
    unit = np.eye(8)
    rates = (unit[2] - a_cg * unit[3] - unit[6], unit[2] + b_cg * unit[3] - unit[7])
    arms = (-a_cg, b_cg)
    a = np.zeros((8, 8))
    b = np.zeros((8, 2))
    e = np.zeros((8, 2))
    for i, corner in enumerate((params.front, params.rear)):
        damping = 0.5 * (corner.damping_extension + corner.damping_compression)
        spring = corner.spring_linear * unit[i] + damping * rates[i]          # S_i
        tire = corner.tire_stiffness * unit[4 + i] + corner.tire_damping * unit[6 + i]
        a[i] = rates[i]
        a[2] -= spring / sprung_mass
        b[2, i] = 1.0 / sprung_mass
        a[3] -= arms[i] * spring / inertia
        b[3, i] = arms[i] / inertia
        a[4 + i] = unit[6 + i]
        e[4 + i, i] = -1.0
        a[6 + i] = (spring - tire) / corner.unsprung_mass
        b[6 + i, i] = -1.0 / corner.unsprung_mass
        e[6 + i, i] = corner.tire_damping / corner.unsprung_mass
    return {'a': a, 'b': b, 'e': e, 'comfort_c': a[2:4].copy(), 'comfort_d': b[2:4].copy(),
            'travel': unit[0:2].copy(), 'tire': unit[4:6].copy()}
