"""
Conversions between the core's records and standard ROS messages.

Every message carries a header stamped with sim time (integer nanoseconds, so a stamp maps
back to its step index exactly). Layouts:

- ``/suspension/state`` (sensor_msgs/JointState) is a stamped, labelled vector: ``name``
  lists the channels of :data:`STATE_CHANNELS` and ``position`` holds their values in SI
  units (``velocity`` and ``effort`` are empty). A plant of another model
  (``model:=half_car``) lists that model's channels instead (``heave_position``, ...,
  ``front_deflection``, ..., ``sprung_mass``).
- ``/road`` (trajectory_msgs/JointTrajectory) carries a chunk of road samples on the
  plant's stage grid: ``joint_names`` = the road tracks (``['road']`` for the quarter car),
  one point per grid instant with ``positions`` = the tracks' heights (m), ``velocities``
  = their vertical velocities (m/s) and ``time_from_start`` = ``i * grid_interval``
  (exact ns); ``header.stamp`` = the first instant, whose grid index is the stamp over the
  grid interval. Bags recorded before hold the older ``sensor_msgs/JointState`` chunks,
  still read (:mod:`suspension_msgs_py.road_layout`).
- ``/suspension/force`` and ``/suspension/applied_force`` (geometry_msgs/WrenchStamped):
  the vertical force in ``wrench.force.z`` (N); the stamp is the sample the command answers
  (force) or the start of the step it acted over (applied force). A model with several
  actuators (the half car) has ``/suspension/forces`` and ``/suspension/applied_forces``
  (sensor_msgs/JointState) instead: ``name`` = its actuators (``force_front``,
  ``force_rear``), ``position`` = one force each (N), the same stamps.
- ``/suspension/body_imu`` (sensor_msgs/Imu): body vertical acceleration in
  ``linear_acceleration.z`` (m/s^2, gravity removed; the half car's heave acceleration at
  the centre of gravity); orientation not provided.
- ``/suspension/events`` (diagnostic_msgs/DiagnosticArray): one status per event, ``name``
  = the reporting node, ``message`` = the event kind, ``values`` = details.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping, Sequence, TypeVar

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from suspension_msgs_py import road_layout
from suspension_msgs_py.road_layout import RoadChunk
from suspension_msgs_py.timebase import NS_PER_S
from suspension_msgs_py.topics import FRAME, LEVEL_NAMES, LEVELS, STATE_CHANNELS
from trajectory_msgs.msg import JointTrajectory

#: A record built from a state message: the plant's sample type, for one (the contract
#: names no record of the cores: the node that owns one passes it in).
Record = TypeVar('Record')


def message_class(type_name: str):
    """Return the class of ``pkg/msg/Type`` (or ``pkg/Type``); ValueError if not installed."""
    package, _, name = type_name.replace('/msg/', '/').partition('/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {type_name} is not installed') from None


# -- serialization ------------------------------------------------------------------------
def serialize_exact(msg) -> bytes:
    """
    ``msg``'s CDR bytes exactly as a publisher sends them.

    ``rclpy.serialization.serialize_message`` returns a buffer of the estimated size, for
    JointState up to 8 bytes longer than the fields, for a JointTrajectory of 500 points
    about 4 kB (uninitialised), which strict readers (rosbags) refuse; a raw subscription
    delivers the exact payload. The exact one is the shortest prefix that deserializes to the
    same message (found by bisection: every longer prefix does, every shorter one is refused).
    """
    data = serialize_message(msg)

    def whole(size: int) -> bool:
        try:
            return deserialize_message(data[:size], type(msg)) == msg
        except Exception:   # noqa: BLE001 - too short: rclpy refuses the buffer
            return False

    low, high = 4, len(data)        # whole(high); the answer is in (low, high]
    while high - low > 1:
        middle = (low + high) // 2
        if whole(middle):
            high = middle
        else:
            low = middle
    return data[:high]


# -- sim time ----------------------------------------------------------------------------
def stamp(ns: int) -> Time:
    """Return a ``builtin_interfaces/Time`` for ``ns`` nanoseconds of sim time."""
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_ns(time_msg: Time) -> int:
    return time_msg.sec * NS_PER_S + time_msg.nanosec


def clock_msg(ns: int) -> Clock:
    return Clock(clock=stamp(ns))


# -- plant state -------------------------------------------------------------------------
def set_stamp(time_msg: Time, ns: int) -> None:
    """Set ``time_msg`` (a message's stamp, in place) to ``ns`` nanoseconds of sim time."""
    time_msg.sec, time_msg.nanosec = divmod(ns, NS_PER_S)


def state_msg(sample: Any, ns: int, reuse: JointState | None = None) -> JointState:
    """
    Return the state message of ``sample`` at ``ns``; refills ``reuse`` (one of these) if given.

    ``sample`` is anything with an attribute per channel of :data:`STATE_CHANNELS` (the
    plant's sample). Refilling one message in place spares the real-time loop a message and
    its arrays per step: publishing serializes it at once, so the next step may overwrite it.
    """
    if reuse is None:
        msg = JointState()
        msg.header.frame_id = FRAME
        msg.name = list(STATE_CHANNELS)
        msg.position = [0.0] * len(STATE_CHANNELS)
    else:
        msg = reuse
    set_stamp(msg.header.stamp, ns)
    position = msg.position
    for i, name in enumerate(STATE_CHANNELS):
        position[i] = getattr(sample, name)
    return msg


def state_values(msg: JointState) -> Sequence[float]:
    """Return a state message's values in :data:`STATE_CHANNELS` order; refuse another layout."""
    if tuple(msg.name) != STATE_CHANNELS or len(msg.position) != len(STATE_CHANNELS):
        raise ValueError(f'state message has channels {list(msg.name)!r}, expected '
                         f'{list(STATE_CHANNELS)!r}')
    return msg.position


def sample_from_state(msg: JointState, record: Callable[..., Record]) -> Record:
    """
    Return ``record(t, *values)``: the sample a state message carries (``t`` from its stamp).

    ``record`` takes the time (s) and the channels of :data:`STATE_CHANNELS` in order, as
    the plant's sample type does.
    """
    return record(stamp_ns(msg.header.stamp) / NS_PER_S, *state_values(msg))


def channels_msg(names: Sequence[str], values: Sequence[float], ns: int,
                 reuse: JointState | None = None) -> JointState:
    """
    Return a labelled vector at ``ns``: ``name`` = ``names``, ``position`` = ``values``.

    The state of any model (its channels) and the forces of a model with several actuators
    (one per actuator, N); refills ``reuse`` (one of these, same names) if given.
    """
    if reuse is None:
        msg = JointState()
        msg.header.frame_id = FRAME
        msg.name = list(names)
    else:
        msg = reuse
    set_stamp(msg.header.stamp, ns)
    msg.position = [float(v) for v in values]
    return msg


def channel_values(msg: JointState, names: Sequence[str]) -> Sequence[float]:
    """Return a labelled vector's values in ``names`` order; refuse another layout."""
    if tuple(msg.name) != tuple(names) or len(msg.position) != len(names):
        raise ValueError(f'message has channels {list(msg.name)!r}, expected '
                         f'{list(names)!r}')
    return msg.position


def imu_msg(sample: Any, ns: int) -> Imu:
    """Return the IMU message of ``sample`` (its ``body_acceleration``) at ``ns``."""
    return vertical_imu_msg(sample.body_acceleration, ns)


def vertical_imu_msg(acceleration: float, ns: int) -> Imu:
    """Return an IMU message of a vertical body ``acceleration`` (m/s^2) at ``ns``."""
    msg = Imu()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = 'body'
    msg.orientation_covariance[0] = -1.0     # REP 145: no orientation estimate
    msg.linear_acceleration.z = float(acceleration)
    return msg


# -- forces ------------------------------------------------------------------------------
def force_msg(force: float, ns: int, reuse: WrenchStamped | None = None) -> WrenchStamped:
    """Return the force message of ``force`` (N) at ``ns``; refills ``reuse`` if given."""
    if reuse is None:
        msg = WrenchStamped()
        msg.header.frame_id = FRAME
    else:
        msg = reuse
    set_stamp(msg.header.stamp, ns)
    msg.wrench.force.z = float(force)
    return msg


def force_from_msg(msg: WrenchStamped) -> tuple[int, float]:
    """``(stamp_ns, force)`` of a force message."""
    return stamp_ns(msg.header.stamp), float(msg.wrench.force.z)


# -- road --------------------------------------------------------------------------------
def road_msg(first_index: int, grid_interval_ns: int, tracks: Sequence[str],
             heights: Sequence[Sequence[float]],
             velocities: Sequence[Sequence[float]]) -> JointTrajectory:
    """
    Return a chunk of road samples from grid index ``first_index``, stamped at its instant.

    ``heights[t]`` and ``velocities[t]`` are track ``tracks[t]``'s. The message of the bytes
    :func:`~suspension_msgs_py.road_layout.encode_road` gives, which the road node publishes
    as they are.
    """
    return deserialize_message(road_layout.encode_road(
        first_index, grid_interval_ns, tracks, heights, velocities), JointTrajectory)


def road_from_msg(msg: JointTrajectory | JointState, grid_interval_ns: int) -> RoadChunk:
    """
    Return the chunk a road message carries; ValueError if it is off the reader's grid.

    A ``sensor_msgs/JointState`` is read as the older layout. The plant and the controller
    subscribe raw and decode the bytes (:func:`~suspension_msgs_py.road_layout.decode_road`).
    """
    type_name = (road_layout.LEGACY_ROAD_TYPE if isinstance(msg, JointState)
                 else road_layout.ROAD_TYPE)
    return road_layout.decode_road(serialize_message(msg), grid_interval_ns, type_name)


# -- events ------------------------------------------------------------------------------
def event_msg(ns: int, node: str, kind: str, level: str = 'warn',
              details: Mapping[str, object] | None = None) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp(ns)
    status = DiagnosticStatus(level=bytes([LEVELS[level]]), name=node, message=kind,
                              hardware_id='active_suspension')
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in (details or {}).items()]
    msg.status = [status]
    return msg


def event_from_msg(msg: DiagnosticArray) -> list[dict]:
    """Events as dicts ``{'t', 'node', 'kind', 'level', **details}``."""
    t = stamp_ns(msg.header.stamp) / NS_PER_S
    return [{'t': t, 'node': s.name, 'kind': s.message,
             'level': LEVEL_NAMES.get(ord(s.level), str(s.level)),
             **{kv.key: kv.value for kv in s.values}} for s in msg.status]
