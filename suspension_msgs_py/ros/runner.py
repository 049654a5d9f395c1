"""
Spinning a node: the ``main()`` every executable shares.

The EventsExecutor is several times faster than the single-threaded one for a lockstep
loop, but it hangs when spun without a timeout; it is always spun with
``spin_once(timeout_sec=...)`` in a loop here. SIGINT and SIGTERM end the loop and the
process exits with status 0; a bad parameter or ``--ros-args`` argument at start, or a
parameter name the node does not declare, exits with status 2 and one line naming the file
and the field (:mod:`.ros_args`); a
node whose ``exit_status`` says an error ended its work exits with that (1).

rclpy's own signal handler shuts the context down under a running callback, which then
fails at random; instead, the handlers here only raise a flag that the spin loop checks
between callbacks, so a node is always stopped between two messages.
"""

from __future__ import annotations

import signal
import sys
import time
from typing import Callable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from suspension_msgs_py.ros.node_help import print_help, wants_help
from suspension_msgs_py.ros.orphans import end_with_supervisor, SupervisorGone
from suspension_msgs_py.ros.ros_args import (check_declared, check_ros_args, explain,
                                             explain_parameter, RosArgsError, with_source)

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
SPIN_TIMEOUT = 0.1  # s
#: s a node that ends by itself may wait for its last messages' acknowledgements: longer
#: than two heartbeat periods of Fast DDS (3 s), since a lost sample is repaired only at
#: the writer's next heartbeat.
REPAIR_WAIT = 8.0
#: What rclpy.init raises for arguments rcl refuses (by name: rclpy does not export them).
RCL_ARGUMENT_ERRORS = ('RCLError', 'UnknownROSArgsError', 'RCLInvalidROSArgsError')


class StartupError(ValueError):
    """A node refused its parameters at start; the message is one line."""


def spin_until(executor, done: Callable[[], bool], deadline: float | None = None) -> bool:
    """Spin ``executor`` until ``done()`` (True) or the wall-clock ``deadline`` (False)."""
    while not done():
        if deadline is not None and time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    return True


def flush(node: Node, timeout: float = 3.0) -> bool:
    """
    Wait until every subscriber acknowledged what the node published (reliable QoS).

    A node that ends by itself (the plant after its last step) must not exit while its
    last messages, 'finished' above all, are still unacknowledged: a lost datagram is only
    repaired by a later heartbeat, which an exiting writer never sends.
    """
    deadline = time.monotonic() + timeout
    acked = True
    for publisher in node.publishers:
        remaining = max(deadline - time.monotonic(), 0.0)
        acked &= publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
    return acked


def make_executor(context=None):
    return EventsExecutor(context=context)


def run_node(factory: Callable[..., Node], args: Sequence[str] | None = None,
             linger: float = 0.2) -> int:
    """
    Create the node, spin it until it says it is done or a signal arrives, clean up.

    After the node is done, the publishers of a node with ``FLUSH_ON_EXIT`` (one whose last
    messages others still need) are flushed (:func:`flush`, for at most the node's
    ``FLUSH_TIMEOUT`` s, default 3), and ``linger`` seconds of
    extra spinning answer any late request before the process exits.
    """
    if wants_help(args):
        return print_help(factory)
    return run_nodes([factory], args, linger)


def run_nodes(factories: Sequence[Callable[..., Node]], args: Sequence[str] | None = None,
              linger: float = 0.2) -> int:
    """
    Run several nodes in this process on one executor, as :func:`run_node` runs one.

    The run ends when any node says it is done (the plant after its last step). Each node
    reads its parameters from ``args`` as ``-p <node name>:<parameter>:=<value>``, as
    nodes loaded into one ROS 2 component container do.
    """
    stop = []
    status = EXIT_OK

    def request_stop(signum, frame) -> None:
        stop.append(signum)

    who = factories[0].__name__ if len(factories) == 1 else 'composed'
    try:
        check_ros_args(args)
    except RosArgsError as exc:
        print(f'{who}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        end_with_supervisor()   # a SIGTERM, hence a clean stop, if the supervisor dies
    except SupervisorGone as exc:
        print(f'{who}: error: {exc}; not starting', file=sys.stderr)
        return EXIT_FAILED
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:    # rcl's RCLError and its subclasses are not exported
        if type(exc).__name__ not in RCL_ARGUMENT_ERRORS:
            raise
        print(f'{who}: error: {explain(exc)}', file=sys.stderr)
        return EXIT_USAGE
    nodes: list[Node] = []
    try:
        for factory in factories:
            try:
                nodes.append(factory())
                check_declared(nodes[-1], args)
            except (StartupError, ParameterException) as exc:
                # rclpy refuses a value of the wrong type with a ParameterException (which
                # a node may pass on as a StartupError): said with where it was set.
                print(f'{factory.__name__}: error: '
                      f'{with_source(explain_parameter(exc, args), args)}', file=sys.stderr)
                return EXIT_USAGE
            except RosArgsError as exc:
                print(f'{factory.__name__}: error: {exc}', file=sys.stderr)
                return EXIT_USAGE
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # A real-time plant steps in a thread of its own; this thread serves its inputs.
        spin_until(executor, lambda: bool(stop) or any(getattr(node, 'done', False)
                                                       for node in nodes))
        if not stop:
            for node in nodes:
                if getattr(node, 'FLUSH_ON_EXIT', False):
                    flush(node, getattr(node, 'FLUSH_TIMEOUT', 3.0))
            spin_until(executor, lambda: bool(stop), time.monotonic() + linger)
        status = max((getattr(node, 'exit_status', EXIT_OK) for node in nodes), default=EXIT_OK)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
