"""
The nonlinear quarter car of the paper (eqs. 1-6), integrated with fixed-step RK4.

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
g``, so that the total tire force, static load included, never pulls the wheel down. The
actuator between command and force (:class:`Actuator`) is a pure delay, the saturation, a
rate limit and a first-order lag. The plain-float arithmetic (no numpy in the
inner loop) is deliberate: for four states it is several times faster than array code.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import math
from typing import Callable, Sequence

from suspension_msgs_py.timebase import grid_interval, step_grid
from suspension_msgs_py.topics import PASSIVE_FORCE, STATE_CHANNELS
from suspension_sim.params import MassSchedule, PlantParams
from suspension_sim.roads import road_on_grid

State = tuple[float, float, float, float]
REST: State = (0.0, 0.0, 0.0, 0.0)


def accelerations(state: Sequence[float], force: float, road_height: float,
                  road_velocity: float, sprung_mass: float,
                  p: PlantParams) -> tuple[float, float]:
    """
    Body and wheel accelerations ``(x_c'', x_w'')`` in m/s^2 (eq. 1).

    Parameters
    ----------
    state : sequence of 4 floats
        ``(x_c, x_c', x_w, x_w')`` in m and m/s.
    force : float
        Actuator force F (N) as applied (already saturated).
    road_height, road_velocity : float
        x_g (m) and x_g' (m/s) at the tire.
    sprung_mass : float
        m_c at this instant (kg).
    p : PlantParams
        Plant parameters.

    """
    x_c, v_c, x_w, v_w = state
    defl = x_c - x_w
    defl_rate = v_c - v_w
    spring = p.spring_linear * defl + p.spring_cubic * defl * defl * defl
    if p.bump_stop:
        spring += bump_stop_force(defl, defl_rate, p.travel_limit, p.bump_stop_stiffness,
                                  p.bump_stop_damping)
    damping = (p.damping_extension if defl_rate > 0.0 else p.damping_compression) * defl_rate
    damping += p.friction_suspension_force * math.tanh(p.friction_suspension_scaling * defl_rate)
    guide = p.friction_body_force * math.tanh(p.friction_body_scaling * v_c)
    tire = p.tire_stiffness * (x_w - road_height) + p.tire_damping * (v_w - road_velocity)
    if p.tire_liftoff:
        tire = min(tire, (sprung_mass + p.unsprung_mass) * p.gravity)
    acc_c = (-spring - damping - guide + force) / sprung_mass
    acc_w = (spring + damping - tire - force) / p.unsprung_mass
    return acc_c, acc_w


def bump_stop_force(deflection: float, deflection_rate: float, limit: float,
                    stiffness: float, damping: float) -> float:
    """
    Force (N) of the elastic stop beyond ``+/- limit`` (m), in the spring's sign convention.

    Parameters
    ----------
    deflection, deflection_rate : float
        d = x_c - x_w (m) and d' (m/s).
    limit : float
        Travel d_max (m) at which the stop is touched, either way (bump or rebound).
    stiffness, damping : float
        k_bs (N/m) and C_bs (N s/m) of the stop while in contact.

    Returns
    -------
    float
        0 within the travel; beyond it, ``sign(d) max(0, k_bs (|d| - d_max) + C_bs sign(d)
        d')``: the stop pushes the body back towards the travel and never pulls.

    """
    over = abs(deflection) - limit
    if over <= 0.0:
        return 0.0
    sign = 1.0 if deflection > 0.0 else -1.0
    return sign * max(0.0, stiffness * over + damping * sign * deflection_rate)


def tire_load(state: Sequence[float], road_height: float, road_velocity: float,
              p: PlantParams, sprung_mass: float | None = None) -> float:
    """
    Dynamic tire load ``F_dyn = k_t (x_w - x_g) + C_t (x_w' - x_g')`` in N (eq. 8).

    With ``p.tire_liftoff`` it is at most the static load ``(m_c + m_w) g`` at
    ``sprung_mass`` (kg; default the nominal m_c): the tire is then off the road.
    """
    load = (p.tire_stiffness * (state[2] - road_height)
            + p.tire_damping * (state[3] - road_velocity))
    if p.tire_liftoff:
        mass = p.sprung_mass if sprung_mass is None else sprung_mass
        load = min(load, (mass + p.unsprung_mass) * p.gravity)
    return load


def stage_times(k: int, step: float, substeps: int) -> list[float]:
    """Return the instants (s) at which step ``k`` needs the road, on the road grid."""
    interval = grid_interval(step, substeps)
    return [i * interval for i in step_grid(k, substeps)]


def rk4_step(state: Sequence[float], t: float, step: float, substeps: int, force: float,
             road_heights: Sequence[float], road_velocities: Sequence[float],
             mass: MassSchedule, p: PlantParams) -> State:
    """
    Advance the state by one fixed step with ``substeps`` classical RK4 sub-steps.

    ``road_heights`` and ``road_velocities`` are the road at the step's :func:`stage_times`;
    the force is held constant over the step (zero-order hold).
    """
    h = step / substeps
    x_c, v_c, x_w, v_w = state
    for j in range(substeps):
        t0 = t + j * h
        i = 2 * j
        g0, g1, g2 = road_heights[i], road_heights[i + 1], road_heights[i + 2]
        r0, r1, r2 = road_velocities[i], road_velocities[i + 1], road_velocities[i + 2]
        m0, m1, m2 = mass(t0), mass(t0 + 0.5 * h), mass(t0 + h)

        a1c, a1w = accelerations((x_c, v_c, x_w, v_w), force, g0, r0, m0, p)
        s2 = (x_c + 0.5 * h * v_c, v_c + 0.5 * h * a1c, x_w + 0.5 * h * v_w, v_w + 0.5 * h * a1w)
        a2c, a2w = accelerations(s2, force, g1, r1, m1, p)
        s3 = (x_c + 0.5 * h * s2[1], v_c + 0.5 * h * a2c,
              x_w + 0.5 * h * s2[3], v_w + 0.5 * h * a2w)
        a3c, a3w = accelerations(s3, force, g1, r1, m1, p)
        s4 = (x_c + h * s3[1], v_c + h * a3c, x_w + h * s3[3], v_w + h * a3w)
        a4c, a4w = accelerations(s4, force, g2, r2, m2, p)

        x_c += h / 6.0 * (v_c + 2.0 * s2[1] + 2.0 * s3[1] + s4[1])
        v_c += h / 6.0 * (a1c + 2.0 * a2c + 2.0 * a3c + a4c)
        x_w += h / 6.0 * (v_w + 2.0 * s2[3] + 2.0 * s3[3] + s4[3])
        v_w += h / 6.0 * (a1w + 2.0 * a2w + 2.0 * a3w + a4w)
    return (x_c, v_c, x_w, v_w)


@dataclass(frozen=True)
class ForceCommand:
    """
    What the actuator did with a commanded force.

    ``applied`` is the force used over the step (N); ``saturated`` says it was clipped to the
    limit; ``rejected`` says the command was not finite and the passive force (0 N) was used.
    """

    commanded: float
    applied: float
    saturated: bool
    rejected: bool


def actuate(command: float, limit: float) -> ForceCommand:
    """
    Saturate a commanded force to ``+/- limit``; a non-finite command becomes passive.

    This is the only way a force reaches :func:`rk4_step` in the project's runners, so a NaN
    or infinite command never reaches the integrator.
    """
    command = float(command)
    if not math.isfinite(command):
        return ForceCommand(command, PASSIVE_FORCE, False, True)
    if command > limit:
        return ForceCommand(command, limit, True, False)
    if command < -limit:
        return ForceCommand(command, -limit, True, False)
    return ForceCommand(command, command, False, False)


def actuator_response(previous: float, target: float, alpha: float, max_change: float) -> float:
    """
    Return the force (N) held over the next step, from the one held over the last.

    A first-order lag ``y_k = y_{k-1} + alpha (u_k - y_{k-1})`` with ``alpha = 1 -
    exp(-h / tau)`` (``alpha = 1``: no lag), exact for a step input, then a rate limit:
    ``|y_k - y_{k-1}| <= max_change`` (N per step; ``inf``: none). Plain arithmetic on floats
    or numpy arrays alike.
    """
    change = alpha * (target - previous)
    return previous + min(max(change, -max_change), max_change)


class Actuator:
    """
    The actuator between the commanded and the applied force.

    A command passes a pure delay of ``actuator_delay`` samples (passive before the first
    delayed command arrives), the saturation and non-finite guard of :func:`actuate`, then
    :func:`actuator_response` (lag and rate limit). With every option off it is exactly
    :func:`actuate`.
    """

    def __init__(self, params: PlantParams) -> None:
        self.limit = params.actuator_force_limit
        bandwidth = params.actuator_bandwidth
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * bandwidth * params.step) \
            if bandwidth > 0.0 else 1.0
        rate = params.actuator_rate_limit
        self.max_change = rate * params.step if rate > 0.0 else math.inf
        self.dynamic = self.alpha < 1.0 or rate > 0.0
        self.queue = [PASSIVE_FORCE] * params.actuator_delay
        self.held = PASSIVE_FORCE

    def apply(self, command: float, commit: bool = True) -> ForceCommand:
        """
        Return what the actuator applies over the next step for ``command`` (N).

        ``commanded`` is the command as received; ``commit=False`` leaves the state alone
        (to report what would be applied at the end of a run).
        """
        delayed = command
        if self.queue:
            delayed = self.queue[0]
            if commit:
                self.queue = self.queue[1:] + [command]
        saturated = actuate(delayed, self.limit)
        if not self.dynamic:
            out = saturated
        else:
            applied = actuator_response(self.held, saturated.applied, self.alpha,
                                        self.max_change)
            out = ForceCommand(saturated.commanded, applied, saturated.saturated,
                               saturated.rejected)
        if commit:
            self.held = out.applied
        return ForceCommand(float(command), out.applied, out.saturated, out.rejected)


@dataclass(frozen=True)
class PlantSample:
    """
    Everything measured at one sim instant ``t`` (s), SI units.

    Accelerations are those acting at ``t`` under ``applied_force``, the force held over the
    step that ended at ``t`` (what an accelerometer reads just before the next command).
    """

    t: float
    body_position: float
    body_velocity: float
    body_acceleration: float
    wheel_position: float
    wheel_velocity: float
    wheel_acceleration: float
    deflection: float
    tire_load: float
    road_height: float
    road_velocity: float
    applied_force: float
    sprung_mass: float


#: The measured channels of a :class:`PlantSample` (every field but ``t``), in the order the
#: state topic carries them.
SAMPLE_CHANNELS = STATE_CHANNELS
if tuple(f.name for f in fields(PlantSample) if f.name != 't') != STATE_CHANNELS:
    raise ImportError("PlantSample fields differ from the contract's STATE_CHANNELS")


class QuarterCar:
    """
    The quarter car with its fixed step, mass schedule and actuator.

    Parameters
    ----------
    params : PlantParams
        Validated plant parameters (step and sub-steps included).
    mass : MassSchedule, optional
        Sprung mass over time; default the constant nominal mass.

    """

    def __init__(self, params: PlantParams, mass: MassSchedule | None = None) -> None:
        low, high = (mass or params.mass_schedule()).extremes
        if low < params.sprung_mass_min or high > params.sprung_mass_max:
            raise ValueError(f'mass schedule outside [{params.sprung_mass_min:g}, '
                             f'{params.sprung_mass_max:g}] kg')
        self.params = params
        self.mass = mass or params.mass_schedule()
        self.step_size = params.step
        self.substeps = params.substeps

    def stage_times(self, k: int) -> list[float]:
        return stage_times(k, self.step_size, self.substeps)

    def sample(self, t: float, state: Sequence[float], applied_force: float,
               road_height: float, road_velocity: float) -> PlantSample:
        """Measure the plant at ``t`` with ``applied_force`` acting."""
        m_c = self.mass(t)
        acc_c, acc_w = accelerations(state, applied_force, road_height, road_velocity, m_c,
                                     self.params)
        return PlantSample(
            t, state[0], state[1], acc_c, state[2], state[3], acc_w, state[0] - state[2],
            tire_load(state, road_height, road_velocity, self.params, m_c),
            road_height, road_velocity, applied_force, m_c)

    def step(self, state: Sequence[float], t: float, applied_force: float,
             road_heights: Sequence[float], road_velocities: Sequence[float]) -> State:
        """Advance ``state`` from ``t`` to ``t + step`` with the road at :meth:`stage_times`."""
        return rk4_step(state, t, self.step_size, self.substeps, applied_force, road_heights,
                        road_velocities, self.mass, self.params)

    def road_samples(self, road: Callable[[float], tuple[float, float]],
                     k: int) -> tuple[list[float], list[float]]:
        """Evaluate a road function at step ``k``'s stage times."""
        grid = step_grid(k, self.substeps)
        return road_on_grid(road, grid[0], len(grid), grid_interval(self.step_size,
                                                                    self.substeps))
