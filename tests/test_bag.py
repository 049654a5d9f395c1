"""Bags: rosbag2-compatible MCAP written and read back, by us and by independent readers."""

import io
import shutil
import struct

from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import IndexType, Writer
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from suspension_msgs_py import bag, topics
from suspension_msgs_py.cdr import cdr_stamp_ns
from suspension_msgs_py.ros import convert, qos
from suspension_sim.app import cli
from suspension_sim.plant import PlantSample
import yaml

STEP_NS = 1_000_000
STEPS = 400
QOS = {name: bag.qos_profiles_yaml([{
    'history': 'keep_last', 'depth': profile.depth,
    'reliability': profile.reliability.name.lower(),
    'durability': profile.durability.name.lower(), 'deadline': bag.INFINITE_DURATION,
    'lifespan': bag.INFINITE_DURATION, 'liveliness': 'automatic',
    'liveliness_lease_duration': bag.INFINITE_DURATION,
    'avoid_ros_namespace_conventions': False}]) for name, profile in qos.TOPIC_QOS.items()}


def sample(k: int) -> PlantSample:
    t = k * 1e-3
    return PlantSample(t, *(np.sin(t * (i + 1)) * 10.0 ** -i for i in range(12)))


def graph_messages():
    """(topic, message, log_time_ns) of every graph topic type, as the graph sends them."""
    out = []
    for k in range(STEPS + 1):
        ns = k * STEP_NS
        if k % 100 == 0 and k < STEPS:
            heights = [0.001 * i for i in range(201)]
            out.append((topics.ROAD, convert.road_msg(2 * k, STEP_NS // 2, ['road'], [heights],
                                                      [[-h for h in heights]]), ns))
        out.append((topics.STATE, convert.state_msg(sample(k), ns), ns))
        out.append((topics.BODY_IMU, convert.imu_msg(sample(k), ns), ns))
        if k < STEPS:
            out.append((topics.FORCE, convert.force_msg(-3.5 * k, ns), ns))
            out.append((topics.APPLIED_FORCE, convert.force_msg(-3.0 * k, ns), ns))
        out.append((topics.CLOCK, convert.clock_msg(ns), ns))
        if k in (0, STEPS):
            kind = 'started' if k == 0 else 'finished'
            out.append((topics.EVENTS, convert.event_msg(ns, 'plant', kind, 'ok',
                                                         {'steps': STEPS, 'k': k}), ns))
    return out


cdr = convert.serialize_exact


def stamp_of(topic, msg):
    return convert.stamp_ns(msg.clock if topic == topics.CLOCK else msg.header.stamp)


def write_bag(path, messages=None, chunk_size=bag.DEFAULT_CHUNK_SIZE):
    messages = graph_messages() if messages is None else messages
    with bag.BagWriter(path, chunk_size=chunk_size) as writer:
        for name, type_name in topics.TOPIC_TYPES.items():
            writer.add_topic(name, type_name, QOS[name])
        for topic, msg, log_ns in messages:
            writer.write(topic, cdr(msg), log_ns, stamp_of(topic, msg))
    return messages


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp('bags') / 'graph'
    messages = write_bag(path)
    return path, messages


def assert_same_values(topic, got, sent):
    """Field by field, for any reader's message object (rclpy, mcap_ros2, rosbags)."""
    if topic == topics.CLOCK:
        assert (got.clock.sec, got.clock.nanosec) == (sent.clock.sec, sent.clock.nanosec)
        return
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in (got, sent)]
    assert stamps[0] == stamps[1]
    assert got.header.frame_id == sent.header.frame_id
    if topic == topics.ROAD:
        assert list(got.joint_names) == list(sent.joint_names)
        assert len(got.points) == len(sent.points)
        for point, sent_point in zip(got.points, sent.points):
            for field in ('positions', 'velocities', 'accelerations', 'effort'):
                assert list(getattr(point, field)) == list(getattr(sent_point, field)), field
            assert (point.time_from_start.sec, point.time_from_start.nanosec) == (
                sent_point.time_from_start.sec, sent_point.time_from_start.nanosec)
    elif topic == topics.STATE:
        assert list(got.name) == list(sent.name)
        for field in ('position', 'velocity', 'effort'):
            assert list(getattr(got, field)) == list(getattr(sent, field)), field
    elif topic == topics.BODY_IMU:
        assert got.linear_acceleration.z == sent.linear_acceleration.z
        assert list(got.orientation_covariance) == list(sent.orientation_covariance)
    elif topic in (topics.FORCE, topics.APPLIED_FORCE):
        assert got.wrench.force.z == sent.wrench.force.z
    elif topic == topics.EVENTS:
        (status,), (sent_status,) = got.status, sent.status
        assert (status.level, status.name, status.message, status.hardware_id) == (
            sent_status.level, sent_status.name, sent_status.message, sent_status.hardware_id)
        assert [(v.key, v.value) for v in status.values] == [
            (v.key, v.value) for v in sent_status.values]
    else:
        raise AssertionError(topic)


def level_byte(value):
    return value if isinstance(value, int) else value[0]


# -- round trips -------------------------------------------------------------------------
def test_round_trip_with_our_reader_and_rclpy(recorded):
    path, sent = recorded
    reader = bag.BagReader(path)
    assert reader.topics() == topics.TOPIC_TYPES
    assert reader.count() == len(sent) and reader.summary_present
    assert reader.counts()[topics.STATE] == STEPS + 1
    assert (reader.start_ns, reader.duration_ns) == (0, STEPS * STEP_NS)
    got = list(reader.messages())
    assert [m.topic for m in got] == [t for t, _, _ in sent]   # log-time, then file order
    for message, (topic, msg, log_ns) in zip(got, sent):
        assert message.type_name == topics.TOPIC_TYPES[topic]
        assert (message.log_time_ns, message.publish_time_ns) == (log_ns, stamp_of(topic, msg))
        assert cdr_stamp_ns(message.data) == stamp_of(topic, msg)
        decoded = deserialize_message(message.data, type(msg))
        assert_same_values(topic, decoded, msg)
    states = list(reader.messages([topics.STATE, topics.CLOCK]))
    assert {m.topic for m in states} == {topics.STATE, topics.CLOCK}
    assert len(states) == 2 * (STEPS + 1)
    # In bulk through the message indexes: the same messages, states as payload rows.
    bulk = reader.read_topics([topics.STATE, topics.CLOCK], rows=[topics.STATE])
    assert bulk[topics.CLOCK].messages == [m for m in states if m.topic == topics.CLOCK]
    assert bulk[topics.STATE].messages == [] and len(bulk[topics.STATE].rows) > 1
    assert sorted(row.tobytes() for rows in bulk[topics.STATE].rows for row in rows) == sorted(
        m.data for m in states if m.topic == topics.STATE)
    info = reader.topic_info()[topics.ROAD]
    assert info.offered_qos_profiles == QOS[topics.ROAD]
    assert info.type_description_hash == bag.type_hash('trajectory_msgs/msg/JointTrajectory')
    assert info.type_description_hash.startswith('RIHS01_')


def test_independent_mcap_ros2_decoder_reads_every_message(recorded):
    path, sent = recorded
    with open(path / 'graph_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = list(reader.iter_decoded_messages(log_time_order=True))
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) >= 1 and summary.chunk_indexes[0].compression == 'zstd'
        (record,) = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    assert len(decoded) == len(sent)
    for (schema, channel, message, value), (topic, msg, log_ns) in zip(decoded, sent):
        assert channel.topic == topic and schema.name == topics.TOPIC_TYPES[topic]
        assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert (message.log_time, message.publish_time) == (log_ns, stamp_of(topic, msg))
        if topic == topics.EVENTS:
            # mcap_ros2 keeps a byte as bytes: compare the level apart.
            assert level_byte(value.status[0].level) == level_byte(msg.status[0].level)
            value.status[0].level = msg.status[0].level = 0
        assert_same_values(topic, value, msg)
    # The Metadata record holds the bag's YAML, as metadata.yaml does.
    on_disk = yaml.safe_load((path / 'metadata.yaml').read_text())
    assert yaml.safe_load(record.metadata['serialized_metadata']) == \
        on_disk['rosbag2_bagfile_information']


def test_independent_rosbags_reader_opens_the_directory(recorded):
    path, sent = recorded
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == topics.TOPIC_TYPES
        assert {c.topic: c.msgcount for c in reader.connections} == bag.BagReader(
            path).counts()
        assert reader.message_count == len(sent)
        assert reader.duration == STEPS * STEP_NS + 1      # rosbags counts the end inclusive
        assert reader.ros_distro == 'jazzy'
        for connection in reader.connections:
            (offered,) = connection.ext.offered_qos_profiles
            assert offered.depth == qos.TOPIC_QOS[connection.topic].depth
            assert offered.reliability.name == 'RELIABLE'
            assert connection.digest == bag.type_hash(connection.msgtype)
        messages = list(reader.messages())
    # Paired with the MCAP channels (a mismatch of name, type or QoS drops a topic).
    assert len(messages) == len(sent)
    for (connection, log_ns, raw), (topic, msg, sent_log) in zip(messages, sent):
        assert (connection.topic, log_ns) == (topic, sent_log)
        value = typestore.deserialize_cdr(raw, connection.msgtype)
        assert_same_values(topic, value, msg)


def test_metadata_yaml_has_the_rosbag2_jazzy_layout(recorded):
    path, sent = recorded
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert (info['version'], info['storage_identifier'], info['ros_distro']) == (
        9, 'mcap', 'jazzy')
    assert info['relative_file_paths'] == ['graph_0.mcap']
    assert info['duration'] == {'nanoseconds': STEPS * STEP_NS}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 0}
    assert info['message_count'] == len(sent)
    assert info['files'] == [{'path': 'graph_0.mcap', 'starting_time': {
        'nanoseconds_since_epoch': 0}, 'duration': {'nanoseconds': STEPS * STEP_NS},
        'message_count': len(sent)}]
    topic = info['topics_with_message_count'][0]
    assert list(topic['topic_metadata']) == ['name', 'type', 'serialization_format',
                                             'offered_qos_profiles', 'type_description_hash']
    (qos,) = topic['topic_metadata']['offered_qos_profiles']
    assert list(qos) == ['history', 'depth', 'reliability', 'durability', 'deadline',
                         'lifespan', 'liveliness', 'liveliness_lease_duration',
                         'avoid_ros_namespace_conventions']
    assert qos['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert '&id' not in (path / 'metadata.yaml').read_text()     # no YAML aliases


def test_message_definition_lists_each_dependency_once_after_the_type():
    text = bag.message_definition('geometry_msgs/msg/WrenchStamped')
    installed = (bag.share_directories()[0] / 'geometry_msgs' / 'msg' /
                 'WrenchStamped.msg').read_text()
    assert text.startswith(installed)
    separator = '=' * 80 + '\nMSG: '
    names = [part.split('\n', 1)[0] for part in text.split(separator)[1:]]
    # Depth first, each level in name order (rosbag2 keeps its dependencies in a std::set),
    # each named as its field writes it.
    assert names == ['geometry_msgs/Wrench', 'geometry_msgs/Vector3', 'std_msgs/Header',
                     'builtin_interfaces/Time']
    assert bag.message_definition('rosgraph_msgs/Clock').count('MSG: ') == 1
    with pytest.raises(bag.BagError, match='no_such_msgs'):
        bag.message_definition('no_such_msgs/msg/Thing')


# -- errors ------------------------------------------------------------------------------
def one_line_error(path, **kwargs) -> str:
    with pytest.raises(bag.BagError) as error:
        bag.BagReader(path, **kwargs)
    text = str(error.value)
    assert '\n' not in text and str(path) in text
    return text


@pytest.mark.faults
def test_missing_foreign_and_empty_bags_are_refused_in_one_line(tmp_path):
    assert 'no such bag' in one_line_error(tmp_path / 'missing')
    assert 'no MCAP file' in one_line_error(tmp_path)
    text_file = tmp_path / 'notes.mcap'
    text_file.write_text('hello, not a bag\n' * 10)
    assert 'not an MCAP file' in one_line_error(text_file)
    # MCAP, but not rosbag2: another profile, or JSON messages.
    for profile, encoding, expected in (('ros1', 'ros', 'profile'), ('ros2', 'json', 'json')):
        foreign = tmp_path / f'{profile}_{encoding}.mcap'
        with open(foreign, 'wb') as stream:
            writer = Writer(stream)
            writer.start(profile=profile, library='test')
            schema = writer.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
            channel = writer.register_channel('/chatter', encoding, schema)
            writer.add_message(channel, 1, b'{}', 1)
            writer.finish()
        assert expected in one_line_error(foreign)
    sqlite_bag = tmp_path / 'sqlite'
    sqlite_bag.mkdir()
    (sqlite_bag / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': {
        'version': 9, 'storage_identifier': 'sqlite3', 'relative_file_paths': ['x.db3']}}))
    assert 'sqlite3' in one_line_error(sqlite_bag)


def chunk_spans(data: bytes) -> list[tuple[int, int, int]]:
    """
    List (start, end, messages) of each chunk record of a complete MCAP file.

    Found with the mcap library's own record classes.
    """
    spans, position = [], 8
    while position < len(data) - 8:
        opcode, length = struct.unpack_from('<BQ', data, position)
        end = position + 9 + length
        if opcode == 0x06:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[position + 9:end])))
            count = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            spans.append((position, end, count))
        position = end
    return spans


@pytest.fixture(scope='module')
def small_chunks(tmp_path_factory):
    path = tmp_path_factory.mktemp('chunks') / 'graph'
    sent = write_bag(path, chunk_size=8 * 1024)
    data = (path / 'graph_0.mcap').read_bytes()
    spans = chunk_spans(data)
    assert len(spans) >= 5 and sum(n for _, _, n in spans) == len(sent)
    return path, sent, data, spans


def cut_offsets(data, spans):
    """Offsets to cut at: inside the header, in chunks, right after one, in the summary."""
    second_start, second_end, _ = spans[1]
    return {
        'empty': 0, 'inside the magic': 5, 'after the header': spans[0][0],
        'inside the first chunk': spans[0][0] + 100,
        'inside the second chunk': (second_start + second_end) // 2,
        'right after the second chunk': second_end,
        'inside the last chunk': spans[-1][1] - 10,
        'after every chunk': spans[-1][1] + 20, 'one byte short': len(data) - 1,
    }


def kept_before(spans, offset):
    return sum(n for _, end, n in spans if end <= offset)


def killed_copy(source, target, offset, keep_metadata=False):
    """Return the bag as a recorder killed at byte ``offset`` leaves it (no metadata.yaml)."""
    target.mkdir()
    data = (source / 'graph_0.mcap').read_bytes()[:offset]
    (target / 'graph_0.mcap').write_bytes(data)
    if keep_metadata:
        shutil.copy(source / 'metadata.yaml', target / 'metadata.yaml')
    return target


def test_a_truncated_file_is_reported_with_what_it_holds(small_chunks, tmp_path):
    path, sent, data, spans = small_chunks
    for name, offset in cut_offsets(data, spans).items():
        killed = killed_copy(path, tmp_path / name.replace(' ', '_'), offset)
        before = (killed / 'graph_0.mcap').read_bytes()
        expected = kept_before(spans, offset)
        text = one_line_error(killed)
        assert f'truncated after {expected} messages' in text, (name, text)
        assert text.endswith(f'run suspension bag repair {killed}')
        reader = bag.BagReader(killed, allow_truncated=True)
        assert reader.truncation == text and not reader.summary_present
        assert reader.count() == expected
        got = list(reader.messages())
        assert [(m.topic, m.log_time_ns) for m in got] == [
            (t, ns) for t, _, ns in sent[:expected]]
        assert reader.read_topics([topics.STATE], rows=[topics.STATE])[topics.STATE] == (
            bag.TopicData([], [m for m in got if m.topic == topics.STATE]))
        assert (killed / 'graph_0.mcap').read_bytes() == before     # reading changes nothing
        assert sorted(p.name for p in killed.iterdir()) == ['graph_0.mcap']


def test_a_file_without_summary_is_read_by_scanning(tmp_path):
    path = tmp_path / 'plain.mcap'
    sent = graph_messages()[:50]
    with open(path, 'wb') as stream:
        writer = Writer(stream, use_summary_offsets=False, use_statistics=False,
                        repeat_channels=False, repeat_schemas=False,
                        index_types=IndexType.NONE)
        writer.start(profile='ros2', library='test')
        schemas, channels = {}, {}
        for topic, msg, log_ns in sent:
            type_name = topics.TOPIC_TYPES[topic]
            if type_name not in schemas:
                schemas[type_name] = writer.register_schema(
                    type_name, 'ros2msg', bag.message_definition(type_name).encode())
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, 'cdr', schemas[type_name])
            writer.add_message(channels[topic], log_ns, cdr(msg),
                               stamp_of(topic, msg))
        writer.finish()
    reader = bag.BagReader(path)
    assert not reader.summary_present and reader.truncation is None
    assert reader.count() == 50
    assert [m.topic for m in reader.messages()] == [t for t, _, _ in sent]


def test_the_writer_puts_every_finished_chunk_on_disk(tmp_path):
    # What a SIGKILL leaves: the bag as written so far, never closed.
    path = tmp_path / 'open'
    sent = graph_messages()
    writer = bag.BagWriter(path, chunk_size=4 * 1024)
    for name, type_name in topics.TOPIC_TYPES.items():
        writer.add_topic(name, type_name, QOS[name])
    for i, (topic, msg, log_ns) in enumerate(sent):
        writer.write(topic, cdr(msg), log_ns, stamp_of(topic, msg))
        if i in (200, 1200):
            reader = bag.BagReader(path, allow_truncated=True)
            chunks = chunk_spans((path / 'open_0.mcap').read_bytes() + b'\0' * 9)
            assert chunks and reader.count() == sum(n for _, _, n in chunks)
            assert i + 1 - reader.count() == writer.pending < 400   # the chunk in memory
    writer.flush()          # ends the chunk in memory now
    assert writer.pending == 0
    assert bag.BagReader(path, allow_truncated=True).count() == len(sent)
    writer.close()
    assert bag.BagReader(path).count() == len(sent)


# -- repair ------------------------------------------------------------------------------
def test_repair_keeps_every_message_of_the_completed_chunks(small_chunks, tmp_path):
    path, sent, data, spans = small_chunks
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for i, (name, offset) in enumerate(cut_offsets(data, spans).items()):
        killed = killed_copy(path, tmp_path / name.replace(' ', '_'), offset,
                             keep_metadata=i % 2 == 1)
        expected = kept_before(spans, offset)
        report = bag.repair(killed)
        assert report.message_count == expected, name
        backup = killed / 'graph_0.mcap.orig'
        assert report.repaired == [(killed / 'graph_0.mcap', backup)]
        assert backup.read_bytes() == data[:offset]
        last_chunk_end = max([end for _, end, _ in spans if end <= offset], default=0)
        assert 0 <= report.dropped_bytes <= offset - last_chunk_end
        lines = report.lines()
        assert 1 <= len(lines) <= 2 and f'kept {expected} messages' in lines[0]
        reader = bag.BagReader(killed)
        assert reader.summary_present and reader.count() == expected
        assert [(m.topic, m.log_time_ns, m.publish_time_ns) for m in reader.messages()] == [
            (t, ns, stamp_of(t, msg)) for t, msg, ns in sent[:expected]]
        kept_topics = {t for t, _, _ in sent[:expected]}
        assert report.kept == reader.counts()
        assert {n for n, c in report.kept.items() if c} == kept_topics
        metadata = reader.metadata['rosbag2_bagfile_information']
        assert metadata['message_count'] == expected
        with RosbagsReader(killed) as independent:
            assert independent.message_count == expected
            for connection, _, raw in independent.messages():
                typestore.deserialize_cdr(raw, connection.msgtype)
        with pytest.raises(bag.BagError, match='repaired before'):
            bag.repair(killed)
        assert backup.read_bytes() == data[:offset]


def test_repair_leaves_an_intact_bag_alone(recorded, tmp_path):
    path, sent = recorded
    copy = tmp_path / 'graph'
    shutil.copytree(path, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    report = bag.repair(copy)
    assert not report.repaired and report.message_count == len(sent)
    assert 'nothing to repair' in report.lines()[0]
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before
    (copy / 'metadata.yaml').unlink()
    assert bag.repair(copy).wrote_metadata
    assert yaml.safe_load((copy / 'metadata.yaml').read_text()) == yaml.safe_load(
        before['metadata.yaml'])
    with pytest.raises(bag.BagError, match='no such bag'):
        bag.repair(tmp_path / 'missing')


# -- command line ------------------------------------------------------------------------
def test_bag_info_prints_topics_counts_duration_and_summary(recorded, capsys):
    path, sent = recorded
    assert cli.main(['bag', 'info', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'summary present' in out and f'{len(sent)} messages' in out
    assert 'duration 0.400 s' in out
    for name, type_name in topics.TOPIC_TYPES.items():
        line = next(line for line in out.splitlines() if line.startswith(name + ' '))
        assert type_name in line
    assert f'{STEPS + 1}' in next(line for line in out.splitlines()
                                  if line.startswith(topics.STATE + ' '))


def test_bag_commands_on_a_killed_bag(small_chunks, tmp_path, capsys):
    path, sent, data, spans = small_chunks
    killed = killed_copy(path, tmp_path / 'killed', spans[2][1] + 50)
    expected = kept_before(spans, spans[2][1] + 50)
    assert cli.main(['bag', 'info', str(killed)]) == 1
    out = capsys.readouterr().out
    assert f'truncated after {expected} messages; run suspension bag repair' in out
    assert 'summary missing' in out
    assert cli.main(['bag', 'repair', str(killed)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert 1 <= len(out) <= 2 and f'kept {expected} messages' in out[0]
    assert cli.main(['bag', 'repair', str(killed)]) == 2
    error = capsys.readouterr().err.strip()
    assert '\n' not in error and 'repaired before' in error
    assert cli.main(['bag', 'info', str(tmp_path / 'missing')]) == 2
    assert 'no such bag' in capsys.readouterr().err
