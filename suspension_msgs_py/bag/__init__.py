"""
rosbag2-compatible bags (MCAP storage, CDR messages), written and read without ROS.

A bag is a directory holding ``<name>_0.mcap`` and, once closed, ``metadata.yaml``, in the
layout rosbag2 Jazzy writes (metadata version 9), so ``ros2 bag``, Foxglove, the ``mcap``
tools and the ``rosbags`` library read it. Inside the MCAP file: profile ``ros2``, one
schema per message type (encoding ``ros2msg``: the type's installed ``.msg`` text followed
by its dependencies), one channel per topic (message encoding ``cdr``, channel metadata
``offered_qos_profiles`` and ``topic_type_hash``), messages with ``log_time`` (receive time)
and ``publish_time`` (send time) in integer nanoseconds, chunked and zstd-compressed, and a
Metadata record ``rosbag2`` holding the bag's YAML, as rosbag2 writes it.

Only ``mcap``, ``numpy`` and ``yaml`` are used here, never rclpy: the scorer and the command
line read bags on machines without ROS.

One job per module: :mod:`~.layout` (names, :class:`BagError`, the message and topic
records), :mod:`~.msgdefs` (message definitions and type hashes), :mod:`~.qos_yaml` (QoS
profiles as rosbag2 writes them), :mod:`~.writer` (:class:`BagWriter`, ``metadata.yaml``),
:mod:`~.scan` (reading a file record by record), :mod:`~.chunks` (bulk reading through
the message indexes), :mod:`~.integrity` (the CRC and index checks of every chunk, and what
damage is called), :mod:`~.mcapfile` (one file of a bag), :mod:`~.reader`
(:class:`BagReader`) and :mod:`~.repair`.

Damage: every chunk read is checked (its CRC, its size, its index entry), the summary
against its CRC, the data section against its CRC where the writer computed one. A
damaged part is refused in one line naming the file, the byte offset and chunk, and what
to do (:class:`BagDamaged`); ``BagReader(..., salvage=True)`` reads every intact chunk
instead and lists what it skipped, and :func:`repair` rewrites the bag from them.

Crash safety: each completed chunk goes to the operating system at once, so a process killed
while recording loses only the chunk it was filling. Such a file has no summary and no
footer; :class:`BagReader` says so in one line and :func:`repair` rewrites a complete file
from every message of the completed chunks, keeping the original as a backup.
"""

from suspension_msgs_py.bag.chunks import TopicData, Unindexed
from suspension_msgs_py.bag.integrity import BagDamaged, Damage
from suspension_msgs_py.bag.layout import (BagError, BagMessage, DEFAULT_CHUNK_SIZE,
                                           TopicInfo)
from suspension_msgs_py.bag.msgdefs import message_definition, share_directories, type_hash
from suspension_msgs_py.bag.qos_yaml import (INFINITE_DURATION, parse_qos_profiles,
                                             qos_profiles_yaml)
from suspension_msgs_py.bag.reader import BagReader
from suspension_msgs_py.bag.repair import repair, RepairReport
from suspension_msgs_py.bag.writer import BagWriter
# The recorder stamps what it writes with it.
from suspension_msgs_py.cdr import cdr_stamp_ns

__all__ = ['BagDamaged', 'BagError', 'BagMessage', 'BagReader', 'BagWriter', 'Damage',
           'DEFAULT_CHUNK_SIZE',
           'INFINITE_DURATION', 'RepairReport', 'TopicData', 'TopicInfo', 'cdr_stamp_ns',
           'message_definition', 'parse_qos_profiles', 'qos_profiles_yaml', 'repair',
           'share_directories', 'type_hash', 'Unindexed']
