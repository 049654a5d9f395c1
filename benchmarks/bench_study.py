"""
The experiment's tune of every controller, and ``suspension study`` on 1 and 2 workers, timed.

Both against the scalar simulate loop measured in the same run.
Run: ``.venv/bin/python benchmarks/bench_study.py [--controller tdannc] [--duration 2]
[--replicates 4] [--sweep default|quick] [--repeat 2] [--no-tune]``.

The tune is the experiment's: tune.yaml's default (its roads, swarm, budget and seeds) for
every controller, one Dask task each, on an embedded cluster of 2 workers. The study is
study.yaml's sweep (``--sweep``: its default one,
as ``make run``'s atlas runs it, or the quick one) with every controller, ``--replicates``
replicates and ``--duration`` s runs, on a fresh embedded LocalCluster (``study``'s own,
under config/dask.yaml) of 1 then 2 single-threaded workers (cluster start-up excluded; the
two runs give the same results.csv, checked). Beside it, the machine's own ceiling: the
same tasks run by 1 then 2 plain processes (a multiprocessing pool, no scheduler), so the
Dask figure can be read against what two processes give on this machine at all; and the CPU
an idle 2-worker cluster uses in 10 s, under Dask's defaults and under config/dask.yaml.
The four study measures alternate, ``--repeat`` times, and the best of each is kept. A
run-step is one closed-loop step of one run. Prints figures; nothing is asserted.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import multiprocessing
import os
import platform
import tempfile
import time

from suspension_control.registry import controller_names
from suspension_sim.app.study import embedded_cluster, pending_tasks, RESULTS, run_study, \
    study_gains
from suspension_sim.app.study_config import load_study, plan_study
from suspension_sim.app.tune import tune_all, tuning_roads
from suspension_sim.app.tune_config import load_tune
from suspension_sim.evaluation.simulate import run
from suspension_sim.evaluation.study_runs import run_task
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
    with embedded_cluster(workers) as cluster:
        start = time.perf_counter()
        run_study(config, out, cluster.scheduler_address, show_progress=False, report=False)
        return time.perf_counter() - start


def pool_seconds(config, workers: int) -> float:
    """Seconds for the study's tasks on a pool of ``workers`` plain processes (start excluded)."""
    pending = pending_tasks(config, {}, study_gains(config))
    with multiprocessing.get_context('spawn').Pool(workers) as pool:
        pool.map(abs, range(workers))  # the processes are up and have imported numpy
        start = time.perf_counter()
        for _ in pool.imap_unordered(run_task, pending):
            pass
        return time.perf_counter() - start


def idle_cpu(settings_file: str | None, seconds: float = 10.0) -> tuple[float, float]:
    """CPU seconds of this process (scheduler, nannies) and of each worker, idle 2 workers."""
    import psutil  # a dependency of distributed

    def cpu(process) -> float:
        times = process.cpu_times()
        return times.user + times.system

    with embedded_cluster(2, settings_file):
        time.sleep(2.0)  # start-up done
        me = psutil.Process()
        workers = me.children(recursive=True)
        before = [cpu(me)] + [cpu(w) for w in workers]
        time.sleep(seconds)
        after = [cpu(me)] + [cpu(w) for w in workers]
    used = [b - a for a, b in zip(before, after)]
    # The spawn resource tracker is a child too: it sleeps, so the busiest children are the
    # two workers.
    return used[0], sum(sorted(used[1:])[-2:]) / 2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--controller', default='tdannc',
                        help='the controller of the scalar simulate rate')
    parser.add_argument('--duration', type=float, default=2.0, help='study run length, s')
    parser.add_argument('--replicates', type=int, default=4)
    parser.add_argument('--sweep', choices=('default', 'quick'), default='default',
                        help="study.yaml's sweep: the atlas's own (default) or the quick one "
                             '(a small study: a few large tasks, so less to share)')
    parser.add_argument('--repeat', type=int, default=2,
                        help='times each study measure is taken (best kept), alternating')
    parser.add_argument('--no-tune', action='store_true', help='skip the tune timing')
    args = parser.parse_args()
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, {platform.platform()}, load average '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    scalar = scalar_rate(args.controller, args.duration)
    print(f'scalar simulate {args.controller}: {scalar:.0f} steps/s')
    if not args.no_tune:
        # The experiment's tune: every controller, tune.yaml's seeds, on 2 Dask workers.
        config = load_tune()
        plant = load_plant()
        roads = tuning_roads(config, plant)
        names = list(controller_names())
        start = time.perf_counter()
        with embedded_cluster(2) as cluster:
            results = tune_all(names, config, plant, roads, cluster.scheduler_address)
        seconds = time.perf_counter() - start
        evaluations = sum(r.evaluations for r in results)
        print(f'tune all: {evaluations} evaluations over {len(config.roads)} roads '
              f'({len(names)} controllers, {len(config.seeds)} seeds each, 2 workers) in '
              f'{seconds:.1f} s, {evaluations / seconds:.2f} evaluations/s')
        for r in results:
            print(f'  {r.controller}: J {r.printed_value:.4g} printed -> {r.tuned_value:.4g} '
                  f'tuned, {r.evaluations} evaluations, {r.seconds:.1f} s')
    config = replace(load_study(quick=args.sweep == 'quick'), duration=args.duration,
                     replicates=args.replicates)
    runs = len(plan_study(config))
    steps = round(args.duration / load_plant().step)
    print(f'study: {runs} runs of {args.duration:g} s ({steps} steps), '
          f'{len(config.controllers)} controllers, batches of {config.batch_size}, '
          f'{args.sweep} sweep')
    with tempfile.TemporaryDirectory() as empty:
        defaults = os.path.join(empty, 'dask.yaml')
        open(defaults, 'w').close()
        for name, path in (("Dask's defaults", defaults), ('config/dask.yaml', None)):
            scheduler, worker = idle_cpu(path)
            print(f'idle 10 s, 2 workers, {name}: scheduler process {scheduler:.2f} s CPU, '
                  f'each worker {worker:.2f} s CPU')
    # The four measures alternate within each repeat: this machine's speed drifts over
    # minutes, and a ratio is only fair between figures taken close together.
    dask, pool, texts = {1: [], 2: []}, {1: [], 2: []}, set()
    for repeat in range(1, args.repeat + 1):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as out:
                dask[workers].append(study_seconds(config, workers, out))
                texts.add(open(os.path.join(out, RESULTS)).read())
        for workers in (1, 2):
            pool[workers].append(pool_seconds(config, workers))
        print(f'repeat {repeat}: Dask 1 worker {dask[1][-1]:.1f} s, 2 workers '
              f'{dask[2][-1]:.1f} s ({dask[1][-1] / dask[2][-1]:.2f}x); plain 1 process '
              f'{pool[1][-1]:.1f} s, 2 processes {pool[2][-1]:.1f} s '
              f'({pool[1][-1] / pool[2][-1]:.2f}x)', flush=True)
    for workers in (1, 2):
        best = min(dask[workers])
        rate = runs * steps / best
        print(f'study workers {workers}: {best:.1f} s, {runs / best:.2f} runs/s, '
              f'{rate:.0f} run-steps/s, {rate / scalar:.1f}x scalar simulate')
    each = ', '.join(f'{one / two:.2f}x' for one, two in zip(dask[1], dask[2]))
    print(f'study speed-up with 2 workers: {min(dask[1]) / min(dask[2]):.2f}x one worker '
          f'(best/best; each repeat {each}); results.csv identical: {len(texts) == 1}')
    print(f'ceiling, the same tasks on plain processes: 1 process {min(pool[1]):.1f} s, '
          f'2 processes {min(pool[2]):.1f} s, {min(pool[1]) / min(pool[2]):.2f}x')


if __name__ == '__main__':
    main()
