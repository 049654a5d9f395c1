"""
Topic names, message types, the state channel order and QoS of the node graph.

The one place they are defined. Nothing here imports ROS: the bag format, the scoring and
the tools read the same names without rclpy. :mod:`suspension_msgs_py.ros.qos` turns the
QoS specifications into rclpy profiles.
"""

from __future__ import annotations

from typing import NamedTuple

#: The graph's names are relative: a node started in a namespace (``-r __ns:=/car1``) has
#: every topic under it (``/car1/suspension/state``), so that two cars share one ROS domain;
#: in the root namespace they are the absolute names of before (``/suspension/state``).
#: The sim clock too: ``clock`` is ROS's ``/clock`` in the root namespace, and each car's own
#: in a namespace, so that two lockstep cars never step to each other's time (a node on
#: ``use_sim_time`` there takes ``-r /clock:=/car1/clock``).
CLOCK = 'clock'
ROAD = 'road'
STATE = 'suspension/state'
BODY_IMU = 'suspension/body_imu'
#: The sensors node's output: the state layout with the measured channels (body and wheel
#: acceleration, deflection) as the sensors report them; the rest is the plant's.
MEASURED_STATE = 'suspension/measured_state'
#: The body accelerometer as the sensors node reports it.
SENSOR_IMU = 'suspension/sensors/body_imu'
FORCE = 'suspension/force'
APPLIED_FORCE = 'suspension/applied_force'
#: A model with several actuators (the half car): one command per actuator in one message,
#: ``sensor_msgs/JointState`` with ``name`` = the model's actuators (``force_front``,
#: ``force_rear``) and ``position`` = their forces (N), in place of ``FORCE``; the forces
#: applied likewise in place of ``APPLIED_FORCE``. The quarter car keeps its WrenchStamped.
FORCES = 'suspension/forces'
APPLIED_FORCES = 'suspension/applied_forces'
EVENTS = 'suspension/events'


def absolute(name: str, namespace: str = '') -> str:
    """
    Return the fully qualified name of the relative ``name`` in ``namespace`` ('' = root).

    A bag holds a topic under ``absolute(name)``, its name in the root namespace, whatever
    namespace the car ran in: a bag of ``/car1`` reads, scores and replays as any other.
    """
    namespace = namespace.strip('/')
    return f'/{namespace}/{name}' if namespace else f'/{name}'


def namespace_name(namespace: str) -> str:
    """
    Return ``namespace`` as ROS spells it (``car1`` -> ``/car1``; '' and '/' -> '').

    ValueError if it is not a valid ROS namespace: tokens of letters, digits and
    underscores, none starting with a digit, separated by single slashes.
    """
    tokens = namespace.strip().strip('/').split('/')
    if tokens == ['']:
        return ''
    for token in tokens:
        if not token or not (token.replace('_', 'a').isalnum() and token.isascii()) \
                or token[0].isdigit():
            raise ValueError(f'namespace: {namespace!r} is not a ROS namespace (tokens of '
                             'letters, digits and underscores, not starting with a digit, '
                             'between single slashes)')
    return '/' + '/'.join(tokens)


#: Every topic of the base graph (road, plant, controller) with its message type: what the
#: recorder records by default, and the README table.
TOPIC_TYPES = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    ROAD: 'trajectory_msgs/msg/JointTrajectory',
    STATE: 'sensor_msgs/msg/JointState',
    BODY_IMU: 'sensor_msgs/msg/Imu',
    FORCE: 'geometry_msgs/msg/WrenchStamped',
    APPLIED_FORCE: 'geometry_msgs/msg/WrenchStamped',
    EVENTS: 'diagnostic_msgs/msg/DiagnosticArray',
}

#: The sensors node's topics: recorded when asked, not by default (a recorder waits for a
#: publisher of every topic it records).
SENSOR_TOPIC_TYPES = {
    MEASURED_STATE: 'sensor_msgs/msg/JointState',
    SENSOR_IMU: 'sensor_msgs/msg/Imu',
}
ALL_TOPIC_TYPES = {**TOPIC_TYPES, **SENSOR_TOPIC_TYPES}

#: The force topics of a model with several actuators, in place of ``FORCE`` and
#: ``APPLIED_FORCE`` (:func:`graph_topic_types`).
FORCES_TOPIC_TYPES = {
    FORCES: 'sensor_msgs/msg/JointState',
    APPLIED_FORCES: 'sensor_msgs/msg/JointState',
}
#: Every topic a recorder may record: the quarter car's graph's and the other models'.
RECORDABLE_TOPIC_TYPES = {**ALL_TOPIC_TYPES, **FORCES_TOPIC_TYPES}


def force_topics(actuators: int) -> tuple[str, str]:
    """Return the command and applied-force topics of a model with ``actuators`` actuators."""
    return (FORCE, APPLIED_FORCE) if actuators == 1 else (FORCES, APPLIED_FORCES)


def graph_topic_types(actuators: int = 1) -> dict[str, str]:
    """
    Return the base graph's topics and types for a model with ``actuators`` actuators.

    One actuator (the quarter car): :data:`TOPIC_TYPES`. More: the same with the force
    topics of :data:`FORCES_TOPIC_TYPES` in place of the quarter car's.
    """
    if actuators == 1:
        return dict(TOPIC_TYPES)
    swap = dict(zip((FORCE, APPLIED_FORCE), force_topics(actuators)))
    return {swap.get(name, name): RECORDABLE_TOPIC_TYPES[swap.get(name, name)]
            for name in TOPIC_TYPES}


#: The channels of a ``suspension/state`` message (its ``name`` field), in order; the
#: values are in ``position``, SI units. ``applied_force`` is the force held over the step
#: that ended at the stamp.
STATE_CHANNELS = (
    'body_position', 'body_velocity', 'body_acceleration',
    'wheel_position', 'wheel_velocity', 'wheel_acceleration',
    'deflection', 'tire_load', 'road_height', 'road_velocity',
    'applied_force', 'sprung_mass',
)

#: The road node's defaults: plant steps per /road chunk, and chunks it keeps published
#: ahead of the plant's /clock (the road a law with preview can read ahead).
ROAD_CHUNK_STEPS = 250
ROAD_LEAD_CHUNKS = 4

#: ``frame_id`` of every stamped message of the graph.
FRAME = 'suspension'

#: The interface every listening socket of a run binds to (the Foxglove server, the embedded
#: Dask cluster and its dashboard) unless an explicit option names another.
LOCALHOST = '127.0.0.1'

#: N: the force of the passive suspension (no actuator force), and the fail-safe command of
#: every controller and of the plant's watchdog.
PASSIVE_FORCE = 0.0


class QosSpec(NamedTuple):
    """
    A topic's QoS: always reliable and keep-last; ``depth`` messages kept.

    ``transient_local`` keeps the last ``depth`` messages for subscribers that join late.
    """

    depth: int
    transient_local: bool = False


#: Lockstep data: nothing may be lost. The controller paces the loop; the depth is the slack
#: a slower subscriber (a recorder writing to disk) has: 5 s of sim time at 1 kHz.
DATA_QOS = QosSpec(depth=5000)

#: Road chunks are published ahead; a plant that joins late still gets the recent ones.
ROAD_QOS = QosSpec(depth=16, transient_local=True)

#: Events are rare and matter: kept for late joiners (a recorder started after a fault).
EVENTS_QOS = QosSpec(depth=200, transient_local=True)

#: /clock is reliable too: in lockstep, sim time is the timeline.
CLOCK_QOS = DATA_QOS

TOPIC_QOS = {
    CLOCK: CLOCK_QOS, ROAD: ROAD_QOS, STATE: DATA_QOS, BODY_IMU: DATA_QOS, FORCE: DATA_QOS,
    APPLIED_FORCE: DATA_QOS, EVENTS: EVENTS_QOS, MEASURED_STATE: DATA_QOS,
    SENSOR_IMU: DATA_QOS, FORCES: DATA_QOS, APPLIED_FORCES: DATA_QOS,
}

#: Event severities, as diagnostic_msgs/DiagnosticStatus levels.
LEVELS = {'ok': 0, 'warn': 1, 'error': 2}
LEVEL_NAMES = {value: name for name, value in LEVELS.items()}
