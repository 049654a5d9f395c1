"""
The half car: body heave and pitch on a front and a rear corner (4 degrees of freedom).

State ``x = (z, z', theta, theta', z_wf, z_wf', z_wr, z_wr')``: body heave at the centre of
gravity (m, m/s), body pitch (rad, rad/s), front and rear wheel (m, m/s); deviations from
static equilibrium (gravity cancels). Forces ``u = (u_f, u_r)`` (N): one actuator per
corner between body and wheel, positive pushing the body up. Road: one ``(height,
velocity)`` pair per track (m, m/s), the rear track the front one delayed by the wheelbase.

Geometry (small pitch angles, linearised as in the standard half car): the body corners move
``z_f = z - a theta`` and ``z_r = z + b theta``, so that ``theta > 0`` lowers the front
(nose down). Per corner ``i``, with ``d_i = z_i - z_wi`` (the deflection, positive in
extension) and the suspension force ``S_i`` of
:class:`~suspension_sim.models.half_car_params.CornerParams`::

    T_i = k_ti (z_wi - z_gi) + c_ti (z_wi' - z_gi')        (tire: the dynamic tire load)
    F_i = u_i - S_i                                        (on the body corner, upwards)

    m_s z''      = F_f + F_r
    I_p theta''  = -a F_f + b F_r
    m_wi z_wi''  = S_i - T_i - u_i

The cubic spring acts on the deviation from static equilibrium, as in the quarter car. The
pitch inertia follows a load schedule with the radius of gyration fixed
(:meth:`~suspension_sim.models.half_car_params.HalfCarParams.pitch_inertia_at`).
"""

from __future__ import annotations

from suspension_msgs_py.arrayops import ops_for
from suspension_sim.models.actuator import ActuatorSettings
from suspension_sim.models.base import Corner, Track, VehicleModel
from suspension_sim.models.half_car_params import CONFIG_FILE, CornerParams, CORNERS

#: Each corner's measured channels, prefixed by the corner's name (``front_deflection``).
CORNER_CHANNELS = ('body_position', 'body_velocity', 'body_acceleration', 'wheel_position',
                   'wheel_velocity', 'wheel_acceleration', 'deflection', 'tire_load',
                   'road_height', 'road_velocity', 'applied_force')


def suspension_force(ops, deflection, rate, corner: CornerParams):
    """
    Return the suspension's force ``S`` (N) at a deflection (m) and its rate (m/s).

    ``S`` pushes the wheel up and the body corner down when the suspension is extended
    (``deflection > 0``). The cubic and friction terms are skipped when no member has them.
    """
    force = corner.spring_linear * deflection
    if ops.any(corner.spring_cubic != 0.0):
        force = force + corner.spring_cubic * deflection * deflection * deflection
    damping = ops.where(rate > 0.0, corner.damping_extension, corner.damping_compression)
    force = force + damping * rate
    if ops.any(corner.friction_force != 0.0):
        force = force + corner.friction_force * ops.tanh(corner.friction_scaling * rate)
    return force


def tire_load(wheel_position, wheel_velocity, road, corner: CornerParams):
    """Return one corner's dynamic tire load ``k_t (z_w - z_g) + c_t (z_w' - z_g')`` (N)."""
    height, velocity = road
    return (corner.tire_stiffness * (wheel_position - height)
            + corner.tire_damping * (wheel_velocity - velocity))


class HalfCarModel(VehicleModel):
    """
    The half car on the vehicle-model seam (see the module's equations).

    Parameters are a :class:`~suspension_sim.models.half_car_params.HalfCarParams`; each
    value may be a float (one run) or an ``(N,)`` array (a batch, whose state components are
    then ``(N,)`` arrays too).
    """

    NAME = 'half_car'
    STATES = ('heave_position', 'heave_velocity', 'pitch_angle', 'pitch_rate',
              'front_wheel_position', 'front_wheel_velocity', 'rear_wheel_position',
              'rear_wheel_velocity')
    ACTUATORS = tuple(f'force_{corner}' for corner in CORNERS)
    TRACKS = (Track('front'), Track('rear', 'wheelbase'))
    CHANNELS = (('heave_position', 'heave_velocity', 'heave_acceleration', 'pitch_angle',
                 'pitch_rate', 'pitch_acceleration')
                + tuple(f'{corner}_{name}' for corner in CORNERS for name in CORNER_CHANNELS)
                + ('sprung_mass',))
    CONFIG = CONFIG_FILE
    COMFORT_CHANNELS = ('heave_acceleration', 'pitch_acceleration')

    @staticmethod
    def dynamics(x: tuple, u: tuple, road: tuple, params, sprung_mass) -> tuple:
        """Return ``dx/dt`` (the module's equations) in the order of :attr:`STATES`."""
        ops = ops_for(x[0])
        heave, heave_rate, pitch, pitch_rate, wheel_f, rate_f, wheel_r, rate_r = x
        force_f, force_r = u
        a = params.cg_to_front
        b = params.cg_to_rear
        front, rear = params.front, params.rear
        spring_f = suspension_force(ops, heave - a * pitch - wheel_f,
                                    heave_rate - a * pitch_rate - rate_f, front)
        spring_r = suspension_force(ops, heave + b * pitch - wheel_r,
                                    heave_rate + b * pitch_rate - rate_r, rear)
        body_f = force_f - spring_f
        body_r = force_r - spring_r
        heave_acc = (body_f + body_r) / sprung_mass
        pitch_acc = (b * body_r - a * body_f) / params.pitch_inertia_at(sprung_mass)
        acc_f = (spring_f - tire_load(wheel_f, rate_f, road[0], front) - force_f) \
            / front.unsprung_mass
        acc_r = (spring_r - tire_load(wheel_r, rate_r, road[1], rear) - force_r) \
            / rear.unsprung_mass
        return (heave_rate, heave_acc, pitch_rate, pitch_acc, rate_f, acc_f, rate_r, acc_r)

    @staticmethod
    def outputs(x: tuple, u: tuple, road: tuple, params, sprung_mass) -> tuple:
        """Return the measured channels (:attr:`CHANNELS`) at ``x`` under ``u``."""
        rates = HalfCarModel.dynamics(x, u, road, params, sprung_mass)
        heave, heave_rate, pitch, pitch_rate = x[:4]
        heave_acc, pitch_acc = rates[1], rates[3]
        arms = (-params.cg_to_front, params.cg_to_rear)
        corners = (params.front, params.rear)
        channels = [heave, heave_rate, heave_acc, pitch, pitch_rate, pitch_acc]
        for i, corner in enumerate(corners):
            arm = arms[i]
            wheel, wheel_rate, wheel_acc = x[4 + 2 * i], x[5 + 2 * i], rates[5 + 2 * i]
            body = heave + arm * pitch
            channels += [body, heave_rate + arm * pitch_rate, heave_acc + arm * pitch_acc,
                         wheel, wheel_rate, wheel_acc, body - wheel,
                         tire_load(wheel, wheel_rate, road[i], corner), road[i][0], road[i][1],
                         u[i]]
        channels.append(sprung_mass)
        return tuple(channels)

    @staticmethod
    def static_tire_loads(params, sprung_mass) -> tuple:
        """
        Each tire's static load (N) at ``sprung_mass`` (kg), front then rear.

        The body's weight splits by the lever rule, ``b / (a + b)`` on the front axle and
        ``a / (a + b)`` on the rear; each wheel adds its own weight.
        """
        wheelbase = params.wheelbase
        g = params.gravity
        return ((sprung_mass * params.cg_to_rear / wheelbase + params.front.unsprung_mass) * g,
                (sprung_mass * params.cg_to_front / wheelbase + params.rear.unsprung_mass) * g)

    @staticmethod
    def corners(params) -> tuple[Corner, ...]:
        """
        Return the front and rear corners as quarter cars.

        Each carries its lever-rule share of the body, ``b / L`` on the front and ``a / L``
        on the rear, on its own suspension, wheel and tire.
        """
        wheelbase = params.wheelbase
        shares = (params.cg_to_rear / wheelbase, params.cg_to_front / wheelbase)
        return tuple(Corner(name, f'{name}_', share, getattr(params, name))
                     for name, share in zip(CORNERS, shares))

    @staticmethod
    def actuator_settings(params) -> tuple:
        """Return each corner's actuator: ideal (no delay or lag), saturated at its limit."""
        return tuple(ActuatorSettings(getattr(params, name).actuator_force_limit, params.step)
                     for name in CORNERS)
