"""The node graph picture and the ROS tables in docs/ are what the code gives, never stale."""

import importlib.util
from pathlib import Path
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def gen_docs():
    spec = importlib.util.spec_from_file_location('gen_docs', REPO / 'tools' / 'gen_docs.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['gen_docs'] = module        # its NamedTuple looks its module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop('gen_docs', None)


@pytest.fixture(scope='module')
def generated(gen_docs, tmp_path_factory):
    svg = tmp_path_factory.mktemp('gen') / 'node_graph.svg'
    text = gen_docs.generate(svg, gen_docs.INTERFACES.read_text())
    return svg.read_bytes(), text


def test_regenerating_the_node_graph_gives_the_committed_picture(generated, gen_docs):
    svg, _ = generated
    assert svg == gen_docs.SVG.read_bytes(), 'docs/img/node_graph.svg: run tools/gen_docs.py'
    assert b'suspension/measured_state' in svg and b'>controller<' in svg


def test_regenerating_the_ros_tables_gives_the_committed_page(generated, gen_docs):
    _, text = generated
    assert text == gen_docs.INTERFACES.read_text(), (
        'docs/ros-interfaces.md: run tools/gen_docs.py')


def test_the_tables_come_from_the_nodes_as_built(gen_docs, tmp_path):
    from suspension_msgs_py import topics

    built, sensors_sub = gen_docs.nodes(tmp_path)
    by_name = {node.name: node for node in built}
    assert by_name['plant'].publishes == tuple(sorted(
        [topics.CLOCK, topics.STATE, topics.BODY_IMU, topics.APPLIED_FORCE, topics.EVENTS]))
    assert topics.FORCE in by_name['plant'].subscribes
    # The plant's events too: its 'finished' ends the controller as it ends the road.
    assert by_name['controller'].subscribes == tuple(sorted([topics.EVENTS, topics.STATE]))
    assert sensors_sub == tuple(sorted([topics.EVENTS, topics.MEASURED_STATE]))
    table = '\n'.join(gen_docs.topic_table(built, sensors_sub))
    assert ('| `suspension/force` | `geometry_msgs/msg/WrenchStamped` | reliable, keep last '
            '5000, volatile | controller | plant, recorder |') in table
    params = '\n'.join(gen_docs.parameter_tables(built))
    assert '| `tdannc.xi` | double | `1200.0` | settable |' in params
    assert 'use_sim_time' not in params


def test_a_stale_block_is_replaced_and_a_missing_marker_is_an_error(gen_docs):
    begin, end = gen_docs.BEGIN.format('topics'), gen_docs.END.format('topics')
    text = f'prose\n{begin}\n| stale |\n{end}\nmore prose\n'
    filled = gen_docs.fill(text, {'topics': ['| new |']}, 'page.md')
    assert filled == f'prose\n{begin}\n| new |\n{end}\nmore prose\n'
    with pytest.raises(SystemExit, match='page.md: needs one'):
        gen_docs.fill('no markers\n', {'topics': ['x']}, 'page.md')


def test_every_state_channel_has_a_unit_and_a_meaning(gen_docs):
    from suspension_msgs_py import topics

    assert set(gen_docs.CHANNEL_UNITS) == set(topics.STATE_CHANNELS)
    assert set(gen_docs.CHANNEL_WHAT) == set(topics.STATE_CHANNELS)
