"""
The node graph as separate processes: road, plant and controller, watched by a monitor.

:func:`run_graph` starts each node as its own process (own session, so it can be stopped by
signalling its process group, and a terminal's Ctrl-C reaches only this process), and spins
a small monitor node here that collects the plant's states and events. It waits until the
plant exits by itself (after its ``finished`` event) or a timeout, stops the other nodes
(SIGINT, then SIGTERM, then SIGKILL) and scores the collected states like
``suspension simulate``. Children inherit the environment (ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE, PYTHONPATH); unless the user set them, a run claims a free
ROS domain and localhost-only discovery first (:func:`isolate_run`), so two runs on one
machine, or a run and another ROS 2 system on the network, never talk to each other.
With a ``namespace`` every node, the monitor included, runs in it (``-r __ns:=/car1``): the
contract's names are relative, so two cars share one domain without meeting. The result
is built in :mod:`suspension_sim.app.graph_result`, the plan (inputs checked, each node's
parameters) in :mod:`suspension_sim.app.graph_plan`.
"""

from __future__ import annotations

from dataclasses import replace
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Any, Callable, Mapping

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from suspension_msgs_py import timebase, topics
from suspension_msgs_py.ros.domains import isolate_run
from suspension_sim.app import composed as composed_loop
from suspension_sim.app.external import ExternalWatch
# The plan is re-exported: callers and tests import it from here.
from suspension_sim.app.graph_plan import (GraphPlan, MODULES, node_parameters,  # noqa: F401
                                           plan_graph)
from suspension_sim.app.graph_result import collect_result, GraphResult
from suspension_sim.app.inputs import resolve_scenario, run_config_text
from suspension_sim.app.monitor import Monitor, StateSummary
from suspension_sim.app.processes import NodeProcess, stop_processes, StopRequests
from suspension_sim.models.registry import model_class

NODES = ('road', 'plant', 'controller')
SPIN_TIMEOUT = 0.1      # s: the EventsExecutor hangs when spun without a timeout
POLL_PERIOD = 0.1       # s wall between two looks at the node processes
STAMP_EVERY = 10        # states between two looks at the sim time (a deserialization)
DRAIN_TIME = 20.0       # s wall at most for the last states and the self-ending nodes
# s wall without a new state, once they flow, after which a real-time run is ended as hung:
# its plant never waits for anyone, so silence means a process that no longer runs.
STALL_LIMIT = 5.0
# They end by themselves after 'finished' (the project's controller node too, not a user's
# own). Not the player: a road bag longer than the run would be replayed to its end for
# nothing; it is stopped at once instead.
SELF_ENDING = ('road', 'recorder')
SELF_ENDING_CONTROLLER = 'controller'   # when it is the built-in one
# Whose work may be over before the plant starts: a player whose whole road lies within its
# lead publishes it at once and exits 0, after every reader acknowledged it (FLUSH_ON_EXIT).
ENDS_BEFORE_START = ('player',)
LOGS_PARENT: str | None = None  # where temporary log folders go (None: the system's temp)

ProgressHook = Callable[[float, Mapping[str, 'NodeProcess']], None]


class GraphInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during :func:`run_graph`; the nodes are stopped, ``result`` kept."""

    def __init__(self, result: 'GraphResult') -> None:
        super().__init__('interrupted')
        self.result = result


# -- running -----------------------------------------------------------------------------
def _say(text: str) -> None:
    print(f'graph: {text}', file=sys.stderr, flush=True)


def run_graph(scenario: str | None, controller: str, mass: str | None = None,
              mode: str = 'lockstep', duration: float | None = None, timeout: float = 600.0,
              extra_params: Mapping[str, Mapping[str, Any]] | None = None,
              progress: bool = True, on_progress: ProgressHook | None = None,
              on_monitor: Callable[[Node], None] | None = None,
              log_dir: str | os.PathLike | None = None, bag: str | None = None,
              road_from: str | None = None, composed: bool = False,
              sensors: str | None = None, controller_cmd: str | None = None,
              foxglove_port: int | None = None, foxglove_host: str = topics.LOCALHOST,
              namespace: str | None = None, keep_states: bool = True,
              model: str = 'quarter_car') -> GraphResult:
    """
    Run road, plant and controller as processes until the plant finishes; score it.

    Parameters
    ----------
    scenario, controller, mass, mode, duration
        As for ``suspension graph``; ``duration`` None runs the scenario's; ``scenario``
        None runs the road bag's (``road_from``), or bump.
    timeout : float
        s of wall time after which the nodes are stopped and the run counts as failed.
    extra_params : mapping, optional
        More parameters by node name, e.g. ``{'controller': {'tdannc.xi': 600.0}}``.
    progress : bool
        Print a progress line to stderr about every 10 % of sim time.
    on_progress : callable, optional
        ``on_progress(sim_time, processes)`` as the states arrive (every few steps):
        ``processes`` maps node names to :class:`NodeProcess` (pid, signal(), ...), for
        example to kill the controller at some sim time.
    on_monitor : callable, optional
        Called with the monitor node before the processes start, to add subscriptions.
    log_dir : path, optional
        Where the node logs go (kept). Default: a temporary directory, removed after a
        successful run and kept (its path printed) otherwise.
    bag : path, optional
        Record every topic of the run into this new bag directory (a recorder process).
    road_from : path, optional
        Replay the ``/road`` of this bag (a player process) instead of the road node.
    composed : bool
        Road, plant and controller in one process on one executor
        (:mod:`suspension_sim.app.composed`), its process named 'plant'.
    sensors : str, optional
        Start the sensors node with this sensor set (``config/sensors``) between plant and
        controller.
    controller_cmd : str, optional
        With ``controller`` ``external[:NAME]``: the command line of the user's controller,
        started as the graph's ``controller`` process (:mod:`suspension_sim.app.external`).
    foxglove_port : int, optional
        Stream every topic live to Foxglove on ``ws://127.0.0.1:PORT``
        (:mod:`suspension_sim.app.live`; needs the ``foxglove-sdk`` package).
    foxglove_host : str
        The interface the Foxglove server listens on: localhost unless given.
    namespace : str, optional
        Every node of the run, the monitor too, in this ROS namespace (``car1``), and so
        every topic under it (``/car1/suspension/state``, the sim clock ``/car1/clock``):
        two runs in one ROS domain then never see each other. A bag holds the topics under
        their root names all the same (see the recorder).
    keep_states : bool
        Keep every state in the result's record (its channels); False folds them into the
        scores and counts as they arrive (:class:`~suspension_sim.app.monitor.StateSummary`)
        and the record has no samples: memory that does not grow with the run.
    model : str
        The vehicle model every node runs (``half_car``: a law per corner, scored by
        :func:`~suspension_sim.evaluation.model_scores.model_scores`).

    Raises ConfigError or GainError before starting anything when an input is refused, and
    :class:`GraphInterrupted` (a KeyboardInterrupt) after stopping the nodes on Ctrl-C.

    """
    # A road bag's own scenario file (the run configuration it carries) is written here.
    with tempfile.TemporaryDirectory(prefix='suspension-scenario-', dir=LOGS_PARENT) as held:
        return _run_graph(resolve_scenario(scenario, road_from, held), controller, mass, mode,
                          duration, timeout, extra_params, progress, on_progress, on_monitor,
                          log_dir, bag, road_from, composed, sensors, controller_cmd,
                          foxglove_port, foxglove_host, namespace, keep_states, model)


def _run_graph(scenario, controller, mass, mode, duration, timeout, extra_params, progress,
               on_progress, on_monitor, log_dir, bag, road_from, composed, sensors,
               controller_cmd, foxglove_port, foxglove_host, namespace,
               keep_states=True, model='quarter_car') -> GraphResult:
    plan = plan_graph(scenario, controller, mass, mode, duration, timeout, bag, road_from,
                      sensors, controller_cmd, namespace, model)
    # The sensors node and a user's controller are processes of their own: not composed.
    plan = replace(plan, composed=composed and plan.sensors is None and plan.external is None)
    params = node_parameters(plan, scenario, extra_params=extra_params, timeout=timeout)
    isolation = isolate_run()
    if progress:
        _say(isolation)
        if plan.namespace:
            _say(f'every node and topic in the namespace {plan.namespace}')
        if plan.external is not None and (plan.external.remapped or plan.namespace):
            how = ('remapped from ' + topics.STATE if plan.external.command else
                   'start it with --ros-args ' + ' '.join(plan.external.ros_args()))
            _say(f'your controller reads '
                 f'{topics.absolute(plan.external.state_topic, plan.namespace)} ({how})')
    temporary = log_dir is None
    run_dir = Path(tempfile.mkdtemp(prefix='suspension-graph-', dir=LOGS_PARENT)
                   if temporary else log_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if plan.bag:
        # The recorder attaches the run's configuration: the bag is scored without it.
        config_file = run_dir / 'run_config.yaml'
        config_file.write_text(run_config_text(plan, params), encoding='utf-8')
        params['recorder']['run_config'] = str(config_file)
    processes = {name: NodeProcess(name, plan.command(name, params[name]),
                                   run_dir / f'{name}.log')
                 for name in plan.nodes}
    if plan.composed:
        processes['plant'] = NodeProcess(
            'plant', composed_loop.command(params, plan.namespace, run_dir / 'composed.yaml'),
            run_dir / 'plant.log')
    context = Context()
    rclpy.init(context=context)
    executor = EventsExecutor(context=context)
    try:
        # Subscribed before the nodes start: the plant waits for this state subscriber.
        # Folded states (bounded memory) for the quarter car; another model's scores read
        # its channels whole (model_scores).
        folded = not keep_states and plan.model == 'quarter_car'
        monitor = Monitor(context, plan.namespace, StateSummary(
            plan.window, timebase.seconds_to_ns(plan.step)) if folded else None,
            model_class(plan.model).CHANNELS)
        executor.add_node(monitor.node)
        if on_monitor is not None:
            on_monitor(monitor.node)
        watch = None if plan.external is None else ExternalWatch(monitor.node, plan.external)
        if watch is not None:
            # From before the nodes start: the plant waits for the name before step 0.
            monitor.node.create_timer(POLL_PERIOD, watch.poll)
        live = (None if foxglove_port is None
                else _live_view(monitor.node, foxglove_port, foxglove_host))
    except BaseException:
        executor.shutdown()
        context.try_shutdown()
        if temporary:
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    started_at = time.monotonic()
    try:
        timed_out, interrupted, notes = _supervise(
            plan, processes, monitor, executor, run_dir, started_at + timeout, progress,
            on_progress)
        monitor.take_events()
    finally:
        if live is not None:
            live.close()
        executor.shutdown()
        monitor.node.destroy_node()
        context.try_shutdown()
    result = collect_result(plan, processes, monitor, started_at,
                            time.monotonic() - started_at, timed_out, interrupted, notes,
                            run_dir)
    if watch is not None:
        result.record.controller = watch.label
        ended_early = any(n.endswith('before the plant started') for n in result.notes)
        if watch.found is None and not result.ok and not ended_early:
            _say(f'no node publishing {topics.absolute(topics.FORCE)} was named'
                 + (f' {watch.external.name}' if watch.external.name else '')
                 + (f' (seen: {", ".join(sorted(watch.seen))})' if watch.seen else ''))
    _explain(result, processes)
    if temporary and result.ok:
        shutil.rmtree(run_dir, ignore_errors=True)
        result.log_dir = None
    elif not result.ok:
        _say(f'node logs kept in {run_dir}')
    if interrupted:
        raise GraphInterrupted(result)
    return result


def _live_view(node: Node, port: int, host: str = topics.LOCALHOST):
    # Imported here: foxglove-sdk is an optional dependency of this one option.
    from suspension_sim.app.live import LiveView

    view = LiveView(node, port, host)
    _say(f'Foxglove: open a Foxglove WebSocket connection to ws://{host}:{view.port}')
    return view


def _supervise(plan: GraphPlan, processes: Mapping[str, NodeProcess], monitor: Monitor,
               executor, run_dir: Path, deadline: float, progress: bool,
               on_progress: ProgressHook | None) -> tuple[bool, bool, list[str]]:
    """
    Start the nodes, watch them until the plant ends, stop them all.

    Ctrl-C and SIGTERM (a supervisor, a test timeout) must stop the nodes: they are in
    their own sessions and would outlive this process. Returns ``(timed_out, interrupted,
    notes)``.
    """
    timed_out = interrupted = False
    notes: list[str] = []
    with StopRequests() as stops:
        try:
            try:
                for process in processes.values():
                    process.start()
                if progress:
                    _say(f'{plan.scenario.name} / {plan.controller} ({plan.mode}, '
                         f'{plan.duration:g} s): ' + ', '.join(
                             f'{n} pid {p.pid}' for n, p in processes.items())
                         + f'; logs in {run_dir}')
                timed_out = _watch(plan, processes, monitor, executor, deadline, progress,
                                   on_progress, notes, lambda: stops.count > 0)
                # The plant's exit can overtake its 'finished' event queued behind states.
                monitor.take_events()
                if not timed_out and not stops.count and monitor.event('finished'):
                    _drain(monitor, executor, plan, processes, lambda: stops.count > 0)
            except KeyboardInterrupt:
                stops.count += 1
            finally:
                if stops.count:
                    interrupted = True
                    notes.append('interrupted')
                # Before the start the others may still be importing: SIGTERM ends them
                # there without a KeyboardInterrupt traceback each.
                early = monitor.event('started') is None
                stop_processes(processes, lambda: stops.count > 1,
                               polite=signal.SIGTERM if early else signal.SIGINT)
        except KeyboardInterrupt:
            interrupted = True
    return timed_out, interrupted, notes


def _explain(result: GraphResult, processes: Mapping[str, NodeProcess]) -> None:
    """Say why a run failed: the plant's missing end, each failed node's last log lines."""
    if result.finished is None and processes['plant'].stopped_with is None \
            and 'plant' not in result.failed_nodes:
        _say('the plant exited without its finished event')
    if result.record.meta.get('diverged'):
        _say(result.record.meta['diverged'])
    if result.untrusted:
        _say('the plant got inputs from outside this run (' + ', '.join(result.untrusted)
             + "): its scores are not this run's")
    early = next((note for note in result.notes if note.endswith('before the plant started')),
                 None)
    for name in result.failed_nodes:
        process = processes[name]
        if early and process.stopped_with:
            # Stopped here, as it started: its log says nothing of the cause.
            _say(f'{name} stopped ({process.stopped_with}): the {early}')
            continue
        how = f' after {process.stopped_with}' if process.stopped_with else ''
        _say(f'{name} exited with status {process.returncode}{how}; last lines of '
             f'{process.log_path}:\n{_indent(process.tail())}')


def _indent(text: str) -> str:
    return '\n'.join('    ' + line for line in text.splitlines()) or '    (empty)'


class StallWatch:
    """
    Whether the states stopped coming: none new for ``limit`` s of wall time once begun.

    ``limit`` None never calls a stall (lockstep: the plant waits for its inputs, with its
    own time-outs).
    """

    def __init__(self, limit: float | None) -> None:
        self.limit = limit
        self.count = 0
        self.since = 0.0

    def stalled(self, count: int, now: float) -> bool:
        """Take the number of states seen at wall time ``now`` (s); True once stalled."""
        if count != self.count:
            self.count, self.since = count, now
            return False
        return self.limit is not None and count > 0 and now - self.since > self.limit


def _watch(plan: GraphPlan, processes: Mapping[str, NodeProcess], monitor: Monitor,
           executor, deadline: float, progress: bool, on_progress: ProgressHook | None,
           notes: list[str], stop: Callable[[], bool]) -> bool:
    """Spin the monitor until the plant exits or ``stop()``; True if the deadline passed."""
    plant = processes['plant']
    next_report = 0.1
    checked = 0
    last_poll = 0.0
    reported_exits: set[str] = set()
    stall = StallWatch(STALL_LIMIT if plan.mode == 'realtime' else None)
    while True:
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)
        count = monitor.count
        now = time.monotonic()
        if count - checked >= STAMP_EVERY or (count > checked and now - last_poll > POLL_PERIOD):
            checked = count
            sim_time = monitor.latest_ns() / timebase.NS_PER_S
            if progress and sim_time >= next_report * plan.duration - 1e-9:
                rate = (count - 1) / max(monitor.last_at - monitor.first_at, 1e-9)
                _say(f't = {sim_time:6.3f} of {plan.duration:g} s '
                     f'({100 * sim_time / plan.duration:3.0f} %), {rate:7.0f} steps/s')
                next_report = np.floor(sim_time / plan.duration * 10 + 1e-9) / 10 + 0.1
            if on_progress is not None:
                on_progress(sim_time, processes)
        if now - last_poll < POLL_PERIOD:
            continue
        last_poll = now
        if not plant.running() or stop():
            return False
        for name, process in processes.items():
            if name == 'plant' or process.running() or name in reported_exits:
                continue
            reported_exits.add(name)
            monitor.take_events()
            if name in ENDS_BEFORE_START and process.returncode == 0:
                continue
            if monitor.event('started') is None:
                # The plant would wait its startup timeout for nothing: give up now.
                notes.append(f'{name} exited before the plant started')
                last = [line for line in process.tail().splitlines() if line.strip()]
                _say(f'{name} exited with status {process.returncode} before the plant '
                     f'started' + (f': {last[-1].strip()}' if last else ' (no output)')
                     + '; stopping')
                return False
            if process.returncode != 0 and monitor.event('finished') is None:
                notes.append(f'{name} exited with status {process.returncode} during the run')
                _say(notes[-1] + '; the plant carries on')
        if stall.stalled(count, now):
            monitor.take_events()
            if monitor.event('finished') is None:   # else the plant is only flushing
                notes.append(f'stalled: no state for {STALL_LIMIT:g} s of wall time in real '
                             'time (a node process no longer runs)')
                _say(notes[-1] + '; stopping')
                return True
        if now > deadline:
            notes.append('timeout: the plant did not finish in time')
            _say(notes[-1] + '; stopping')
            return True


def _drain(monitor: Monitor, executor, plan: GraphPlan,
           processes: Mapping[str, NodeProcess], stop: Callable[[], bool]) -> None:
    """
    After a good end: take the states still queued, let the self-ending nodes end.

    The road and the built-in controller end by themselves on 'finished'; a SIGINT landing
    in their clean-up would end them with status -2 instead.
    """
    started = monitor.event('started')
    steps = int(started['steps']) if started and 'steps' in started else None
    last_ns = None if steps is None else steps * timebase.seconds_to_ns(plan.step)
    deadline = time.monotonic() + DRAIN_TIME
    ending = SELF_ENDING + ((SELF_ENDING_CONTROLLER,) if plan.external is None else ())
    while time.monotonic() < deadline and not stop():
        if (last_ns is None or monitor.latest_ns() == last_ns) \
                and not any(processes[n].running() for n in ending if n in processes):
            return
        executor.spin_once(timeout_sec=0.05)
