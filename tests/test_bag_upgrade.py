"""``suspension bag upgrade``: older bags get rosbag2's schema text, messages untouched."""

from pathlib import Path
import re
import shutil

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from suspension_msgs_py import bag
from suspension_msgs_py.bag.upgrade import upgrade, upgraded_definition
from suspension_sim.app import cli
from suspension_sim.evaluation import bag_scores

BAGS = Path(__file__).resolve().parent.parent / 'bags'
SEPARATOR = '=' * 80


def old_definition(type_name: str) -> str:
    """Give the schema text the writer wrote before: ``MSG: pkg/msg/Type`` sections."""
    return re.sub(r'^MSG: ([A-Za-z0-9_]+)/', r'MSG: \1/msg/', bag.message_definition(type_name),
                  flags=re.MULTILINE)


def records(mcap_path: Path):
    """
    Read a file record by record, in file order, with the mcap library.

    Returns (schemas by name, channels by topic, messages); a message is (topic, data, log
    time, publish time, sequence).
    """
    schemas, channels, messages = {}, {}, []
    with open(mcap_path, 'rb') as stream:
        for record in StreamReader(stream, skip_magic=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                messages.append((channels[record.channel_id].topic, record.data,
                                 record.log_time, record.publish_time, record.sequence))
    by_name = {s.name: (s.encoding, s.data.decode()) for s in schemas.values()}
    by_topic = {c.topic: (schemas[c.schema_id].name, c.message_encoding, c.metadata)
                for c in channels.values()}
    return by_name, by_topic, messages


def old_style_copy(source: Path, target: Path) -> Path:
    """``source`` rewritten as the writer wrote bags before (same messages, old schemas)."""
    (mcap_path,) = bag.BagReader(source).files
    _, channels, messages = records(mcap_path)
    with bag.BagWriter(target) as writer:
        for topic, (type_name, _, metadata) in channels.items():
            writer.add_topic(topic, type_name, metadata['offered_qos_profiles'],
                             type_description_hash=metadata['topic_type_hash'],
                             definition=old_definition(type_name))
        for topic, data, log_ns, publish_ns, _ in messages:
            writer.write(topic, data, log_ns, publish_ns)
    return target


def scores(path: Path):
    (run,) = bag_scores.score_bags([path])
    return run.scores, run.counts, run.samples


@pytest.fixture(scope='module')
def old_bag(tmp_path_factory):
    return old_style_copy(BAGS / 'bump_passive',
                          tmp_path_factory.mktemp('old') / 'bump_passive')


def test_upgrade_rewrites_the_schemas_and_nothing_else(old_bag, tmp_path, capsys):
    path = tmp_path / 'bump_passive'
    shutil.copytree(old_bag, path)
    mcap_path = path / 'bump_passive_0.mcap'
    original = mcap_path.read_bytes()
    metadata = (path / 'metadata.yaml').read_bytes()
    schemas, channels, messages = records(mcap_path)
    assert all('MSG: std_msgs/msg/Header' in text for name, (_, text) in schemas.items()
               if name != 'rosgraph_msgs/msg/Clock')
    scored = scores(path)

    assert cli.main(['bag', 'upgrade', str(path)]) == 0
    (line,) = capsys.readouterr().out.strip().splitlines()
    assert line.startswith(f'upgraded {path}: rewrote the schemas of ')
    assert f'{len(messages)} messages copied unchanged' in line
    assert 'bump_passive_0.mcap.pre-upgrade' in line

    backup = path / 'bump_passive_0.mcap.pre-upgrade'
    assert backup.read_bytes() == original
    assert (path / 'metadata.yaml').read_bytes() == metadata
    new_schemas, new_channels, new_messages = records(mcap_path)
    assert new_messages == messages             # bytes, times, sequence, file order
    assert new_channels == channels             # topic, type, encoding, QoS, type hash
    assert set(new_schemas) == set(schemas)
    for name, (encoding, text) in new_schemas.items():
        assert encoding == 'ros2msg' and text == bag.message_definition(name), name
    assert scores(path) == scored == scores(BAGS / 'bump_passive')

    # Independent readers still read every message.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as independent:
        assert independent.message_count == len(messages)
        for connection, _, raw in independent.messages():
            typestore.deserialize_cdr(raw, connection.msgtype)
    decoders = DecoderFactory()
    with open(mcap_path, 'rb') as stream:
        decoded = sum(1 for _ in make_reader(stream, decoder_factories=[decoders])
                      .iter_decoded_messages())
    assert decoded == len(messages)


@pytest.mark.faults
def test_upgrade_refuses_a_second_time_and_leaves_an_upgraded_bag_alone(old_bag, tmp_path,
                                                                        capsys):
    path = tmp_path / 'bump_passive'
    shutil.copytree(old_bag, path)
    mcap_path = path / 'bump_passive_0.mcap'
    report = upgrade(path)
    assert report.upgraded == [(mcap_path, path / 'bump_passive_0.mcap.pre-upgrade')]
    upgraded = mcap_path.read_bytes()

    assert cli.main(['bag', 'upgrade', str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert '\n' not in error and 'was upgraded before (move the backup away' in error
    assert mcap_path.read_bytes() == upgraded

    # Without the backup: nothing to do, nothing written.
    (path / 'bump_passive_0.mcap.pre-upgrade').unlink()
    report = upgrade(path)
    assert not report.upgraded and 'nothing to upgrade' in report.lines()[0]
    assert sorted(p.name for p in path.iterdir()) == ['bump_passive_0.mcap', 'metadata.yaml']
    assert mcap_path.read_bytes() == upgraded


@pytest.mark.faults
def test_upgrade_refuses_truncated_bags_files_and_missing_paths(old_bag, tmp_path):
    path = tmp_path / 'killed'
    path.mkdir()
    data = (old_bag / 'bump_passive_0.mcap').read_bytes()
    (path / 'killed_0.mcap').write_bytes(data[:len(data) // 2])
    with pytest.raises(bag.BagError, match=f'run suspension bag repair {path} first'):
        upgrade(path)
    assert (path / 'killed_0.mcap').read_bytes() == data[:len(data) // 2]
    assert sorted(p.name for p in path.iterdir()) == ['killed_0.mcap']
    with pytest.raises(bag.BagError, match='takes the bag directory, not a file'):
        upgrade(old_bag / 'bump_passive_0.mcap')
    with pytest.raises(bag.BagError, match='no such bag directory'):
        upgrade(tmp_path / 'missing')


def test_upgraded_text_of_rosbag2s_example_and_broken_schemas():
    old = (f'rosbag2_test_msgdefs/BasicMsg b\n\n{SEPARATOR}\n'
           f'MSG: rosbag2_test_msgdefs/msg/BasicMsg\nfloat32 c\n')
    # rosbag2's can_find_msg_deps expectation, verbatim.
    expected = (
        'rosbag2_test_msgdefs/BasicMsg b\n'
        '\n'
        '================================================================================\n'
        'MSG: rosbag2_test_msgdefs/BasicMsg\n'
        'float32 c\n')
    assert upgraded_definition('rosbag2_test_msgdefs/msg/ComplexMsg', old) == expected
    assert upgraded_definition('rosbag2_test_msgdefs/msg/ComplexMsg', expected) == expected
    with pytest.raises(bag.BagError, match='no definition of rosbag2_test_msgdefs/BasicMsg'):
        upgraded_definition('rosbag2_test_msgdefs/msg/ComplexMsg',
                            'rosbag2_test_msgdefs/BasicMsg b\n')
    with pytest.raises(bag.BagError, match='not a MSG: section'):
        upgraded_definition('rosbag2_test_msgdefs/msg/ComplexMsg',
                            old.replace('MSG: ', 'IDL: '))


@pytest.mark.parametrize('name', ['bump_passive', 'bump_tdannc', 'random_d_tdannc'])
def test_reference_bags_have_rosbag2s_schemas(name, tmp_path):
    (mcap_path,) = bag.BagReader(BAGS / name).files
    schemas, _, _ = records(mcap_path)
    for type_name, (_, text) in schemas.items():
        assert text == bag.message_definition(type_name), type_name
    copy = tmp_path / name
    shutil.copytree(BAGS / name, copy)
    assert not upgrade(copy).upgraded
