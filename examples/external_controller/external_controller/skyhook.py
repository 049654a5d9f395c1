"""
A skyhook controller node that knows the testbed only through its topics.

It imports rclpy and standard messages, nothing of the testbed: it subscribes to
``/suspension/state`` (sensor_msgs/JointState, the channels labelled in ``name``) and answers
every state with one ``/suspension/force`` (geometry_msgs/WrenchStamped, the force in
``wrench.force.z``) stamped with the stamp of the state it answers. That is what the plant
waits for in lockstep. Both topics are reliable, keep-last 5000, volatile.

The sign: a positive force pushes the body up and the wheel down (N). Time is the state's
stamp (sim time, integer ns); the plant's step is 1 ms, so dt between two new samples is
their stamp difference. The plant offers sample 0 again every 0.25 s until it sees an
answer, and a sample may arrive twice: :meth:`Skyhook.on_state` answers a stamp it has
answered before with the same force, without stepping the law again (a PID's integral or
an adaptive law's weights would otherwise move twice). ``suspension check-controller
--controller-cmd skyhook`` checks these rules.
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


def skyhook_force(c_sky, body_velocity):
    """F = -c_sky x_c' (N), from the damping (N s/m) and the body velocity (m/s)."""
    return -c_sky * body_velocity


class Skyhook(Node):
    """Answer each plant state with the skyhook force, stamped like the state."""

    def __init__(self):
        super().__init__('my_skyhook')
        self.c_sky = self.declare_parameter('c_sky', 2000.0).value
        self.index = None
        self.last_stamp = None      # (sec, nanosec) of the last state answered
        self.last_force = 0.0
        self.pub = self.create_publisher(WrenchStamped, FORCE, QOS)
        self.create_subscription(JointState, STATE, self.on_state, QOS)

    def on_state(self, state):
        stamp = (state.header.stamp.sec, state.header.stamp.nanosec)
        if stamp != self.last_stamp:
            # A new sample: step the law once. (A new run starts again at t = 0: compare
            # for equality, not order.)
            if self.index is None:
                self.index = list(state.name).index('body_velocity')
            self.last_force = skyhook_force(self.c_sky, state.position[self.index])
            self.last_stamp = stamp
        command = WrenchStamped()
        command.header.stamp = state.header.stamp
        command.wrench.force.z = self.last_force
        self.pub.publish(command)


USAGE = """usage: skyhook [--help] [--ros-args -p NAME:=VALUE ...]

Skyhook controller node my_skyhook: answers each /suspension/state with one
/suspension/force, F = -c_sky x_c', stamped like the state.

parameters:
  c_sky (double, default 2000.0)
      skyhook damping coefficient, N s/m (>= 0)"""


def main(args=None):
    argv = sys.argv if args is None else args
    if '--help' in remove_ros_args(argv):
        print(USAGE)
        return 0
    rclpy.init(args=args)
    node = Skyhook()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass    # SIGINT / SIGTERM: a normal stop, exit status 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
