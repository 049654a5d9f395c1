"""
Controllers built to break one rule of ``suspension check-controller`` each.

``python broken.py KIND`` runs node ``broken_KIND``: a skyhook (F = -c x_c') that answers
re-offered samples with the force it sent, as the template does, except for the one thing
KIND gets wrong. Like the template, it imports rclpy and standard messages only.
"""

import math
import sys
import time

from geometry_msgs.msg import WrenchStamped
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

QOS = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                 reliability=ReliabilityPolicy.RELIABLE)
C_SKY = 2000.0      # N s/m
STEP_NS = 1_000_000


class Broken(Node):
    """The skyhook with one fault, picked by ``kind``."""

    def __init__(self, kind):
        super().__init__(f'broken_{kind}')
        self.kind = kind
        self.last = None            # (stamp ns, force) of the last answer
        self.integral = 0.0
        self.stalled = False
        self.pub = self.create_publisher(WrenchStamped, '/suspension/force', QOS)
        self.create_subscription(JointState, '/suspension/state', self.on_state, QOS)

    def on_state(self, state):
        ns = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
        velocity = state.position[list(state.name).index('body_velocity')]
        if self.kind == 'double_step':
            # No guard: a re-offered sample steps the integral again.
            self.integral += velocity * 1e-3
            self.answer(ns, -C_SKY * velocity - 1e5 * self.integral)
            return
        if self.last is not None and (ns <= self.last[0] if self.kind == 'monotonic'
                                      else ns == self.last[0]):
            # monotonic: takes an earlier stamp (a new run) for a re-offer.
            self.answer(*self.last)
            return
        force = -C_SKY * velocity
        if self.kind == 'wrong_sign':
            force = -force
        elif self.kind == 'nan' and ns == 100 * STEP_NS:
            force = math.nan
        elif self.kind == 'slow_lockstep' and ns == 50 * STEP_NS and not self.stalled:
            self.stalled = True
            time.sleep(0.8)     # longer than the plant's command_timeout (0.5 s)
        elif self.kind == 'deaf_once' and ns == 100 * STEP_NS and not self.stalled:
            self.stalled = True
            return      # as if the state (or the answer) were lost in transport
        elif self.kind == 'slow_realtime':
            time.sleep(0.005)   # 5 ms per state: cannot keep a 1 kHz plant
        self.answer(ns, force)

    def answer(self, ns, force):
        self.last = (ns, force)
        msg = WrenchStamped()
        stamp = ns + STEP_NS if self.kind == 'wrong_stamp' else ns
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.wrench.force.z = force
        self.pub.publish(msg)


def main():
    kind = sys.argv[1]
    rclpy.init()
    node = Broken(kind)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        if kind == 'fails_on_sigint':
            return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
