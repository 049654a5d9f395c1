"""
Estimate the default atlas's time on two Dask workers from a timed part of it.

Run: ``.venv/bin/python benchmarks/atlas_estimate.py [--every 6]``. Every ``--every``-th
task of the default ``study.yaml`` plan (its batches of one controller, largest first, so
the sample spans the controllers and conditions) runs on a fresh embedded two-worker
LocalCluster; the time of the sample, scaled by runs in the study over runs in the sample,
is the estimate of the atlas's compute. The report is not included (timed separately: it
is a few tens of seconds). The machine's load average is printed before and after: on a
shared machine the estimate is only as good as the load stays.
"""

import argparse
import os
import time

from suspension_sim.app.study import dask_client, pending_tasks, study_gains
from suspension_sim.app.study_config import load_study, plan_study
from suspension_sim.evaluation.study_runs import run_task


def main() -> None:
    """Time the sample and print the estimate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--every', type=int, default=6, help='run every N-th task')
    args = parser.parse_args()
    config = load_study()
    tasks = pending_tasks(config, {}, study_gains(config))
    sample = tasks[::args.every]
    total = len(plan_study(config))
    runs = sum(len(task.runs) for task in sample)
    print(f'atlas: {len(tasks)} tasks, {total} runs of {config.duration:g} s; sample: '
          f'{len(sample)} tasks, {runs} runs; load average {os.getloadavg()[0]:.1f}',
          flush=True)
    started = time.monotonic()
    with dask_client(None, 2) as client:
        ready = time.monotonic()
        futures = [client.submit(run_task, task, pure=False) for task in sample]
        for future in futures:
            future.result()
        done = time.monotonic()
    print(f'cluster start {ready - started:.1f} s; sample {done - ready:.1f} s, '
          f'{runs / (done - ready):.1f} runs/s; estimated atlas compute on 2 workers '
          f'{(done - ready) * total / runs:.0f} s; load average {os.getloadavg()[0]:.1f}')


if __name__ == '__main__':
    main()
