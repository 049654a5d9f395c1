"""
Controller watch node: names an external controller for a graph started by the launch file.

``suspension graph`` watches for the user's controller in its monitor
(:class:`~suspension_sim.app.external.ExternalWatch`); a graph from ``launch/graph.launch.py``
has no monitor, so this node does the same there: it looks on the ROS graph for the node
that publishes ``suspension/force`` (``name``, or any node when empty) and publishes the
``controller_active`` event that names it. The plant (``wait_for_controller_name``) and the
recorder (``wait_for_event``) wait for that event, so the bag names the controller. It runs
until the launch shuts the graph down: its event is transient-local and lives with it.
"""

from __future__ import annotations

import shlex

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from suspension_msgs_py import topics
from suspension_msgs_py.ros.runner import run_node, StartupError
from suspension_sim.app.external import ExternalController, ExternalWatch, NODE_NAME

NAME = 'controller_watch'
POLL_PERIOD = 0.1   # s wall between two looks at the publishers of the force


class ControllerWatchNode(Node):
    """Announces the node publishing the force as the run's controller, once it is seen."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NAME, **kwargs)
        ro = {'read_only': True}
        self.declare_parameter('name', '', ParameterDescriptor(
            description="the controller node's name expected ('' = any node publishing the "
                        'force)', **ro))
        self.declare_parameter('command', '', ParameterDescriptor(
            description="the command that starts it, for the event ('' = started by the "
                        'user)', **ro))
        self.declare_parameter('state_topic', topics.STATE, ParameterDescriptor(
            description=f'the state it reads: {topics.STATE} or, with sensors, '
                        f'{topics.MEASURED_STATE}', **ro))
        get = self.get_parameter
        name = str(get('name').value)
        if name and not NODE_NAME.match(name):
            self.destroy_node()
            raise StartupError(f'name: {name!r} is not a ROS node name (letters, digits, _)')
        try:
            command = tuple(shlex.split(str(get('command').value)))
        except ValueError as exc:
            self.destroy_node()
            raise StartupError(f'command: {exc}') from None
        self.watch = ExternalWatch(self, ExternalController(
            name or None, command, str(get('state_topic').value)))
        self.create_timer(POLL_PERIOD, self._poll)

    def _poll(self) -> None:
        if self.watch.found is None:
            self.watch.poll()
            if self.watch.found is not None:
                self.get_logger().info(f'controller: {self.watch.found}')


def main(args=None) -> int:
    return run_node(ControllerWatchNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
