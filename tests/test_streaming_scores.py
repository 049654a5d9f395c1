"""Scoring a bag chunk by chunk equals scoring it whole; the supervisor's folded states too."""

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from suspension_msgs_py import bag, timebase, topics
from suspension_msgs_py.ros import convert
from suspension_sim.app.monitor import StateSummary
from suspension_sim.evaluation import analysis, bag_scores, bag_stream, long_records
from suspension_sim.evaluation.coverage import coverage
from suspension_sim.evaluation.nonfinite import diagnose
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.window_stats import MassTrace
from suspension_sim.params import load_plant
from suspension_sim.plant import PlantSample, SAMPLE_CHANNELS

BAGS = Path(__file__).resolve().parent.parent / 'bags'
REFERENCE = [BAGS / name for name in ('bump_passive', 'bump_tdannc', 'random_d_tdannc')]
STATE = topics.absolute(topics.STATE)
EVENTS = topics.absolute(topics.EVENTS)
FIELDS = ('scenario', 'controller', 'mass', 'window', 'sampling_rate', 'samples', 'states',
          'counts', 'finished', 'controller_text', 'controller_gains', 'scored_span',
          'coverage', 'partial', 'config_note', 'reference')


def whole(monkeypatch, paths, **options):
    """Return the scores of ``paths``, each bag read by load_run, as before streaming."""
    with monkeypatch.context() as patch:
        def refuse(*args, **kwargs):
            raise bag_stream.NotStreamable('read whole')
        patch.setattr(bag_stream, 'stream_run', refuse)
        return bag_scores.score_bags(paths, **options)


def streamed(monkeypatch, paths, **options):
    """Score ``paths`` chunk by chunk; fail if a bag was read whole instead."""
    taken = []
    original = bag_stream.stream_run

    def spy(*args, **kwargs):
        found = original(*args, **kwargs)
        taken.append(found[0].source)
        return found
    with monkeypatch.context() as patch:
        patch.setattr(bag_stream, 'stream_run', spy)
        scores = bag_scores.score_bags(paths, **options)
    assert taken == [str(p) for p in paths]
    return scores


def assert_scores_equal(new, old, rtol=1e-12, spectrum_atol=0.0):
    assert len(new) == len(old)
    for a, b in zip(new, old):
        for name in FIELDS:
            assert getattr(a, name) == getattr(b, name), (a.path, name)
        for which in ('scores', 'full_run'):
            mine, theirs = getattr(a, which), getattr(b, which)
            assert list(mine) == list(theirs)
            for name, value in theirs.items():
                if isinstance(value, float) and math.isfinite(value) and value != 0.0:
                    assert abs(mine[name] - value) <= rtol * abs(value), (a.path, which, name)
                else:
                    assert mine[name] == value or (math.isnan(mine[name])
                                                   and math.isnan(value)), (which, name)
        assert (a.gains is None) == (b.gains is None)
        for name, value in (b.gains or {}).items():
            assert abs(a.gains[name] - value) <= rtol * max(abs(value), 1e-300), name
        assert np.array_equal(a.spectrum[0], b.spectrum[0])
        if spectrum_atol:
            assert np.allclose(a.spectrum[1], b.spectrum[1], rtol=0, atol=spectrum_atol)
        else:
            assert np.array_equal(a.spectrum[1], b.spectrum[1])


@pytest.mark.parametrize('block', [bag_stream.BLOCK_STATES, 500])
def test_the_reference_bags_score_as_read_whole(monkeypatch, block):
    monkeypatch.setattr(bag_stream, 'BLOCK_STATES', block)
    assert_scores_equal(streamed(monkeypatch, REFERENCE), whole(monkeypatch, REFERENCE))


def long_bag(path: Path, seconds: float, scenario: str, mass: np.ndarray | None = None,
             chunk_size: int = 64 * 1024, events_last: bool = False) -> Path:
    """Write a synthetic recorded run: ``seconds`` at 1 kHz, sample 0 twice, random signals."""
    steps = int(round(seconds * 1000))
    rng = np.random.default_rng(7)
    t = np.arange(steps + 1) * 1e-3
    values = rng.normal(size=(steps + 1, len(SAMPLE_CHANNELS)))
    values += np.sin(2 * np.pi * 1.7 * t)[:, None]
    column = {name: i for i, name in enumerate(SAMPLE_CHANNELS)}
    values[:, column['sprung_mass']] = 94.38 if mass is None else mass
    values[:, column['road_height']] = np.round(values[:, column['road_height']], 3)
    started = convert.event_msg(0, 'plant', 'started', 'ok',
                                {'scenario': scenario, 'steps': steps})
    active = convert.event_msg(0, 'controller', 'controller_active', 'ok',
                               {'controller': 'passive'})
    with bag.BagWriter(path, chunk_size=chunk_size) as writer:
        writer.add_topic(STATE, 'sensor_msgs/msg/JointState')
        writer.add_topic(EVENTS, 'diagnostic_msgs/msg/DiagnosticArray')
        if not events_last:
            writer.write(EVENTS, serialize_message(started), 0, 0)
            writer.write(EVENTS, serialize_message(active), 0, 0)
        reuse = None
        for k in [0, *range(steps + 1)]:
            ns = k * 1_000_000
            reuse = convert.state_msg(PlantSample(t[k], *values[k]), ns, reuse)
            writer.write(STATE, serialize_message(reuse), ns, ns)
        done = convert.event_msg(steps * 1_000_000, 'plant', 'finished', 'ok',
                                 {'steps': steps})
        if events_last:
            for event in (started, active):
                writer.write(EVENTS, serialize_message(event), steps * 1_000_000,
                             steps * 1_000_000)
        writer.write(EVENTS, serialize_message(done), steps * 1_000_000, steps * 1_000_000)
    return path


@pytest.fixture(scope='module')
def long_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('long')
    seconds = 180.0
    n = int(seconds * 1000) + 1
    ramp = np.interp(np.arange(n) * 1e-3, [0.0, 60.0, 120.0], [94.38, 150.0, 150.0])
    return [long_bag(root / 'bump_long', seconds, 'bump'),
            long_bag(root / 'random_long', seconds, 'random_d', mass=ramp)]


def test_a_long_run_scores_as_read_whole(monkeypatch, long_bags):
    # 180001 samples in blocks of 2**14: the sums run over many blocks.
    new = streamed(monkeypatch, long_bags)
    assert_scores_equal(new, whole(monkeypatch, long_bags))
    assert new[0].samples == 1001 and new[0].states == 180001
    assert new[1].mass.endswith('-> 150 kg over 0..60 s')       # a ramp, found in blocks
    # A window over the whole run: the whole-run scores are the window's.
    window = (0.0, 200.0)
    new = streamed(monkeypatch, long_bags, window=window)
    assert_scores_equal(new, whole(monkeypatch, long_bags, window=window))
    assert new[0].full_run == new[0].scores


def test_a_long_window_s_blocked_transform_scores_as_numpy_s_whole(monkeypatch, long_bags):
    # The streamed scores of a window longer than LONG_RECORD (here made 20 s) come from
    # the acceleration on disk, transformed a block at a time (long_records): equal to
    # numpy's whole transform of the bag read whole, to 1e-12.
    window = (1.0, 170.0)
    old = whole(monkeypatch, long_bags, window=window)
    monkeypatch.setattr(long_records, 'LONG_RECORD', 20_000)
    monkeypatch.setattr(long_records, 'BLOCK', 1 << 14)
    taken = []
    original = long_records.rfft_blocks

    def spy(samples, *args, **kwargs):
        taken.append(type(samples))
        return original(samples, *args, **kwargs)
    monkeypatch.setattr(long_records, 'rfft_blocks', spy)
    new = streamed(monkeypatch, long_bags, window=window)
    assert_scores_equal(new, old, spectrum_atol=1e-14)
    # Per bag: the window's rms and spectrum, and the whole run's rms.
    assert set(taken) == {long_records.SampleFile} and len(taken) == 3 * len(long_bags)


def test_states_before_the_started_event_wait_for_the_window(monkeypatch, tmp_path):
    # An older bag (no run configuration) whose plant events come after its states.
    path = long_bag(tmp_path / 'late_events', 30.0, 'bump', events_last=True)
    monkeypatch.setattr(bag_stream, 'BLOCK_STATES', 1000)
    new = streamed(monkeypatch, [path])
    assert_scores_equal(new, whole(monkeypatch, [path]))
    assert new[0].samples == 1001 and new[0].config_note is not None


def test_missing_samples_are_counted_and_refused_as_before(monkeypatch, tmp_path, long_bags):
    # The states of a middle chunk taken out: the same one-line refusal, the same counts.
    reader = bag.BagReader(long_bags[0])
    cut = tmp_path / 'gap'
    with bag.BagWriter(cut, chunk_size=64 * 1024) as writer:
        for name, info in reader.topic_info().items():
            writer.add_topic(name, info.type_name)
        for message in reader.messages():
            if message.topic == STATE and 50_000_000_000 <= message.log_time_ns < 51_000_000_000:
                continue
            writer.write(message.topic, message.data, message.log_time_ns,
                         message.publish_time_ns)
    failures_new, failures_old = [], []
    streamed_scores = bag_scores.score_bags([cut], failures=failures_new)
    whole_scores = whole(monkeypatch, [cut], failures=failures_old)
    assert streamed_scores == whole_scores == []
    assert failures_new == failures_old and '1000 samples missing' in failures_new[0][1]
    # Salvaged: read whole, as before.
    (salvaged,) = bag_scores.score_bags([cut], salvage=True)
    assert salvaged.coverage.missing == 1000 and salvaged.partial is not None
    # bag info counts them from the stamps alone, a chunk at a time, as load_run does.
    for path in (cut, *long_bags, *REFERENCE):
        assert bag_stream.stream_coverage(path) == analysis.load_run(
            path, salvage=True).meta['coverage']


def test_bag_info_counts_the_samples_chunk_by_chunk(monkeypatch, capsys, long_bags):
    from suspension_sim.app import bag_cli, cli
    taken = []
    original = bag_stream.stream_coverage

    def spy(path):
        taken.append(path)
        return original(path)
    monkeypatch.setattr(bag_cli, 'stream_coverage', spy)
    monkeypatch.setattr(bag_cli, 'load_run', None)          # not read whole
    assert cli.main(['bag', 'info', str(long_bags[1])]) == 0
    assert taken == [str(long_bags[1])]
    assert '/suspension/state: 180001 of 180001 samples, covering 0..180 s, complete' in \
        capsys.readouterr().out


@pytest.mark.parametrize('mass', [
    [94.0] * 9, [94.0] * 4 + [120.0] * 5, [94.0, 94.0, 96.0, 98.0, 100.0, 100.0, 100.0],
    [94.0, 96.0, 98.0, 98.0, 100.0], [94.0, 95.0, 94.0, 95.0], [94.0, math.nan, 95.0],
    [math.nan] * 3, [94.0, 96.0, 98.0 + 1e-9, 100.0, 100.0],
])
def test_the_mass_trace_describes_as_describe_mass(mass):
    mass = np.asarray(mass, dtype=float)
    t = np.arange(mass.size) * 0.25
    expected = analysis.describe_mass(t, mass)
    for cuts in ([], [1], [2, 3], list(range(1, mass.size))):
        trace = MassTrace()
        for piece_t, piece_m in zip(np.split(t, cuts), np.split(mass, cuts)):
            trace.add(piece_t, piece_m)
        assert trace.describe() == expected, cuts


def test_the_folded_states_give_the_kept_record_s_report():
    # As the monitor gets them: sample 0 twice, batches of 37, one gap, a NaN late on.
    rng = np.random.default_rng(3)
    k = np.array([0, 0, *range(1, 400), *range(405, 1001)])
    t_ns = k * 1_000_000
    channels = {name: rng.normal(size=k.size) for name in topics.STATE_CHANNELS}
    channels['body_position'][700] = math.nan
    summary = StateSummary((0.2, 0.9), 1_000_000)
    for start in range(0, k.size, 37):
        summary.add(t_ns[start:start + 37], {n: v[start:start + 37] for n, v in channels.items()})
    keep = np.ones(k.size, dtype=bool)
    keep[1] = False
    kept = {name: values[keep] for name, values in channels.items()}
    record = RunRecord('bump', 'passive', 'x', t_ns[keep] / timebase.NS_PER_S, kept,
                       (0.2, 0.9))
    expected = score_result(record)
    for name, value in summary.scores.scores().items():
        assert abs(float(value) - expected[name]) <= 1e-12 * abs(expected[name]), name
    assert summary.samples == record.samples
    assert summary.gaps.coverage(1000) == coverage(t_ns[keep], 1_000_000, 1000)
    plant = load_plant()
    found = diagnose(*summary.non_finite, plant, 'passive')
    assert found == diagnose(record.t, kept, plant, 'passive')
    assert f'non-finite at t = {k[700] / 1000:.6g} s' in found


def test_a_long_run_is_plotted_decimated_while_read(monkeypatch, long_bags, tmp_path):
    from suspension_sim.app.plot import plot_bags
    from suspension_sim.evaluation import plot_record
    from suspension_sim.evaluation.scores import sampling_rate, welch_psd

    (score,) = bag_scores.score_bags(long_bags[1:])
    run = plot_record.plot_run(long_bags[1], score.window, score.sampling_rate)
    full = analysis.load_run(long_bags[1])
    assert run.meta['decimated'] == full.samples == 180001
    assert run.mass == full.mass and run.events == full.events
    per_bin = -(-(full.samples + 1) // plot_record.BINS)      # the bag holds sample 0 twice
    edges = np.arange(0, full.samples, per_bin)
    assert np.array_equal(run.t[0::2], full.t[edges])
    assert np.array_equal(run.t[1::2], full.t[np.append(edges[1:], full.samples) - 1])
    for name in ('body_acceleration', 'road_height', 'applied_force'):
        assert np.array_equal(run[name][0::2], np.minimum.reduceat(full[name], edges)), name
        assert np.array_equal(run[name][1::2], np.maximum.reduceat(full[name], edges)), name
    mask = full.window_mask(score.window)
    f, psd = welch_psd(full['body_acceleration'][mask], sampling_rate(full.t[mask]))
    assert np.array_equal(run.meta['psd'][0], f) and np.array_equal(run.meta['psd'][1], psd)
    written = plot_bags(long_bags, tmp_path)
    assert sorted(Path(p).name for p in written) == ['plot_psd.png', 'plot_time.png']
