"""
The real-time variant: keep the latest state, answer at the node's own rate.

For ``suspension graph --mode realtime``, where the plant advances with the wall clock and
holds the latest command. A timer at ``rate`` Hz computes the force from the newest state
received and stamps it with that state's stamp, so the plant can tell how old it is.
"""

import sys

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState

STATE = '/suspension/state'
FORCE = '/suspension/force'
QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                 reliability=ReliabilityPolicy.RELIABLE)


class RealtimeSkyhook(Node):
    """Skyhook at its own rate from the latest state."""

    def __init__(self):
        super().__init__('my_skyhook_rt')
        self.c_sky = self.declare_parameter('c_sky', 2000.0).value
        rate = self.declare_parameter('rate', 1000.0).value
        self.latest = None
        self.pub = self.create_publisher(WrenchStamped, FORCE, QOS)
        self.create_subscription(JointState, STATE, self.on_state, QOS)
        self.create_timer(1.0 / rate, self.on_timer)

    def on_state(self, state):
        self.latest = state     # only the newest matters in real time

    def on_timer(self):
        state = self.latest
        if state is None:
            return
        command = WrenchStamped()
        command.header.stamp = state.header.stamp
        velocity = state.position[list(state.name).index('body_velocity')]
        command.wrench.force.z = -self.c_sky * velocity
        self.pub.publish(command)


USAGE = """usage: skyhook_realtime [--help] [--ros-args -p NAME:=VALUE ...]

Real-time skyhook controller node my_skyhook_rt: keeps the latest /suspension/state and
publishes F = -c_sky x_c' on /suspension/force at its own rate, stamped like that state.

parameters:
  c_sky (double, default 2000.0)
      skyhook damping coefficient, N s/m (>= 0)
  rate (double, default 1000.0)
      commands per second of wall time, Hz (> 0)"""


def main(args=None):
    argv = sys.argv if args is None else args
    if '--help' in remove_ros_args(argv):
        print(USAGE)
        return 0
    rclpy.init(args=args)
    node = RealtimeSkyhook()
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
