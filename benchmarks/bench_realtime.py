"""
Real time at 1 kHz against the machine's own floor: cyclictest, then Python, then the graph.

Run: ``.venv/bin/python benchmarks/bench_realtime.py [--duration 60] [--repeat 2]
[--cyclictest-duration 60] [--quick] [--controller passive]``.

In one run, in this order, repeated ``--repeat`` times (default 2):

1. ``cyclictest`` (Debian's rt-tests: C, SCHED_FIFO 80, mlockall, one thread at 1 kHz, on
   the core the plant's loop gets) for ``--cyclictest-duration`` s: the floor of this
   machine. Skipped, with a note, where cyclictest is not installed (``make bench`` and
   ``.ci/run`` install it);
2. the Python absolute-deadline loop alone (:class:`suspension_msgs_py.ros.deadline.
   DeadlineLoop`, with the plant's measures: SCHED_FIFO, pinned to that core, mlockall,
   frozen collector) doing nothing at each deadline;
3. a bare 1 kHz rclpy timer with the same measures, spun like every node here (the
   EventsExecutor, ``spin_once`` with a timeout);
4. the graph in ``--mode realtime`` with a recorder, as separate processes;
5. the same composed (road, plant and controller in one process),

each but cyclictest for ``--duration`` s. For each: the periods later than 1 ms, and the
p50 / p99 / max lateness (how far behind its deadline each period was served: cyclictest's
latency; for the graph, each step's integration behind its deadline, as the plant counts
it). For the graph also the controller's deadline misses (counted apart from the plant's),
the holds the plant's own lateness caused, and whether the recorder got every message. A
summary ends the output with the ratios of each graph run to the cyclictest of the same
repeat. Nothing is asserted. Environment as in ``bench_lockstep.py`` (a ``ROS_DOMAIN_ID``
of its own, localhost discovery, this tree).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lockstep import print_header, set_environment  # noqa: E402
import numpy as np  # noqa: E402, I100 - after the path of bench_lockstep, as it is

PERIOD_NS = 1_000_000
LATE_NS = 1_000_000             # "later than 1 ms", as cyclictest's histogram counts it
CYCLICTEST_PRIORITY = 80        # the measurement: C at SCHED_FIFO 80
HISTOGRAM_US = 20000            # cyclictest's histogram range; beyond it: overflows
FIGURES = ('periods', 'late_1ms', 'p50_ms', 'p99_ms', 'max_ms')


def figures(lateness_ns) -> dict:
    """Periods, those later than 1 ms, and p50 / p99 / max lateness (ms) of ``lateness_ns``."""
    values = np.asarray(lateness_ns, dtype=float)
    if not values.size:
        return {'periods': 0}
    p50, p99 = np.percentile(values, [50, 99]) / 1e6
    return {'periods': int(values.size), 'late_1ms': int((values > LATE_NS).sum()),
            'p50_ms': f'{p50:.4f}', 'p99_ms': f'{p99:.4f}',
            'max_ms': f'{values.max() / 1e6:.4f}'}


# -- cyclictest -------------------------------------------------------------------------
def cyclictest_command(duration: float, cpu: int) -> list[str]:
    return ['cyclictest', '-m', '-p', str(CYCLICTEST_PRIORITY), '-i', '1000', '-t', '1',
            *(['-a', str(cpu)] if cpu >= 0 else []), '-D', f'{int(round(duration))}',
            '-q', '-h', str(HISTOGRAM_US)]


def parse_cyclictest(text: str) -> dict:
    """Return the figures of cyclictest's histogram output (``-q -h US``, in us)."""
    counts = {int(b): int(c) for b, c in re.findall(r'^(\d+) (\d+)\s*$', text, re.M)}
    overflow = re.search(r'^# Histogram Overflows: (\d+)', text, re.M)
    maximum = re.search(r'^# Max Latencies: (\d+)', text, re.M)
    if not counts or maximum is None:
        raise ValueError('no histogram in the output of cyclictest')
    buckets = np.array(sorted(counts))
    weights = np.array([counts[b] for b in buckets])
    over = int(overflow.group(1)) if overflow else 0
    total = int(weights.sum()) + over
    cumulative = np.cumsum(weights)

    def percentile(q: float) -> float:
        rank = q / 100 * total
        i = int(np.searchsorted(cumulative, rank))
        return float(buckets[i]) / 1e3 if i < buckets.size else HISTOGRAM_US / 1e3

    return {'periods': total, 'late_1ms': int(weights[buckets > LATE_NS // 1000].sum()) + over,
            'p50_ms': f'{percentile(50):.4f}', 'p99_ms': f'{percentile(99):.4f}',
            'max_ms': f'{int(maximum.group(1)) / 1e3:.4f}'}


def run_cyclictest(duration: float, cpu: int) -> dict | None:
    if shutil.which('cyclictest') is None:
        print('  SKIPPED: cyclictest not found (Debian: apt-get install rt-tests; make bench '
              'and .ci/run install it); the ratios to the floor are not given')
        return None
    argv = cyclictest_command(duration, cpu)
    print(f'  command: {" ".join(argv)}')
    done = subprocess.run(argv, capture_output=True, text=True, timeout=duration + 60)
    try:
        result = parse_cyclictest(done.stdout)
    except ValueError as exc:
        print(f'  FAILED: {exc} (exit code {done.returncode}): {done.stderr.strip()[-500:]}')
        return None
    print('  cyclictest: ' + ', '.join(f'{k}={v}' for k, v in result.items()))
    return result


# -- the Python loops, each in a child process -------------------------------------------
def _measures(cpu: int, priority: int) -> list:
    """Take the plant's process measures in this (child) process: FIFO, CPU, mlock, gc."""
    from suspension_msgs_py.ros.realtime import apply, RealtimeSettings

    return apply(RealtimeSettings(enabled=True, priority=priority, cpu=cpu))


def deadline_loop_child(duration: float, cpu: int, priority: int) -> dict:
    """Run the plant's loop alone: absolute deadlines, nothing done at each."""
    from suspension_msgs_py.ros.deadline import DeadlineLoop
    from suspension_msgs_py.ros.realtime import raise_priority, shorten_gil_switch

    # As the plant takes them (suspension_sim/nodes/plant.py).
    outcomes = _measures(cpu, priority - 1) + [shorten_gil_switch(0.0001)]
    periods = int(round(duration * 1e9 / PERIOD_NS))
    lateness = np.zeros(periods + 64, dtype=np.int64)
    seen = [0]

    def body(deadline: int, now: int, passed: int) -> bool:
        for i in range(passed):
            if seen[0] < lateness.size:
                lateness[seen[0]] = now - deadline - i * PERIOD_NS
            seen[0] += 1
        return seen[0] < periods

    loop = DeadlineLoop(PERIOD_NS / 1e9, body, setup=lambda: [
        raise_priority(priority, tids=[0], measure='loop_priority')])
    outcomes += loop.start()
    while loop.running:
        time.sleep(0.1)
    return {**figures(lateness[:min(seen[0], periods)]),
            'measures': {o.measure: o.text() for o in outcomes}}


def bare_timer_child(duration: float, cpu: int, priority: int) -> dict:
    """Run a 1 kHz rclpy timer with the same measures; each period served by a tick."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    periods = int(round(duration * 1e9 / PERIOD_NS))
    ticks = np.zeros(periods + 2, dtype=np.int64)
    count = [0]

    def tick() -> None:
        if count[0] < ticks.size:
            ticks[count[0]] = time.monotonic_ns()
        count[0] += 1

    rclpy.init()
    node = rclpy.create_node('bench_bare_timer')
    outcomes = _measures(cpu, priority)
    node.create_timer(PERIOD_NS / 1e9, tick)
    executor = EventsExecutor()
    executor.add_node(node)
    start = time.monotonic_ns()
    while count[0] < ticks.size and time.monotonic_ns() - start < (duration + 30) * 1e9:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    # The grid starts at the first tick: period j is due then + j ms, served by the first
    # tick at or after it (rcl skips a period a late tick ran over, as a burst would).
    got = ticks[:min(count[0], ticks.size)]
    deadlines = got[0] + PERIOD_NS * np.arange(1, periods + 1)
    served = np.searchsorted(got, deadlines)
    ok = served < got.size
    return {**figures(got[served[ok]] - deadlines[ok]),
            'measures': {o.measure: o.text() for o in outcomes}}


def run_child(kind: str, duration: float, cpu: int, log_dir: Path) -> dict | None:
    argv = [sys.executable, str(Path(__file__).resolve()), f'--{kind}-child', str(duration),
            '--cpu', str(cpu)]
    log = log_dir / f'{kind}.log'
    with log.open('w') as out:
        done = subprocess.run(argv, stdout=subprocess.PIPE, stderr=out, text=True,
                              timeout=duration + 90)
    lines = [line for line in done.stdout.splitlines() if line.startswith('{')]
    if done.returncode != 0 or not lines:
        print(f'  FAILED: exit code {done.returncode}\n' + log.read_text()[-2000:])
        return None
    result = json.loads(lines[-1])
    measures = result.pop('measures')
    print(f'  {kind}: ' + ', '.join(f'{k}={v}' for k, v in result.items()))
    print('  measures: ' + ', '.join(f'{k}={v}' for k, v in measures.items()))
    return result


# -- the graph --------------------------------------------------------------------------
def run_graph_once(args, composed: bool, log_dir: Path, label: str) -> dict | None:
    from suspension_sim.app.graph import run_graph

    bag = log_dir / f'bag-{label}'
    try:
        result = run_graph(args.scenario, args.controller, mode='realtime',
                           duration=args.duration, timeout=args.duration + 120,
                           progress=False, composed=composed, bag=str(bag),
                           log_dir=log_dir / label)
    except Exception as exc:  # noqa: BLE001 - one failed run is reported, the rest go on
        print(f'  FAILED: {exc}')
        return None
    events = result.record.events
    for e in events:
        if e['kind'] == 'realtime_setup':
            shown = ('gc', 'mlock', 'priority', 'cpu', 'clock', 'loop_priority')
            print(f'  {e["node"]} realtime_setup: '
                  + ', '.join(f'{m}={e[m]}' for m in shown if m in e))
    finished = result.finished
    if finished is None:
        print(f'  FAILED: the plant did not finish; exit codes {result.exit_codes}')
        return None
    print('  plant finished: ' + ', '.join(f'{k}={v}' for k, v in finished.items()
                                           if k not in ('t', 'node', 'kind', 'level')))
    summary = next((e for e in events if e['kind'] == 'recorder_summary'), None)
    counts = ('messages', 'gaps', 'missing_tail')
    print('  recorder: ' + (', '.join(f'{k}={summary[k]}' for k in counts)
                            if summary else 'no recorder_summary'))
    shutil.rmtree(bag, ignore_errors=True)
    return {'periods': int(finished['steps']), 'late_1ms': int(finished['missed']),
            'p50_ms': finished.get('lateness_p50_ms'), 'p99_ms': finished.get('lateness_p99_ms'),
            'max_ms': finished.get('lateness_max_ms'),
            'controller_misses': int(finished['controller_misses']),
            'plant_held': int(finished['plant_held_commands']),
            'recorder': 'complete' if result.recorder_complete else 'INCOMPLETE', 'ok': result.ok}


# -- the summary ------------------------------------------------------------------------
def ratio(value, floor) -> str:
    if value is None or floor is None:
        return '-'
    value, floor = float(value), float(floor)
    return f'{value / floor:.2f}' if floor > 0 else ('1.00' if value == 0 else 'inf')


def summary(results: list[tuple[int, str, dict | None]]) -> None:
    print('summary (lateness in ms; late_1ms = periods served more than 1 ms after their '
          'deadline; the graph: its own missed steps):')
    for repeat, label, result in results:
        if result is None:
            print(f'  {label} #{repeat}: not measured (see its run above)')
            continue
        shown = ('controller_misses', 'plant_held', 'recorder')
        extra = ''.join(f' {k}={result[k]}' for k in shown if k in result)
        print(f'  {label} #{repeat}: '
              + ' '.join(f'{k}={result.get(k, "?")}' for k in FIGURES) + extra)
    by = {(repeat, label): result for repeat, label, result in results}
    for repeat in sorted({r for r, _, _ in results}):
        floor = by.get((repeat, 'cyclictest'))
        for label in ('graph separate', 'graph composed'):
            graph = by.get((repeat, label))
            if graph is None:
                continue
            print(f'  ratio {label} / cyclictest #{repeat}: late_1ms='
                  f'{ratio(graph["late_1ms"], floor and floor["late_1ms"])} p99='
                  f'{ratio(graph["p99_ms"], floor and floor["p99_ms"])}'
                  + ('' if floor else ' (no cyclictest in this run)'))
    print('  target (issue 26): the graph at most 2x cyclictest in late_1ms and in p99, the '
          'recorder complete, the controller misses counted apart')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0,
                        help='wall time of each Python and graph run, s (default 60)')
    parser.add_argument('--cyclictest-duration', type=float, default=60.0,
                        help='wall time of each cyclictest run, s (default 60)')
    parser.add_argument('--repeat', type=int, default=2,
                        help='times the whole sequence runs (default 2)')
    parser.add_argument('--quick', action='store_true',
                        help='a smoke run: 10 s each, one repeat')
    parser.add_argument('--scenario', default='random_d')
    parser.add_argument('--controller', default='passive')
    parser.add_argument('--cpu', type=int, default=None,
                        help="the loop's core (default: the one the graph pins the plant to)")
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: one no test run or benchmark here holds)')
    parser.add_argument('--deadline-child', type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--bare-child', type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    from suspension_sim.app.placement import LOOP_PRIORITY, loop_cpu

    cpu = loop_cpu() if args.cpu is None else args.cpu
    if args.deadline_child is not None:
        print(json.dumps(deadline_loop_child(args.deadline_child, cpu, LOOP_PRIORITY)))
        return 0
    if args.bare_child is not None:
        print(json.dumps(bare_timer_child(args.bare_child, cpu, LOOP_PRIORITY)))
        return 0
    if args.quick:
        args.duration = args.cyclictest_duration = 10.0
        args.repeat = 1
    domain = set_environment(args.domain)
    print_header(domain)
    print(f'real time at 1 kHz, {args.repeat} repeats of: cyclictest '
          f'{args.cyclictest_duration:g} s, the Python deadline loop, a bare rclpy timer, the '
          f'graph separate and composed with a recorder ({args.duration:g} s each; scenario '
          f'{args.scenario}, controller {args.controller}); loop core {cpu}')

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    log_dir = Path(tempfile.mkdtemp(prefix='bench_realtime-'))
    results: list[tuple[int, str, dict | None]] = []
    plan = [('cyclictest', lambda: run_cyclictest(args.cyclictest_duration, cpu)),
            ('deadline loop', lambda: run_child('deadline', args.duration, cpu, log_dir)),
            ('bare timer', lambda: run_child('bare', args.duration, cpu, log_dir)),
            ('graph separate', lambda: run_graph_once(args, False, log_dir,
                                                      f'separate-{len(results)}')),
            ('graph composed', lambda: run_graph_once(args, True, log_dir,
                                                      f'composed-{len(results)}'))]
    try:
        for repeat in range(1, args.repeat + 1):
            for label, measure in plan:
                print(f'run {label} #{repeat}')
                results.append((repeat, label, measure()))
    except KeyboardInterrupt:
        print('interrupted')
        return 130
    summary(results)
    print(f'logs of the node processes: {log_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
