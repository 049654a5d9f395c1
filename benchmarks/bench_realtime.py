"""
Real time at 1 kHz: a bare rclpy timer, then the graph with a recorder, hygiene on and off.

Run: ``.venv/bin/python benchmarks/bench_realtime.py [--duration 60] [--quick]
[--no-ablation] [--controller passive]``.

In one run, each for ``--duration`` s of sim time (= wall time):

1. a bare 1 kHz ``create_timer`` in a process of its own, spun like every node here (the
   EventsExecutor, ``spin_once`` with a timeout): the transport's own floor on this machine;
2. the graph (road, plant in ``mode:=realtime``, controller, recorder: each its own process)
   with the real-time hygiene on, as ``suspension graph --mode realtime`` runs it;
3. the same with the hygiene off (``realtime.enabled:=false`` for plant and controller);
4. unless ``--no-ablation``: the same with each measure off alone (gc, mlock, priority),
   and with the plant's spin wait (off by default) on alone, so the effect of each shows.

Both the bare timer and the plant count their ticks with the same
:class:`suspension_sim.supervisor.RealtimeStats`: late ticks (ticks that found more than one
step due), missed steps (the steps those ticks did late), step jitter ``|tick interval -
1 ms|`` p50 / p99 / p99.9 / max and lateness (how far behind its wall-clock deadline each
step was done). A summary ends the output, with each run's p99 jitter over the bare
timer's. The plant's ``realtime_setup`` event says what was applied or refused. Nothing is
asserted. Environment as in ``bench_lockstep.py`` (a ``ROS_DOMAIN_ID`` of its own,
localhost discovery, this tree).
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
from bench_lockstep import (controller_available, NODE_MODULES,  # noqa: E402
                            print_header, Processes, Session, set_environment, spin_until)

FIGURES = ('late', 'missed', 'jitter_p50_ms', 'jitter_p99_ms', 'jitter_p999_ms',
           'jitter_max_ms', 'lateness_p50_ms', 'lateness_p99_ms', 'lateness_max_ms')
RECORDER_MODULE = 'suspension_msgs_py.nodes.recorder'
#: Each measure on by default, off alone, as ``realtime.<name>`` values of plant (and
#: controller); and the one off by default, on alone (the plant's spin wait, s).
ABLATION = {'gc': False, 'mlock': False, 'priority': 0}
ADDED = {'spin_wait': 0.0002}
PLANT_ONLY = ('spin_wait',)


def bare_timer(duration: float) -> dict:
    """Run a 1 kHz timer alone in this process for ``duration`` s; return its statistics."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from suspension_sim.supervisor import RealtimeStats

    period, steps = 0.001, round(duration * 1000)
    stats = RealtimeStats(period)
    loop = {'start': None, 'done': 0}

    def tick() -> None:
        # As the plant's real-time tick: the first tick is sample 0, then the steps due.
        now = time.monotonic()
        if loop['start'] is None:
            loop['start'] = now
            return
        for _ in range(stats.steps_due(now, loop['start'], loop['done'])):
            stats.step_done(now, loop['start'], loop['done'])
            loop['done'] += 1

    rclpy.init()
    node = rclpy.create_node('bench_bare_timer')
    node.create_timer(period, tick)
    executor = EventsExecutor()
    executor.add_node(node)
    while loop['done'] < steps:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return {'steps': loop['done'], 'late': stats.late, 'missed': stats.missed,
            **stats.summary()}


def run_bare(procs: Processes, duration: float) -> dict | None:
    proc = procs.start('bare-timer', [sys.executable, str(Path(__file__).resolve()),
                                      '--bare-child', str(duration)])
    try:
        proc.wait(timeout=duration + 60.0)
    except Exception:  # noqa: BLE001 - a timeout: reported, the other runs go on
        print(f'  FAILED: the bare timer did not finish within {duration + 60:g} s')
        return None
    text = Path(proc.log_path).read_text()
    lines = [line for line in text.splitlines() if line.startswith('{')]
    if proc.returncode != 0 or not lines:
        print(f'  FAILED: bare timer exit code {proc.returncode}\n' + text[-2000:])
        return None
    figures = json.loads(lines[-1])
    print('  bare timer: ' + ', '.join(f'{k}={v}' for k, v in figures.items()))
    return figures


def run_graph(procs: Processes, args, log_dir: Path, label: str,
              hygiene: dict) -> dict | None:
    """Run the graph in real time with a recorder; ``hygiene``: realtime.* of the loop."""
    from diagnostic_msgs.msg import DiagnosticArray
    from suspension_msgs_py import topics
    from suspension_msgs_py.ros import convert, qos
    from suspension_sim.app.processes import param_arg

    py = sys.executable
    common = ['-p', f'scenario:={args.scenario}', '-p', f'duration:={args.duration}']

    def realtime_args(node: str) -> list[str]:
        values = {'enabled': True, **hygiene}
        return [a for name, value in values.items()
                if node == 'plant' or name not in PLANT_ONLY
                for a in ('-p', param_arg(f'realtime.{name}', value))]

    bag = log_dir / f'bag-{label.replace(" ", "_").replace(",", "")}'
    with Session() as session:
        node = session.node('bench_monitor')
        events: list[dict] = []
        node.create_subscription(DiagnosticArray, topics.EVENTS,
                                 lambda m: events.extend(convert.event_from_msg(m)),
                                 qos.EVENTS_QOS)
        recorder = procs.start('recorder', [py, '-m', RECORDER_MODULE, '--ros-args',
                                            '-p', f'bag:={bag}'])
        procs.start('road', [py, '-m', args.road_module, '--ros-args', *common])
        procs.start('plant', [
            py, '-m', args.plant_module, '--ros-args', *common, '-p', 'mode:=realtime',
            '-p', 'wait_for_subscribers:=2', '-p', 'wait_for_recorders:=1',
            *realtime_args('plant')])
        procs.start(f'controller-{args.controller}', [
            py, '-m', args.controller_module, '--ros-args',
            '-p', f'controller:={args.controller}', *realtime_args('controller')])

        def plant_event(kind: str) -> dict | None:
            return next((e for e in events if e['node'] == 'plant' and e['kind'] == kind),
                        None)

        if not spin_until(session.executor, lambda: plant_event('started') is not None, 90.0):
            print('  FAILED: the plant never reported started\n' + procs.tails())
            return None
        timeout = args.duration + 60.0
        if not spin_until(session.executor, lambda: plant_event('finished') is not None,
                          timeout):
            print(f'  FAILED: no finished event within {timeout:g} s\n' + procs.tails())
            return None
        try:
            # It ends by itself once everything up to 'finished' is written.
            recorder.wait(timeout=60.0)
        except subprocess.TimeoutExpired:
            print('  recorder still running 60 s after the plant finished: stopped')
        procs.stop()
    for source in ('plant', 'controller'):
        setup = next((e for e in events if e['node'] == source
                      and e['kind'] == 'realtime_setup'), None)
        shown = ('gc', 'mlock', 'priority', 'cpu', 'spin_wait_ms')
        print(f'  {source} realtime_setup: ' + (', '.join(
            f'{m}={setup[m]}' for m in shown if m in setup) if setup else 'MISSING'))
    finished = plant_event('finished')
    details = {k: v for k, v in finished.items() if k not in ('t', 'node', 'kind', 'level')}
    print('  plant finished: ' + ', '.join(f'{k}={v}' for k, v in details.items()))
    others: dict[str, int] = {}
    for e in events:
        if e['kind'] not in ('started', 'finished', 'realtime_stats', 'realtime_setup',
                             'recorder_ready', 'recorder_summary', 'controller_active'):
            others[f'{e["node"]}:{e["kind"]}'] = others.get(f'{e["node"]}:{e["kind"]}', 0) + 1
    if others:
        print('  other events: ' + ', '.join(f'{k} x{n}' for k, n in others.items()))
    recorded = re.search(r'recorder_summary (.*)$', Path(recorder.log_path).read_text(), re.M)
    print('  recorder: ' + (recorded.group(1) if recorded else 'no recorder_summary logged'))
    shutil.rmtree(bag, ignore_errors=True)
    return details


def summary(results: list[tuple[str, dict | None]]) -> None:
    bare = dict(results).get('bare timer')
    floor = float(bare['jitter_p99_ms']) if bare and 'jitter_p99_ms' in bare else None
    print("summary (ms; ratio = p99 jitter / the bare timer's p99 jitter in this run):")
    for label, figures in results:
        if figures is None:
            print(f'  {label}: FAILED')
            continue
        values = ' '.join(f'{k}={figures.get(k, "?")}' for k in FIGURES)
        ratio = (f'{float(figures["jitter_p99_ms"]) / floor:.2f}'
                 if floor and 'jitter_p99_ms' in figures else '?')
        print(f'  {label}: steps={figures.get("steps", "?")} {values} ratio_p99={ratio}')
    print('  target (issue): 0 missed steps with the recorder, and ratio_p99 <= 1.2')


def runs(args) -> list[tuple[str, dict]]:
    plan = [('graph, hygiene on', {}), ('graph, hygiene off', {'enabled': False})]
    if args.ablation:
        plan += [(f'graph, all but {name}', {name: value}) for name, value in ABLATION.items()]
        plan += [(f'graph, plus {name}', {name: value}) for name, value in ADDED.items()]
    return plan


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0,
                        help='sim (= wall) time of each run, s (default 60)')
    parser.add_argument('--quick', action='store_true',
                        help='a smoke run: 10 s each, no ablation')
    parser.add_argument('--no-ablation', dest='ablation', action='store_false',
                        help='skip the runs with one measure off each')
    parser.add_argument('--scenario', default='random_d')
    parser.add_argument('--controller', default='passive')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: one no test run or benchmark here holds)')
    parser.add_argument('--bare-child', type=float, default=None, help=argparse.SUPPRESS)
    for node, module in NODE_MODULES.items():
        parser.add_argument(f'--{node}-module', default=module,
                            help=f'module run as the {node} process (default {module})')
    args = parser.parse_args()
    if args.bare_child is not None:
        print(json.dumps(bare_timer(args.bare_child)), flush=True)
        return 0
    if args.quick:
        args.duration, args.ablation = 10.0, False
    domain = set_environment(args.domain)

    print_header(domain)
    print(f'real-time plant, scenario {args.scenario}, {args.duration:g} s each, controller '
          f'{args.controller}; road + plant + controller + recorder processes')
    if not controller_available(args.controller_module):
        print(f'controller node {args.controller_module} not found: nothing measured')
        return 0

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    log_dir = Path(tempfile.mkdtemp(prefix='bench_realtime-'))
    procs = Processes(log_dir)
    results: list[tuple[str, dict | None]] = []
    try:
        print('run 1: bare timer')
        results.append(('bare timer', run_bare(procs, args.duration)))
        procs.stop()
        for i, (label, hygiene) in enumerate(runs(args), 2):
            print(f'run {i}: {label}')
            results.append((label, run_graph(procs, args, log_dir, label, hygiene)))
            procs.stop()
    except KeyboardInterrupt:
        print('interrupted')
        return 130
    finally:
        procs.stop()
    summary(results)
    print(f'logs of the node processes and the bags: {log_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
