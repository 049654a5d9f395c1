"""
Batched closed-loop steps per second at N = 1, 64, 1024, 4096, against scalar simulate.

Run: ``.venv/bin/python benchmarks/bench_batch.py [--scenario bump] [--duration 1]
[--repeat 3] [--sizes 1,64,1024,4096]``.

For TDANNC (the heaviest law: TDC plus the adaptive RBF weights) and the passive
suspension, the scalar ``simulate.run`` and ``run_batch`` with N identical members run one
after the other, each ``--repeat`` times interleaved (so a load change on a shared machine
hits both), best time kept; on one core (the batch is plain numpy, single-threaded). A
member-step is one closed-loop step of one member; the ratio is member-steps/s over the
scalar loop's steps/s measured in the same run. Prints figures; nothing is asserted.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import os
import platform
import time

import numpy as np
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

CONTROLLERS = ('tdannc', 'passive')


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def check(scenario, controller: str) -> float:
    """Largest relative difference of the batch's acc_rms from the scalar run's (N = 3)."""
    ref = score_result(run(scenario, controller))['acc_rms']
    batch = run_batch(scenario, controller, [Member()] * 3).scores['acc_rms']
    return float(np.max(np.abs(batch - ref)) / abs(ref))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='bump')
    parser.add_argument('--duration', type=float, default=1.0,
                        help='sim time per run, s (default 1: the rate does not depend on it)')
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--sizes', default='1,64,1024,4096')
    args = parser.parse_args()
    sizes = [int(v) for v in args.sizes.split(',')]

    scenario = replace(load_scenario(args.scenario), duration=args.duration,
                       score_end=min(load_scenario(args.scenario).score_end, args.duration))
    steps = int(round(args.duration / load_plant().step))
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, numpy {np.__version__}, {platform.platform()}')
    print(f'scenario {scenario.name}: {args.duration:g} s ({steps} steps per member), '
          f'best of {args.repeat}, interleaved; one core')
    print(f'{"controller":<11}{"runner":<9}{"N":>6}{"time s":>10}{"member-steps/s":>16}'
          f'{"vs scalar":>11}')
    for controller in CONTROLLERS:
        best = {n: float('inf') for n in ['scalar'] + sizes}
        for _ in range(args.repeat):
            best['scalar'] = min(best['scalar'], timed(lambda: run(scenario, controller)))
            for n in sizes:
                members = [Member()] * n
                best[n] = min(best[n], timed(lambda: run_batch(scenario, controller, members)))
        scalar_rate = steps / best['scalar']
        print(f'{controller:<11}{"scalar":<9}{1:>6}{best["scalar"]:>10.3f}'
              f'{scalar_rate:>16.0f}{1.0:>10.1f}x')
        for n in sizes:
            rate = n * steps / best[n]
            print(f'{controller:<11}{"batch":<9}{n:>6}{best[n]:>10.3f}{rate:>16.0f}'
                  f'{rate / scalar_rate:>10.1f}x')
        print(f'{controller}: batch N=3 acc_rms vs scalar: max relative difference '
              f'{check(scenario, controller):.1e}')


if __name__ == '__main__':
    main()
