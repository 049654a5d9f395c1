"""Message layouts of the contract: the road chunk carries its grid index once, in its stamp."""

import pytest
from suspension_msgs_py.ros import convert

GRID_NS = 500_000   # half a 1 ms step: one RK4 sub-step


def test_road_chunk_round_trip_takes_the_index_from_the_stamp():
    msg = convert.road_msg(7, GRID_NS, [0.1, 0.2], [1.0, 2.0])
    assert list(msg.effort) == [GRID_NS]                  # the index is not repeated
    assert convert.stamp_ns(msg.header.stamp) == 7 * GRID_NS
    first, heights, velocities = convert.road_from_msg(msg, GRID_NS)
    assert (first, list(heights), list(velocities)) == (7, [0.1, 0.2], [1.0, 2.0])


def test_a_chunk_of_the_older_layout_is_read_when_its_index_agrees():
    msg = convert.road_msg(7, GRID_NS, [0.1], [1.0])
    msg.effort = [float(GRID_NS), 7.0]
    assert convert.road_from_msg(msg, GRID_NS)[0] == 7
    msg.effort = [float(GRID_NS), 8.0]
    with pytest.raises(ValueError, match='not on its grid index'):
        convert.road_from_msg(msg, GRID_NS)


@pytest.mark.parametrize('change, problem', [
    (lambda m: setattr(m.header.stamp, 'nanosec', 7 * GRID_NS + 1), 'not on its grid index'),
    (lambda m: setattr(m, 'effort', [float(GRID_NS // 2)]), 'grid interval'),
    (lambda m: setattr(m, 'velocity', [1.0, 2.0]), 'unequal'),
    (lambda m: setattr(m, 'name', ['x']), 'layout'),
])
def test_a_chunk_off_the_plants_grid_is_refused(change, problem):
    msg = convert.road_msg(7, GRID_NS, [0.1], [1.0])
    change(msg)
    with pytest.raises(ValueError, match=problem):
        convert.road_from_msg(msg, GRID_NS)
