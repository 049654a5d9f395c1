"""
``suspension param list|get|set NODE [NAME [VALUE]]``: parameters without ros2cli.

A thin client on the standard parameter services every ROS 2 node offers
(``/NODE/list_parameters``, ``get_parameters``, ``set_parameters``, through rclpy's
``AsyncParameterClient``): the same as ``ros2 param list|get|set`` where ROS is installed.
VALUE is read as YAML, as ``ros2 param set`` does (``600`` an integer, ``600.0`` a double,
``[1.0, 2.0]`` a list); the node's own checks decide, and a refusal prints its reason (for
a name the node does not declare, the closest names it does).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable

import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from suspension_msgs_py.ros.ros_args import closest
import yaml

SPIN_TIMEOUT = 0.1      # s: the EventsExecutor hangs when spun without a timeout
EXIT_FAILED = 1
EXIT_USAGE = 2


class ParamError(RuntimeError):
    """The node is not there, or did not answer in time; one line."""


def parse_value(text: str) -> Any:
    """Type a command-line parameter value as ``ros2 param set`` does."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return text if value is None or isinstance(value, dict) else value


def _wait(executor, future, deadline: float, what: str):
    while not future.done():
        if time.monotonic() > deadline:
            raise ParamError(f'{what}: no answer in time')
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    return future.result()


def run_param(action: str, node_name: str, name: str | None = None, value: str | None = None,
              timeout: float = 10.0, out: Callable[[str], None] = print) -> int:
    """Run one ``param`` action against the running node ``node_name``; return the status."""
    node_name = node_name if node_name.startswith('/') else '/' + node_name
    context = Context()
    rclpy.init(args=[], context=context, domain_id=_domain())
    executor = EventsExecutor(context=context)
    node = rclpy.create_node(f'suspension_param_{os.getpid()}', context=context)
    executor.add_node(node)
    try:
        client = AsyncParameterClient(node, node_name)
        deadline = time.monotonic() + timeout
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                # The usual cause: the graph is in a domain of its own (its first line).
                raise ParamError(f'{node_name}: no such node (its parameter services did not '
                                 f'appear within {timeout:g} s); suspension graph runs in a '
                                 f'ROS domain of its own: set ROS_DOMAIN_ID and '
                                 f'ROS_AUTOMATIC_DISCOVERY_RANGE as its first line says')
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
        return _act(client, executor, action, node_name, name, value, deadline, out)
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def _domain() -> int | None:
    text = os.environ.get('ROS_DOMAIN_ID')
    return int(text) if text and text.isdigit() else None


def _act(client, executor, action, node_name, name, value, deadline, out) -> int:
    if action == 'list':
        result = _wait(executor, client.list_parameters(), deadline, node_name)
        for each in sorted(result.result.names):
            out(f'  {each}')
        return 0
    if action == 'get':
        result = _wait(executor, client.get_parameters([name]), deadline, node_name)
        values = result.values
        if not values or values[0].type == 0:
            out(f'Parameter not set: {name}')
            return EXIT_FAILED
        kind = Parameter.Type(values[0].type).name.lower()
        out(f'{name} ({kind}): {parameter_value_to_python(values[0])}')
        return 0
    parameter = Parameter(name, value=parse_value(value))
    result = _wait(executor, client.set_parameters([parameter]), deadline, node_name)
    outcome = result.results[0]
    if outcome.successful:
        out('Set parameter successful')
        return 0
    names = _wait(executor, client.list_parameters(), deadline, node_name).result.names
    if name not in names:
        # rclpy's reason names no parameter ('undeclared parameter(s): []').
        out(f'Setting parameter failed: {node_name} has no parameter {name}'
            f'{closest(name, names) or f" (suspension param list {node_name} lists them)"}')
        return EXIT_FAILED
    out(f'Setting parameter failed: {outcome.reason}')
    return EXIT_FAILED


def main_param(args) -> int:
    """Run the ``param`` subcommand; exit status 2 without the NAME (and VALUE) it needs."""
    missing = ('NAME' if args.action != 'list' and args.name is None else
               'VALUE' if args.action == 'set' and args.value is None else None)
    if missing:
        print(f'suspension param {args.action}: error: {missing} is required', file=sys.stderr)
        return EXIT_USAGE
    try:
        return run_param(args.action, args.node, args.name, args.value, args.timeout)
    except ParamError as exc:
        print(f'suspension param: error: {exc}', file=sys.stderr)
        return EXIT_FAILED
