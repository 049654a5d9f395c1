"""The recorder node: a lockstep run recorded whole, a killed recorder repaired, SIGINT."""

import io
import os
import re
import signal
import struct
import subprocess
import sys

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import breakup_chunk
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from ros_harness import private_context, spin_until
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import JointState
from suspension_control.nodes.controller import ControllerNode
from suspension_msgs_py import bag, topics
from suspension_msgs_py.nodes.recorder import RecorderNode
from suspension_msgs_py.ros import convert, qos
from suspension_sim.app.graph import run_graph
from suspension_sim.evaluation.simulate import run
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.road import RoadNode
from suspension_sim.plant import PlantSample

STEP_NS = 1_000_000
STEP = Parameter('step', value=STEP_NS / 1e9)
#: A bag's name of each topic: its root name, whatever namespace the car ran in.
IN_BAG = {name: topics.absolute(name) for name in topics.ALL_TOPIC_TYPES}
PLANT_WAIT = {'wait_for_subscribers': 3, 'wait_for_recorders': 1}


class CountingTap:
    """A test node counting every graph topic as published (raw, nothing decoded)."""

    def __init__(self, context):
        self.node = rclpy.create_node('counting_tap', context=context)
        self.counts = {name: 0 for name in topics.TOPIC_TYPES}
        for name, type_name in topics.TOPIC_TYPES.items():
            self.node.create_subscription(convert.message_class(type_name), name,
                                          lambda data, name=name: self._count(name),
                                          qos.TOPIC_QOS[name], raw=True)

    def _count(self, name):
        self.counts[name] += 1


def recorded_states(reader):
    """(publish stamps, positions) of the recorded states, one per stamp."""
    by_stamp = {}
    for message in reader.messages(IN_BAG[topics.STATE]):
        msg = deserialize_message(message.data, JointState)
        assert message.publish_time_ns == convert.stamp_ns(msg.header.stamp)
        by_stamp.setdefault(message.publish_time_ns, list(msg.position))
    stamps = sorted(by_stamp)
    return np.array(stamps), np.array([by_stamp[s] for s in stamps])


# -- in-process --------------------------------------------------------------------------
@pytest.mark.ros
def test_lockstep_run_is_recorded_whole_and_equals_simulate(tmp_path):
    path = tmp_path / 'bump_tdannc'
    with private_context() as (context, executor):
        # On sim time, as under `ros2 launch`: the recorder's own timer must not stop with
        # /clock.
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(path)), STEP, Parameter('use_sim_time', value=True)])
        road = RoadNode(context=context)
        plant = PlantNode(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in PLANT_WAIT.items()])
        law = ControllerNode(context=context, parameter_overrides=[
            Parameter('controller', value='tdannc')])
        tap = CountingTap(context)
        nodes = (recorder, road, plant, law, tap.node)
        for node in nodes:
            executor.add_node(node)
        assert spin_until(executor, lambda: recorder.done, 120), plant.counts
        assert plant.done and recorder.writer.closed
        summary = recorder.summary
        published = dict(tap.counts)
        for node in nodes:
            node.destroy_node()
    steps = plant.counts['steps']
    assert steps == 3000

    reader = bag.BagReader(path)
    assert reader.summary_present and reader.truncation is None
    assert reader.topics() == {IN_BAG[name]: kind for name, kind in topics.TOPIC_TYPES.items()}
    counts = {name.lstrip('/'): count for name, count in reader.counts().items()}
    assert counts == summary['counts']
    # Everything the plant (and road, controller) published is in the bag.
    for name in (topics.STATE, topics.BODY_IMU, topics.APPLIED_FORCE, topics.CLOCK,
                 topics.ROAD, topics.FORCE):
        assert counts[name] == published[name], name
    assert counts[topics.STATE] == steps + 1 + summary['repeats'][topics.STATE]
    assert counts[topics.APPLIED_FORCE] == steps
    assert counts[topics.BODY_IMU] == counts[topics.STATE]
    assert counts[topics.CLOCK] >= 2
    assert summary['gap_counts'] == {name: 0 for name in summary['gap_counts']}
    assert summary['missing_tail'] == {} and summary['finished']

    events = [e for m in reader.messages(IN_BAG[topics.EVENTS])
              for e in convert.event_from_msg(deserialize_message(
                  m.data, convert.message_class(topics.TOPIC_TYPES[topics.EVENTS])))]
    kinds = [(e['node'], e['kind']) for e in events]
    assert ('recorder', 'recorder_ready') in kinds
    assert kinds.index(('recorder', 'recorder_ready')) < kinds.index(('plant', 'started'))
    assert ('plant', 'finished') in kinds

    # Sim-time stamps: log time is the latest /clock, which the plant publishes after the
    # state and IMU of its step; the road is published ahead.
    log_times = []
    for message in reader.messages():
        log_times.append(message.log_time_ns)
        if message.topic in (IN_BAG[topics.STATE], IN_BAG[topics.BODY_IMU], IN_BAG[topics.ROAD]):
            assert message.log_time_ns <= message.publish_time_ns
    assert log_times == sorted(log_times) and log_times[-1] == steps * STEP_NS

    stamps, values = recorded_states(reader)
    reference = run('bump', 'tdannc')
    assert_allclose(stamps, np.round(reference.t * 1e9), rtol=0, atol=0)
    for i, name in enumerate(topics.STATE_CHANNELS):
        assert_allclose(values[:, i], reference[name], rtol=0, atol=1e-12, err_msg=name)
    # A state's applied_force is the force held over the step that ended at its stamp.
    assert_array_equal(reference['applied_force'][1:], reference['force'][:-1])


@pytest.mark.ros
def test_recorder_reports_gaps_and_repeats_in_the_stamps(tmp_path):
    state = PlantSample(*range(13))
    with private_context() as (context, _):
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(tmp_path / 'gaps')), STEP])
        for k in (0, 0, 1, 2, 4, 5):        # sample 0 offered twice, step 3 lost
            recorder._on_message(topics.STATE, serialize_message(
                convert.state_msg(state, k * STEP_NS)))
        for k in (0, 10, 20, 40, 45):       # /clock every 10 steps, one lost, a short last
            recorder._on_message(topics.CLOCK, serialize_message(
                convert.clock_msg(k * STEP_NS)))
        recorder._on_message(topics.APPLIED_FORCE, serialize_message(
            convert.force_msg(1.0, 2 * STEP_NS)))   # the first one is not at t = 0
        recorder.destroy_node()
    summary = recorder.summary
    assert summary['counts'][topics.STATE] == 6 and summary['repeats'][topics.STATE] == 1
    assert summary['gaps'][topics.STATE] == [(2 * STEP_NS, 4 * STEP_NS)]
    assert summary['gaps'][topics.CLOCK] == [(20 * STEP_NS, 40 * STEP_NS)]
    assert summary['gaps'][topics.APPLIED_FORCE] == [(None, 2 * STEP_NS)]
    assert summary['gap_counts'][topics.BODY_IMU] == 0
    # The bag was closed by destroy_node: complete, log times from /clock.
    reader = bag.BagReader(tmp_path / 'gaps')
    assert reader.summary_present and reader.count() == 12
    assert [m.log_time_ns for m in reader.messages(IN_BAG[topics.APPLIED_FORCE])] == [
        45 * STEP_NS]


@pytest.mark.ros
def test_a_recorder_waiting_for_an_event_is_ready_only_once_it_has_recorded_it(tmp_path):
    import time

    from diagnostic_msgs.msg import DiagnosticArray
    from suspension_msgs_py.nodes.recorder import READY_SETTLE
    from suspension_msgs_py.ros.runner import StartupError

    def event(kind):
        return serialize_message(convert.event_msg(0, 'graph_monitor', kind, 'ok', {}))

    with private_context() as (context, _):
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(tmp_path / 'named')), STEP,
            Parameter('wait_for_event', value='controller_active')])
        # Every topic matched: only the event is missing.
        for sub in recorder.subscriptions_by_topic.values():
            sub.get_publisher_count = lambda: 1
        recorder._on_message(topics.EVENTS, event('started'))
        for _ in range(2):
            recorder._on_timer()
            time.sleep(READY_SETTLE)
        assert not recorder.ready_sent
        recorder._on_message(topics.EVENTS, event('controller_active'))
        for _ in range(2):
            recorder._on_timer()
            time.sleep(READY_SETTLE)
        assert recorder.ready_sent
        recorder.destroy_node()
        with pytest.raises(StartupError, match='wait_for_event'):
            RecorderNode(context=context, parameter_overrides=[
                Parameter('bag', value=str(tmp_path / 'no_events')), STEP,
                Parameter('wait_for_event', value='controller_active'),
                Parameter('topics', value=['/clock'])])
    assert not (tmp_path / 'no_events').exists()
    kinds = [e['kind'] for m in bag.BagReader(tmp_path / 'named').messages(
        IN_BAG[topics.EVENTS])
        for e in convert.event_from_msg(deserialize_message(m.data, DiagnosticArray))]
    assert kinds == ['started', 'controller_active']


@pytest.mark.ros
def test_recorder_refuses_an_existing_bag_no_step_and_unknown_topics(tmp_path):
    from suspension_msgs_py.ros.runner import StartupError

    with private_context() as (context, _):
        with pytest.raises(StartupError, match='already exists'):
            RecorderNode(context=context, parameter_overrides=[
                Parameter('bag', value=str(tmp_path)), STEP])
        with pytest.raises(StartupError, match='bag: required'):
            RecorderNode(context=context)
        with pytest.raises(StartupError, match="step: required, the plant's step"):
            RecorderNode(context=context, parameter_overrides=[
                Parameter('bag', value=str(tmp_path / 'new'))])
        with pytest.raises(StartupError, match='nope'):
            RecorderNode(context=context, parameter_overrides=[
                Parameter('bag', value=str(tmp_path / 'new')),
                STEP, Parameter('topics', value=['/clock', '/nope'])])
    assert not (tmp_path / 'new').exists()


# -- the recorder as its own process -----------------------------------------------------
def start_recorder(path, log_path, chunk_size):
    """Return the recorder in its own session, as `suspension graph` starts nodes."""
    with open(log_path, 'wb') as log:
        return subprocess.Popen(
            [sys.executable, '-m', 'suspension_msgs_py.nodes.recorder', '--ros-args',
             '-p', f'bag:={path}', '-p', f'chunk_size:={chunk_size}', '-p', 'step:=0.001'],
            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True, env={**os.environ, 'PYTHONUNBUFFERED': '1'})


def stop(process, timeout=10.0):
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout)


def complete_chunks(data: bytes) -> tuple[list[list], dict[int, str]]:
    """
    Return the messages of each complete chunk of a (possibly cut) MCAP file.

    Also the topics by channel id; read with the mcap library's record classes,
    independently of suspension_msgs_py.bag.
    """
    chunks, channels, position = [], {}, 8
    while position + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, position)
        end = position + 9 + length
        if end > len(data):
            break
        if opcode == 0x06:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[position + 9:end])))
            records = breakup_chunk(chunk, validate_crc=True)
            channels.update({r.id: r.topic for r in records if isinstance(r, Channel)})
            chunks.append([r for r in records if isinstance(r, Message)])
        position = end
    return chunks, channels


def suspension(*args):
    return subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', *args],
                          capture_output=True, text=True, timeout=60)


def assert_contiguous_states_from_zero(reader):
    stamps, values = recorded_states(reader)
    assert len(stamps) and stamps[0] == 0
    assert np.all(np.diff(stamps) == STEP_NS)
    return stamps, values


@pytest.mark.e2e
@pytest.mark.faults
def test_killed_recorder_keeps_every_completed_chunk_and_is_repaired(tmp_path):
    path = tmp_path / 'killed'
    recorder = start_recorder(path, tmp_path / 'recorder.log', chunk_size=64 * 1024)
    killed = []
    on_disk = []      # the file as it was the moment before the kill

    def kill_recorder(t, processes):
        if t >= 1.5 and not killed:
            on_disk.append((path / 'killed_0.mcap').read_bytes())
            os.killpg(recorder.pid, signal.SIGKILL)
            killed.append(t)

    try:
        result = run_graph('bump', 'tdannc', timeout=120, progress=False,
                           extra_params={'plant': PLANT_WAIT}, on_progress=kill_recorder)
        recorder.wait(10)
    finally:
        stop(recorder)
    assert killed and recorder.returncode == -signal.SIGKILL
    assert result.ok, (result.exit_codes, result.notes)
    assert int(result.finished['steps']) == 3000   # the run went on without the recorder

    mcap_path = path / 'killed_0.mcap'
    killed_bytes = mcap_path.read_bytes()
    chunks, channels = complete_chunks(killed_bytes)
    in_chunks = sum(len(c) for c in chunks)
    assert len(chunks) >= 3, 'expected several chunks before the kill'
    assert not (path / 'metadata.yaml').exists()

    with pytest.raises(bag.BagError) as error:
        bag.BagReader(path)
    text = str(error.value)
    assert '\n' not in text
    assert f'truncated after {in_chunks} messages; run suspension bag repair {path}' in text

    repaired = suspension('bag', 'repair', str(path))
    assert repaired.returncode == 0, repaired.stderr
    lines = repaired.stdout.strip().splitlines()
    assert 1 <= len(lines) <= 2 and f'kept {in_chunks} messages' in lines[0], lines
    assert (path / 'killed_0.mcap.orig').read_bytes() == killed_bytes

    reader = bag.BagReader(path)
    assert reader.summary_present and reader.count() == in_chunks
    stamps, values = assert_contiguous_states_from_zero(reader)
    chunk_states = {m.publish_time for c in chunks for m in c
                    if channels[m.channel_id] == IN_BAG[topics.STATE]}
    assert set(stamps.tolist()) == chunk_states
    print(f'killed at {killed[0]:.3f} s: {len(chunks)} complete chunks, {in_chunks} messages, '
          f'states up to {stamps[-1] / 1e9:.3f} s, file {len(killed_bytes)} bytes; '
          f'repair: {lines}')
    # Every chunk complete on disk before the kill is kept. How far the recorder lagged the
    # plant (the messages still queued to it, the chunk in memory) depends on the machine's
    # load and is not asserted.
    before, _ = complete_chunks(on_disk[0])
    assert len(before) >= 1
    assert {m.publish_time for c in before for m in c
            if channels[m.channel_id] == IN_BAG[topics.STATE]} <= set(stamps.tolist())
    reference = run('bump', 'tdannc')
    n = len(stamps)
    for i, name in enumerate(topics.STATE_CHANNELS):
        assert_allclose(values[:, i], reference[name][:n], rtol=0, atol=1e-12, err_msg=name)

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as independent:
        assert independent.message_count == in_chunks
        assert {c.topic: c.msgcount for c in independent.connections} == reader.counts()
        for connection, _, raw in independent.messages():
            typestore.deserialize_cdr(raw, connection.msgtype)

    again = suspension('bag', 'repair', str(path))
    assert again.returncode == 2 and 'repaired before' in again.stderr


@pytest.mark.e2e
@pytest.mark.faults
def test_sigint_finishes_the_bag_and_a_finished_run_ends_the_recorder(tmp_path):
    interrupted, finished = tmp_path / 'interrupted', tmp_path / 'finished'
    first = start_recorder(interrupted, tmp_path / 'interrupted.log', chunk_size=64 * 1024)
    second = start_recorder(finished, tmp_path / 'finished.log', chunk_size=64 * 1024)
    sent = []

    def interrupt(t, processes):
        if t >= 0.75 and not sent:
            os.killpg(first.pid, signal.SIGINT)
            sent.append(t)

    try:
        result = run_graph('bump', 'passive', duration=1.5, timeout=120, progress=False,
                           extra_params={'plant': {'wait_for_subscribers': 4,
                                                   'wait_for_recorders': 2}},
                           on_progress=interrupt)
        first.wait(15)
        second.wait(15)         # ends by itself after the plant's 'finished'
    finally:
        stop(first)
        stop(second)
    assert result.ok, (result.exit_codes, result.notes)
    assert sent and first.returncode == 0 and second.returncode == 0

    # Interrupted mid-run: a complete file, summary and metadata.yaml, states from t = 0.
    reader = bag.BagReader(interrupted)
    assert reader.summary_present and (interrupted / 'metadata.yaml').exists()
    stamps, _ = assert_contiguous_states_from_zero(reader)
    # Interrupted before the run's end (the plant goes on to 1.5 s). How far the recorder had
    # got is not checked: on a busy machine it lags the plant by any amount. What it wrote is
    # all there: its summary counts exactly the messages the file holds.
    assert stamps[-1] < 1.5e9
    summary = re.search(r'recorder_summary .*? messages=(\d+)',
                        (tmp_path / 'interrupted.log').read_text())
    assert summary and int(summary.group(1)) == reader.count()

    # Ran to the end: every step, no gap.
    reader = bag.BagReader(finished)
    stamps, _ = assert_contiguous_states_from_zero(reader)
    assert stamps[-1] == 1500 * STEP_NS
    assert reader.count(IN_BAG[topics.APPLIED_FORCE]) == 1500
    log = (tmp_path / 'finished.log').read_text()
    assert 'recorder_summary' in log and 'gaps=0' in log and 'missing_tail=0' in log
    info = suspension('bag', 'info', str(finished))
    assert info.returncode == 0 and 'summary present' in info.stdout


@pytest.mark.ros
@pytest.mark.parametrize('tail_comes', [True, False], ids=['repaired', 'lost'])
def test_after_finished_the_recorder_waits_for_a_missing_tail_then_gives_up(
        tmp_path, monkeypatch, tail_comes):
    # A state lost on the way holds back the later ones (reliable, in order) until the
    # plant's next heartbeat repairs it: the recorder must not end 0.5 s after 'finished'.
    from types import SimpleNamespace

    from suspension_msgs_py.nodes import recorder as recorder_module

    now = [100.0]
    monkeypatch.setattr(recorder_module, 'time', SimpleNamespace(monotonic=lambda: now[0]))
    state = PlantSample(*range(13))
    with private_context() as (context, _):
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(tmp_path / 'tail')), STEP,
            Parameter('topics', value=[topics.STATE, topics.EVENTS])])
        for k in range(6):
            recorder._on_message(topics.STATE, serialize_message(
                convert.state_msg(state, k * STEP_NS)))
        recorder._on_message(topics.EVENTS, serialize_message(convert.event_msg(
            10 * STEP_NS, 'plant', 'finished', 'ok', {'steps': 10})))
        now[0] += 2 * recorder_module.FINISH_GRACE
        recorder._on_timer()
        assert not recorder.done       # states 6..10 are still to come
        if tail_comes:
            now[0] += 3.0
            for k in range(6, 11):
                recorder._on_message(topics.STATE, serialize_message(
                    convert.state_msg(state, k * STEP_NS)))
            now[0] += recorder_module.FINISH_GRACE
        else:
            now[0] += recorder_module.TAIL_WAIT
        recorder._on_timer()
        assert recorder.done
        recorder.destroy_node()
    assert recorder.summary['missing_tail'] == ({} if tail_comes else {topics.STATE: 5})
