"""The short version of ``benchmarks/bench_soak.py``: every figure is measured and printed."""

import importlib.util
from pathlib import Path
import subprocess
import sys

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / 'benchmarks' / 'bench_soak.py'


@pytest.fixture(scope='module')
def bench_soak():
    spec = importlib.util.spec_from_file_location('bench_soak', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_missed_steps_per_minute_come_from_the_cumulative_counts_of_the_first_and_last_window(
        bench_soak):
    # 30 minutes of realtime_stats (one a second): 1 missed step a minute for ten minutes,
    # none for ten, then 3 a minute; the finished event last.
    events, missed = [], 0
    for second in range(1, 1801):
        if second % 60 == 0:
            missed += 1 if second <= 600 else 0 if second <= 1200 else 3
        kind = 'finished' if second == 1800 else 'realtime_stats'
        events.append({'t': float(second), 'node': 'plant', 'kind': kind,
                       'missed': str(missed)})
    events.insert(5, {'t': 5.0, 'node': 'controller', 'kind': 'realtime_stats', 'missed': '99'})
    assert bench_soak.missed_per_minute(events) == pytest.approx((1.0, 3.0, 600.0))
    short = [e for e in events if e['t'] < 900.0] + [
        {'t': 900.0, 'node': 'plant', 'kind': 'finished', 'missed': '10'}]
    first, last, window = bench_soak.missed_per_minute(short)
    assert window == 300.0 and first == pytest.approx(1.0) and last == pytest.approx(0.0)
    lockstep = [{'t': 2.0, 'node': 'plant', 'kind': 'finished', 'missed': '0'}]
    assert bench_soak.missed_per_minute(lockstep) is None


def test_the_recorder_is_complete_only_when_its_summary_says_no_gap_and_no_missing_tail():
    from suspension_sim.app.graph_result import recorder_complete

    assert recorder_complete([{'kind': 'recorder_summary', 'gaps': '0',
                               'missing_tail': '0'}]) is True
    assert recorder_complete([{'kind': 'recorder_summary', 'gaps': '2',
                               'missing_tail': '0'}]) is False
    assert recorder_complete([{'kind': 'recorder_summary', 'gaps': '0',
                               'missing_tail': '1'}]) is False
    assert recorder_complete([{'kind': 'started'}]) is None


def test_the_summary_names_the_largest_growth_of_the_table(bench_soak):
    mb = bench_soak.MB
    graphs = [{'mode': 'lockstep', 'duration': 60.0,
               'samples': {'10 %': {'plant': 80 * mb, 'recorder': 90 * mb},
                           '100 %': {'plant': 81 * mb, 'recorder': 97.5 * mb}}},
              {'mode': 'realtime', 'duration': 30.0,
               'samples': {'10 %': {'plant': 80 * mb, 'road': None},
                           '100 %': {'plant': 79 * mb, 'road': 99 * mb}}}]
    study = {'runs': 8, 'tasks': 2, 'seconds': 3.0, 'rss': {'10 %': 100 * mb, '100 %': 103 * mb}}
    rows = bench_soak.rss_rows(graphs, study)
    assert [(r[2], None if r[5] is None else r[5] / mb) for r in rows] == [
        ('lockstep plant', 1.0), ('lockstep recorder', 7.5), ('realtime plant', -1.0),
        ('realtime road', None), ('study client', 3.0)]
    line = bench_soak.summary_line([], [], None)
    assert line == 'soak summary: largest RSS growth between 10 % and 100 % -'
    table = bench_soak.report(graphs[:0], [], study)
    assert '| study 8 runs (2 tasks, 3 s) | client | 100.0 | 103.0 | +3.0 |' in table
    assert '+3.0 MB (study client)' in table
    graphs_only = bench_soak.summary_line(graphs, [], None)
    assert graphs_only.startswith('soak summary: largest RSS growth between 10 % and 100 % '
                                  '+7.5 MB (lockstep recorder)')


@pytest.mark.e2e
def test_a_short_soak_reports_every_process_the_bag_and_the_score(tmp_path):
    out = tmp_path / 'soak.md'
    done = subprocess.run([sys.executable, str(SCRIPT), '--duration', '2', '--realtime', '3',
                           '--study', 'none', '--out', str(out)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    text = out.read_text()
    assert text.strip() == done.stdout.strip()
    assert 'soak: lockstep 2.0 / 2 s of sim time' in done.stderr     # the progress lines
    for mode, duration in (('lockstep', 2), ('realtime', 3)):
        label = f'| {mode} {duration} s |'
        rows = {line.split('|')[2].strip(): line.split('|')[3:6]
                for line in text.splitlines() if line.startswith(label) and 'True' not in line}
        assert set(rows) == {'supervisor', 'recorder', 'road', 'plant', 'controller'}, mode
        for name, (first, last, growth) in rows.items():
            # '-': no RSS read for that process at that point (the whole report says when).
            assert '-' not in (first.strip(), last.strip()), text + done.stderr
            assert float(first) > 10 and float(last) > 10, (mode, name, first, last)
        [run] = [line for line in text.splitlines() if line.startswith(label + ' True |')]
        cells = [c.strip() for c in run.split('|')[1:-1]]
        bag_mb, per_minute, score_s, score_rss = (float(c) for c in cells[3:7])
        # Both printed to 0.01 MB: the size per simulated minute agrees with the size to
        # within that rounding, times the minutes' inverse.
        scale = 60 / duration
        assert bag_mb > 0 and abs(per_minute - bag_mb * scale) <= 0.005 * scale + 0.005
        assert score_s > 0 and score_rss > 10
        rates, controller_misses, complete = cells[8:11]
        if mode == 'realtime':
            assert rates.endswith(f'({1 / 60:g} min)') and int(controller_misses) >= 0
            assert complete in ('True', 'False')
        else:
            assert (rates, controller_misses) == ('-', '-')
    [summary] = [line for line in text.splitlines() if line.startswith('soak summary: ')]
    assert 'realtime 3 s: score' in summary and 'lockstep 2 s: score' in summary
    assert 'missed steps per minute' in summary
