"""
Lockstep closed loop across processes, against the bare round trip of its transport.

Run: ``.venv/bin/python benchmarks/bench_lockstep.py [--duration 3] [--repeat 3]``.

Measures, side by side in this one run, on this machine:

- the ceiling: a ping-pong between this process and an echo process over the lockstep
  loop's own QoS (``qos.DATA_QOS``), message types and executor: a
  sensor_msgs/JointState built with ``convert.state_msg`` out, a geometry_msgs/WrenchStamped
  built with ``convert.force_msg`` back, EventsExecutor spun with ``spin_once(timeout_sec=0.1)``;
  round trips per second after a warm-up;
- the lockstep closed loop: road, plant and controller nodes, each its own process
  (``python -m suspension_sim.nodes.road`` ...), a monitor node in this process subscribed
  to the plant's state (the plant waits for it: ``wait_for_subscribers:=2``); steps per
  second = state samples 1..N over the wall time between their first receipts;
- the same loop composed (``LAW/composed``): road, plant and controller in one process on
  one executor (``python -m suspension_sim.app.composed``), as a component container runs
  them, timed by the plant.

The runs are interleaved (ceiling, each law, repeated) so that a busy spell of a shared
machine falls on all of them, and each prints the CPU time every process used per round
trip or step (from ``/proc``) and how many cores other processes kept busy meanwhile.
``--prefix plant='py-spy record -o plant.txt -f raw --'`` runs a node under a profiler (its
CPU figure is then the profiler's); ``--plant-module`` etc. swap a node's module for an A/B
comparison.

Every process gets a ``ROS_DOMAIN_ID`` no test run or other benchmark holds and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. The code measured is this working tree (its
root goes first on ``sys.path`` and ``PYTHONPATH``). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
from pathlib import Path
import platform
import shlex
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from suspension_msgs_py.ros import qos

REPO = Path(__file__).resolve().parents[1]
PING = '/bench_lockstep/ping'
PONG = '/bench_lockstep/pong'
STEP_NS = 1_000_000          # the plant's 1 kHz step; only used to space ping stamps
CONTROLLER_MODULE = 'suspension_control.nodes.controller'
NODE_MODULES = {'road': 'suspension_sim.nodes.road', 'plant': 'suspension_sim.nodes.plant',
                'controller': CONTROLLER_MODULE}


def set_environment(domain: int | None) -> int:
    """Isolate this run (before rclpy is imported) and make children import this tree."""
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    if domain is None:
        # A domain no test run or other benchmark here holds: no cross talk.
        from suspension_msgs_py.ros.domains import claim_domain
        domain = claim_domain()
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    paths = [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]
    os.environ['PYTHONPATH'] = os.pathsep.join(paths)
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    return domain


def print_header(domain: int) -> None:
    """Return the machine, date, command and ROS environment a benchmark's figures belong to."""
    print(f'machine: {platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, {platform.platform()}')
    print(f'date: {datetime.datetime.now().astimezone().isoformat(timespec="seconds")}, '
          f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    print(f'command: {shlex.join([sys.executable] + sys.argv)}')
    print(f'ROS_DOMAIN_ID={domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST '
          f'RMW_IMPLEMENTATION={os.environ["RMW_IMPLEMENTATION"]}; code: {REPO}')


# -- child processes --------------------------------------------------------------------
class Processes:
    """Child processes, each in its own session; stopped by signalling their groups."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.started = 0

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        self.started += 1
        log = open(self.log_dir / f'{self.started:02d}-{name}.log', 'w')
        proc = subprocess.Popen(argv, cwd=self.log_dir, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        log.close()
        proc.log_path = log.name
        self.procs.append((name, proc))
        return proc

    def stop(self, grace: float = 3.0) -> None:
        for _, proc in self.procs:
            self._signal(proc, signal.SIGINT)
        deadline = time.monotonic() + grace
        for _, proc in self.procs:
            try:
                proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                pass
            self._signal(proc, signal.SIGKILL)     # the whole group, even if the leader left
            proc.wait()
        self.procs.clear()

    @staticmethod
    def _signal(proc: subprocess.Popen, sig: int) -> None:
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def tails(self, lines: int = 8) -> str:
        out = []
        for name, proc in self.procs:
            text = Path(proc.log_path).read_text(errors='replace').splitlines()[-lines:]
            out.append(f'    --- {name} (exit {proc.poll()}) {proc.log_path}')
            out.extend(f'    {line}' for line in text)
        return '\n'.join(out)


def spin_until(executor, done, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.1)
    return True


CLK_TCK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pids: dict[str, int]) -> dict[str, float]:
    """
    Return the user + system CPU time of each process, in seconds.

    This process's own by process_time; the whole machine's busy time under the key
    ``'_machine'``.
    """
    out = {}
    for name, pid in pids.items():
        if pid == os.getpid():
            out[name] = time.process_time()
            continue
        try:
            fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
            out[name] = (int(fields[11]) + int(fields[12])) / CLK_TCK
        except (OSError, IndexError, ValueError):
            out[name] = float('nan')
    out.update(machine_seconds())
    return out


def machine_seconds() -> dict[str, float]:
    """
    Read the machine's busy and stolen CPU time since boot (s) from ``/proc/stat``.

    ``'_machine'``: user, nice, system, irq and softirq of every core: what the processes
    of this machine ran (idle, iowait and steal left out). ``'_steal'``: time the hypervisor
    gave to other guests while this one wanted to run, a disturbance no process here shows.
    """
    try:
        ticks = [int(x) for x in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
        return {'_machine': (ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6]) / CLK_TCK,
                '_steal': ticks[7] / CLK_TCK}
    except (OSError, ValueError, IndexError):
        return {'_machine': float('nan'), '_steal': float('nan')}


#: Why a closed-loop run has no CPU figures: its started event came with the finished one.
LATE_START = ('the plant started before this process saw it (the events of the loop '
              'arrived together)')

#: Cores of accounting noise: /proc counts in clock ticks (10 ms), so over about a second
#: "others" can come out this far below zero without anything being wrong.
CPU_NOISE = 0.05


def others_and_steal(before: dict, after: dict, ours: float, wall: float) -> tuple[float, float]:
    """
    Measure the cores other processes kept busy and the hypervisor stole over ``wall`` s.

    ``ours`` is the CPU time (s) of the measured processes. "Others" is NaN when the
    accounting does not add up (the machine counted less than ours by more than the noise):
    the figure is then unknown, not zero.
    """
    others = (after['_machine'] - before['_machine'] - ours) / wall
    steal = (after['_steal'] - before['_steal']) / wall
    if others < -CPU_NOISE:
        others = float('nan')
    return max(others, 0.0) if others == others else others, steal


def cpu_per_event(before: dict, after: dict, events: int, wall: float) -> dict[str, float]:
    """
    Return the microseconds of CPU per event, by process and in total.

    Also the cores these processes kept busy, and the cores busy with anything else on the
    machine meanwhile.
    """
    used = {name: after[name] - before[name] for name in before
            if not name.startswith('_')}
    out = {name: 1e6 * value / events for name, value in used.items()}
    out['total'] = sum(out.values())
    out['cores busy'] = sum(used.values()) / wall
    out['others'], out['steal'] = others_and_steal(before, after, sum(used.values()), wall)
    return out


def format_cpu(cpu: dict[str, float] | None, why: str = '') -> str:
    """Format the CPU figures of one run for the summary parser, or say why there are none."""
    if cpu is None:
        return f'CPU not measured: {why}'
    parts = [f'{name} {value:.0f}' for name, value in cpu.items()
             if name not in ('cores busy', 'others', 'steal')]
    return (f'CPU us each: {", ".join(parts)}; {cpu["cores busy"]:.2f} cores busy, '
            f'other processes {cpu["others"]:.2f} cores, steal {cpu["steal"]:.2f} cores')


class Session:
    """A private rclpy context and EventsExecutor in this process."""

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
        self.executor = EventsExecutor(context=self.context)
        self.nodes = []
        return self

    def node(self, name: str):
        import rclpy
        node = rclpy.create_node(name, context=self.context)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def __exit__(self, *exc) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()


# -- (a) the ceiling: a bare ping-pong ----------------------------------------------------
def echo_main(lifetime: float) -> int:
    """Child role: answer every state message on PING with a force message on PONG."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from suspension_msgs_py.ros import convert

    rclpy.init()
    node = rclpy.create_node('bench_echo')
    pub = node.create_publisher(WrenchStamped, PONG, qos.DATA_QOS)
    node.create_subscription(
        JointState, PING,
        lambda msg: pub.publish(convert.force_msg(0.0, convert.stamp_ns(msg.header.stamp))),
        qos.DATA_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    parent = os.getppid()
    deadline = time.monotonic() + lifetime
    try:
        while time.monotonic() < deadline and os.getppid() == parent:
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def measure_ceiling(procs: Processes, round_trips: int, warmup: int) -> tuple[float, dict]:
    """Round trips per second between this process and a fresh echo process, and CPU."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from suspension_msgs_py.ros import convert
    from suspension_sim.plant import PlantSample

    echo = procs.start('echo', [sys.executable, str(Path(__file__).resolve()),
                                '--role', 'echo'])
    pids = {'ping': os.getpid(), 'echo': echo.pid}
    sample = PlantSample(0.0, *([0.0] * 12))
    with Session() as session:
        node = session.node('bench_ping')
        pub = node.create_publisher(JointState, PING, qos.DATA_QOS)
        answered = [-1]
        sub = node.create_subscription(
            WrenchStamped, PONG,
            lambda msg: answered.__setitem__(0, convert.stamp_ns(msg.header.stamp)),
            qos.DATA_QOS)
        executor = session.executor
        if not spin_until(executor, lambda: pub.get_subscription_count() >= 1
                          and sub.get_publisher_count() >= 1, 30.0):
            raise RuntimeError('echo process never matched\n' + procs.tails())

        def round_trip(k: int, resend: float | None = None) -> None:
            ns = k * STEP_NS
            pub.publish(convert.state_msg(sample, ns))
            sent = time.monotonic()
            while answered[0] != ns:
                executor.spin_once(timeout_sec=0.1)
                if resend is not None and time.monotonic() - sent > resend:
                    # warm-up only: the echo's writer may match this reader a little later
                    pub.publish(convert.state_msg(sample, ns))
                    sent = time.monotonic()

        for k in range(warmup):
            round_trip(k, resend=0.5)
        cpu_before = cpu_seconds(pids)
        start = time.perf_counter()
        for k in range(warmup, warmup + round_trips):
            round_trip(k)
        elapsed = time.perf_counter() - start
        cpu = cpu_per_event(cpu_before, cpu_seconds(pids), round_trips, elapsed)
    return round_trips / elapsed, cpu


# -- (b) the lockstep closed loop across processes ---------------------------------------
def controller_available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def measure_closed_loop(procs: Processes, law: str, scenario: str, duration: float,
                        modules: dict[str, str], timeout: float,
                        prefixes: dict[str, list[str]], observer: str = 'plant',
                        composed: bool = False) -> tuple[float, dict, dict | None]:
    """
    Measure the lockstep graph: steps per second, its 'finished' event, CPU per step.

    ``observer='plant'``: the rate is the plant's own (steps over the wall time from
    sample 0 to the last step, from its 'finished' event) and nothing else subscribes to
    the state, as in a plain run; ``'monitor'``: a state subscriber here times the samples.
    """
    if observer == 'plant' or composed:
        return measure_by_plant(procs, law, scenario, duration, modules, timeout, prefixes,
                                composed)
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from suspension_msgs_py import topics
    from suspension_msgs_py.ros import convert

    py = sys.executable
    common = ['-p', f'scenario:={scenario}', '-p', f'duration:={duration}']
    with Session() as session:
        node = session.node('bench_monitor')
        received: dict[int, float] = {}
        events: list[dict] = []
        pids = {'monitor': os.getpid()}
        cpu_at: dict[int, dict] = {}
        last_expected = round(duration * 1000) * STEP_NS

        def on_state(msg) -> None:
            ns = convert.stamp_ns(msg.header.stamp)
            if ns not in received:
                received[ns] = time.perf_counter()
                if ns in (STEP_NS, last_expected):
                    cpu_at[ns] = cpu_seconds(pids)

        node.create_subscription(JointState, topics.STATE, on_state, qos.DATA_QOS)
        node.create_subscription(DiagnosticArray, topics.EVENTS,
                                 lambda m: events.extend(convert.event_from_msg(m)),
                                 qos.EVENTS_QOS)
        pids['road'] = procs.start('road', [
            *prefixes.get('road', []), py, '-m', modules['road'], '--ros-args',
            *common]).pid
        pids['plant'] = procs.start('plant', [
            *prefixes.get('plant', []), py, '-m', modules['plant'], '--ros-args',
            *common, '-p', 'wait_for_subscribers:=2']).pid
        pids['controller'] = procs.start(f'controller-{law}', [
            *prefixes.get('controller', []), py, '-m', modules['controller'], '--ros-args',
            '-p', f'controller:={law}']).pid

        def finished() -> dict | None:
            return next((e for e in events if e['node'] == 'plant'
                         and e['kind'] == 'finished'), None)

        if not spin_until(session.executor, lambda: finished() is not None, timeout):
            raise RuntimeError(f'no finished event within {timeout:g} s '
                               f'({len(received)} states seen)\n' + procs.tails())
        summary = finished()
        last = int(summary.get('steps', 0)) * STEP_NS
        spin_until(session.executor, lambda: last in received, 2.0)
    stamps = sorted(ns for ns in received if ns >= STEP_NS)
    if len(stamps) < 2:
        raise RuntimeError(f'only {len(stamps)} state samples after step 0 received')
    first, last = stamps[0], stamps[-1]
    steps = (last - first) // STEP_NS
    wall = received[last] - received[first]
    rate = steps / wall
    summary = dict(summary, received=len(received), measured_steps=steps)
    cpu = None
    if first == STEP_NS and last == last_expected and len(cpu_at) == 2:
        cpu = cpu_per_event(cpu_at[first], cpu_at[last], steps, wall)
    return rate, summary, cpu


def measure_by_plant(procs: Processes, law: str, scenario: str, duration: float,
                     modules: dict[str, str], timeout: float,
                     prefixes: dict[str, list[str]],
                     composed: bool = False) -> tuple[float, dict, dict | None]:
    """
    Time the closed loop by the plant itself; this process only reads events.

    ``composed``: road, plant and controller in one process on one executor
    (``suspension_sim.app.composed``, under the plant's prefix) instead of three.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from suspension_msgs_py import topics
    from suspension_msgs_py.ros import convert
    from suspension_msgs_py.ros.events import publish_event

    py = sys.executable
    common = ['-p', f'scenario:={scenario}', '-p', f'duration:={duration}']
    with Session() as session:
        node = session.node('bench_events')
        pids = {'monitor': os.getpid()}
        cpu_at: dict[str, tuple[dict, float]] = {}
        events: list[dict] = []

        def on_events(msg) -> None:
            for event in convert.event_from_msg(msg):
                events.append(event)
                if event['node'] == 'plant' and event['kind'] in ('started', 'finished'):
                    cpu_at[event['kind']] = (cpu_seconds(pids), time.perf_counter())

        listener = node.create_subscription(DiagnosticArray, topics.EVENTS, on_events,
                                            qos.EVENTS_QOS)
        # The plant waits for this process as for a recorder ('recorder_ready', sent once
        # its events subscription has matched the plant's process): a loop that ends in
        # 1.5 s could otherwise be over, and its process gone, before discovery completes.
        announcer = node.create_publisher(DiagnosticArray, topics.EVENTS, qos.EVENTS_QOS)
        announced = []

        def finished_or_announce() -> bool:
            if not announced and listener.get_publisher_count() > 1:
                announced.append(True)
                publish_event(node, announcer, 0, 'recorder_ready', 'ok',
                              {'observer': 'bench_lockstep'})
            return 'finished' in cpu_at

        if composed:
            from suspension_sim.app.composed import command
            params = {'road': {'scenario': scenario, 'duration': duration},
                      'plant': {'scenario': scenario, 'duration': duration,
                                'wait_for_subscribers': 1, 'wait_for_recorders': 1},
                      'controller': {'controller': law}}
            pids['composed'] = procs.start(f'composed-{law}', [
                *prefixes.get('plant', []), *command(params)]).pid
        else:
            pids['road'] = procs.start('road', [
                *prefixes.get('road', []), py, '-m', modules['road'], '--ros-args',
                *common]).pid
            pids['plant'] = procs.start('plant', [
                *prefixes.get('plant', []), py, '-m', modules['plant'], '--ros-args',
                *common, '-p', 'wait_for_subscribers:=1', '-p', 'wait_for_recorders:=1']).pid
            pids['controller'] = procs.start(f'controller-{law}', [
                *prefixes.get('controller', []), py, '-m', modules['controller'],
                '--ros-args', '-p', f'controller:={law}']).pid
        if not spin_until(session.executor, finished_or_announce, timeout):
            raise RuntimeError(f'no finished event within {timeout:g} s\n' + procs.tails())
    summary = next(e for e in events if e['node'] == 'plant' and e['kind'] == 'finished')
    steps = int(summary['steps'])
    rate = steps / float(summary['loop_seconds'])
    summary = dict(summary, received=steps + 1, measured_steps=steps)
    cpu = None
    (before, t0), (after, t1) = cpu_at.get('started', (None, 0.0)), cpu_at['finished']
    # The started event is transient-local: one that reached this process late, with the
    # finished one, spans a sliver of the loop and would divide nothing by nothing.
    if before is not None and t1 - t0 >= 0.5 * float(summary['loop_seconds']):
        cpu = cpu_per_event(before, after, steps, t1 - t0)
    return rate, summary, cpu


# -- report ------------------------------------------------------------------------------
def variant_name(law: str, composed: bool) -> str:
    """Name a closed-loop variant: the law, '/composed' for the one-process loop."""
    return f'{law}/composed' if composed else law


def us(rate: float) -> str:
    return f'{1e6 / rate:7.0f} us'


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--round-trips', type=int, default=3000,
                        help='timed ping-pong round trips per repetition (default 3000)')
    parser.add_argument('--warmup', type=int, default=300,
                        help='untimed round trips first (default 300)')
    parser.add_argument('--scenario', default='bump')
    parser.add_argument('--duration', type=float, default=3.0,
                        help='sim time of each closed-loop run, s (default 3 = 3000 steps)')
    parser.add_argument('--laws', default='passive,tdannc',
                        help='controllers to run in closed loop, those registered (default '
                             'passive,tdannc)')
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: one no test run or benchmark here holds)')
    for node, module in NODE_MODULES.items():
        parser.add_argument(f'--{node}-module', default=module,
                            help=f'module run as the {node} process, for an A/B comparison '
                                 f'(default {module})')
    parser.add_argument('--timeout', type=float, default=120.0,
                        help='wall-time limit of one closed-loop run, s')
    parser.add_argument('--prefix', action='append', default=[], metavar='NODE=COMMAND',
                        help="command put before a node's python, e.g. for a profiler: "
                             "plant='py-spy record -o plant.svg --' (road, plant, controller)")
    parser.add_argument('--cpus', default=None,
                        help='pin this process and every child to these CPUs, e.g. 0 or 0,1 '
                             '(default: no pinning)')
    parser.add_argument('--observer', choices=['plant', 'monitor'], default='plant',
                        help='who times the closed loop: the plant itself (its finished '
                             'event; nothing else subscribes to the state, default) or a '
                             'state monitor in this process (one more subscriber)')
    parser.add_argument('--role', choices=['echo'], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.cpus:
        os.sched_setaffinity(0, {int(c) for c in args.cpus.split(',')})   # children inherit

    if args.role == 'echo':         # a child: the parent's environment is inherited
        return echo_main(lifetime=600.0)
    domain = set_environment(args.domain)
    prefixes = {}
    for item in args.prefix:
        node, sep, command = item.partition('=')
        if not sep or node not in NODE_MODULES:
            parser.error(f'--prefix {item!r}: expected road|plant|controller=COMMAND')
        prefixes[node] = shlex.split(command)
    modules = {node: getattr(args, f'{node}_module') for node in NODE_MODULES}

    from suspension_control.registry import controller_names

    print_header(domain)
    if args.cpus:
        print(f'all processes pinned to CPU(s) {args.cpus}')
    for node, module in modules.items():
        if module != NODE_MODULES[node]:
            print(f'{node} process: python -m {module} (instead of {NODE_MODULES[node]})')
    for node, command in prefixes.items():
        print(f'{node} runs under: {shlex.join(command)} (figures not representative)')
    print(f'(a) ceiling: ping-pong between 2 processes (this one and a fresh echo process '
          f'each run), JointState built by convert.state_msg out, WrenchStamped built by '
          f'convert.force_msg back, qos.DATA_QOS, EventsExecutor '
          f'spin_once(timeout_sec=0.1); {args.round_trips} round trips after {args.warmup} '
          f'warm-up')
    if args.observer == 'plant':
        print(f'(b) lockstep closed loop: road, plant, controller, 3 processes, scenario '
              f'{args.scenario}, {args.duration:g} s = {round(args.duration * 1000)} steps; '
              f'steps/s = steps over the wall time from sample 0 to the last step, timed by '
              f'the plant (its finished event); this process reads the events only')
    else:
        print(f'(b) lockstep closed loop: road, plant (wait_for_subscribers:=2), controller, '
              f'3 processes + the monitor here, scenario {args.scenario}, {args.duration:g} s '
              f'= {round(args.duration * 1000)} steps; steps/s = state samples 1..N over the '
              f'wall time between their receipts by the monitor')
    print('(c) LAW/composed: the same loop with road, plant and controller in one process on '
          'one EventsExecutor (python -m suspension_sim.app.composed), timed by the plant')
    print('runs are interleaved (ceiling, then each law, repeated) so that a busy spell of '
          'the machine falls on all of them; "other processes" = cores the other processes '
          'of the machine kept busy meanwhile (/proc/stat less ours), "steal" = cores the '
          'hypervisor gave to other guests; the load average counts the processes of this '
          'benchmark too')

    laws = []
    if not controller_available(modules['controller']):
        print(f'controller node {modules["controller"]} not found: closed loop not measured')
    else:
        for law in (law for law in args.laws.split(',') if law):
            if law in controller_names():
                laws.append(law)
            else:
                print(f'{law}: not registered (known: {", ".join(controller_names())}): '
                      f'not measured')

    log_dir = Path(tempfile.mkdtemp(prefix='bench_lockstep-'))
    procs = Processes(log_dir)
    variants = [(law, False) for law in laws] + [(law, True) for law in laws]
    results: dict[str, list[float]] = {'ceiling': []}
    results.update((variant_name(*v), []) for v in variants)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    try:
        for i in range(args.repeat):
            print(f'\nrepetition {i + 1} of {args.repeat}')
            try:
                rate, cpu = measure_ceiling(procs, args.round_trips, args.warmup)
            except RuntimeError as exc:
                print(f'  ceiling  FAILED: {exc}')
            else:
                results['ceiling'].append(rate)
                print(f'  ceiling : {rate:8.0f} round trips/s {us(rate)} per round trip')
                print(f'{"":<13}[{format_cpu(cpu)}]')
            finally:
                procs.stop()
            for law, composed in variants:
                name = variant_name(law, composed)
                try:
                    rate, summary, cpu = measure_closed_loop(
                        procs, law, args.scenario, args.duration, modules, args.timeout,
                        prefixes, args.observer, composed)
                except RuntimeError as exc:
                    print(f'  {name:<8} FAILED: {exc}')
                    continue
                finally:
                    procs.stop()
                results[name].append(rate)
                keys = ('steps', 'stale_commands', 'timeouts', 'passive_steps')
                plant = ' '.join(f'{k}={summary.get(k, "?")}' for k in keys)
                flag = '' if summary.get('timeouts', '0') == '0' and \
                    summary.get('passive_steps', '0') == '0' else \
                    '  FAILSAFE ENGAGED: not a pure lockstep run'
                print(f'  {name:<8}: {rate:8.0f} steps/s       {us(rate)} per step  [plant '
                      f'{plant}; monitor got {summary["received"]} states]{flag}')
                print(f'{"":<13}[{format_cpu(cpu, LATE_START)}]')
    except KeyboardInterrupt:
        print('interrupted')
        return 130
    finally:
        procs.stop()

    if not results['ceiling']:
        print('no ceiling measured')
        return 1
    best_ceiling = max(results['ceiling'])
    median_ceiling = statistics.median(results['ceiling'])
    print(f'\nsummary ({args.repeat} runs each; per s = round trips/s for the ceiling, '
          f'steps/s for a closed loop):')
    print(f'  {"measurement":<30}{"best/s":>8}{"us":>6}{"median/s":>10}{"best/best":>11}'
          f'{"med/med":>9}   each run')
    for name, rates in results.items():
        if not rates:
            continue
        best, median = max(rates), statistics.median(rates)
        label = 'ceiling (ping-pong)' if name == 'ceiling' else f'closed loop {name}'
        print(f'  {label:<30}{best:>8.0f}{1e6 / best:>6.0f}{median:>10.0f}'
              f'{best / best_ceiling:>11.1%}{median / median_ceiling:>9.1%}   '
              + ' '.join(f'{r:.0f}' for r in rates))
    for name, rates in results.items():
        if name != 'ceiling' and rates:
            ratio = statistics.median(rates) / median_ceiling
            verdict = 'meets' if ratio >= 0.95 else 'is BELOW'
            print(f'  target (closed loop >= 95 % of the ceiling, median against median): '
                  f'{name} {verdict} it at {ratio:.1%}')
    print(f'  logs of the node processes: {log_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
