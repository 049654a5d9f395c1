"""
A controller that feeds back the body acceleration it reads: F = -G x_c'' (G in kg).

Node ``accel_feedback``; it reads ``/suspension/state`` as any controller of one's own
does, so what it reads shows in the force: with a sensors node, the graph remaps it to the
measured state, whose body acceleration is the accelerometer's.
"""

import sys

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                 reliability=ReliabilityPolicy.RELIABLE)
GAIN = 100.0    # kg


class AccelFeedback(Node):
    """Answer each state with -GAIN times its body acceleration, stamped like it."""

    def __init__(self):
        super().__init__('accel_feedback')
        self.pub = self.create_publisher(WrenchStamped, '/suspension/force', QOS)
        self.create_subscription(JointState, '/suspension/state', self.on_state, QOS)

    def on_state(self, state):
        msg = WrenchStamped()
        msg.header.stamp = state.header.stamp
        msg.wrench.force.z = -GAIN * state.position[list(state.name).index('body_acceleration')]
        self.pub.publish(msg)


def main():
    rclpy.init()
    node = AccelFeedback()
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
