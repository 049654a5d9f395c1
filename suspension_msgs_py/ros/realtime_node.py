"""
The ``realtime.*`` parameters of a node and the ``realtime_setup`` event they lead to.

The plant, the controller, the road node and the recorder declare the same parameters
(:func:`declare`), take the measures :mod:`suspension_msgs_py.ros.realtime` offers once
they are set up (:func:`setup`), and publish what was applied or refused as a
``realtime_setup`` event at sim time 0, so a bag says under which conditions it was made.
"""

from __future__ import annotations

from typing import Callable

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.publisher import Publisher
from suspension_msgs_py.ros.events import publish_event
from suspension_msgs_py.ros.realtime import apply, event_details, Outcome, RealtimeSettings

DEFAULTS = RealtimeSettings()
DESCRIPTIONS = {
    'gc': 'freeze and disable the garbage collector for the loop',
    'mlock': 'lock the memory of the process (mlockall)',
    'priority': 'SCHED_FIFO priority 1..99 of the node thread (the plant: of its deadline '
                'loop, its executor one less), its DDS threads SCHED_RR at the same, where '
                'permitted (0 = leave the scheduler alone)',
    'cpu': 'pin every thread of the process to this CPU (-1 = any)',
    'batch': 'with priority 0: SCHED_BATCH for every thread (a node kept off the loop CPU)',
    'avoid_cpu': 'keep every thread off this CPU (-1 = any; the loop CPU, with cpu -1)',
    'spin_wait': 's before each step deadline spent spinning, 0..0.001 (0 = sleep only)',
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
        cpu=int(get('realtime.cpu').value), batch=bool(get('realtime.batch').value),
        avoid_cpu=int(get('realtime.avoid_cpu').value),
        spin_wait=(float(get('realtime.spin_wait').value)
                   if node.has_parameter('realtime.spin_wait') else 0.0))


def setup(node: Node, events: Publisher, chosen: RealtimeSettings, source: str,
          more: Callable[[], list[Outcome]] | None = None) -> list[Outcome]:
    """
    Take the measures ``chosen`` asks for and publish the ``realtime_setup`` event.

    ``more()``, called after them, takes further ones (the plant starts its deadline loop
    there) and returns their outcomes, published in the same event. Returns every outcome.
    """
    outcomes = apply(chosen)
    if more is not None:
        outcomes += more()
    level = 'warn' if any(o.state == 'refused' for o in outcomes) else 'ok'
    publish_event(node, events, 0, 'realtime_setup', level, event_details(chosen, outcomes),
                  source=source)
    return outcomes
