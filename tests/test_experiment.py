"""``suspension experiment --quick``: runs, bags, scores, report and figures, all consistent."""

import json
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from suspension_control.registry import gains_over_printed
from suspension_msgs_py import bag, topics
from suspension_sim.app import experiment
from suspension_sim.app.experiment import _recorded, _score_all, lost_states, plan, PlannedRun
from suspension_sim.app.experiment_stages import experiment_laws
from suspension_sim.app.half_car_stage import QUICK_PLAN
from suspension_sim.app.study import read_rows, RESULTS
from suspension_sim.app.study_config import AXES, load_study, plan_study
from suspension_sim.app.study_report import win_map, with_comfort
from suspension_sim.app.tune_config import load_tune
from suspension_sim.evaluation.bag_scores import score_bags
from suspension_sim.evaluation.criteria import load_criteria, run_scores
from suspension_sim.evaluation.report import format_score
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.evaluation.study_runs import columns
from suspension_sim.params import load_plant
import yaml

# The quick experiment is 14 graph runs, a short tune and a short atlas: minutes on a loaded
# 2-core machine.
pytestmark = [pytest.mark.e2e, pytest.mark.timeout(1200)]
BAGS = Path(__file__).resolve().parent.parent / 'bags'


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp('experiment')
    proc = subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', 'experiment', '--quick',
                           '--out', str(out)], capture_output=True, text=True, timeout=1140)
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


def test_report_sets_the_tuned_gains_beside_the_printed_ones(quick):
    out, _ = quick
    report = (out / 'report.md').read_text()
    heading = 'Tuned gains, on the tuning roads and on roads the tuner never saw'
    assert f'## {heading}' in report and heading in (out / 'report.html').read_text()
    gains = yaml.safe_load((out / 'tuned' / 'gains.yaml').read_text())
    assert set(gains) >= set(experiment_laws(quick=True)) - {'passive'}
    # One held-out comparison recomputed in-process from the gains file the tune wrote:
    # the whole run on the testbed plant, Wk comfort over passive.
    criteria = load_criteria()
    plant = criteria.plant(load_plant())
    road = load_tune(quick=True).held_out[0]

    def comfort(controller, chosen=None):
        return run_scores(simulate(road, controller, chosen, plant=plant), plant,
                          criteria)['acc_wk_rms']

    passive = comfort('passive')
    printed, tuned = comfort('skyhook') / passive, comfort('skyhook', gains['skyhook']) / passive
    row = next(line for line in report.splitlines() if line.startswith(f'| {road.name} |'))
    assert f'| {printed:.3f} ' in row or f'-> {printed:.3f} ' in row
    assert f'-> {tuned:.3f} ' in row
    for figure in ('convergence.png', 'pareto.png'):
        assert (out / 'tuned' / figure).read_bytes()[:4] == b'\x89PNG'
        assert f'(tuned/{figure})' in report


def test_report_has_the_atlas_of_its_own_results(quick):
    out, _ = quick
    report = (out / 'report.md').read_text()
    assert '## Robustness atlas' in report
    config = load_study(quick=True)
    rows = read_rows(out / 'atlas' / RESULTS, columns(list(AXES)))
    assert sorted(rows) == list(range(len(plan_study(config))))
    winners = win_map(with_comfort([rows[i] for i in sorted(rows)]), config)
    for value, line in zip(config.map_values[1], winners):
        assert f'| {value} | ' + ' | '.join(line) + ' |' in report
    for figure in ('study_degradation.png', 'study_win_map.png'):
        assert (out / 'atlas' / figure).is_file() and f'(atlas/{figure})' in report


def test_report_has_the_half_car_section_in_its_testbed_part(quick):
    out, _ = quick
    report = (out / 'report.md').read_text()
    testbed = report.index("## Part 2: the testbed's verdict")
    assert report.index('## The half car: heave and pitch') > testbed
    saved = json.loads((out / 'half_car' / 'scores.json').read_text())
    assert saved['laws'] == list(QUICK_PLAN.laws) and saved['seeds'] == list(QUICK_PLAN.seeds)
    for figure in ('bump_acceleration.png', 'bump_travel.png'):
        assert (out / 'half_car' / figure).read_bytes()[:4] == b'\x89PNG'
        assert f'(half_car/{figure})' in report
    assert (out / 'half_car' / 'half_car.md').is_file()


def test_report_has_the_semi_active_section_with_the_tuned_gains(quick):
    # Each law with the gains the rest of Part 2 uses (the tuned ones), on the three cars.
    out, _ = quick
    report = (out / 'report.md').read_text()
    assert report.index('## Semi-active dampers: what each law loses') > \
        report.index("## Part 2: the testbed's verdict")
    saved = json.loads((out / 'semi_active' / 'semi_active.json').read_text())
    assert saved['laws'] == experiment_laws(quick=True) and saved['roads'] == ['bump']
    tuned = gains_over_printed(out / 'tuned' / 'gains.yaml')
    assert saved['gains'] == json.loads(json.dumps(tuned))
    assert (out / 'semi_active' / 'semi_active.md').read_text().strip() in report


def copy_without_states(source, path, start_ns, end_ns):
    """Copy a bag, leaving out the states stamped in [start_ns, end_ns): a recorder's gap."""
    reader = bag.BagReader(source)
    with bag.BagWriter(path) as writer:
        for name, type_name in reader.topics().items():
            writer.add_topic(name, type_name)
        for message in reader.messages():
            if message.topic == topics.absolute(topics.STATE) \
                    and start_ns <= message.publish_time_ns < end_ns:
                continue
            writer.write(message.topic, message.data, message.log_time_ns,
                         message.publish_time_ns)


def test_a_bag_with_lost_states_is_not_scored_and_says_so(tmp_path, capsys):
    # A recorder starved on a busy machine lost states inside the window: the scores of
    # such a bag are not computed over a broken timeline, and the run is named as failed.
    bags = tmp_path / 'bags'
    bags.mkdir()
    shutil.copytree(BAGS / 'bump_passive', bags / 'bump_passive')
    copy_without_states(BAGS / 'bump_tdannc', bags / 'bump_tdannc', 500_000_000, 700_000_000)
    runs = [PlannedRun('bump', 'passive'), PlannedRun('bump', 'tdannc')]
    failed: list[str] = []
    report_runs, saved, _ = _score_all(runs, bags, failed, {})
    assert [run.controller for run in report_runs] == ['passive']
    assert [entry['label'] for entry in saved] == ['bump_passive']
    assert len(failed) == 1 and failed[0].startswith('bump_tdannc (not scored: ')
    assert 'missing between others' in failed[0] and 'not scored' in capsys.readouterr().err


def test_lost_states_counts_what_the_bag_lacks_of_the_plants_steps(tmp_path):
    class Finished:
        finished = {'steps': 3000}
    copy_without_states(BAGS / 'bump_tdannc', tmp_path / 'gap', 500_000_000, 700_000_000)
    assert lost_states(Finished(), _recorded(BAGS / 'bump_tdannc')) == 0
    assert lost_states(Finished(), _recorded(tmp_path / 'gap')) == 200
    assert _recorded(tmp_path / 'nowhere') is None
    assert lost_states(Finished(), None) == 3001


class FakeResult:
    def __init__(self, ok: bool):
        self.ok = ok
        self.finished = {'steps': 3000} if ok else None


@pytest.mark.parametrize('outcomes, runs', [((False, True), 2), ((False, False), 2),
                                            ((True,), 1)])
def test_a_failed_run_is_made_once_more_and_a_second_failure_is_kept(tmp_path, monkeypatch,
                                                                     capsys, outcomes, runs):
    # On a busy machine the graph's monitor can miss the plant's last event: the run is
    # deterministic, so the experiment makes it again once; a run failing twice stays failed.
    made = []

    def fake_run_graph(*args, bag, **kwargs):
        assert not Path(bag).exists(), 'the recorder needs a new bag directory'
        made.append(bag)
        shutil.copytree(BAGS / 'bump_tdannc', bag)
        return FakeResult(outcomes[len(made) - 1])

    monkeypatch.setattr(experiment, 'run_graph', fake_run_graph)
    bag = tmp_path / 'bump_tdannc'
    result, recorded = experiment._run_recorded(PlannedRun('bump', 'tdannc'), bag, '[1/1]',
                                                False, {})
    assert len(made) == runs and result.ok == outcomes[-1]
    assert recorded.samples == 3001
    said = capsys.readouterr().err
    assert ('the run failed; running it again' in said) == (not outcomes[0])


def test_a_run_whose_recorder_lost_states_is_run_again_into_a_fresh_bag(tmp_path, monkeypatch,
                                                                        capsys):
    calls = []

    class Result:
        ok = True
        finished = {'steps': 3000}

    def fake_run_graph(scenario, controller, *, bag, **kwargs):
        assert not Path(bag).exists(), 'the recorder needs a new bag directory'
        if not calls:       # the first attempt: a starved recorder
            copy_without_states(BAGS / 'bump_tdannc', Path(bag), 500_000_000, 700_000_000)
        else:
            shutil.copytree(BAGS / 'bump_tdannc', bag)
        calls.append(bag)
        return Result()

    monkeypatch.setattr(experiment, 'run_graph', fake_run_graph)
    bag_dir = tmp_path / 'bump_tdannc'
    result, recorded = experiment._run_recorded(PlannedRun('bump', 'tdannc'), bag_dir, '[1/1]',
                                                True, {})
    assert result.ok and len(calls) == 2
    assert lost_states(result, recorded) == 0
    assert 'kept 200 states fewer than the plant stepped' in capsys.readouterr().err


def test_a_bag_still_short_after_its_second_run_is_left_to_the_scoring(tmp_path, monkeypatch,
                                                                       capsys):
    # Both attempts lose states: the run is not scored against simulate over a broken
    # timeline here; _score_all names it (test_a_bag_with_lost_states_is_not_scored...).
    class Result:
        ok = True
        finished = {'steps': 3000}
        steps_per_second = 1.0

    def fake_run_graph(scenario, controller, *, bag, **kwargs):
        copy_without_states(BAGS / 'bump_tdannc', Path(bag), 500_000_000, 700_000_000)
        return Result()

    monkeypatch.setattr(experiment, 'run_graph', fake_run_graph)
    deviations, failed = experiment._run_all([PlannedRun('bump', 'tdannc')], tmp_path, {}, True)
    assert deviations == {} and failed == []
    assert 'its bag lacks 200 states' in capsys.readouterr().err
