"""
Bags as they were recorded before: the road as sensor_msgs/JointState, no run configuration.

Also copies of a bag with another run configuration, and a scenario file of a user's own.

The reference bags are regenerated with today's recorder; these copies stand in for the
bags recorded earlier, which must still be read.
"""

from pathlib import Path

from sensor_msgs.msg import JointState
from suspension_msgs_py import bag, road_layout, topics
from suspension_msgs_py.bag.attachments import file_attachments, RUN_CONFIG, YAML_MEDIA_TYPE
from suspension_msgs_py.ros import convert
import yaml

ROAD = topics.absolute(topics.ROAD)


def older_chunk_bytes(chunk: road_layout.RoadChunk) -> bytes:
    """Return ``chunk`` in the older layout: one name, the samples in position, velocity."""
    (heights,), (velocities,) = chunk.heights, chunk.velocities
    msg = JointState(name=[road_layout.LEGACY_TRACK], position=heights, velocity=velocities,
                     effort=[float(chunk.grid_ns)])
    msg.header.stamp = convert.stamp(chunk.first_index * chunk.grid_ns)
    msg.header.frame_id = 'road'
    return convert.serialize_exact(msg)


def older_road_copy(source: Path, target: Path) -> Path:
    """``source`` with its /road rewritten in the older layout; everything else as recorded."""
    reader = bag.BagReader(source)
    infos = reader.topic_info()
    with bag.BagWriter(target) as writer:
        for name, info in infos.items():
            if name == ROAD:
                writer.add_topic(name, road_layout.LEGACY_ROAD_TYPE, info.offered_qos_profiles)
            else:
                writer.add_topic(name, info.type_name, info.offered_qos_profiles,
                                 type_description_hash=info.type_description_hash)
        for message in reader.messages():
            data = message.data
            if message.topic == ROAD:
                data = older_chunk_bytes(road_layout.decode_road(data, None, message.type_name))
            writer.write(message.topic, data, message.log_time_ns, message.publish_time_ns)
        for path in reader.files:
            for found in file_attachments(path):
                writer.add_attachment(found.name, found.data, found.media_type)
    return target


def without_run_config(source: Path, target: Path) -> Path:
    """``source`` with every message as recorded and no attachment (no run configuration)."""
    return copied(source, target, {})


def with_run_config(source: Path, target: Path, document: dict) -> Path:
    """``source`` with every message as recorded and ``document`` as its run configuration."""
    return copied(source, target, {RUN_CONFIG: yaml.safe_dump(document,
                                                              sort_keys=False).encode()})


def copied(source: Path, target: Path, attachments: dict[str, bytes]) -> Path:
    """``source`` with every message as recorded and only ``attachments`` (YAML, by name)."""
    reader = bag.BagReader(source)
    with bag.BagWriter(target) as writer:
        for name, data in attachments.items():
            writer.add_attachment(name, data, YAML_MEDIA_TYPE)
        for name, info in reader.topic_info().items():
            writer.add_topic(name, info.type_name, info.offered_qos_profiles,
                             type_description_hash=info.type_description_hash)
        for message in reader.messages():
            writer.write(message.topic, message.data, message.log_time_ns,
                         message.publish_time_ns)
    return target


def user_scenario(duration: float) -> str:
    """Return a scenario file of a user's own: class B at 20 m/s, scored from 0.3 s."""
    return f"""\
name: my_b
description: ISO 8608 class B at 20 m/s, a road of the user's own
road:
  kind: iso8608
  class: B
  speed: 20.0
  n0: 0.1
  n00: 0.011
  seed: 7
  sample_interval: 0.001
  noise_convention: one_sided
duration: {duration:g}
score_window: [0.3, {duration:g}]
"""
