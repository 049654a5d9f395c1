"""Message layouts of the contract: a road chunk carries its grid index once, in its stamp."""

import pytest
from sensor_msgs.msg import JointState
from suspension_msgs_py import road_layout
from suspension_msgs_py.ros import convert
from trajectory_msgs.msg import JointTrajectory

GRID_NS = 500_000   # half a 1 ms step: one RK4 sub-step


def test_road_chunk_round_trip_takes_the_index_from_the_stamp():
    msg = convert.road_msg(7, GRID_NS, ['road'], [[0.1, 0.2]], [[1.0, 2.0]])
    assert isinstance(msg, JointTrajectory) and list(msg.joint_names) == ['road']
    assert convert.stamp_ns(msg.header.stamp) == 7 * GRID_NS
    assert msg.header.frame_id == road_layout.ROAD_FRAME
    assert [(list(p.positions), list(p.velocities), list(p.accelerations), list(p.effort))
            for p in msg.points] == [([0.1], [1.0], [], []), ([0.2], [2.0], [], [])]
    assert [convert.stamp_ns(p.time_from_start) for p in msg.points] == [0, GRID_NS]
    chunk = convert.road_from_msg(msg, GRID_NS)
    assert (chunk.first_index, chunk.tracks, chunk.track('road')) == (
        7, ('road',), ([0.1, 0.2], [1.0, 2.0]))


def test_a_point_holds_one_value_per_track():
    msg = convert.road_msg(3, GRID_NS, ['front', 'rear'], [[0.1, 0.2], [0.0, 0.1]],
                           [[1.0, 2.0], [0.5, 1.0]])
    assert [list(p.positions) for p in msg.points] == [[0.1, 0.0], [0.2, 0.1]]
    assert [list(p.velocities) for p in msg.points] == [[1.0, 0.5], [2.0, 1.0]]
    chunk = convert.road_from_msg(msg, GRID_NS)
    assert chunk.track('rear') == ([0.0, 0.1], [0.5, 1.0])
    with pytest.raises(ValueError, match="no 'road'"):
        chunk.track('road')


def older_chunk(first=7, heights=(0.1,), velocities=(1.0,), effort=(float(GRID_NS),)):
    """Return a chunk as the road node published it before: one JointState."""
    msg = JointState(name=['road'], position=list(heights), velocity=list(velocities),
                     effort=list(effort))
    msg.header.stamp = convert.stamp(first * GRID_NS)
    msg.header.frame_id = 'road'
    return msg


def test_a_chunk_of_the_older_layouts_is_read_when_its_index_agrees():
    chunk = convert.road_from_msg(older_chunk(heights=[0.1, 0.2], velocities=[1.0, 2.0]),
                                  GRID_NS)
    assert (chunk.first_index, chunk.heights, chunk.velocities) == (
        7, ([0.1, 0.2],), ([1.0, 2.0],))
    assert convert.road_from_msg(older_chunk(effort=[float(GRID_NS), 7.0]), GRID_NS) \
        .first_index == 7
    with pytest.raises(ValueError, match='not on its grid index'):
        convert.road_from_msg(older_chunk(effort=[float(GRID_NS), 8.0]), GRID_NS)


@pytest.mark.parametrize('change, problem', [
    (lambda m: setattr(m.header.stamp, 'nanosec', 7 * GRID_NS + 1), 'not on its grid index'),
    (lambda m: setattr(m, 'effort', [float(GRID_NS // 2)]), 'grid interval'),
    (lambda m: setattr(m, 'velocity', [1.0, 2.0]), 'unequal'),
    (lambda m: setattr(m, 'name', ['x']), 'layout'),
])
def test_an_older_chunk_off_the_plants_grid_is_refused(change, problem):
    msg = older_chunk()
    change(msg)
    with pytest.raises(ValueError, match=problem):
        convert.road_from_msg(msg, GRID_NS)


def set_offset(point, ns):
    point.time_from_start.sec, point.time_from_start.nanosec = divmod(ns, 10 ** 9)


@pytest.mark.parametrize('change, problem', [
    (lambda m: setattr(m.header.stamp, 'nanosec', 7 * GRID_NS + 1), 'not on its grid index'),
    (lambda m: set_offset(m.points[1], GRID_NS // 2), 'grid interval 250000 ns differs'),
    (lambda m: set_offset(m.points[2], 3 * GRID_NS), 'point 2: time_from_start'),
    (lambda m: set_offset(m.points[0], 1), 'point 0: time_from_start is not 0'),
    (lambda m: setattr(m.points[2], 'velocities', [1.0, 2.0]), 'point 2 holds 2 values'),
    (lambda m: setattr(m.points[0], 'positions', []), 'point 0 holds 0 values'),
    (lambda m: setattr(m.points[1], 'accelerations', [0.0]), 'accelerations or effort'),
    (lambda m: setattr(m.points[0], 'effort', [0.0]), 'accelerations or effort'),
    (lambda m: setattr(m, 'joint_names', ['road', 'road']), 'distinct'),
    (lambda m: setattr(m, 'joint_names', []), 'distinct'),
    (lambda m: setattr(m, 'points', []), 'without points'),
])
def test_a_chunk_off_the_plants_grid_or_layout_is_refused(change, problem):
    msg = convert.road_msg(7, GRID_NS, ['road'], [[0.1, 0.2, 0.3]], [[1.0, 2.0, 3.0]])
    change(msg)
    with pytest.raises(ValueError, match=problem):
        convert.road_from_msg(msg, GRID_NS)
