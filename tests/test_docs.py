"""The README's benchmark figures are a quote of docs/benchmarks.md, and the docs stand alone."""

import importlib.util
from pathlib import Path
import re
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def run_all():
    spec = importlib.util.spec_from_file_location('run_all', REPO / 'benchmarks' / 'run_all.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['run_all'] = module     # its dataclasses look their module up there
    # It imports its neighbour summaries.py, as when run as a script from benchmarks/.
    sys.path.insert(0, str(REPO / 'benchmarks'))
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.path.remove(str(REPO / 'benchmarks'))
        sys.modules.pop('run_all', None)
        sys.modules.pop('summaries', None)


def test_the_readme_quotes_the_headline_figures_of_docs_benchmarks(run_all):
    readme = (REPO / 'README.md').read_text()
    quote = run_all.headline_quote((REPO / 'docs' / 'benchmarks.md').read_text())
    assert quote in readme, 'README.md: run make bench (or run_all.py --quote-only)'
    assert '| bench_realtime.py |' in quote and '; git revision: `' in quote


def test_quote_into_replaces_only_what_lies_between_the_markers(run_all, tmp_path):
    benchmarks = tmp_path / 'benchmarks.md'
    benchmarks.write_text('# Benchmarks\n\n- date: today\n- git revision: `abc`\n\n'
                          '## Headline figures\n\n| a | b |\n|---|---|\n| x | 1 |\n\nrest\n')
    readme = tmp_path / 'README.md'
    readme.write_text(f'before\n{run_all.QUOTE_BEGIN}\nstale | 0 |\n{run_all.QUOTE_END}\nafter\n')
    assert run_all.quote_into(readme, benchmarks)
    text = readme.read_text()
    assert text.startswith('before\n') and text.endswith('\nafter\n')
    assert '| x | 1 |' in text and 'stale' not in text and 'rest' not in text
    assert 'Measured on date: today; git revision: `abc`.' in text
    readme.write_text('no markers\n')
    assert not run_all.quote_into(readme, benchmarks)


def test_a_merge_replaces_only_the_re_run_benchmarks(run_all):
    def document(revision: str, figures: dict[str, list[str]]) -> str:
        lines = ['# Benchmarks', '', f'- git revision: `{revision}`', '', '## Headline figures',
                 '', '| benchmark | figure | value | ratios |', '|---|---|---|---|']
        lines += [f'| {script} | {value} |' for script, values in figures.items()
                  for value in values]
        for script, values in figures.items():
            lines += ['', f'## {script}', '', f'what {script}', '', *values]
        return '\n'.join(lines) + '\n'
    old = document('old', {'bench_a.py': ['a1'], 'bench_b.py': ['b1', 'b2'],
                           'bench_c.py': ['c1']})
    new = document('new', {'bench_b.py': ['B1'], 'bench_d.py': ['D1']})
    text = run_all.merged(old, new, ['bench_b.py', 'bench_d.py'], 'b and d at new')
    lines = text.splitlines()
    assert lines[2:4] == ['- git revision: `old`', '- re-measured since: b and d at new']
    table = [line for line in lines if line.startswith('| bench_')]
    assert table == ['| bench_a.py | a1 |', '| bench_b.py | B1 |', '| bench_c.py | c1 |',
                     '| bench_d.py | D1 |']
    b = lines.index('## bench_b.py')
    assert lines[b:b + 6] == ['## bench_b.py', '', 'Re-measured alone: b and d at new.', '',
                              'what bench_b.py', '']
    assert 'b2' not in lines and lines.count('a1') == 1 and lines[-1] == 'D1'
    assert lines.index('## bench_c.py') < lines.index('## bench_d.py')


def test_the_study_summary_reads_every_figure_bench_study_prints(run_all):
    # bench_study.py's lines as it printed them in a short run (--sweep quick
    # --replicates 1 --duration 0.5 --no-tune; so few runs that two workers gain little):
    # the parser must keep up with the script.
    printed = '\n'.join([
        'scalar simulate tdannc: 7492 steps/s',
        'study: 84 runs of 0.5 s (500 steps), 6 controllers, batches of 48, quick sweep',
        "idle 10 s, 2 workers, Dask's defaults: scheduler process 0.70 s CPU, each worker "
        '0.49 s CPU',
        'idle 10 s, 2 workers, config/dask.yaml: scheduler process 0.12 s CPU, each worker '
        '0.06 s CPU',
        'repeat 1: Dask 1 worker 4.7 s, 2 workers 2.5 s (1.89x); plain 1 process 4.0 s, '
        '2 processes 2.6 s (1.54x)',
        'repeat 2: Dask 1 worker 3.8 s, 2 workers 2.9 s (1.29x); plain 1 process 4.0 s, '
        '2 processes 2.4 s (1.66x)',
        'study workers 1: 3.8 s, 22.08 runs/s, 11042 run-steps/s, 1.5x scalar simulate',
        'study workers 2: 2.5 s, 33.85 runs/s, 16923 run-steps/s, 2.3x scalar simulate',
        'study speed-up with 2 workers: 1.53x one worker (best/best; each repeat 1.89x, '
        '1.29x); results.csv identical: True',
        'ceiling, the same tasks on plain processes: 1 process 4.0 s, 2 processes 2.4 s, 1.66x',
    ])
    summary = run_all.summarize_study(printed)
    table = '\n'.join(summary.table)
    assert '| the same tasks, 2 plain process(es) | 2.4 |' in table
    assert '| study, 2 worker(s) | 2.5 |' in table
    speedup = {name: (value, note) for name, value, note in summary.headline}
    assert speedup['study speed-up, 2 workers over 1'] == (
        '1.53', 'best/best, each repeat 1.89x, 1.29x; results identical: True; plain '
        'processes 1.66x')
    assert any('1.66x as fast as one' in note for note in summary.notes)
    assert any("under Dask's defaults: the scheduler's process used 0.70 s of CPU and each "
               'worker 0.49 s' in note for note in summary.notes)
    assert any('under config/dask.yaml: the scheduler' in note for note in summary.notes)


def test_the_realtime_summary_reads_every_figure_bench_realtime_prints(run_all):
    # bench_realtime.py's summary as it printed it in a short run (--quick, beside a test
    # run on the same 2 cores): the parser must keep up with the script.
    printed = '\n'.join([
        'real time at 1 kHz, 1 repeats of: cyclictest 10 s, the Python deadline loop, a bare '
        'rclpy timer, the graph separate and composed with a recorder (10 s each; scenario '
        'random_d, controller passive); loop core 1',
        'summary (lateness in ms; late_1ms = periods served more than 1 ms after their '
        'deadline; the graph: its own missed steps):',
        '  cyclictest #1: periods=9997 late_1ms=1 p50_ms=0.0150 p99_ms=0.0310 max_ms=3.5340',
        '  deadline loop #1: periods=10000 late_1ms=5 p50_ms=0.0193 p99_ms=0.0319 '
        'max_ms=2.6853',
        '  bare timer #1: periods=10000 late_1ms=8 p50_ms=0.2226 p99_ms=0.2587 max_ms=2.6377',
        '  graph separate #1: periods=10000 late_1ms=72 p50_ms=0.0175 p99_ms=0.3533 '
        'max_ms=33.4734 controller_misses=214 plant_held=80 recorder=INCOMPLETE',
        '  graph composed #1: periods=10000 late_1ms=72 p50_ms=0.0189 p99_ms=0.5786 '
        'max_ms=12.9222 controller_misses=114 plant_held=85 recorder=complete',
        '  ratio graph separate / cyclictest #1: late_1ms=72.00 p99=11.40',
        '  ratio graph composed / cyclictest #1: late_1ms=72.00 p99=18.66',
        '  target (issue 26): the graph at most 2x cyclictest in late_1ms and in p99, the '
        'recorder complete, the controller misses counted apart',
    ])
    summary = run_all.summarize_realtime(printed)
    table = '\n'.join(summary.table)
    assert '| cyclictest | 1 | 9997 | 1 | 0.0150 / 0.0310 / 3.5340 | - | - | - | - |' in table
    assert ('| graph composed | 1 | 10000 | 72 | 0.0189 / 0.5786 / 12.9222 | 114 | 85 | '
            'complete | 72.00 / 18.66 |') in table
    assert '| bare timer | 1 | 10000 | 8 |' in table and 'not parsed' not in table
    headline = {name: (value, note) for name, value, note in summary.headline}
    assert headline['real time, separate processes, with a recorder: steps later than 1 ms, '
                    'p99 lateness (repeat 1)'] == (
        '72 late; p99 0.3533 ms; recorder INCOMPLETE',
        'over cyclictest of the same repeat: late 72.00x, p99 11.40x')
    assert len(headline) == 2
    assert summary.notes[0].startswith('Setting: 1 repeats of: cyclictest 10 s')
    assert any(note.startswith('Target (issue 26)') for note in summary.notes)


def test_the_long_score_summary_reads_every_figure_bench_score_long_prints(run_all):
    # bench_score_long.py's output as it printed it (--copies 5 60, beside a benchmark).
    printed = '\n'.join([
        'source: recorded, 60 s',
        '| 5 x 60 s | 300001 | 62.6 | 2.95 | 106.9 | 0  |',
        '| 60 x 60 s | 3600001 | 752.4 | 16.33 | 197.4 | 0  |',
        '| bag | states | size (MB) | score (s) | score peak RSS (MB) | status |',
        '|---|---:|---:|---:|---:|---|',
        '| 5 x 60 s | 300001 | 62.6 | 2.95 | 106.9 | 0  |',
        '| 60 x 60 s | 3600001 | 752.4 | 16.33 | 197.4 | 0  |',
        'summary: 60 x 60 s: score 16.33 s, peak RSS 197.4 MB, status 0; 5 x: 2.95 s, peak '
        "RSS 106.9 MB; time ratio 0.46 of 12 x the 5 x bag's",
    ])
    summary = run_all.summarize_score_long(printed)
    table = '\n'.join(summary.table)
    assert table.count('| 60 x 60 s | 3600001 | 752.4 | 16.33 | 197.4 | 0 |') == 1
    assert len(summary.table) == 4
    assert 'not parsed' not in table
    assert summary.headline == [(
        'score of a 60 min bag: peak RSS (MB)', '197.4',
        "16.33 s, 0.46 of 12 x the 5-min bag's 2.95 s (peak 106.9 MB); exit status 0")]


def test_the_model_seam_summary_reads_the_lockstep_graph_on_the_wall_clock(run_all):
    # bench_model_seam.py's final table as it prints it (made-up rates).
    printed = '\n'.join([
        'old: a60f443^ = a60f443dd805 (batch: the plant once)',
        'measurement                                       old /s      new /s  new / old',
        'scalar steps/s (wall)                               60000       50000      83.3%',
        'batch N=4096 member-steps/s (wall)               2000000     1900000      95.0%',
        'lockstep graph steps/s (wall)                        2100        2050      97.6%',
        'scalar steps/s (CPU)                                61000       51000      83.6%',
        'batch N=4096 member-steps/s (CPU)                2010000     1950000      97.0%',
        'targets: scalar >= 80 %, batch >= 100 %, lockstep >= 95 % of the old revision',
    ])
    summary = run_all.summarize_model_seam(printed)
    assert [h[:2] for h in summary.headline] == [
        ('model seam: lockstep graph steps/s, this tree (wall time)', '2050'),
        ('model seam: scalar steps/s, this tree (CPU time)', '51000'),
        ('model seam: batch N=4096 member-steps/s, this tree (CPU time)', '1950000')]
    assert summary.headline[0][2] == '97.6 % of the old revision (2100/s)'
    assert len(summary.table) == 2 + 5 and 'not parsed' not in '\n'.join(summary.table)


def test_the_soak_summary_reads_every_figure_bench_soak_prints(run_all):
    # The soak's own report of made-up runs (an hour of lockstep, 30 minutes in real
    # time, a study), read back as run_all reads it.
    spec = importlib.util.spec_from_file_location('bench_soak',
                                                  REPO / 'benchmarks' / 'bench_soak.py')
    bench_soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_soak)
    mb = bench_soak.MB

    def graph(mode, duration, plant_growth, per_minute, recorder):
        names = ('supervisor', 'recorder', 'road', 'plant', 'controller')
        return {'mode': mode, 'duration': duration, 'ok': True, 'wall': 1.0,
                'samples': {'10 %': {n: 80 * mb for n in names},
                            '100 %': {n: (80 + (plant_growth if n == 'plant' else 1)) * mb
                                      for n in names}},
                'bag_bytes': 700 * mb, 'bag_mb_per_min': 12.3,
                'finished': {'missed': '12', 'late': '30', 'controller_misses': '7'},
                'per_minute': per_minute, 'recorder': recorder}

    graphs = [graph('realtime', 1800.0, 4.5, (0.4, 0.6, 600.0), True),
              graph('lockstep', 3600.0, 2.5, None, True)]
    scores = [{'seconds': 9.5, 'peak_rss_mb': 150.0, 'status': 0},
              {'seconds': 16.25, 'peak_rss_mb': 197.5, 'status': 0}]
    study = {'runs': 20160, 'tasks': 420, 'seconds': 600.0,
             'rss': {'10 %': 100 * mb, '100 %': 103 * mb}}
    summary = run_all.summarize_soak(bench_soak.report(graphs, scores, study))
    table = '\n'.join(summary.table)
    assert '| realtime 1800 s | plant | 80.0 | 84.5 | +4.5 |' in table
    assert '0.40 / 0.60 (10 min)' in table and 'not parsed' not in table
    assert summary.headline == [
        ('soak: largest RSS growth, 10 % to 100 % of a run (MB)', '+4.5',
         'realtime plant; target within 20 MB; 60 min lockstep bag: score 16.25 s, peak '
         '197.5 MB; study of 20160 runs (600 s)'),
        ('soak: real-time missed steps per minute, first / last window', '0.40 / 0.60',
         '30 min run, windows of 10 min; recorder complete: True')]
    # The real-time half alone (make soak-realtime): one row, its growth among its own.
    alone = run_all.summarize_soak_realtime(bench_soak.report(graphs[:1], scores[:1], None))
    assert alone.headline == [
        ('soak, real time alone: missed steps per minute, first / last window', '0.40 / 0.60',
         '30 min run, windows of 10 min; recorder complete: True; largest RSS growth +4.5 MB '
         '(realtime plant)')]


def test_the_docs_point_at_nothing_outside_the_repository():
    for path in [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]:
        text = path.read_text()
        assert '../shared' not in text, path.name
        assert not re.search(r'\bSPEC section\b', text), path.name


def test_every_link_of_the_readme_is_a_file_of_the_repository():
    readme = (REPO / 'README.md').read_text()
    links = re.findall(r'\]\(([^)#\s]+)(?:#[^)]*)?\)', readme)
    assert 'docs/controller-contract.md' in links and 'docs/img/node_graph.svg' in links
    missing = [link for link in links if not link.startswith(('http://', 'https://'))
               and not (REPO / link).is_file()]
    assert not missing, missing
    assert len(readme.splitlines()) < 150, 'README.md: a front page, read in five minutes'


@pytest.mark.parametrize('page, heading', [('README.md', '## What the experiment found'),
                                           ('docs/experiment.md', '## In short')])
def test_the_summaries_of_the_experiment_quote_the_committed_report(page, heading):
    # Every figure of the summary is one the report prints (as printed, not rounded again).
    report = (REPO / 'docs' / 'experiment' / 'report.md').read_text()
    text = (REPO / page).read_text()
    assert heading in text
    summary = text.split(heading, 1)[1].split('\n## ', 1)[0]
    figures = re.findall(r'(?<![\w.])\d+(?:\.\d+)?', summary)
    assert len(figures) > 10
    assert [figure for figure in figures if figure not in report] == []


def test_the_contracts_once_per_sample_example_steps_once_per_stamp():
    from types import SimpleNamespace

    page = (REPO / 'docs' / 'controller-contract.md').read_text()
    section = page.split('## Step once per sample', 1)[1]
    code = section.split('```python\n', 1)[1].split('```', 1)[0]
    scope = {}
    exec(compile(code, 'controller-contract.md', 'exec'), scope)
    steps, published = [], []

    def law(t, dt, values):
        steps.append((t, dt))
        return -2000.0 * values['body_velocity']

    node = scope['OncePerSample'](law, lambda force, stamp: published.append(
        (force, stamp.nanosec)))

    def state(ns, velocity):
        stamp = SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9)
        return SimpleNamespace(header=SimpleNamespace(stamp=stamp),
                               name=['body_position', 'body_velocity'],
                               position=[0.0, velocity])

    for ns, velocity in ((0, 0.1), (0, 0.5), (0, 0.7), (1_000_000, 0.2)):
        node.on_state(state(ns, velocity))
    assert steps == [(0.0, 0.001), (0.001, 0.001)]          # sample 0 stepped once
    assert published == [(-200.0, 0), (-200.0, 0), (-200.0, 0), (-400.0, 1_000_000)]
