"""
A controller whose start-up outlasts the plant's command timeout: a constant force.

``slow_start.py FORCE SETUP [--ros-args ...]``: node ``slow_start`` answers each state with
the constant FORCE (N), stamped like it, but its first state only SETUP s late, as a
controller still taking its real-time measures (collector frozen, memory locked) does. A
constant force tells every step the controller drove from a passive one (0 N).
"""

import sys
import time

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState

QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                 reliability=ReliabilityPolicy.RELIABLE)


class SlowStart(Node):
    """Answer each state with ``force`` (N), stamped like it; the first one ``setup`` s late."""

    def __init__(self, force, setup):
        super().__init__('slow_start')
        self.force, self.setup = force, setup
        self.pub = self.create_publisher(WrenchStamped, '/suspension/force', QOS)
        self.create_subscription(JointState, '/suspension/state', self.on_state, QOS)
        self.set_up = False

    def on_state(self, state):
        if not self.set_up:
            time.sleep(self.setup)
            self.set_up = True
        msg = WrenchStamped()
        msg.header.stamp = state.header.stamp
        msg.wrench.force.z = self.force
        self.pub.publish(msg)


def main():
    force, setup = (float(value) for value in remove_ros_args(sys.argv)[1:3])
    rclpy.init()
    node = SlowStart(force, setup)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
