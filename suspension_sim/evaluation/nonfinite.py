"""
A run that went non-finite: where it did, and the likely cause, in one line.

Fixed-step RK4 is stable only while every rate of the plant times the step stays inside
its stability region: about 2.83 along the imaginary axis (an undamped mode, omega h) and
2.79 along the negative real axis (a damping or friction rate, c/m h). A value within the
configured bounds can still leave it (a stiff tire on a light wheel), and the states then
grow to inf and NaN. :func:`diagnose` finds the first non-finite sample and names the
plant field whose rate is furthest beyond its limit (springs and dampers before the
bounded friction terms); when none is beyond it, the law's output (the force applied just
before) or an unstable loop.
"""

from __future__ import annotations

import math

import numpy as np
from suspension_sim.params import PlantParams

#: RK4's stability boundary along the imaginary and the negative real axis (lambda h).
RK4_OSCILLATORY = 2.83
RK4_DAMPED = 2.79
#: The channels whose first non-finite value marks the run as diverged.
STATE_CHANNELS = ('body_position', 'body_velocity', 'wheel_position', 'wheel_velocity',
                  'body_acceleration', 'deflection', 'tire_load')


def plant_rates(plant: PlantParams, deflection: float) -> dict[str, tuple[float, float]]:
    """
    Return field -> (rate in 1/s, RK4's limit for it) of each of the plant's terms.

    ``deflection`` (m) is where the cubic spring's stiffness is taken (the travel limit:
    a diverging run's own deflections say nothing of its cause). The rates: omega =
    sqrt(k/m) for springs, c/m for dampers, F k / m for the friction terms (the slope of
    ``F tanh(k v)`` at rest); m is the wheel's mass, the body's for the body's friction.
    """
    m_c, m_w = plant.sprung_mass_min, plant.unsprung_mass
    rates = {
        'spring_linear': (math.sqrt(plant.spring_linear / m_w), RK4_OSCILLATORY),
        'spring_cubic': (math.sqrt(3.0 * plant.spring_cubic * deflection ** 2 / m_w),
                         RK4_OSCILLATORY),
        'tire_stiffness': (math.sqrt(plant.tire_stiffness / m_w), RK4_OSCILLATORY),
        'damping_extension': (plant.damping_extension / m_w, RK4_DAMPED),
        'damping_compression': (plant.damping_compression / m_w, RK4_DAMPED),
        'tire_damping': (plant.tire_damping / m_w, RK4_DAMPED),
        'friction_suspension': (plant.friction_suspension_force
                                * plant.friction_suspension_scaling / m_w, RK4_DAMPED),
        'friction_body': (plant.friction_body_force * plant.friction_body_scaling / m_c,
                          RK4_DAMPED),
    }
    if plant.bump_stop:
        rates['bump_stop.stiffness'] = (math.sqrt(plant.bump_stop_stiffness / m_w),
                                        RK4_OSCILLATORY)
        rates['bump_stop.damping'] = (plant.bump_stop_damping / m_w, RK4_DAMPED)
    return rates


def first_non_finite(channels) -> tuple[int, str] | None:
    """Return (sample, channel) of the first non-finite state value, or None."""
    found = None
    for name in STATE_CHANNELS:
        if name not in channels:
            continue
        bad = np.flatnonzero(~np.isfinite(np.asarray(channels[name], dtype=float)))
        if bad.size and (found is None or bad[0] < found[0]):
            found = (int(bad[0]), name)
    return found


def diagnose(t, channels, plant: PlantParams, controller: str) -> str | None:
    """
    Return one line on where a run went non-finite and the likely cause; None if it did not.

    ``t`` (s) and ``channels`` are the run's samples (``RunRecord.t``, ``.channels``; the
    force applied is ``force`` or ``applied_force``).
    """
    found = first_non_finite(channels)
    if found is None:
        return None
    index, name = found
    where = f'the run went non-finite at t = {float(t[index]):.6g} s ({name})'
    rates = plant_rates(plant, plant.travel_limit)
    # Springs and dampers first: a friction term's force is bounded (tanh), so a fast
    # friction rate chatters rather than diverges unless nothing else is beyond the limit.
    beyond = sorted(((name.startswith('friction'), -rate * plant.step / limit, name)
                     for name, (rate, limit) in rates.items() if rate * plant.step > limit))
    if beyond:
        field = beyond[0][2]
        rate, limit = rates[field]
        return (f'{where}: likely cause {field} in plant.yaml: its rate {rate:.3g} 1/s '
                f'times the step {plant.step:g} s is {rate * plant.step:.3g}, beyond '
                f"RK4's stability limit {limit} (lower it, or the step)")
    force = channels.get('force', channels.get('applied_force'))
    if force is not None and index > 0:
        last = float(np.asarray(force, dtype=float)[index - 1])
        return (f"{where}: likely cause the {controller} law's output (the force applied "
                f'just before was {last:.6g} N, the actuator limit '
                f'{plant.actuator_force_limit:g} N): an unstable loop; check its gains')
    return f'{where}: the loop is unstable; check the gains and plant.yaml'


def non_finite_scores(scores: dict, names) -> list[str]:
    """Return the names among ``names`` whose score is NaN or infinite."""
    return [n for n in names if n in scores and isinstance(scores[n], float)
            and not math.isfinite(scores[n])]
