"""
One default ``suspension tune`` and ``suspension study`` on 1 and 2 Dask workers, timed.

Both against the scalar simulate loop measured in the same run.
Run: ``.venv/bin/python benchmarks/bench_study.py [--controller tdannc] [--duration 2]
[--replicates 4] [--sweep default|quick] [--no-tune]``.

The tune is tune.yaml's default (its budget, swarm and the four paper roads) for one
controller, in this process. The study is study.yaml's sweep (``--sweep``: its default one,
as ``make run``'s atlas runs it, or the quick one) with every controller, ``--replicates``
replicates and ``--duration`` s runs, on a fresh embedded LocalCluster of
1 then 2 single-threaded workers (cluster start-up excluded; the two runs give the same
results.csv, checked). A run-step is one closed-loop step of one run. Prints figures;
nothing is asserted.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import logging
import os
import platform
import tempfile
import time

from suspension_sim.app.study import RESULTS, run_study
from suspension_sim.app.study_config import load_study, plan_study
from suspension_sim.app.tune import tune_controller
from suspension_sim.app.tune_config import load_tune
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario


def scalar_rate(controller: str, duration: float) -> float:
    """Steps/s of the scalar simulate loop on the study's road, best of 3."""
    scenario = replace(load_scenario('random_d'), duration=duration, score_end=duration)
    best = float('inf')
    for _ in range(3):
        start = time.perf_counter()
        run(scenario, controller)
        best = min(best, time.perf_counter() - start)
    return round(duration / load_plant().step) / best


def study_seconds(config, workers: int, out: str) -> float:
    from distributed import LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=':0', silence_logs=logging.ERROR) as cluster:
        start = time.perf_counter()
        run_study(config, out, cluster.scheduler_address, show_progress=False, report=False)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--controller', default='tdannc', help='the controller tuned')
    parser.add_argument('--duration', type=float, default=2.0, help='study run length, s')
    parser.add_argument('--replicates', type=int, default=4)
    parser.add_argument('--sweep', choices=('default', 'quick'), default='default',
                        help="study.yaml's sweep: the atlas's own (default) or the quick one "
                             '(a small study: a few large tasks, so less to share)')
    parser.add_argument('--no-tune', action='store_true', help='skip the tune timing')
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, {platform.platform()}, load average '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    scalar = scalar_rate(args.controller, args.duration)
    print(f'scalar simulate {args.controller}: {scalar:.0f} steps/s')
    if not args.no_tune:
        config = load_tune()
        start = time.perf_counter()
        result = tune_controller(args.controller, config, show_progress=False)
        seconds = time.perf_counter() - start
        print(f'tune {args.controller}: {result.evaluations} evaluations over '
              f'{len(config.roads)} roads ({", ".join(config.roads)}) in {seconds:.1f} s, '
              f'{result.evaluations / seconds:.2f} evaluations/s; objective '
              f'{result.printed_value:.4g} printed -> {result.tuned_value:.4g} tuned')
    config = replace(load_study(quick=args.sweep == 'quick'), duration=args.duration,
                     replicates=args.replicates)
    runs = len(plan_study(config))
    steps = round(args.duration / load_plant().step)
    print(f'study: {runs} runs of {args.duration:g} s ({steps} steps), '
          f'{len(config.controllers)} controllers, batches of {config.batch_size}, '
          f'{args.sweep} sweep')
    seconds = {}
    texts = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            seconds[workers] = study_seconds(config, workers, out)
            texts[workers] = open(os.path.join(out, RESULTS)).read()
        rate = runs * steps / seconds[workers]
        print(f'study workers {workers}: {seconds[workers]:.1f} s, '
              f'{runs / seconds[workers]:.2f} runs/s, {rate:.0f} run-steps/s, '
              f'{rate / scalar:.1f}x scalar simulate')
    print(f'study speed-up with 2 workers: {seconds[1] / seconds[2]:.2f}x one worker; '
          f'results.csv identical: {texts[1] == texts[2]}')


if __name__ == '__main__':
    main()
