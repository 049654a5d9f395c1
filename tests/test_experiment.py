"""``suspension experiment --quick``: runs, bags, scores, report and figures, all consistent."""

import json
import subprocess
import sys

import pytest
from suspension_sim.app.experiment import plan
from suspension_sim.evaluation.bag_scores import score_bags
from suspension_sim.evaluation.report import format_score

# The quick experiment is 14 graph runs: minutes on a loaded 2-core machine.
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(900)]


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('experiment')
    proc = subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', 'experiment', '--quick',
                           '--out', str(out)], capture_output=True, text=True, timeout=840)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return out, proc


def test_every_planned_run_has_a_bag_and_a_progress_line(quick):
    out, proc = quick
    runs = plan(quick=True)
    bags = sorted(p.name for p in (out / 'bags').iterdir() if p.is_dir())
    assert bags == sorted(r.label for r in runs)
    for i, run in enumerate(runs, 1):
        assert f'[{i:2d}/{len(runs)}] {run.label}' in proc.stderr


def test_report_and_figures_exist(quick):
    out, _ = quick
    report = (out / 'report.md').read_text()
    html = (out / 'report.html').read_text()
    figures = sorted(out.glob('fig_*.png'))
    assert figures, 'no figures'
    for figure in figures:
        data = figure.read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000
        assert figure.name in report and figure.name in html
    assert 'paper' in report.lower()
    # The report says which revision made it, and judges the heavy runs by their own bound.
    assert '| git revision | ' in report and '| git revision | unknown |' not in report
    assert 'N (m_c 154.30 kg)' in report


def test_scores_are_those_of_the_bags(quick):
    out, _ = quick
    saved = {run['label']: run for run in json.loads((out / 'scores.json').read_text())}
    rescored = score_bags(sorted(str(p) for p in (out / 'bags').iterdir() if p.is_dir()))
    assert len(rescored) == len(saved)
    report = (out / 'report.md').read_text()
    for run in rescored:
        label = run.path.name
        for name, value in run.scores.items():
            if isinstance(value, float):
                assert saved[label]['scores'][name] == pytest.approx(value, rel=1e-12, abs=1e-15)
        assert f'| {format_score("acc_rms", run.scores["acc_rms"])} |' in report
    # The graph runs reproduce the in-process reference.
    for label, run in saved.items():
        assert run['reference_deviation'] < 1e-9, label
