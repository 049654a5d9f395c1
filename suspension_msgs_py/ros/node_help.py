"""
``NODE --help``: a node executable lists its parameters and exits.

The parameters are the ones the node really declares: the node is built once, in a private
context with discovery off (it meets no other node, and nothing spins), and every
``declare_parameter`` call is recorded with its default and descriptor. A node that refuses
its (absent) parameters at start, such as a recorder without a bag, is listed all the same.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
import sys
from typing import Any, Callable, Sequence, TextIO

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

HELP_FLAGS = ('-h', '--help')
DISCOVERY = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


@dataclass(frozen=True)
class ParameterHelp:
    """One declared parameter: name, ROS type, default, description, constraints."""

    name: str
    kind: str
    default: Any
    description: str
    constraints: str
    read_only: bool


def wants_help(args: Sequence[str] | None) -> bool:
    """Tell whether ``-h`` or ``--help`` comes before any ``--ros-args``."""
    argv = list(sys.argv[1:] if args is None else args)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    return any(flag in argv for flag in HELP_FLAGS)


def _type_name(value: Any, descriptor) -> str:
    kind = descriptor.type if descriptor is not None and descriptor.type else None
    if kind is None:
        kind = Parameter.Type.from_parameter_value(value).value
    return Parameter.Type(kind).name.lower()


def _constraints(descriptor) -> str:
    if descriptor is None:
        return ''
    parts = [descriptor.additional_constraints] if descriptor.additional_constraints else []
    for bound in list(descriptor.floating_point_range) + list(descriptor.integer_range):
        parts.append(f'range {bound.from_value:g}..{bound.to_value:g}')
    return '; '.join(parts)


def offline_context(ros_args: Sequence[str] = ()) -> Context:
    """
    Return an initialised rclpy context for building nodes offline (shut it down after).

    ``ros_args`` (``-p NAME:=VALUE`` ...) are given to the nodes built in it.
    """
    context = Context()
    # No discovery (read at init): building the node must not reach a running graph.
    previous = os.environ.get(DISCOVERY)
    os.environ[DISCOVERY] = 'OFF'
    try:
        # Quiet: what the node would log at start is not part of its help or docs.
        rclpy.init(args=['--ros-args', '--log-level', 'fatal', *ros_args], context=context)
    finally:
        if previous is None:
            del os.environ[DISCOVERY]
        else:
            os.environ[DISCOVERY] = previous
    return context


def declared_parameters(factory: Callable[..., Node],
                        ros_args: Sequence[str] = ()) -> list[ParameterHelp]:
    """
    Build the node once, offline, and return what it declared, in declaration order.

    ``ros_args`` (``-p NAME:=VALUE`` ...) are given to the node as it is built.
    """
    declared: list[ParameterHelp] = []

    class Listing(factory):
        def declare_parameter(self, name, value=None, descriptor=None, *args, **kwargs):
            declared.append(ParameterHelp(
                name, _type_name(value, descriptor), value,
                descriptor.description if descriptor is not None else '',
                _constraints(descriptor), bool(descriptor is not None and descriptor.read_only)))
            return super().declare_parameter(name, value, descriptor, *args, **kwargs)

    context = offline_context(ros_args)
    try:
        node = Listing(context=context)
        node.destroy_node()
    except Exception:   # the node refused its start values: the declarations are complete
        pass
    finally:
        context.try_shutdown()
    return declared


def format_help(executable: str, summary: str, parameters: Sequence[ParameterHelp]) -> str:
    """Return the text of ``EXECUTABLE --help``."""
    lines = [f'usage: {executable} [--help] [--ros-args -p NAME:=VALUE ...]', '', summary, '',
             'parameters (set with --ros-args -p NAME:=VALUE, or at run time where not '
             'read-only):']
    for p in parameters:
        default = repr(p.default) if isinstance(p.default, str) else p.default
        flags = ', read-only' if p.read_only else ''
        lines.append(f'  {p.name} ({p.kind}{flags}, default {default})')
        if p.description:
            lines.append(f'      {p.description}')
        if p.constraints:
            lines.append(f'      {p.constraints}')
    return '\n'.join(lines)


def print_help(factory: Callable[..., Node], out: TextIO = sys.stdout) -> int:
    """Print the node's help (summary and parameters) to ``out``; return exit status 0."""
    summary = (factory.__doc__ or factory.__name__).strip().splitlines()[0]
    # The executable's name (``ros2 run active_suspension plant``) is the module's.
    # (Under ``python -m`` the module is __main__; its spec keeps the real name.)
    spec = getattr(sys.modules.get(factory.__module__), '__spec__', None)
    executable = (spec.name if spec else factory.__module__).rsplit('.', 1)[-1]
    print(format_help(executable, summary, declared_parameters(factory)), file=out)
    return 0
