"""The MPC's quadratic program: LQR when unconstrained, limits kept, preview used."""

import control
import numpy as np
import pytest
from suspension_control.linear_design import discretise, LinearQuarterCar, lqr_cost, LqrWeights
from suspension_control.mpc_design import MpcProblem, MpcSettings, UNCONSTRAINED
from suspension_sim.params import load_plant
from suspension_sim.roads import BumpRoad

PLANT = load_plant()
CAR = LinearQuarterCar.of(PLANT)
WEIGHTS = LqrWeights(body_acceleration=1.0, travel=1.0e4, tire_deflection=1.0e5,
                     force=1.0e-6)
PERIOD = 0.005


def settings(**changes):
    values = {'horizon': 40, 'period': PERIOD, 'force_limit': PLANT.actuator_force_limit,
              'travel_limit': 0.1, 'slack_weight': 1.0e8}
    values.update(changes)
    return MpcSettings(**values)


def test_unconstrained_the_first_move_is_the_discrete_lqr_law():
    problem = MpcProblem(CAR, WEIGHTS, settings(force_limit=1e9))
    a_d, b_d, _ = discretise(CAR, PERIOD)
    q, r, n = lqr_cost(CAR, WEIGHTS)
    gain, _, _ = control.dlqr(a_d, b_d, q * PERIOD, r * PERIOD, n * PERIOD)
    for x0 in ([0.01, 0.1, 0.001, -0.2], [-0.02, 0.3, -0.002, 0.5]):
        x0 = np.array(x0)
        # No limit binds: the unconstrained optimum, exact (not OSQP's 1e-6 tolerance).
        assert problem.solve(x0)[0] == pytest.approx(-(gain @ x0)[0], rel=1e-9)
        assert problem.last_status == UNCONSTRAINED


def closed_loop(problem, road_velocity, preview):
    """Run the MPC on the discretised linear car over a road; return travel, accel, u."""
    a_d, b_d, e_d = discretise(CAR, PERIOD)
    c_a, d_a = CAR.body_acceleration()
    horizon = problem.settings.horizon
    padded = np.concatenate([road_velocity, np.zeros(horizon)])
    x = np.zeros(4)
    travel, accel, forces = [], [], []
    for k in range(len(road_velocity)):
        ahead = padded[k:k + horizon] if preview else None
        u = problem.solve(x, ahead)[0]
        travel.append(x[0])
        accel.append((c_a @ x)[0] + d_a[0, 0] * u)
        forces.append(u)
        x = a_d @ x + b_d[:, 0] * u + e_d[:, 0] * padded[k]
    return np.array(travel), np.array(accel), np.array(forces)


def bump_velocity(duration=1.5):
    bump = BumpRoad(0.05, 5.0, 10.0)  # 10 cm high, 5 m long, at 10 m/s
    times = np.arange(0.0, duration, PERIOD) + 0.5 * PERIOD
    return np.array([bump(t)[1] for t in times])


def test_the_force_never_exceeds_its_limit():
    problem = MpcProblem(CAR, WEIGHTS, settings(force_limit=300.0))
    _, _, forces = closed_loop(problem, bump_velocity(), preview=False)
    assert np.abs(forces).max() <= 300.0
    assert np.abs(forces).max() > 299.0  # the limit was reached: the check had to hold


def test_the_travel_limit_holds_on_the_bump_where_it_can():
    free = MpcProblem(CAR, WEIGHTS, settings(travel_limit=1.0))
    travel, _, _ = closed_loop(free, bump_velocity(), preview=False)
    limit = 0.7 * np.abs(travel).max()  # tighter than the unconstrained law's travel
    problem = MpcProblem(CAR, WEIGHTS, settings(travel_limit=limit))
    travel, _, _ = closed_loop(problem, bump_velocity(), preview=True)
    assert np.abs(travel).max() <= limit * 1.01


def test_preview_gives_better_comfort_on_the_bump_at_no_more_travel():
    problem = MpcProblem(CAR, WEIGHTS, settings())
    travel_blind, accel_blind, _ = closed_loop(problem, bump_velocity(), preview=False)
    travel_seen, accel_seen, _ = closed_loop(problem, bump_velocity(), preview=True)
    rms = np.sqrt(np.mean(accel_seen ** 2)), np.sqrt(np.mean(accel_blind ** 2))
    assert rms[0] < 0.95 * rms[1]  # measured: 1.57 against 1.72 m/s^2 (-9 %)
    assert np.abs(travel_seen).max() <= np.abs(travel_blind).max() * 1.05
