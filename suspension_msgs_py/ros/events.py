"""A node's events: published on the events topic and logged at their severity."""

from __future__ import annotations

from typing import Any, Mapping

from rclpy.node import Node
from rclpy.publisher import Publisher
from suspension_msgs_py.ros import convert
from suspension_msgs_py.timebase import NS_PER_S


def publish_event(node: Node, publisher: Publisher, ns: int, kind: str, level: str,
                  details: Mapping[str, Any], source: str | None = None) -> None:
    """
    Publish an event on ``publisher`` (the events topic) and log it on ``node``'s logger.

    Parameters
    ----------
    node : Node
        The reporting node.
    publisher : Publisher
        Its publisher of ``/suspension/events``.
    ns : int
        Sim time of the event, integer ns.
    kind : str
        The event kind (``started``, ``controller_timeout``, ...).
    level : str
        Severity, a key of ``topics.LEVELS``: ``ok`` is logged as info, others as warnings.
    details : mapping
        Named details, sent as text.
    source : str, optional
        The node the event names (default: ``node``'s name).

    """
    publisher.publish(convert.event_msg(ns, source or node.get_name(), kind, level, details))
    text = f'{kind} at t={ns / NS_PER_S:.3f} s'
    if details:
        text += f': {dict(details)}'
    # Two calls, not one through a variable: rclpy refuses to log from one call site at two
    # severities ('Logger severity cannot be changed between calls').
    if level == 'ok':
        node.get_logger().info(text)
    else:
        node.get_logger().warning(text)
