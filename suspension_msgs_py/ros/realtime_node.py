"""
The ``realtime.*`` parameters of a node and the ``realtime_setup`` event they lead to.

The plant and the controller declare the same parameters (:func:`declare`), take the
measures :mod:`suspension_msgs_py.ros.realtime` offers once they are set up
(:func:`setup`), and publish what was applied or refused as a ``realtime_setup`` event at
sim time 0, so a bag says under which conditions it was made.
"""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.publisher import Publisher
from suspension_msgs_py.ros.events import publish_event
from suspension_msgs_py.ros.realtime import apply, event_details, RealtimeSettings

DEFAULTS = RealtimeSettings()
DESCRIPTIONS = {
    'gc': 'freeze and disable the garbage collector for the loop',
    'mlock': 'lock the memory of the process (mlockall)',
    'priority': 'SCHED_FIFO priority 1..99, where permitted (0 = leave the scheduler alone)',
    'cpu': 'pin the process to this CPU (-1 = any)',
    'spin_wait': 's before each step deadline spent spinning, 0..0.001 (0 = timer only)',
}


def declare(node: Node, enabled: bool, spin_wait: bool = False) -> None:
    """
    Declare ``realtime.enabled`` (default ``enabled``) and one parameter per measure.

    ``realtime.spin_wait`` only for a node with a deadline loop (``spin_wait``).
    """
    node.declare_parameter('realtime.enabled', enabled, ParameterDescriptor(
        description='take the real-time measures below', read_only=True))
    for name, description in DESCRIPTIONS.items():
        if name == 'spin_wait' and not spin_wait:
            continue
        node.declare_parameter(f'realtime.{name}', getattr(DEFAULTS, name),
                               ParameterDescriptor(description=description, read_only=True))


def settings(node: Node) -> RealtimeSettings:
    """Return the declared ``realtime.*`` parameters; a ValueError names the one refused."""
    get = node.get_parameter
    return RealtimeSettings(
        enabled=bool(get('realtime.enabled').value), gc=bool(get('realtime.gc').value),
        mlock=bool(get('realtime.mlock').value), priority=int(get('realtime.priority').value),
        cpu=int(get('realtime.cpu').value),
        spin_wait=(float(get('realtime.spin_wait').value)
                   if node.has_parameter('realtime.spin_wait') else 0.0))


def setup(node: Node, events: Publisher, chosen: RealtimeSettings, source: str) -> None:
    """Take the measures ``chosen`` asks for and publish the ``realtime_setup`` event."""
    outcomes = apply(chosen)
    level = 'warn' if any(o.state == 'refused' for o in outcomes) else 'ok'
    publish_event(node, events, 0, 'realtime_setup', level, event_details(chosen, outcomes),
                  source=source)
