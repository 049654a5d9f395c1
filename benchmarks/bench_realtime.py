"""
Real-time plant across processes: late and missed steps, step jitter, end-to-end lag.

Run: ``.venv/bin/python benchmarks/bench_realtime.py [--duration 30] [--controller passive]``.

Starts the road node, the plant node in ``mode:=realtime`` and a controller node, each its
own process, for ``--duration`` s of sim time (= wall time), then prints what the plant
reports in its ``finished`` event on ``topics.EVENTS`` (steps, late and missed steps, p50 /
p99 / max step jitter) beside what a monitor in this process saw of the state topic
(arrival intervals and lag behind the wall-clock schedule). Environment as in
``bench_lockstep.py`` (a ``ROS_DOMAIN_ID`` of its own, localhost discovery, this tree).
Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lockstep import (NODE_MODULES, STEP_NS, Processes, Session,  # noqa: E402
                            controller_available, cpu_seconds, print_header,
                            set_environment, spin_until)
from suspension_msgs_py.ros import qos

EXPECTED = ('steps', 'late', 'missed', 'jitter_p50_ms', 'jitter_p99_ms', 'jitter_max_ms')


def percentiles(values_ms: np.ndarray) -> str:
    if values_ms.size == 0:
        return 'no data'
    p50, p99 = np.percentile(values_ms, [50, 99])
    return f'p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {values_ms.max():.3f} ms'


def run_once(procs: Processes, args, watch_state: bool) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from suspension_msgs_py import topics
    from suspension_msgs_py.ros import convert

    py = sys.executable
    common = ['-p', f'scenario:={args.scenario}', '-p', f'duration:={args.duration}']
    with Session() as session:
        node = session.node('bench_monitor')
        received: dict[int, float] = {}
        events: list[dict] = []
        if watch_state:
            node.create_subscription(
                JointState, topics.STATE,
                lambda m: received.setdefault(convert.stamp_ns(m.header.stamp),
                                              time.monotonic()),
                qos.DATA_QOS)
        node.create_subscription(DiagnosticArray, topics.EVENTS,
                                 lambda m: events.extend(convert.event_from_msg(m)),
                                 qos.EVENTS_QOS)
        pids = {'monitor': os.getpid()}
        pids['road'] = procs.start('road', [py, '-m', args.road_module, '--ros-args',
                                            *common]).pid
        pids['plant'] = procs.start('plant', [
            py, '-m', args.plant_module, '--ros-args', *common,
            '-p', 'mode:=realtime', '-p', f'wait_for_subscribers:={2 if watch_state else 1}']).pid
        pids['controller'] = procs.start(f'controller-{args.controller}', [
            py, '-m', args.controller_module, '--ros-args',
            '-p', f'controller:={args.controller}']).pid

        def plant_event(kind: str) -> dict | None:
            return next((e for e in events if e['node'] == 'plant' and e['kind'] == kind),
                        None)

        timeout = args.duration + 60.0
        if not spin_until(session.executor, lambda: plant_event('started') is not None, 60.0):
            print('  FAILED: the plant never reported started\n' + procs.tails())
            return
        cpu_start, wall_start = cpu_seconds(pids), time.monotonic()
        if not spin_until(session.executor, lambda: plant_event('finished') is not None,
                          timeout):
            print(f'  FAILED: no finished event within {timeout:g} s\n' + procs.tails())
            return
        cpu_end, wall_end = cpu_seconds(pids), time.monotonic()
        finished = plant_event('finished')
        last = int(finished.get('steps', 0)) * STEP_NS
        spin_until(session.executor, lambda: not watch_state or last in received, 2.0)

    print(f'  plant finished event (t = {finished["t"]:.3f} s sim):')
    details = {k: v for k, v in finished.items() if k not in ('t', 'node', 'kind', 'level')}
    print('    ' + ', '.join(f'{k}={v}' for k, v in details.items()))
    missing = [k for k in EXPECTED if k not in details]
    if missing:
        print(f'    MISSING from the event: {", ".join(missing)}')
    steps = int(details.get('steps', 0))
    expected = round(args.duration * 1000)
    print(f'  steps {steps} of {expected} expected; late steps {details.get("late", "?")}, '
          f'missed steps {details.get("missed", "?")}')
    if all(k in details for k in EXPECTED[3:]):
        print(f'  step jitter (plant, |tick interval - 1 ms|): p50 {details["jitter_p50_ms"]} '
              f'ms, p99 {details["jitter_p99_ms"]} ms, max {details["jitter_max_ms"]} ms')
    stats = [e for e in events if e['node'] == 'plant' and e['kind'] == 'realtime_stats']
    if stats:
        worst = [(e['t'], float(e['jitter_max_ms'])) for e in stats if 'jitter_max_ms' in e]
        bad = [f't={t:.0f} s: {m:.1f} ms' for t, m in worst if m > 5.0]
        print(f'  plant realtime_stats events: {len(stats)}; per-event max jitter over 5 ms: '
              + (', '.join(bad) if bad else 'none'))
    others = [e for e in events if e['kind'] not in ('started', 'finished', 'realtime_stats')]
    if others:
        kinds: dict[str, int] = {}
        for e in others:
            kinds[f'{e["node"]}:{e["kind"]}'] = kinds.get(f'{e["node"]}:{e["kind"]}', 0) + 1
        print('  other events: ' + ', '.join(f'{k} x{n}' for k, n in kinds.items()))
    wall = wall_end - wall_start
    busy = {name: (cpu_end[name] - cpu_start[name]) / wall for name in pids}
    others = (cpu_end['_machine'] - cpu_start['_machine']) / wall - sum(busy.values())
    print(f'  wall time started -> finished {wall:.3f} s for {steps / 1000:.3f} s of sim '
          f'time; CPU (cores) ' + ', '.join(f'{k} {v:.2f}' for k, v in busy.items())
          + f'; other processes {max(others, 0.0):.2f}')

    if watch_state and len(received) > 2:
        stamps = np.array(sorted(received))
        arrival = np.array([received[s] for s in stamps])
        k = stamps // STEP_NS
        print(f'  monitor: {len(stamps)} distinct state samples received '
              f'(steps {k[0]}..{k[-1]}, {int(k[-1] - k[0] + 1 - len(k))} absent)')
        # Arrival intervals between consecutive samples, against the 1 ms step.
        consecutive = np.diff(k) == 1
        intervals = np.diff(arrival)[consecutive] * 1e3
        print(f'  monitor: |arrival interval - 1 ms|: '
              f'{percentiles(np.abs(intervals - 1.0))}')
        worst = np.argsort(np.diff(arrival))[::-1][:5]
        print('  monitor: longest arrival gaps: ' + ', '.join(
            f'{np.diff(arrival)[i] * 1e3:.1f} ms before step {k[i + 1]}' for i in sorted(worst)))
        # Lag behind the schedule: arrival minus stamp, less the smallest such offset.
        offset = arrival - stamps / 1e9
        lag = (offset - offset.min()) * 1e3
        print(f'  monitor: lag behind the wall-clock schedule (arrival - stamp, least = 0): '
              f'{percentiles(lag)}; over 2 ms: {int((lag > 2.0).sum())}, '
              f'over 5 ms: {int((lag > 5.0).sum())}')
        tenths = np.array_split(lag, 10)
        print('  monitor: median lag in each tenth of the run (ms): '
              + ' '.join(f'{np.median(part):.2f}' for part in tenths if part.size))
        # Bursts: samples that arrived within 0.2 ms of the previous one (catch-up steps).
        print(f'  monitor: samples arriving < 0.2 ms after the previous one (bursts): '
              f'{int((intervals < 0.2).sum())}')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=30.0,
                        help='sim (= wall) time of each run, s (default 30)')
    parser.add_argument('--scenario', default='random_d')
    parser.add_argument('--controller', default='passive')
    parser.add_argument('--repeat', type=int, default=1)
    parser.add_argument('--events-only', action='store_true',
                        help='the monitor reads the events topic only, not the state')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: one no test run or benchmark here holds)')
    for node, module in NODE_MODULES.items():
        parser.add_argument(f'--{node}-module', default=module,
                            help=f'module run as the {node} process, for an A/B comparison '
                                 f'(default {module})')
    args = parser.parse_args()
    domain = set_environment(args.domain)

    print_header(domain)
    print(f'real-time plant, scenario {args.scenario}, {args.duration:g} s, controller '
          f'{args.controller}, road + plant + controller processes, monitor here reading '
          f'{"events only" if args.events_only else "events and state"}')
    for node, module in NODE_MODULES.items():
        if getattr(args, f'{node}_module') != module:
            print(f'{node} process: python -m {getattr(args, f"{node}_module")} '
                  f'(instead of {module})')
    if not controller_available(args.controller_module):
        print(f'controller node {args.controller_module} not found: nothing measured')
        return 0

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    log_dir = Path(tempfile.mkdtemp(prefix='bench_realtime-'))
    procs = Processes(log_dir)
    try:
        for i in range(args.repeat):
            print(f'run {i + 1}:')
            run_once(procs, args, watch_state=not args.events_only)
            procs.stop()
    except KeyboardInterrupt:
        print('interrupted')
        return 130
    finally:
        procs.stop()
    print(f'logs of the node processes: {log_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
