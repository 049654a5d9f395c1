"""
The rosbag2 MCAP layout every module of the bag package shares: names, limits, records.

Only ``mcap`` is used here, never rclpy.
"""

from __future__ import annotations

from typing import NamedTuple

from mcap.writer import CompressionType

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
METADATA_FILE = 'metadata.yaml'
METADATA_VERSION = 9            # rosbag2 Jazzy
STORAGE_IDENTIFIER = 'mcap'
ROS_DISTRO = 'jazzy'
METADATA_RECORD = 'rosbag2'     # the MCAP Metadata record rosbag2 writes at close
BACKUP_SUFFIX = '.orig'
#: Small enough that a SIGKILL loses little: about 0.27 s of the 1 kHz graph (some 970 bytes a
#: step before compression).
DEFAULT_CHUNK_SIZE = 256 * 1024
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                '': CompressionType.NONE, 'none': CompressionType.NONE}


class BagError(ValueError):
    """A bag cannot be written or read; the message is one line naming the path."""


class BagMessage(NamedTuple):
    """One recorded message: serialized CDR ``data`` and its times in nanoseconds."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class TopicInfo(NamedTuple):
    """A topic as recorded: type, offered QoS (rosbag2 YAML), type hash, message count."""

    name: str
    type_name: str
    offered_qos_profiles: str
    type_description_hash: str
    message_count: int
