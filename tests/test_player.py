"""The player: recorded roads drive live plants, bags replay with their timing, bad bags."""

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
from numpy.testing import assert_allclose
from older_bags import older_road_copy, ROAD
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import private_context, spin_until, Tap
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from suspension_msgs_py import topics
from suspension_msgs_py.bag import BagReader
from suspension_msgs_py.nodes.player import PlayerNode
from suspension_msgs_py.ros import convert, qos
from suspension_msgs_py.ros.runner import StartupError
from suspension_sim.app import graph
from suspension_sim.app.graph import run_graph
from suspension_sim.evaluation.scores import basic_scores
from suspension_sim.scenario import load_scenario

BAGS = os.path.join(os.path.dirname(__file__), os.pardir, 'bags')
RANDOM_TDANNC = os.path.join(BAGS, 'random_d_tdannc')
BUMP_PASSIVE = os.path.join(BAGS, 'bump_passive')


def recorded_states(path):
    """State channels of a bag's /suspension/state, by channel name, plus 't'."""
    msgs = [deserialize_message(m.data, JointState)
            for m in BagReader(path).messages(topics=[topics.absolute(topics.STATE)])]
    values = np.array([m.position for m in msgs])
    states = {name: values[:, i] for i, name in enumerate(topics.STATE_CHANNELS)}
    states['t'] = np.array([convert.stamp_ns(m.header.stamp) for m in msgs]) / 1e9
    return states


def window_scores(states, scenario):
    eps = 1e-9
    mask = (states['t'] >= scenario.score_start - eps) & (states['t'] <= scenario.score_end + eps)
    return basic_scores(states['body_acceleration'][mask], states['deflection'][mask],
                        states['tire_load'][mask])


@pytest.mark.e2e
def test_recorded_road_reproduces_the_recorded_tdannc_run():
    scenario = load_scenario('random_d')
    recorded = recorded_states(RANDOM_TDANNC)
    assert recorded['t'].size == 10001
    result = run_graph('random_d', 'tdannc', road_from=RANDOM_TDANNC, timeout=120,
                       progress=False)
    assert result.ok, (result.exit_codes, result.notes)
    assert set(result.exit_codes) == {'player', 'plant', 'controller'}
    expected = window_scores(recorded, scenario)
    for name, value in expected.items():
        assert_allclose(result.record.scores[name], value, rtol=0, atol=1e-6, err_msg=name)
    assert_allclose(result.record['body_position'], recorded['body_position'], atol=1e-12)


@pytest.mark.e2e
def test_two_controllers_meet_exactly_the_same_recorded_road(monkeypatch):
    # The run ends when the plant finishes: the player of a longer road bag is not waited
    # for (it used to idle until the drain time ran out).
    monkeypatch.setattr(graph, 'DRAIN_TIME', 600.0)
    result = run_graph(None, 'passive', road_from=RANDOM_TDANNC, duration=2.0,
                       timeout=120, progress=False)
    assert result.ok, (result.exit_codes, result.notes)
    assert result.wall_seconds < 300 and result.record.scenario == 'random_d'
    recorded = recorded_states(RANDOM_TDANNC)
    n = result.record.t.size
    assert n == 2001
    assert np.array_equal(result.record['road_height'], recorded['road_height'][:n])
    # A different controller on that road: a different body motion.
    assert not np.allclose(result.record['body_position'], recorded['body_position'][:n])


@pytest.mark.e2e
def test_a_road_recorded_in_the_older_layout_drives_the_same_run(monkeypatch, tmp_path):
    # The road as sensor_msgs/JointState chunks (bags recorded before JointTrajectory).
    older = older_road_copy(Path(RANDOM_TDANNC), tmp_path / 'older')
    assert BagReader(older).topics()[ROAD] == 'sensor_msgs/msg/JointState'
    monkeypatch.setattr(graph, 'DRAIN_TIME', 600.0)
    result = run_graph(None, 'tdannc', road_from=str(older), duration=2.0, timeout=120,
                       progress=False)
    assert result.ok, (result.exit_codes, result.notes)
    recorded = recorded_states(RANDOM_TDANNC)
    n = result.record.t.size
    assert n == 2001
    for name in ('road_height', 'road_velocity', 'body_position', 'wheel_position'):
        assert np.array_equal(result.record[name], recorded[name][:n]), name


@pytest.mark.ros
def test_timed_replay_publishes_every_message_with_its_timing():
    with private_context() as (context, executor):
        tap = Tap(context)
        executor.add_node(tap.node)
        player = PlayerNode(context=context, parameter_overrides=[
            Parameter('bag', value=BUMP_PASSIVE), Parameter('rate', value=6.0),
            Parameter('topics', value=[topics.STATE, topics.APPLIED_FORCE])])
        executor.add_node(player)
        clocks = []
        tap.node.create_subscription(Clock, topics.CLOCK, clocks.append, qos.CLOCK_QOS)
        start = time.monotonic()
        assert spin_until(executor, lambda: player.done, 30)
        wall = time.monotonic() - start
        assert spin_until(executor, lambda: len(tap.states) == 3001, 10)
        player.destroy_node()
        tap.node.destroy_node()
    states = tap.state_arrays()
    recorded = recorded_states(BUMP_PASSIVE)
    assert_allclose(states['t_ns'] / 1e9, recorded['t'])
    assert np.array_equal(states['body_acceleration'], recorded['body_acceleration'])
    assert len(tap.applied) == 3000
    # 3 s of sim time at 6x takes half a second at least: the recorded timing is kept.
    assert wall > 0.45
    assert clocks and convert.stamp_ns(clocks[-1].clock) >= 2.9e9


@pytest.mark.ros
def test_a_player_in_a_namespace_replays_into_it():
    with private_context() as (context, executor):
        heard = {'/car2': [], '': []}
        listeners = []
        for namespace, kept in heard.items():
            node = rclpy.create_node('listener', namespace=namespace, context=context)
            node.create_subscription(JointState, topics.STATE, kept.append, qos.DATA_QOS,
                                     raw=True)
            listeners.append(node)
            executor.add_node(node)
        # The bag's root names are replayed on the relative ones, under the player's name.
        player = PlayerNode(context=context, namespace='/car2', parameter_overrides=[
            Parameter('bag', value=BUMP_PASSIVE), Parameter('rate', value=20.0),
            Parameter('topics', value=[topics.absolute(topics.STATE)])])
        executor.add_node(player)
        expected = len(recorded_states(BUMP_PASSIVE)['t'])
        assert spin_until(executor, lambda: player.done and len(heard['/car2']) == expected,
                          60)
        assert listeners[0].resolve_topic_name(topics.STATE) == '/car2/suspension/state'
        for node in (player, *listeners):
            node.destroy_node()
    assert heard[''] == []


@pytest.mark.ros
@pytest.mark.parametrize('case', ['missing', 'foreign', 'truncated', 'no_such_topic'])
@pytest.mark.faults
def test_bad_bags_are_refused_in_one_line(tmp_path, case):
    if case == 'missing':
        path = tmp_path / 'absent'
    elif case == 'foreign':
        path = tmp_path / 'foreign.mcap'
        path.write_bytes(b'this is not an mcap file at all' * 10)
    else:
        path = tmp_path / 'bag'
        shutil.copytree(BUMP_PASSIVE, path)
    if case == 'truncated':
        mcap = next(path.glob('*.mcap'))
        data = mcap.read_bytes()
        mcap.write_bytes(data[:len(data) // 2])
        before = mcap.read_bytes()
    wanted = ['/nowhere'] if case == 'no_such_topic' else ['']
    with private_context() as (context, executor):
        with pytest.raises(StartupError) as info:
            PlayerNode(context=context, parameter_overrides=[
                Parameter('bag', value=str(path)), Parameter('topics', value=wanted)])
    message = str(info.value)
    assert '\n' not in message and str(path) in message
    if case == 'truncated':
        assert 'repair' in message
        assert mcap.read_bytes() == before        # never modified by the player
    if case == 'no_such_topic':
        assert '/nowhere' in message


SUBSCRIBER = """
import sys, time
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from suspension_msgs_py import topics
from suspension_msgs_py.ros import convert, qos
rclpy.init()
node = rclpy.create_node('plain_subscriber')
stamps = set()
node.create_subscription(JointState, topics.STATE,
                         lambda m: stamps.add(convert.stamp_ns(m.header.stamp)), qos.DATA_QOS)
executor = EventsExecutor()
executor.add_node(node)
deadline = time.monotonic() + float(sys.argv[1])
while len(stamps) < int(sys.argv[2]) and time.monotonic() < deadline:
    executor.spin_once(timeout_sec=0.1)
print(len(stamps), flush=True)
"""


def _node(module, *params):
    args = [a for p in params for a in ('-p', p)]
    return subprocess.Popen([sys.executable, '-m', module, '--ros-args', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


@pytest.mark.e2e
def test_timed_replay_holds_its_rate_with_a_recorder_and_a_subscriber_in_other_processes(
        tmp_path):
    # Across processes the player used to wait for acknowledgements every 200 messages and
    # managed about 70 states/s: 10 s of states took minutes, not 10 s.
    states = 10001
    deadline = 90.0         # s wall: many times the 10 s the replay takes
    recorded = tmp_path / 'replayed'
    recorder = _node('suspension_msgs_py.nodes.recorder', f'bag:={recorded}',
                     f"topics:=['{topics.STATE}']", 'step:=0.001')
    subscriber = subprocess.Popen([sys.executable, '-c', SUBSCRIBER, str(deadline),
                                   str(states)], stdout=subprocess.PIPE, text=True)
    player = _node('suspension_msgs_py.nodes.player', f'bag:={RANDOM_TDANNC}', 'rate:=1.0',
                   f"topics:=['{topics.STATE}']", 'wait_for_subscribers:=2',
                   'startup_timeout:=60.0')
    try:
        out, _ = subscriber.communicate(timeout=deadline + 30)
        player_log, _ = player.communicate(timeout=60)
    finally:
        for process in (player, recorder):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        recorder_log, _ = recorder.communicate(timeout=30)
        for process in (player, subscriber):
            if process.poll() is None:
                process.kill()
    assert int(out) == states, player_log
    assert player.returncode == 0, player_log
    assert recorder.returncode == 0, recorder_log
    times = BagReader(str(recorded)).messages(topics=[topics.absolute(topics.STATE)])
    assert len({m.publish_time_ns for m in times}) == states


@pytest.mark.parametrize('block', [1, 7, 1024])
def test_the_replay_queue_reads_twice_in_the_order_of_a_full_sort(monkeypatch, tmp_path, block):
    from suspension_msgs_py import bag
    from suspension_msgs_py.bag import replay

    # Publish times up to 40 ms either side of the log time, and many equal ones.
    rng = np.random.default_rng(5)
    path = tmp_path / 'shuffled'
    with bag.BagWriter(path, chunk_size=2048) as writer:
        for name in ('/a', '/b'):
            writer.add_topic(name, 'std_msgs/msg/String')
        for i in range(3000):
            log = i * 1_000_000
            publish = max(0, log + int(rng.integers(-40, 41)) * 1_000_000)
            writer.write(('/a', '/b')[i % 2], i.to_bytes(4, 'little'), log, publish)
    monkeypatch.setattr(replay, 'BLOCK', block)
    reader = BagReader(path)
    every = sorted((m.publish_time_ns, i, m.topic, m.data[::-1])
                   for i, m in enumerate(reader.messages(['/a', '/b'])))
    queue = replay.ReplayQueue(reader, ['/a', '/b'], lambda topic, data: data[::-1])
    assert len(queue) == 3000 and queue.first_ns == every[0][0]
    taken, held = [], 0
    while queue.peek() is not None:
        held = max(held, len(queue._heap))
        taken.append(queue.pop())
    assert taken == every
    # Held: the messages read ahead of their turn, a block and the 80 ms of disorder.
    assert held <= 2 * block + 81
    with pytest.raises(IndexError):
        queue.pop()
