"""
The nonlinear quarter car of the paper (eqs. 1-6), written once for one run and a batch.

State ``x = (x_c, x_c', x_w, x_w')``: body and wheel displacement (m) and velocity (m/s),
deviations from static equilibrium (gravity cancels). Inputs: the actuator force ``F`` (N,
between body and wheel, positive pushing the body up), the road height ``x_g`` (m) and
vertical velocity ``x_g'`` (m/s) under the tire, and the sprung mass ``m_c(t)`` (kg).

Forces (paper eqs. 2-5, docs/model.md)::

    F_s  = k_s d + k_ns d^3                         d  = x_c - x_w     (spring)
    F_c  = C_s1 d'  if d' > 0  else  C_s2 d'        d' = x_c' - x_w'   (damper)
           + F_f1 tanh(k_f1 d')                     (spring/damper friction)
    F_f  = F_f2 tanh(k_f2 x_c')                     (chassis guide friction, on the body)
    F_kt = k_t (x_w - x_g),  F_ct = C_t (x_w' - x_g')  (tire)

    m_c x_c'' = -F_s - F_c - F_f + F
    m_w x_w'' =  F_s + F_c - F_kt - F_ct - F

The dynamic tire load is ``F_dyn = F_kt + F_ct``. Two plant limits are options (off by
default, the paper's case): an elastic stop beyond the travel limit ``d_max``, added to the
spring, ``F_bs = sign(d) max(0, k_bs (|d| - d_max) + C_bs sign(d) d')`` when
``|d| > d_max`` (it pushes back, never pulls); and tire lift-off, ``F_dyn <= (m_c(t) + m_w)
g``, so that the total tire force, static load included, never pulls the wheel down.

The same functions serve a single run and a batch (:mod:`suspension_msgs_py.arrayops`):
on floats with :data:`~suspension_msgs_py.arrayops.SCALAR` (plain float arithmetic, several
times faster than numpy for four states) and on ``(N,)`` arrays with
:data:`~suspension_msgs_py.arrayops.ARRAY`, the parameters then floats (shared) or arrays
(one value per member) and the options bool masks; an optional term is skipped when no
member has it on. ``ops`` is picked from the state unless given.
"""

from __future__ import annotations

from suspension_msgs_py.arrayops import ops_for
from suspension_sim.models.base import Corner, Track, VehicleModel


def bump_stop_force(deflection, deflection_rate, limit, stiffness, damping, ops=None):
    """
    Force (N) of the elastic stop beyond ``+/- limit`` (m), in the spring's sign convention.

    Parameters
    ----------
    deflection, deflection_rate : float or ndarray
        d = x_c - x_w (m) and d' (m/s).
    limit : float or ndarray
        Travel d_max (m) at which the stop is touched, either way (bump or rebound).
    stiffness, damping : float or ndarray
        k_bs (N/m) and C_bs (N s/m) of the stop while in contact.
    ops : namespace, optional
        :data:`~suspension_msgs_py.arrayops.SCALAR` or ``ARRAY``; default from ``deflection``.

    Returns
    -------
    float or ndarray
        0 within the travel; beyond it, ``sign(d) max(0, k_bs (|d| - d_max) + C_bs sign(d)
        d')``: the stop pushes the body back towards the travel and never pulls.

    """
    ops = ops or ops_for(deflection)
    over = ops.abs(deflection) - limit
    sign = ops.where(deflection > 0.0, 1.0, -1.0)
    push = sign * ops.maximum(0.0, stiffness * over + damping * sign * deflection_rate)
    return ops.where(over > 0.0, push, 0.0)


def tire_force(wheel_position, wheel_velocity, road_height, road_velocity, params,
               sprung_mass, ops=None):
    """
    Dynamic tire load ``F_dyn = k_t (x_w - x_g) + C_t (x_w' - x_g')`` in N (eq. 8).

    Where ``params.tire_liftoff`` it is at most the static load ``(m_c + m_w) g`` at
    ``sprung_mass`` (kg): the tire is then off the road and pulls nothing.
    """
    ops = ops or ops_for(wheel_position)
    load = (params.tire_stiffness * (wheel_position - road_height)
            + params.tire_damping * (wheel_velocity - road_velocity))
    if ops.any(params.tire_liftoff):
        static, = QuarterCarModel.static_tire_loads(params, sprung_mass)
        load = ops.where(params.tire_liftoff, ops.minimum(load, static), load)
    return load


class QuarterCarModel(VehicleModel):
    """The paper's quarter car: one body, one wheel, one actuator between them, one track."""

    NAME = 'quarter_car'
    STATES = ('body_position', 'body_velocity', 'wheel_position', 'wheel_velocity')
    ACTUATORS = ('force',)
    TRACKS = (Track('road'),)
    #: Equal to the contract's ``STATE_CHANNELS`` (tests/test_plant.py checks it).
    CHANNELS = ('body_position', 'body_velocity', 'body_acceleration',
                'wheel_position', 'wheel_velocity', 'wheel_acceleration',
                'deflection', 'tire_load', 'road_height', 'road_velocity',
                'applied_force', 'sprung_mass')
    CONFIG = 'plant.yaml'
    COMFORT_CHANNELS = ('body_acceleration',)

    @staticmethod
    def dynamics(x, u, road, params, sprung_mass, ops=None, with_tire=False):
        """
        Return ``(x_c', x_c'', x_w', x_w'')`` (m/s, m/s^2) at ``x`` (eq. 1).

        Parameters
        ----------
        x : tuple of 4 floats or ndarrays
            ``(x_c, x_c', x_w, x_w')`` in m and m/s.
        u : tuple of 1
            The actuator force F (N) as applied (already saturated).
        road : tuple of 1 pair
            ``((x_g, x_g'),)``: the road under the tire (m, m/s).
        params : PlantParams or namespace
            Plant parameters (floats, or arrays of one value per member).
        sprung_mass : float or ndarray
            m_c at this instant (kg).
        ops : namespace, optional
            :data:`~suspension_msgs_py.arrayops.SCALAR` or ``ARRAY``; default from ``x``.
        with_tire : bool
            Also return the dynamic tire load ``F_dyn`` (N) as a fifth value, for
            :meth:`outputs` (which would otherwise compute it a second time).

        """
        ops = ops or ops_for(x[0])
        x_c, v_c, x_w, v_w = x
        force, = u
        (height, velocity), = road
        p = params
        defl = x_c - x_w
        rate = v_c - v_w
        spring = p.spring_linear * defl + p.spring_cubic * defl * defl * defl
        # Most steps touch no stop, and then adding its 0 would leave the spring as it is.
        if ops.any(p.bump_stop) and ops.any(ops.abs(defl) > p.travel_limit):
            spring = spring + ops.where(p.bump_stop, bump_stop_force(
                defl, rate, p.travel_limit, p.bump_stop_stiffness, p.bump_stop_damping, ops),
                0.0)
        damping = ops.where(rate > 0.0, p.damping_extension, p.damping_compression) * rate
        damping = damping + p.friction_suspension_force * ops.tanh(
            p.friction_suspension_scaling * rate)
        guide = p.friction_body_force * ops.tanh(p.friction_body_scaling * v_c)
        tire = tire_force(x_w, v_w, height, velocity, p, sprung_mass, ops)
        # -spring - damping is -(spring + damping) exactly: one sum serves both bodies.
        total = spring + damping
        acc_c = (-total - guide + force) / sprung_mass
        acc_w = (total - tire - force) / p.unsprung_mass
        if with_tire:
            return (v_c, acc_c, v_w, acc_w, tire)
        return (v_c, acc_c, v_w, acc_w)

    @staticmethod
    def outputs(x, u, road, params, sprung_mass, ops=None):
        """
        Return the measured channels (:attr:`CHANNELS`, SI units) at ``x``.

        The accelerations are those under the force ``u`` at this instant; the arguments
        are those of :meth:`dynamics`.
        """
        ops = ops or ops_for(x[0])
        x_c, v_c, x_w, v_w = x
        force, = u
        (height, velocity), = road
        _, acc_c, _, acc_w, tire = QuarterCarModel.dynamics(x, u, road, params, sprung_mass,
                                                            ops, with_tire=True)
        return (x_c, v_c, acc_c, x_w, v_w, acc_w, x_c - x_w, tire, height, velocity, force,
                sprung_mass)

    @staticmethod
    def static_tire_loads(params, sprung_mass):
        """Return the tire's static load ``((m_c + m_w) g,)`` (N) at ``sprung_mass`` (kg)."""
        return ((sprung_mass + params.unsprung_mass) * params.gravity,)

    @staticmethod
    def corners(params) -> tuple[Corner, ...]:
        """Return the one corner: the whole quarter car, its channels unprefixed."""
        return (Corner('corner', '', 1.0, params),)

    @staticmethod
    def actuator_settings(params) -> tuple:
        """Return the one actuator's settings: the plant's own (delay, lag, semi-active)."""
        return (params,)
