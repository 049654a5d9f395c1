"""Topic names and QoS profiles of the node graph: the one place they are defined."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CLOCK = '/clock'
ROAD = '/road'
STATE = '/suspension/state'
BODY_IMU = '/suspension/body_imu'
FORCE = '/suspension/force'
APPLIED_FORCE = '/suspension/applied_force'
EVENTS = '/suspension/events'

#: Every topic of the graph with its message type, for the recorder and the README table.
TOPIC_TYPES = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    ROAD: 'sensor_msgs/msg/JointState',
    STATE: 'sensor_msgs/msg/JointState',
    BODY_IMU: 'sensor_msgs/msg/Imu',
    FORCE: 'geometry_msgs/msg/WrenchStamped',
    APPLIED_FORCE: 'geometry_msgs/msg/WrenchStamped',
    EVENTS: 'diagnostic_msgs/msg/DiagnosticArray',
}

#: Lockstep data: nothing may be lost. The controller paces the loop; the depth is the slack
#: a slower subscriber (a recorder writing to disk) has: 5 s of sim time at 1 kHz.
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: Road chunks are published ahead; a plant that joins late still gets the recent ones.
ROAD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=16,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Events are rare and matter: kept for late joiners (a recorder started after a fault).
EVENTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: /clock is reliable too: in lockstep, sim time is the timeline.
CLOCK_QOS = DATA_QOS

TOPIC_QOS = {
    CLOCK: CLOCK_QOS, ROAD: ROAD_QOS, STATE: DATA_QOS, BODY_IMU: DATA_QOS, FORCE: DATA_QOS,
    APPLIED_FORCE: DATA_QOS, EVENTS: EVENTS_QOS,
}
