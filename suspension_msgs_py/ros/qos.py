"""The contract's QoS specifications as rclpy profiles, and as rosbag2 records them."""

from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from suspension_msgs_py import topics
from suspension_msgs_py.bag import INFINITE_DURATION
from suspension_msgs_py.timebase import NS_PER_S


def profile(spec: topics.QosSpec) -> QoSProfile:
    """Return the rclpy profile of ``spec``: reliable, keep-last ``depth``, volatile or transient."""
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                  else DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=spec.depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


DATA_QOS = profile(topics.DATA_QOS)
ROAD_QOS = profile(topics.ROAD_QOS)
EVENTS_QOS = profile(topics.EVENTS_QOS)
CLOCK_QOS = profile(topics.CLOCK_QOS)
TOPIC_QOS = {name: profile(spec) for name, spec in topics.TOPIC_QOS.items()}


def _policy(policy) -> str:
    return policy.name.lower()


def _duration(duration) -> dict:
    # 0 is the RMW default; Fast DDS offers it as infinite, and rosbag2 records that.
    ns = duration.nanoseconds
    if ns <= 0:
        return dict(INFINITE_DURATION)
    return {'sec': ns // NS_PER_S, 'nsec': ns % NS_PER_S}


def offered_qos(qos: QoSProfile) -> dict:
    """
    ``qos`` as one entry of rosbag2's ``offered_qos_profiles`` (metadata version 9).

    History and depth are the profile's own (discovery does not carry them, so rosbag2
    itself writes ``unknown`` / 0); the system-default liveliness is written as the
    ``automatic`` Fast DDS offers.
    """
    liveliness = qos.liveliness
    if liveliness == LivelinessPolicy.SYSTEM_DEFAULT:
        liveliness = LivelinessPolicy.AUTOMATIC
    return {
        'history': _policy(qos.history), 'depth': int(qos.depth),
        'reliability': _policy(qos.reliability), 'durability': _policy(qos.durability),
        'deadline': _duration(qos.deadline), 'lifespan': _duration(qos.lifespan),
        'liveliness': _policy(liveliness),
        'liveliness_lease_duration': _duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }
