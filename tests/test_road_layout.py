"""The /road layout: JointTrajectory chunks as rclpy reads them; older JointState bags read."""

import math
from pathlib import Path

from older_bags import older_chunk_bytes, older_road_copy, ROAD
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from suspension_msgs_py import bag, road_layout, timebase, topics
from suspension_msgs_py.config import ConfigError
from suspension_msgs_py.nodes.player import replayed_data, replayed_type
from suspension_msgs_py.ros import convert
from suspension_sim.app.inputs import check_road_bag
from suspension_sim.params import load_plant
from trajectory_msgs.msg import JointTrajectory

BAGS = Path(__file__).resolve().parent.parent / 'bags'
GRID_NS = 250_000


def samples(tracks, count):
    heights = [[0.01 * math.sin(0.03 * i + t) for i in range(count)] for t in range(tracks)]
    velocities = [[math.cos(0.03 * i - t) for i in range(count)] for t in range(tracks)]
    return heights, velocities


@pytest.mark.parametrize('tracks', [('road',), ('front', 'rear'), ('a', 'b', 'c')])
@pytest.mark.parametrize('count', [1, 2, 501])
def test_the_bytes_are_the_message_rclpy_reads_and_no_byte_more(tracks, count):
    first = 4_000_123
    heights, velocities = samples(len(tracks), count)
    data = road_layout.encode_road(first, GRID_NS, tracks, heights, velocities)
    msg = deserialize_message(data, JointTrajectory)
    assert convert.stamp_ns(msg.header.stamp) == first * GRID_NS
    assert (msg.header.frame_id, list(msg.joint_names)) == ('road', list(tracks))
    assert len(msg.points) == count
    for i, point in enumerate(msg.points):
        assert list(point.positions) == [row[i] for row in heights]
        assert list(point.velocities) == [row[i] for row in velocities]
        assert (list(point.accelerations), list(point.effort)) == ([], [])
        assert convert.stamp_ns(point.time_from_start) == i * GRID_NS
    with pytest.raises(Exception):
        deserialize_message(data[:-1], JointTrajectory)
    assert len(convert.serialize_exact(msg)) == len(data)     # rclpy's padding is not zeroed
    chunk = road_layout.decode_road(data, GRID_NS)
    assert (chunk.first_index, chunk.tracks, chunk.heights, chunk.velocities) == (
        first, tuple(tracks), tuple(heights), tuple(velocities))
    assert all(type(v) is float for row in chunk.heights for v in row)   # the plant's floats


def test_bad_chunks_are_refused_before_they_are_sent():
    heights, velocities = samples(2, 3)
    for tracks, problem in ((('road', 'road'), 'distinct'), ((), 'distinct'),
                            (('road',), 'tracks with 2 height')):
        with pytest.raises(ValueError, match=problem):
            road_layout.encode_road(0, GRID_NS, tracks, heights, velocities)
    with pytest.raises(ValueError, match='unequal lengths'):
        road_layout.encode_road(0, GRID_NS, ('a', 'b'), heights, [velocities[0], [1.0]])


def test_an_older_chunk_upgrades_to_the_same_numbers_in_this_layout():
    (heights,), (velocities,) = samples(1, 501)
    chunk = road_layout.RoadChunk(8, GRID_NS, ('road',), (heights,), (velocities,))
    older = older_chunk_bytes(chunk)
    assert deserialize_message(older, JointState).effort.tolist() == [GRID_NS]
    assert road_layout.decode_road(older, GRID_NS, road_layout.LEGACY_ROAD_TYPE) == chunk
    assert road_layout.upgrade_road(older, road_layout.LEGACY_ROAD_TYPE) == \
        road_layout.encode_road(8, GRID_NS, ('road',), (heights,), (velocities,))
    new = road_layout.encode_road(8, GRID_NS, ('road',), (heights,), (velocities,))
    assert road_layout.upgrade_road(new, road_layout.ROAD_TYPE) is new
    with pytest.raises(ValueError, match='expected trajectory_msgs/msg/JointTrajectory or'):
        road_layout.decode_road(new, GRID_NS, 'sensor_msgs/msg/Imu')


@pytest.fixture(scope='module')
def older_bag(tmp_path_factory):
    return older_road_copy(BAGS / 'bump_passive', tmp_path_factory.mktemp('older') / 'bump')


def test_the_reference_bags_hold_todays_layout():
    for name in ('bump_passive', 'bump_tdannc', 'random_d_tdannc'):
        assert bag.BagReader(BAGS / name).topics()[ROAD] == road_layout.ROAD_TYPE, name


def test_an_older_road_bag_is_read_checked_and_replayed_in_todays_layout(older_bag):
    reader = bag.BagReader(older_bag)
    assert reader.topics()[ROAD] == road_layout.LEGACY_ROAD_TYPE
    plant = load_plant()
    grid_ns = timebase.seconds_to_ns(timebase.grid_interval(plant.step, plant.substeps))
    older = [m.data for m in reader.messages(topics=[ROAD])]
    recorded = [m.data for m in bag.BagReader(BAGS / 'bump_passive').messages(topics=[ROAD])]
    assert older != recorded and len(older) == len(recorded)
    assert [road_layout.decode_road(d, grid_ns, road_layout.LEGACY_ROAD_TYPE) for d in older] \
        == [road_layout.decode_road(d, grid_ns) for d in recorded]
    # The player sends the older chunks as the road node sends today's: the same bytes.
    assert replayed_type(ROAD, road_layout.LEGACY_ROAD_TYPE) == road_layout.ROAD_TYPE
    assert [replayed_data(ROAD, road_layout.LEGACY_ROAD_TYPE, d) for d in older] == recorded
    state = topics.absolute(topics.STATE)
    assert replayed_type(state, reader.topics()[state]) == reader.topics()[state]
    check_road_bag(str(older_bag), 3.0, plant.step, plant.substeps)
    with pytest.raises(ConfigError, match=f'road grid interval {grid_ns} ns differs from the '
                                          f"reader's {grid_ns // 2} ns"):
        check_road_bag(str(older_bag), 3.0, plant.step, 2 * plant.substeps)
