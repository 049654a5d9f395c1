"""The report writer on in-process runs: files, valid PNGs, tables consistent with the scores."""

import dataclasses
import math
import struct

import numpy as np
import pytest
from suspension_sim.evaluation import paper
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report import format_score, write_report
from suspension_sim.evaluation.report.figures import spider_radius
from suspension_sim.evaluation.scores import full_score_result, performance_gains
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
#: Every road figure the writer knows; with only bump runs all but the bump ones are skipped.
ROAD_FIGURES = ('fig_bump_time.png', 'fig_bump_plus25_time.png', 'fig_sine_time.png',
                'fig_random_time.png', 'fig_sine_fft.png', 'fig_random_fft.png')


def report_run(scenario, controller, mass='nominal'):
    """Return an in-process run, scored with the project's own functions, its schedule named."""
    plant = load_plant()
    record = run(scenario, controller, plant=plant, mass=mass)
    record.scores = full_score_result(record, plant)
    record.meta['full_run_scores'] = full_score_result(record, plant, None)
    record.meta['mass_schedule'] = mass
    return record


@pytest.fixture(scope='module')
def bump_runs():
    # 1.5 s instead of 3 s: the scoring window is 0..1 s and the figure spans 0..1.5 s.
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.5)
    runs = [report_run(scenario, c) for c in ('passive', 'tdc', 'tdannc')]
    for r in runs[1:]:
        r.meta['performance_gains'] = performance_gains(r.scores, runs[0].scores)
    runs.append(report_run(scenario, 'tdannc', 'heavy'))
    return runs


@pytest.fixture(scope='module')
def written(bump_runs, tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    result = write_report(out, bump_runs, title='Test report',
                          notes=['A note on why TDC differs.'],
                          meta={'date': '2026-01-02', 'machine': 'ci', 'command': 'make run',
                                'wall_time': 12.5, 'git_revision': 'deadbeef'})
    return out, result


def section(markdown, heading):
    """Return the text of one ``## heading`` section."""
    start = markdown.index(f'## {heading}\n')
    end = markdown.find('\n## ', start + 1)
    return markdown[start:end if end >= 0 else None]


def table_cell(text, row_label, header, occurrence=0):
    """Return a cell of the ``occurrence``-th Markdown table in ``text`` with ``header``."""
    tables = [block for block in text.split('\n\n') if block.startswith('| ')]
    tables = [t for t in tables if header in t.splitlines()[0]]
    lines = tables[occurrence].splitlines()
    headers = [h.strip() for h in lines[0].strip('|').split(' | ')]
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip('|').split(' | ')]
        if cells[0] == row_label:
            return cells[headers.index(header)]
    raise AssertionError(f'no row {row_label!r} in the table with {header!r}')


def png_size(path):
    """(width, height) from the IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f'{path.name} is not a PNG'
    assert data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def test_files_written(written):
    out, result = written
    assert (out / 'report.md').is_file() and (out / 'report.html').is_file()
    assert result['markdown'] == str(out / 'report.md')
    assert result['html'] == str(out / 'report.html')
    names = sorted(p.rsplit('/', 1)[-1] for p in result['figures'])
    assert names == ['fig_bump_actuator.png', 'fig_bump_time.png', 'fig_gains_bump.png',
                     'fig_mass_study.png']
    assert sorted(p.name for p in out.glob('*.png')) == names


def test_pngs_valid(written):
    out, result = written
    for path in map(type(out), result['figures']):
        width, height = png_size(path)
        assert 400 < width < 2000 and 300 < height < 2000, (path.name, width, height)
        assert path.stat().st_size > 20_000, path.name


def test_tables_match_scores(written, bump_runs):
    out, _ = written
    markdown = (out / 'report.md').read_text()
    bump = section(markdown, 'Bump road (eq. 42)')
    for r in bump_runs[:3]:
        label = {'passive': 'Passive', 'tdc': 'TDC', 'tdannc': 'TDANNC'}[r.controller]
        cell = table_cell(bump, label, 'acc_rms (m/s^2)')
        assert cell == format_score('acc_rms', r.scores['acc_rms'])
        assert cell == f'{r.scores["acc_rms"]:.3f}'
        assert table_cell(bump, label, 'defl_max (m)') == f'{r.scores["defl_max"]:.5f}'
    mass = section(markdown, 'Sprung-mass study')
    heavy = bump_runs[3]
    assert '| bump | TDANNC | heavy | 154.30 |' in mass
    assert format_score('acc_rms', heavy.scores['acc_rms']) in mass


def test_verdicts_state_costs_with_the_numbers(written, bump_runs):
    bump = section((written[0] / 'report.md').read_text(), 'Bump road (eq. 42)')
    passive, tdannc = bump_runs[0].scores, bump_runs[2].scores
    line = next(line for line in bump.splitlines() if line.startswith('- **TDANNC**'))
    # TDANNC's cost in tire load on the bump is stated, with both numbers.
    worse = line[line.index('**Worse**'):]
    assert (f'rms dynamic tire load {100 * (tdannc["fdyn_rms"] / passive["fdyn_rms"] - 1):+.0f} '
            f'% ({tdannc["fdyn_rms"]:.1f} N against {passive["fdyn_rms"]:.1f} N)') in worse
    assert 'peak suspension travel' in worse
    assert table_cell(bump, 'rms dynamic tire load', 'worst') == 'TDANNC'
    assert table_cell(bump, 'Passive', 'saturated_steps (-)') == '0'
    assert table_cell(bump, 'TDANNC', 'force_rms (N)') == f'{tdannc["force_rms"]:.1f}'
    full = bump_runs[2].meta['full_run_scores']
    assert f'| {full["fdyn_rms"]:.1f} |' in bump and 'Over the full run (0-1.5 s)' in bump


def test_each_run_is_judged_against_the_bound_of_its_own_mass(written, bump_runs):
    markdown = (written[0] / 'report.md').read_text()
    heavy = bump_runs[3].scores
    assert heavy['static_wheel_load'] == pytest.approx((154.3 + 23.92) * 9.81)
    mass = section(markdown, 'Sprung-mass study')
    assert f'{heavy["static_wheel_load"]:.1f} N (m_c 154.30 kg)' in mass
    bump = section(markdown, 'Bump road (eq. 42)')
    assert table_cell(bump, 'Passive', 'tire-load bound') == '1160.5 N (m_c 94.38 kg)'


def test_spider_axes_are_normalised_each_to_its_largest_change():
    gains = np.array([[0.5, -9.0, math.nan], [-1.0, 0.9, 0.0]])
    radii, factors = spider_radius(gains)
    # Axis 0: factors 2 (better) and 2 (worse): the ends of the axis.
    assert radii[:, 0] == pytest.approx([1.0, 0.0]) and factors[0] == pytest.approx(2.0)
    # Axis 1: 10 times worse and 10 times better.
    assert radii[:, 1] == pytest.approx([0.0, 1.0]) and factors[1] == pytest.approx(10.0)
    # No change anywhere: passive's ring, factor 1; a missing gain stays missing.
    assert math.isnan(radii[0, 2]) and radii[1, 2] == 0.5 and factors[2] == 1.0


def test_paper_numbers_beside(written, bump_runs):
    out, _ = written
    bump = section((out / 'report.md').read_text(), 'Bump road (eq. 42)')
    for controller, values in paper.BUMP.items():
        label = {'passive': 'Passive', 'pid': 'PID', 'tdc': 'TDC', 'nnc': 'NNC',
                 'tdannc': 'TDANNC'}[controller]
        row = next(line for line in bump.splitlines()
                   if line.startswith(f'| {label} |') and str(values['fdyn_max']) in line)
        for value in values.values():
            assert str(value) in row
    passive = bump_runs[0].scores
    difference = passive['acc_max'] - paper.BUMP['passive']['acc_max']
    cell = table_cell(bump, 'Passive', 'difference', occurrence=0)
    assert cell.startswith(f'{difference:+.3f} (')
    assert '83.42 %' in bump and '38.85 %' in bump


def test_html_same_content(written, bump_runs):
    out, result = written
    page = (out / 'report.html').read_text()
    assert page.startswith('<!DOCTYPE html>') and '</html>' in page
    for path in result['figures']:
        assert f'src="{path.rsplit("/", 1)[-1]}"' in page
    for r in bump_runs:
        assert f'>{format_score("acc_rms", r.scores["acc_rms"])}<' in page
    assert '<code>make run</code>' in page and 'deadbeef' in page
    assert page.count('<table>') == (out / 'report.md').read_text().count('\n|---')


def test_skipped_and_meta(written):
    out, result = written
    markdown = (out / 'report.md').read_text()
    for name in ROAD_FIGURES[1:] + ('fig_gains_sine.png', 'fig_gains_random_d.png'):
        assert name in result['skipped']
        assert f'`{name}`: skipped' in markdown
    assert not (out / 'fig_sine_time.png').exists()
    assert '| wall time | 12.5 s |' in markdown and '| git revision | deadbeef |' in markdown
    assert 'A note on why TDC differs.' in section(markdown, 'Notes')
    assert 'ok (margin ' in section(markdown, 'Bump road (eq. 42)')


def synthetic(scenario, controller, gains, **scores):
    """Return a short made-up run: only the report's handling is under test."""
    t = np.arange(0, 2.0, 0.001)
    acc = np.sin(2 * math.pi * 1.5 * t)
    channels = {'body_acceleration': acc, 'deflection': 0.01 * acc, 'tire_load': 100 * acc,
                'road_height': np.zeros_like(t), 'sprung_mass': np.full_like(t, 94.38)}
    base = {'acc_max': 1.0, 'acc_min': -1.0, 'acc_rms': 0.707, 'defl_max': 0.01,
            'defl_std': 0.007, 'fdyn_max': 100.0, 'fdyn_rms': 70.7, 'travel_ok': True,
            'travel_limit': 0.05, 'travel_margin': 0.04, 'tire_load_ok': True,
            'static_wheel_load': 1160.5, 'tire_load_margin': 1089.8}
    return RunRecord(scenario, controller, '94.38 kg', t, channels, (0.0, 2.0),
                     scores={**base, **scores},
                     meta={'mass_schedule': 'nominal', 'performance_gains': gains})


def test_violations_clipped_gains_and_plus25(tmp_path):
    gains = {'acc_max': 0.2, 'acc_min': math.nan, 'acc_rms': -3.0, 'defl_max': -1.5,
             'defl_std': 0.1, 'fdyn_max': 0.0, 'fdyn_rms': -0.2}
    runs = [synthetic('random_d', 'passive', None),
            synthetic('random_d', 'tdannc', gains, acc_rms=0.5, travel_ok=False,
                      travel_margin=-0.01),
            synthetic('bump_plus25', 'passive', None),
            synthetic('bump_plus25', 'tdc', dict(gains))]
    result = write_report(tmp_path, runs)
    names = {p.rsplit('/', 1)[-1] for p in result['figures']}
    assert {'fig_random_time.png', 'fig_random_fft.png', 'fig_gains_random_d.png',
            'fig_bump_plus25_time.png', 'fig_gains_bump_plus25.png'} <= names
    assert result['skipped']['fig_mass_study.png']
    markdown = (tmp_path / 'report.md').read_text()
    random = section(markdown, 'Random road, ISO 8608 class D (eq. 44)')
    assert 'VIOLATED (margin -0.01000 m)' in random
    assert table_cell(random, 'TDANNC', 'acc_rms', 1) == '-300.0 %'
    assert table_cell(random, 'Passive', 'measured') == '29.3 %'  # 1 - 0.5 / 0.707
    assert table_cell(random, 'Passive', 'paper') == '56.51 %'
    plus25 = section(markdown, 'Bump road +25 % (section 4.4)')
    assert table_cell(plus25, 'TDC', 'verdict') == 'differs'
    assert 'No runs at other than nominal sprung mass: skipped.' in markdown
    page = (tmp_path / 'report.html').read_text()
    assert '<td style="text-align:right" class="bad">VIOLATED' in page


def test_run_validation():
    t = np.arange(10) * 0.001
    with pytest.raises(ValueError, match='sprung_mass'):
        RunRecord('bump', 'passive', '94.38 kg', t,
                  {'body_acceleration': t, 'deflection': t, 'tire_load': t, 'road_height': t},
                  (0.0, 0.01))
    with pytest.raises(ValueError, match='shape'):
        RunRecord('bump', 'passive', '94.38 kg', t,
                  {'body_acceleration': t[:5], 'deflection': t, 'tire_load': t,
                   'road_height': t, 'sprung_mass': t}, (0.0, 0.01))
    assert format_score('travel_ok', False) == 'VIOLATED'
    assert format_score('fdyn_max', 789.0074) == '789.0'
    assert format_score('acc_rms', math.nan) == 'n/a'
