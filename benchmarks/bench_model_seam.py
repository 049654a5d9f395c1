"""
The quarter car on the vehicle-model seam against an older revision: steps/s, side by side.

Run: ``.venv/bin/python benchmarks/bench_model_seam.py [--old REV] [--repeat 3]
[--duration 1] [--size 4096] [--lockstep-runs 4]``.

Measures, for this working tree and for the revision ``--old`` (checked out into a
temporary git worktree, removed afterwards), the scalar ``simulate.run('bump', 'tdannc')``
in steps/s (the best of three in each process), ``run_batch`` of ``--size`` identical
TDANNC members on the bump in member-steps/s, and the lockstep graph (``run_graph('bump',
'tdannc')``: road, plant and controller as processes, its loop's steps/s as the plant times
it, the best of ``--lockstep-runs``, four by default: on this 2-core machine one run's rate
varies by about 10 % from the next, which a best of two does not smooth; the ROS domain one
no test run or other benchmark holds, discovery on localhost only). Each measurement runs
in a fresh process of this same Python with the checkout first on ``PYTHONPATH`` (so the
tree's code and config are measured, not the installed package), the two revisions
alternating ``--repeat`` times (a load change on a shared machine hits both); the best of
each is kept and the ratios new / old printed, from the wall time and from the process's
CPU time (steadier when other processes share the cores). The default ``--old`` is the
revision before the one that deleted ``suspension_sim/evaluation/batch_plant.py`` (the
batch's own copy of the plant), i.e. the plant before the seam. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import signal
import subprocess
import sys
import tempfile

REPO = Path(__file__).resolve().parents[1]
#: The file whose deletion marks the move onto the seam (its parent is the default --old).
BATCH_COPY = 'suspension_sim/evaluation/batch_plant.py'
#: The clocks timed, and their index in a measurement's pair of times.
CLOCKS = {'wall': 0, 'CPU': 1}

#: Run in each checkout: one scalar run and one batch, timed, printed as JSON.
MEASURE = r"""
import json, sys, time
from dataclasses import replace
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.simulate import run
from suspension_sim.scenario import load_scenario
duration, size = float(sys.argv[1]), int(sys.argv[2])
bump = load_scenario('bump')
run(replace(bump, duration=0.1, score_end=0.1), 'tdannc')      # warm the imports and caches
scalar = (float('inf'), float('inf'))
for _ in range(3):                      # the scalar run is short: its best of three
    wall, cpu = time.perf_counter(), time.process_time()
    result = run(bump, 'tdannc')
    scalar = tuple(map(min, scalar, (time.perf_counter() - wall, time.process_time() - cpu)))
short = replace(bump, duration=duration, score_end=min(bump.score_end, duration))
wall, cpu = time.perf_counter(), time.process_time()
batch = run_batch(short, 'tdannc', [Member()] * size)
batched = time.perf_counter() - wall, time.process_time() - cpu
print(json.dumps({'scalar_steps': len(result['force']) - 1, 'scalar_s': scalar,
                  'batch_steps': int(batch.steps.max()), 'batch_s': batched,
                  'acc_rms': float(batch.scores['acc_rms'][0])}))
"""

#: Run in each checkout: the lockstep graph on the bump, its best loop rate, as JSON.
MEASURE_LOCKSTEP = r"""
import json, sys
from suspension_sim.app.graph import run_graph
rates = []
for _ in range(int(sys.argv[1])):
    result = run_graph('bump', 'tdannc', mode='lockstep', progress=False)
    if not result.ok:
        raise SystemExit(f'lockstep graph failed: exit codes {result.exit_codes}')
    rates.append(result.steps_per_second)
print(json.dumps({'lockstep_steps_s': max(rates),
                  'lockstep_acc_rms': float(result.record.scores['acc_rms'])}))
"""


def git(*args: str) -> str:
    return subprocess.run(['git', *args], cwd=REPO, capture_output=True, text=True,
                          check=True).stdout.strip()


def default_old() -> str:
    """Return the parent of the commit that deleted the batch's plant copy (HEAD if none)."""
    deleted = git('log', '-1', '--format=%H', '--diff-filter=D', '--', BATCH_COPY)
    return f'{deleted}^' if deleted else 'HEAD'


def measure(checkout: Path, duration: float, size: int, lockstep_runs: int,
            domain: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('SUSPENSION_CONFIG_DIR', None)      # each checkout reads its own config/
    measured = {}
    for script, args in ((MEASURE, [str(duration), str(size)]),
                         (MEASURE_LOCKSTEP, [str(lockstep_runs)])):
        if script is MEASURE_LOCKSTEP and lockstep_runs < 1:
            continue
        out = subprocess.run([sys.executable, '-c', script, *args], cwd=checkout, env=env,
                             capture_output=True, text=True)
        if out.returncode != 0:
            raise SystemExit(f'{checkout}: the measurement failed (exit {out.returncode}):\n'
                             + '\n'.join(out.stderr.splitlines()[-20:]))
        measured.update(json.loads(out.stdout.strip().splitlines()[-1]))
    return measured


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--old', default=None,
                        help='the revision to compare with (default: the plant before the '
                             'seam, see above)')
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--duration', type=float, default=1.0,
                        help="the batch's sim time, s (the scalar run is the bump's 3 s)")
    parser.add_argument('--size', type=int, default=4096, help='members of the batch')
    parser.add_argument('--lockstep-runs', type=int, default=4,
                        help='lockstep graph runs per measurement, the best kept (0: none)')
    args = parser.parse_args()
    # run_all.py stops a script on its time limit with SIGTERM: remove the worktree then too.
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    old = args.old or default_old()
    old_rev = git('rev-parse', '--short=12', old)
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, {platform.platform()}')
    print(f'old: {old} = {old_rev} ({git("log", "-1", "--format=%s", old)})')
    print(f'new: this working tree at {git("rev-parse", "--short=12", "HEAD")}'
          + (' with uncommitted changes' if git('status', '--porcelain') else ''))
    print(f"scalar: simulate.run('bump', 'tdannc'); batch: run_batch of {args.size} TDANNC "
          f'members, bump, {args.duration:g} s; best of {args.repeat}, alternating')
    if args.lockstep_runs > 0:
        print(f"lockstep: run_graph('bump', 'tdannc'), 3 processes, best of "
              f'{args.lockstep_runs} per measurement (wall time only)')
    sys.path.insert(0, str(REPO))
    from suspension_msgs_py.ros.domains import claim_domain
    domain = claim_domain()
    best: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix='bench_model_seam_') as tmp:
        checkout = Path(tmp) / 'old'
        git('worktree', 'add', '--detach', str(checkout), old_rev)
        try:
            trees = {'old': checkout, 'new': REPO}
            for r in range(args.repeat):
                for name, tree in trees.items():
                    m = measure(tree, args.duration, args.size, args.lockstep_runs, domain)
                    rates = {}
                    for clock, index in CLOCKS.items():
                        rates[f'scalar {clock}'] = m['scalar_steps'] / m['scalar_s'][index]
                        rates[f'batch {clock}'] = (m['batch_steps'] * args.size
                                                   / m['batch_s'][index])
                    lockstep = ''
                    if 'lockstep_steps_s' in m:
                        rates['lockstep wall'] = m['lockstep_steps_s']
                        lockstep = (f'; lockstep {m["lockstep_steps_s"]:.0f} steps/s, acc_rms '
                                    f'{m["lockstep_acc_rms"]:.9g}')
                    print(f'  run {r + 1} {name}: scalar {rates["scalar wall"]:.0f} steps/s, '
                          f'batch {rates["batch wall"]:.0f} member-steps/s (wall; CPU '
                          f'{rates["scalar CPU"]:.0f}, {rates["batch CPU"]:.0f}); acc_rms '
                          f'{m["acc_rms"]:.9g}{lockstep}', flush=True)
                    mine = best.setdefault(name, rates)
                    for key, value in rates.items():
                        mine[key] = max(mine[key], value)
        finally:
            git('worktree', 'remove', '--force', str(checkout))
    print(f'{"measurement":<44}{"old /s":>12}{"new /s":>12}{"new / old":>11}')
    for clock in CLOCKS:
        for key, label in (('scalar', 'scalar steps/s'),
                           ('batch', f'batch N={args.size} member-steps/s'),
                           ('lockstep', 'lockstep graph steps/s')):
            if f'{key} {clock}' not in best['new']:
                continue        # the graph is timed on the wall clock only
            old_rate, new_rate = best['old'][f'{key} {clock}'], best['new'][f'{key} {clock}']
            print(f'{label + " (" + clock + ")":<44}{old_rate:>12.0f}{new_rate:>12.0f}'
                  f'{100 * new_rate / old_rate:>10.1f}%')
    print('targets: scalar >= 80 %, batch >= 100 %, lockstep >= 95 % of the old revision')


if __name__ == '__main__':
    main()
