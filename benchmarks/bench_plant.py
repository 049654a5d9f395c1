"""
Plant steps per second on a 10 s scenario, and the ratio to scipy's solve_ivp.

Run: ``.venv/bin/python benchmarks/bench_plant.py [--scenario sine] [--repeat 5]``.
Prints figures measured side by side in this one run; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.plant import accelerations, QuarterCar, REST
from suspension_sim.scenario import load_scenario


def plant_only(car, road, steps, step):
    state = REST
    out = np.empty((steps + 1, 4))
    out[0] = state
    for k in range(steps):
        heights, velocities = car.road_samples(road, k)
        state = car.step(state, k * step, 0.0, heights, velocities)
        out[k + 1] = state
    return out


def ivp(params, road, mass, duration, t_eval, **options):
    def rhs(t, x):
        height, velocity = road(t)
        acc_c, acc_w = accelerations(x, 0.0, height, velocity, mass(t), params)
        return (x[1], acc_c, x[3], acc_w)

    return solve_ivp(rhs, (0.0, duration), list(REST), t_eval=t_eval, **options)


def best_of(repeat, fn):
    best, value = float('inf'), None
    for _ in range(repeat):
        start = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - start)
    return best, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='sine')
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()

    params = load_plant()
    scenario = load_scenario(args.scenario)
    car = QuarterCar(params)
    steps = int(round(scenario.duration / params.step))
    t = np.arange(steps + 1) * params.step
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, {platform.platform()}')
    print(f'scenario {scenario.name}: {scenario.duration:g} s at {1 / params.step:g} Hz '
          f'({steps} steps, {params.substeps} RK4 sub-step(s)), best of {args.repeat}')

    plant_s, states = best_of(args.repeat,
                              lambda: plant_only(car, scenario.road, steps, params.step))
    loop_s, loop = best_of(args.repeat, lambda: run(scenario, 'passive', plant=params))
    tight_s, tight = best_of(1, lambda: ivp(params, scenario.road, car.mass, scenario.duration,
                                            t, method='DOP853', rtol=1e-12, atol=1e-14,
                                            max_step=2e-4))
    loose_s, loose = best_of(args.repeat, lambda: ivp(params, scenario.road, car.mass,
                                                      scenario.duration, t, method='RK45',
                                                      rtol=1e-6, atol=1e-9))

    def error(y):
        return max(np.max(np.abs(y[0] - tight.y[0])), np.max(np.abs(y[2] - tight.y[2])))

    rows = [
        ('plant RK4 (this project)', plant_s, error(states.T)),
        ('closed loop, passive controller', loop_s,
         error((loop['body_position'], None, loop['wheel_position']))),
        ('solve_ivp RK45 rtol 1e-6', loose_s, error(loose.y)),
        ('solve_ivp DOP853 rtol 1e-12 (reference)', tight_s, 0.0),
    ]
    print(f'{"integrator":<42}{"time s":>9}{"steps/s":>12}{"vs plant":>10}{"max err m":>11}')
    for name, seconds, err in rows:
        print(f'{name:<42}{seconds:>9.3f}{steps / seconds:>12.0f}{seconds / plant_s:>9.1f}x'
              f'{err:>11.1e}')
    print(f'plant steps per second: {steps / plant_s:.0f}; solve_ivp RK45 takes '
          f'{loose_s / plant_s:.1f}x and DOP853 (tight) {tight_s / plant_s:.1f}x as long')


if __name__ == '__main__':
    main()
