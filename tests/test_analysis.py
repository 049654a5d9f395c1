"""Scoring recorded bags: vectorised CDR decoding, runs, gains, ``suspension score``."""

import json
import math
from pathlib import Path
import shutil
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from older_bags import without_run_config
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from suspension_msgs_py import bag, cdr, timebase, topics
from suspension_msgs_py.bag.attachments import file_attachments
from suspension_msgs_py.ros import convert
from suspension_sim.app import cli
from suspension_sim.evaluation import analysis, bag_scores, bag_stream, simulate
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.scores import (BASIC_SCORES, full_score_result, performance_gain,
                                              SCORES)
from suspension_sim.params import load_plant, MassSchedule
from suspension_sim.plant import PlantSample, SAMPLE_CHANNELS

#: The bag's names of the state and events topics (their root names).
IN_BAG_STATE = topics.absolute(topics.STATE)
IN_BAG_EVENTS = topics.absolute(topics.EVENTS)

BAGS = Path(__file__).resolve().parent.parent / 'bags'
BUMP_TDANNC = BAGS / 'bump_tdannc'
BUMP_PASSIVE = BAGS / 'bump_passive'


def exact_cdr(msg) -> bytes:
    """
    Return the CDR bytes a publisher sends: rclpy's buffer without its trailing padding.

    ``serialize_message`` returns a buffer of the estimated size, for JointState 8 bytes
    longer than the fields (uninitialised); the fields end where the parser stops, and
    that prefix must deserialize to the same message (compared by repr, which is exact
    for floats and, unlike ==, equal for NaN).
    """
    data = serialize_message(msg)
    exact = data[:cdr.parse_joint_state(data).length]
    assert len(data) - len(exact) <= 8
    assert repr(deserialize_message(exact, type(msg))) == repr(msg)
    return exact


def sample(k: int, rng) -> PlantSample:
    values = rng.normal(size=len(SAMPLE_CHANNELS)) * 10.0 ** rng.integers(-12, 6, 12)
    if k % 7 == 3:
        values[k % 12] = [math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7e308][k % 6]
    return PlantSample(k * 1e-3, *values)


def stamps(n: int) -> list[int]:
    """Stamps across second boundaries and near the int32 limit of ``sec``."""
    base = [k * 1_000_000 for k in range(n - 3)]
    return base + [999_999_999, 1_000_000_001, (2 ** 31 - 1) * timebase.NS_PER_S + 999_999_999]


def bits(values) -> np.ndarray:
    """Float64 values as their bit patterns: equal means bit-for-bit (NaN, -0.0 included)."""
    return np.asarray(values, dtype=np.float64).view(np.int64)


def assert_decoded_equal(t_ns, channels, messages):
    """Return the decoded arrays hold exactly what rclpy deserializes from each message."""
    assert t_ns.dtype == np.int64 and list(channels) == list(SAMPLE_CHANNELS)
    assert t_ns.tolist() == [convert.stamp_ns(m.header.stamp) for m in messages]
    for i, name in enumerate(SAMPLE_CHANNELS):
        assert channels[name].dtype == np.float64
        assert np.array_equal(bits(channels[name]), bits([m.position[i] for m in messages]))


@pytest.fixture(scope='module')
def states():
    rng = np.random.default_rng(7)
    sent = [convert.state_msg(sample(k, rng), ns) for k, ns in enumerate(stamps(200))]
    datas = [exact_cdr(msg) for msg in sent]
    return [deserialize_message(d, JointState) for d in datas], datas


def test_decode_states_equals_rclpy_deserialization(states):
    received, datas = states
    assert len({len(d) for d in datas}) == 1
    decoder = cdr.StateDecoder()
    decoder.add_messages(datas)
    assert (decoder.vectorised, decoder.parsed) == (len(datas), 0)      # one array view
    assert_decoded_equal(*decoder.result(), received)
    assert_decoded_equal(*cdr.decode_states(datas), received)


def test_alignment_padding_may_hold_anything(states):
    # Serializers need not initialise the alignment gaps (rclpy's buffers do not): bytes
    # there differ between messages of one layout, which stays vectorised.
    received, datas = states
    gaps = cdr.parse_joint_state(datas[0]).padding
    assert gaps and gaps[0] == (27, 28)     # after 'suspension' and its NUL, before names
    rng = np.random.default_rng(3)
    noisy = []
    for data in datas:
        data = bytearray(data)
        for lo, hi in gaps:
            data[lo:hi] = rng.integers(0, 256, hi - lo, dtype=np.uint8).tobytes()
        noisy.append(bytes(data) + rng.integers(0, 256, 8, dtype=np.uint8).tobytes())
    assert deserialize_message(noisy[5], JointState).position[3] == received[5].position[3]
    decoder = cdr.StateDecoder()
    decoder.add_messages(noisy)
    assert (decoder.vectorised, decoder.parsed) == (len(datas), 0)
    assert_decoded_equal(*decoder.result(), received)


def test_decode_states_parses_other_layouts_one_by_one(states):
    received, datas = states
    # rclpy's own padded buffers (their tail is not part of the fields), another frame id
    # (another length), and velocities (another layout): the same values come out.
    padded = [serialize_message(m) for m in received[:50]]
    other = []
    for msg in received[50:100]:
        msg = deserialize_message(serialize_message(msg), JointState)
        msg.header.frame_id = 'elsewhere'
        other.append(msg)
    moving = []
    for msg in received[100:]:
        msg = deserialize_message(serialize_message(msg), JointState)
        msg.velocity = [1.5] * 3
        msg.effort = [2.5]
        moving.append(msg)
    mixed = padded + [exact_cdr(m) for m in other + moving]
    assert_decoded_equal(*cdr.decode_states(mixed), received[:50] + other + moving)
    # Same length, another frame id of that length: those are parsed one by one, the
    # others still go through the array view, and the order is kept.
    renamed = list(received)
    for i in (3, 77, 150):
        renamed[i] = deserialize_message(serialize_message(received[i]), JointState)
        renamed[i].header.frame_id = 'suspensioN'
    decoder = cdr.StateDecoder()
    decoder.add_messages([exact_cdr(m) for m in renamed])
    assert (decoder.vectorised, decoder.parsed) == (len(datas) - 3, 3)
    assert_decoded_equal(*decoder.result(), renamed)


def test_parse_joint_state_reads_every_field_as_rclpy():
    msg = JointState()
    msg.header.stamp = convert.stamp(12_345_678_901)
    msg.header.frame_id = 'r\u00e4der'
    msg.name = ['a', 'bc', 'def', '']
    msg.position = [0.5, -1.0, 2.0, 3.0]
    msg.velocity = [4.0]
    msg.effort = [5.0, 6.0]
    fields = cdr.parse_joint_state(exact_cdr(msg))
    assert fields.stamp_ns == 12_345_678_901 and fields.frame_id == msg.header.frame_id
    assert fields.names == tuple(msg.name)
    for mine, theirs in ((fields.position, msg.position), (fields.velocity, msg.velocity),
                         (fields.effort, msg.effort)):
        assert mine.tolist() == list(theirs)


def test_decode_states_refuses_foreign_or_cut_messages(states):
    _, datas = states
    with pytest.raises(ValueError, match='encapsulation'):
        cdr.decode_states([b'\x00\x07\x00\x00' + datas[0][4:]])
    with pytest.raises(ValueError, match='ends inside|runs past'):
        cdr.decode_states([datas[0][:100]])
    msg = convert.state_msg(PlantSample(0.0, *range(12)), 0)
    msg.name = list(msg.name[:-1]) + ['other']
    with pytest.raises(ValueError, match='has channels'):
        cdr.decode_states([datas[0], datas[1] + b'\x00' * 8, exact_cdr(msg)])
    msg.position = msg.position[:5]
    with pytest.raises(ValueError, match='12 channel names and 5 position values'):
        cdr.decode_states([exact_cdr(msg)])
    t_ns, channels = cdr.decode_states([])
    assert t_ns.size == 0 and channels == {}


def test_decode_events_equals_convert_event_from_msg():
    msgs = [
        convert.event_msg(3_000_000_000, 'plant', 'finished', 'ok',
                          {'steps': 3000, 'saturated': 0, 'loop_seconds': 1.25}),
        convert.event_msg(235_000_000, 'plant', 'actuator_saturated', 'warn',
                          {'commanded': 2048.5}),
        convert.event_msg(7, 'controller', 'controller_fault', 'error'),
        convert.event_msg(1, 'n\u00f6de', 'k', 'ok', {'k\u00e9y': 'v\u00e4lue', '': ''}),
    ]
    two = convert.event_msg(5, 'a', 'first', 'ok', {'x': 1})
    two.status = two.status + convert.event_msg(5, 'b', 'second', 'warn').status
    two.status[1].level = b'\x03'                   # STALE: not in topics.LEVELS
    for msg in msgs + [two]:
        data = serialize_message(msg)
        received = deserialize_message(data, DiagnosticArray)
        assert cdr.decode_events(data) == convert.event_from_msg(received)


# -- runs from the reference bags ---------------------------------------------------------
@pytest.fixture(scope='module')
def in_process():
    plant = load_plant()
    return plant, {name: simulate.run('bump', name, plant=plant)
                   for name in ('passive', 'tdannc')}


def test_load_run_reads_the_reference_bag(in_process):
    _, results = in_process
    run = analysis.load_run(BUMP_TDANNC)
    meta = run.meta
    assert isinstance(run, RunRecord) and run.source == str(BUMP_TDANNC)
    assert run.t.size == 3001 and meta['t_ns'][-1] == 3_000_000_000
    assert (meta['vectorised'], meta['parsed']) == (3001, 0)
    assert run.scenario == 'bump' and run.controller == 'tdannc' == meta['law']
    assert not meta['switches'] and run.window == (0.0, 1.0)
    assert meta['controller_gains']['tdannc.xi'] == '1200.0'
    assert run.mass == '94.38 kg' and np.all(run['sprung_mass'] == 94.38)
    assert meta['finished']['steps'] == '3000' and meta['finished']['saturated'] == '0'
    assert meta['started']['mode'] == 'lockstep'
    counts = meta['topic_counts']
    assert counts[IN_BAG_STATE] == 3001 and sum(counts.values()) > 12000
    # Lockstep reproduces the in-process loop; the bag holds its values exactly.
    expected = results['tdannc']
    np.testing.assert_allclose(run.t, expected.t, rtol=0, atol=1e-12)
    for name, values in expected.state_channels().items():
        assert np.array_equal(run[name], values), name
    # Reading every message through BagReader gives the same run.
    plain = analysis.load_run(BUMP_TDANNC, indexed=False)
    assert np.array_equal(plain.meta['t_ns'], meta['t_ns']) and plain.events == run.events
    assert all(np.array_equal(plain.channels[k], v) for k, v in run.channels.items())


def test_score_run_equals_the_in_process_scores(in_process):
    plant, results = in_process
    scored = bag_scores.score_run(analysis.load_run(BUMP_TDANNC), plant)
    expected = full_score_result(results['tdannc'], plant)
    assert list(scored['scores']) == list(SCORES)
    for name, value in expected.items():
        if isinstance(value, bool):
            assert scored['scores'][name] is value, name
        else:
            assert scored['scores'][name] == pytest.approx(value, rel=0, abs=1e-9), name
    assert scored['window'] == (0.0, 1.0) and scored['samples'] == 1001
    assert scored['sampling_rate'] == pytest.approx(1000.0)
    frequency, magnitude = scored['fft']['frequency'], scored['fft']['magnitude']
    assert frequency[0] == 0.0 and frequency[-1] <= 10.0 and frequency.size == magnitude.size
    mask = results['tdannc'].window_mask()
    spectrum = np.abs(np.fft.rfft(results['tdannc']['body_acceleration'][mask])) * 2 / mask.sum()
    np.testing.assert_allclose(magnitude[1:], spectrum[1:frequency.size], rtol=0, atol=1e-12)


def test_gains_against_the_passive_run_of_the_same_road(in_process):
    plant, results = in_process
    runs = bag_scores.score_bags([BUMP_TDANNC, BUMP_PASSIVE], plant)
    tdannc, passive = runs
    assert passive.gains is None and passive.reference is None
    assert tdannc.reference == BUMP_PASSIVE
    mine = full_score_result(results['tdannc'], plant)
    theirs = full_score_result(results['passive'], plant)
    assert set(tdannc.gains) == set(BASIC_SCORES) | {'acc_wk_rms'}
    for name, gain in tdannc.gains.items():
        assert gain == pytest.approx(1 - abs(mine[name]) / abs(theirs[name]), abs=1e-9)
        assert gain == pytest.approx(performance_gain(mine[name], theirs[name]), abs=1e-12)
    assert tdannc.gains['acc_rms'] == pytest.approx(1 - 0.327 / 1.973, abs=2e-3)
    # Without its partner, or against a passive run on another road: no gains.
    assert bag_scores.score_bags([BUMP_TDANNC], plant)[0].gains is None
    other_road = bag_scores.score_bags([BUMP_TDANNC, BAGS / 'random_d_tdannc'], plant)
    assert [r.gains for r in other_road] == [None, None]


def test_same_road_is_checked_on_the_samples(in_process, monkeypatch):
    plant, _ = in_process
    original = analysis.load_run

    def shifted(path, **kwargs):
        run = original(path, **kwargs)
        if run.meta['law'] == 'passive':
            run.channels['road_height'] = run.channels['road_height'] + 1e-12
        return run

    with monkeypatch.context() as patch:
        patch.setattr(bag_scores, 'load_run', shifted)
        patch.setattr(bag_stream, 'stream_run', refuse_streaming)
        assert bag_scores.score_bags([BUMP_TDANNC, BUMP_PASSIVE], plant)[0].gains is None


def refuse_streaming(*args, **kwargs):
    raise bag_stream.NotStreamable('read whole')


def test_same_road_is_checked_on_the_samples_of_streamed_bags(in_process, tmp_path):
    # The passive bag again with one road height 1e-12 m higher: no partner.
    plant, _ = in_process
    reader = bag.BagReader(BUMP_PASSIVE)
    road = topics.STATE_CHANNELS.index('road_height')
    shifted = tmp_path / 'shifted'
    with bag.BagWriter(shifted) as writer:
        for name, info in reader.topic_info().items():
            writer.add_topic(name, info.type_name)
        for i, message in enumerate(reader.messages()):
            data = message.data
            if message.topic == IN_BAG_STATE and i % 1000 == 500:
                msg = deserialize_message(data, JointState)
                msg.position[road] += 1e-12
                data = serialize_message(msg)
            writer.write(message.topic, data, message.log_time_ns, message.publish_time_ns)
        for path in reader.files:
            for found in file_attachments(path):
                writer.add_attachment(found.name, found.data, found.media_type)
    assert bag_scores.score_bags([BUMP_TDANNC, shifted], plant)[0].gains is None
    assert bag_scores.score_bags([BUMP_TDANNC, BUMP_PASSIVE], plant)[0].gains is not None


@pytest.mark.parametrize('schedule, text', [
    (MassSchedule('step', 94.38, 154.3, 0.5), '94.38 -> 154.3 kg at 0.5 s'),
    (MassSchedule('ramp', 94.38, 154.3, 0.0, 1.0), '94.38 -> 154.3 kg over 0..1 s'),
    (MassSchedule('ramp', 154.3, 100.0, 0.25, 2.0), '154.3 -> 100 kg over 0.25..2 s'),
])
def test_the_mass_channel_tells_the_schedule(schedule, text):
    t = np.arange(3001) * 1e-3
    assert analysis.describe_mass(t, [schedule(x) for x in t]) == text == schedule.describe()
    assert analysis.describe_mass(t, np.where(t < 1, 94.38, 120 + t)) == '94.38..123 kg, varying'


# -- the command line ---------------------------------------------------------------------
def test_score_table_lists_scores_units_verdicts_and_gains(capsys):
    assert cli.main(['score', str(BUMP_TDANNC), str(BUMP_PASSIVE)]) == 0
    out = capsys.readouterr().out
    assert f'{BUMP_TDANNC}: bump / tdannc (mass 94.38 kg, scored over 0..1 s' in out
    assert f'against {BUMP_PASSIVE}' in out and 'gain: none (this is a passive run)' in out
    line = next(line for line in out.splitlines() if line.startswith('acc_rms'))
    assert line.split()[:4] == ['acc_rms', '0.32697', 'm/s^2', '+83.4%']
    assert next(line for line in out.splitlines()
                if line.startswith('travel_ok')).split()[:3] == ['travel_ok', 'yes', '-']
    assert 'acc_wk_rms' in out and 'spectrum: 11 bins' in out and 'plant: steps 3000' in out


def test_score_json_and_out_directory(tmp_path, capsys, in_process):
    plant, results = in_process
    out = tmp_path / 'scores'
    assert cli.main(['score', str(BUMP_TDANNC), str(BUMP_PASSIVE), '--json',
                     '--out', str(out)]) == 0
    captured = capsys.readouterr()
    document = json.loads(captured.out)
    assert 'scores.json' in captured.err
    assert json.loads((out / 'scores.json').read_text()) == document
    tdannc, passive = document
    assert tdannc['path'] == str(BUMP_TDANNC) and tdannc['controller'] == 'tdannc'
    assert tdannc['scenario'] == 'bump' and tdannc['mass'] == '94.38 kg'
    assert tdannc['score_window'] == [0.0, 1.0] and tdannc['gains_against'] == str(BUMP_PASSIVE)
    assert passive['gains'] is None and passive['controller'] == 'passive'
    expected = full_score_result(results['tdannc'], plant)
    for name, value in expected.items():
        assert tdannc['scores'][name] == pytest.approx(value, rel=0, abs=1e-9)
    assert tdannc['units']['acc_rms'] == 'm/s^2' and tdannc['units']['fdyn_max'] == 'N'
    spectrum = tdannc['spectrum']
    assert len(spectrum['frequency']) == len(spectrum['magnitude']) == 11
    assert spectrum['units'] == ['Hz', 'm/s^2']
    assert tdannc['counts']['/suspension/state'] == 3001
    rows = (out / 'scores.csv').read_text().splitlines()
    header = rows[0].split(',')
    assert len(rows) == 3 and header[:4] == ['path', 'scenario', 'controller', 'mass']
    first = dict(zip(header, rows[1].split(',')))
    assert float(first['acc_rms']) == tdannc['scores']['acc_rms']
    assert first['travel_ok'] == 'true' and first['gains_against'] == str(BUMP_PASSIVE)
    assert float(first['gain_acc_rms']) == tdannc['gains']['acc_rms']
    second = dict(zip(header, rows[2].split(',')))
    assert second['controller'] == 'passive' and second['gain_acc_rms'] == ''


def write_bag(path, by_topic):
    """Return a small bag: ``by_topic`` maps a topic to (type, list of (stamp_ns, CDR bytes))."""
    with bag.BagWriter(path) as writer:
        for name, (type_name, messages) in by_topic.items():
            writer.add_topic(name, type_name)
            for ns, data in messages:
                writer.write(name, data, ns, ns)


@pytest.mark.parametrize('compression', ['zstd', 'lz4', ''])
def test_the_message_index_path_reads_what_bag_reader_reads(tmp_path, states, compression):
    received, datas = states
    padded = [serialize_message(m) for m in received[:30]]       # another length
    order = datas[100:] + padded + datas[30:100]                 # not in stamp order
    events = [serialize_message(convert.event_msg(0, 'plant', 'started', 'ok',
                                                  {'scenario': 'bump'})),
              serialize_message(convert.event_msg(5, 'plant', 'finished', 'ok', {'steps': 1}))]
    path = tmp_path / 'mixed'
    with bag.BagWriter(path, chunk_size=4096, compression=compression) as writer:
        writer.add_topic(IN_BAG_STATE, 'sensor_msgs/msg/JointState')
        writer.add_topic(IN_BAG_EVENTS, 'diagnostic_msgs/msg/DiagnosticArray')
        writer.write(IN_BAG_EVENTS, events[0], 0, 0)
        for i, data in enumerate(order):
            writer.write(IN_BAG_STATE, data, i, i)
        writer.write(IN_BAG_EVENTS, events[1], len(order), len(order))
    fast = analysis.load_run(path)
    plain = analysis.load_run(path, indexed=False)
    assert fast.meta['vectorised'] == len(datas) - 30 and fast.meta['parsed'] == 30
    assert np.array_equal(fast.meta['t_ns'], plain.meta['t_ns']) and fast.events == plain.events
    assert [e['kind'] for e in fast.events] == ['started', 'finished']
    assert fast.scenario == 'bump' and fast.meta['law'] is None and fast.controller == '?'
    assert fast.meta['finished'] == {'steps': '1'}
    assert_decoded_equal(fast.meta['t_ns'], fast.channels, received)
    assert_decoded_equal(plain.meta['t_ns'], plain.channels, received)


@pytest.fixture(scope='module')
def bad_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('bad')
    clock = serialize_message(convert.clock_msg(0))
    write_bag(root / 'no_state', {'/clock': ('rosgraph_msgs/msg/Clock', [(0, clock)])})
    foreign = convert.state_msg(PlantSample(0.0, *range(12)), 0)
    foreign.name = [f'joint{i}' for i in range(12)]
    write_bag(root / 'foreign', {IN_BAG_STATE: (
        'sensor_msgs/msg/JointState', [(0, exact_cdr(foreign))])})
    write_bag(root / 'wrong_type', {IN_BAG_STATE: (
        'rosgraph_msgs/msg/Clock', [(0, clock)])})
    write_bag(root / 'empty_state', {IN_BAG_STATE: ('sensor_msgs/msg/JointState', [])})
    cut = root / 'cut'
    cut.mkdir()
    data = (BUMP_TDANNC / 'bump_tdannc_0.mcap').read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) * 2 // 3])
    (root / 'not_a_bag').mkdir()
    # A bag without its run configuration scores with the configuration folder's scenario.
    without_run_config(BUMP_PASSIVE, root / 'unknown_scenario')
    return root


@pytest.mark.parametrize('name, words', [
    ('missing', 'no such bag'),
    ('not_a_bag', 'no MCAP file'),
    ('no_state', 'no /suspension/state topic'),
    ('foreign', 'lacks the channels body_acceleration'),
    ('wrong_type', 'expected sensor_msgs/msg/JointState'),
    ('empty_state', 'no message on /suspension/state'),
    ('cut', 'run suspension bag repair'),
])
@pytest.mark.faults
def test_a_bad_bag_is_one_line_the_others_are_scored_and_status_2(bad_bags, capsys, name,
                                                                  words):
    # A bad bag used to abort the whole batch: now each readable bag is scored.
    assert cli.main(['score', str(BUMP_PASSIVE), str(bad_bags / name), str(BUMP_TDANNC)]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith(f'{BUMP_PASSIVE}: bump / passive')
    assert f'\n{BUMP_TDANNC}: bump / tdannc' in captured.out
    # The reference bags carry their run configuration: no note.
    assert 'suspension score: note: ' not in captured.err
    (line,) = captured.err.strip().splitlines()
    assert line.startswith('suspension score: error: ') and words in line
    assert str(bad_bags / name) in line


def test_an_unknown_scenario_is_one_line(bad_bags, capsys, monkeypatch, tmp_path):
    config = tmp_path / 'config'
    shutil.copytree(BAGS.parent / 'config', config)
    (config / 'scenarios' / 'bump.yaml').unlink()
    monkeypatch.setenv('SUSPENSION_CONFIG_DIR', str(config))
    assert cli.main(['score', str(bad_bags / 'unknown_scenario')]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "unknown scenario 'bump'" in line and 'unknown_scenario' in line


def test_scoring_needs_no_rclpy():
    code = ('import sys\n'
            'from suspension_sim.app.cli import main\n'
            f'assert main(["score", {str(BUMP_TDANNC)!r}, "--json"]) == 0\n'
            'assert "rclpy" not in sys.modules, "rclpy imported"\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=BAGS.parent, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)[0]['controller'] == 'tdannc'


def test_a_re_offered_sample_is_kept_once_a_conflicting_one_is_refused(tmp_path, states):
    received, datas = states
    # The plant re-offers sample 0 until the controller answers: the recorder keeps copies.
    write_bag(tmp_path / 'offered', {IN_BAG_STATE: (
        'sensor_msgs/msg/JointState',
        [(0, datas[0]), (1, datas[0])] + [(i + 1, d) for i, d in enumerate(datas[1:], 1)])})
    run = analysis.load_run(tmp_path / 'offered')
    assert_decoded_equal(run.meta['t_ns'], run.channels, received)
    assert run.scenario == '?' and run.window == (run.t[0], run.t[-1])
    other = convert.state_msg(PlantSample(0.0, *range(12)), 0)
    write_bag(tmp_path / 'two_runs', {IN_BAG_STATE: (
        'sensor_msgs/msg/JointState', [(0, datas[0]), (1, exact_cdr(other))])})
    with pytest.raises(analysis.AnalysisError, match='with other values'):
        analysis.load_run(tmp_path / 'two_runs')


@pytest.mark.faults
def test_a_repaired_bag_says_which_samples_it_lacks_in_score_and_bag_info(tmp_path, capsys):
    # A cut and repaired bag used to score as '<n> of <n> states': the missing end unsaid.
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = (BUMP_TDANNC / 'bump_tdannc_0.mcap').read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 4])
    bag.repair(cut)
    run = analysis.load_run(cut)
    covered = run.meta['coverage']
    assert covered.expected == 3001 and 0 < covered.present < 3001 and covered.gaps == 1
    assert run.counts['missing_samples'] == 3001 - covered.present
    assert cli.main(['score', str(cut)]) == 0
    out = capsys.readouterr().out
    assert (f'recording: {covered.present} of 3001 samples, covering 0..{covered.covered[1]:g}'
            f' s; INCOMPLETE: {3001 - covered.present} missing in 1 gaps') in out
    assert covered.covered[1] < 1.0                     # the scoring window is 0..1 s
    assert f'scored over 0..1 s, samples at 0..{covered.covered[1]:g} s' in out
    cli.main(['score', '--json', str(cut)])
    (document,) = json.loads(capsys.readouterr().out)
    assert document['coverage']['missing_samples'] == 3001 - covered.present
    assert not document['coverage']['complete']
    cli.main(['bag', 'info', str(cut)])
    assert 'INCOMPLETE' in capsys.readouterr().out
    cli.main(['bag', 'info', str(BUMP_TDANNC)])
    assert '/suspension/state: 3001 of 3001 samples, covering 0..3 s, complete' in \
        capsys.readouterr().out


def test_coverage_counts_gaps_at_the_start_inside_and_at_the_end():
    from suspension_sim.evaluation.coverage import coverage
    step = 1_000_000
    covered = coverage([2 * step, 3 * step, 6 * step], step, steps=9)
    assert (covered.expected, covered.present, covered.missing, covered.gaps) == (10, 3, 7, 3)
    assert covered.covered == (0.002, 0.006) and not covered.complete
    alone = coverage([2 * step, 3 * step], step)
    assert alone.complete and not alone.known_length and alone.expected == 2


def test_the_layout_check_finds_any_changed_fixed_byte_in_any_row(states):
    _, datas = states
    rows = np.frombuffer(b''.join(datas), np.uint8).reshape(len(datas), -1)
    decoder = cdr.StateDecoder()
    decoder.add_rows(rows[:1].copy())
    fixed = np.flatnonzero(decoder._fixed_mask)
    assert 0 < fixed.size < rows.shape[1]
    for row in (0, 1, len(datas) // 2, len(datas) - 1):
        for byte in fixed.tolist():
            changed = rows.copy()
            changed[row, byte] ^= 0x10
            same = decoder._same_layout(changed)
            assert not same[row] and int(same.sum()) == len(datas) - 1, (row, byte)
    assert decoder._same_layout(rows).all()


@pytest.mark.parametrize('window', [(0.0, 3.0), (0.0, 1.0)])
def test_the_whole_run_scores_are_those_of_an_unwindowed_scoring(window):
    def same(a, b):
        return a.keys() == b.keys() and all(
            a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
            for k in a)

    run = analysis.load_run(BUMP_TDANNC)
    plant = load_plant()
    scored = bag_scores.score_run(run, plant, window=window)
    whole = full_score_result(run, plant, None)
    assert same(scored['full_run'], whole)
    # Over a window of every sample the two are one computation; over a part they differ.
    assert same(scored['scores'], whole) == (window == (0.0, 3.0))
