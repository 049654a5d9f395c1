"""
``suspension study`` (issue 15): Dask scheduling, resumption and the atlas.

Checked: worker-count independence, a worker killed mid-study, interrupt and resume, and
the atlas written. The studies here are the quick sweep cut to three controllers and short
runs, split into many small tasks so that two workers really share them. Every cluster is a
context manager (closed on exit) and every wait is bounded by the study's timeout.
"""

import csv
from dataclasses import replace
import io
import os
import signal

import pytest
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.app.cli import main
from suspension_sim.app.study import BASE_SCENARIO, embedded_cluster, RESULTS, run_study
from suspension_sim.app.study_config import load_study, parse_study, plan_study, tasks
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.evaluation.study_runs import apply_condition, NOISY_SENSORS, run_task, Task
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import load_sensors
import yaml

TIMEOUT = 120.0


@pytest.fixture(scope='module')
def config():
    return replace(load_study(quick=True), controllers=('passive', 'tdc', 'tdannc'),
                   duration=0.3, batch_size=8, timeout=TIMEOUT)


@pytest.fixture(scope='module')
def scheduler():
    """One two-worker cluster shared by the tests that need two workers (startup is slow)."""
    with embedded_cluster(2) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope='module')
def reference(config, tmp_path_factory):
    out = tmp_path_factory.mktemp('one_worker')
    written = run_study(config, out, workers=1, show_progress=False, report=False)
    assert written['computed'] == written['runs'] == len(plan_study(config))
    return (out / RESULTS).read_text()


def test_two_workers_give_the_same_results(config, reference, scheduler, tmp_path):
    run_study(config, tmp_path, scheduler, show_progress=False, report=False)
    assert (tmp_path / RESULTS).read_text() == reference


def test_results_do_not_depend_on_the_batching(config, reference, scheduler, tmp_path):
    # Other batch sizes cut the runs into other tasks (equal batches, largest first).
    for size in (5, 48):
        out = tmp_path / str(size)
        run_study(replace(config, batch_size=size), out, scheduler, show_progress=False,
                  report=False)
        assert (out / RESULTS).read_text() == reference, size


def test_tasks_are_equal_batches_of_one_controller_largest_first(config):
    runs = plan_study(config)
    batches = tasks(replace(config, batch_size=7), runs)
    assert sorted(r.index for b in batches for r in b) == [r.index for r in runs]
    assert all(len({r.controller for r in b}) == 1 and len(b) <= 7 for b in batches)
    assert [len(b) for b in batches] == sorted((len(b) for b in batches), reverse=True)
    for name in config.controllers:
        sizes = [len(b) for b in batches if b[0].controller == name]
        assert max(sizes) - min(sizes) <= 1


def test_a_killed_worker_loses_nothing(config, reference, scheduler, tmp_path):
    killed = []

    def kill_one(done, client):
        if done == 1 and not killed:
            pids = client.run(os.getpid)            # {worker address: pid}
            pid = sorted(pids.values())[0]
            os.kill(pid, signal.SIGKILL)            # its nanny restarts it
            killed.append(pid)

    run_study(config, tmp_path, scheduler, show_progress=False, report=False,
              on_task=kill_one)
    assert killed
    assert (tmp_path / RESULTS).read_text() == reference


def test_interrupted_study_resumes_from_what_it_wrote(config, reference, scheduler,
                                                      tmp_path):
    def interrupt(done, client):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(config, tmp_path, scheduler, show_progress=False, report=False,
                  on_task=interrupt)
    text = (tmp_path / RESULTS).read_text()
    written_rows = text.count('\n') - 1
    assert 0 < written_rows < len(plan_study(config))
    # A line torn by a crash is dropped and its run computed again.
    (tmp_path / RESULTS).write_text(text + '999,0,0,tdc,0.8')
    resumed = run_study(config, tmp_path, scheduler, show_progress=False, report=False)
    assert resumed['computed'] < resumed['runs']
    assert (tmp_path / RESULTS).read_text() == reference
    again = run_study(config, tmp_path, workers=1, show_progress=False)
    assert again['computed'] == 0  # nothing left to run: only the report is written
    assert {'study.md', 'study_degradation.png', 'study_win_map.png'} <= {
        p.name for p in tmp_path.iterdir()}


def test_another_study_in_the_folder_is_refused(config, scheduler, tmp_path):
    run_study(replace(config, controllers=('passive',)), tmp_path, scheduler,
              show_progress=False, report=False)
    with pytest.raises(ConfigError, match='holds another study'):
        run_study(config, tmp_path, scheduler, show_progress=False, report=False)


def test_a_gains_file_changes_only_its_controllers_and_is_part_of_the_fingerprint(
        config, reference, scheduler, tmp_path):
    gains = tmp_path / 'gains.yaml'
    gains.write_text(yaml.safe_dump({'tdc': {'lp': 50.0, 'ld': 10.0}}))
    out = tmp_path / 'tuned'
    run_study(config, out, scheduler, show_progress=False, report=False, gains_file=gains)
    before = list(csv.DictReader(io.StringIO(reference)))
    after = list(csv.DictReader(io.StringIO((out / RESULTS).read_text())))
    assert len(before) == len(after)
    for old, new in zip(before, after):
        assert (old == new) == (old['controller'] != 'tdc'), old['controller']
    with pytest.raises(ConfigError, match='holds another study'):
        run_study(config, out, scheduler, show_progress=False, report=False)


def test_quick_study_from_the_command_line(tmp_path, capsys):
    assert main(['study', '--quick', '--out', str(tmp_path)]) == 0
    text = (tmp_path / 'study.md').read_text()
    assert 'Which controller wins where' in text and 'TDANNC - TDC' in text
    rows = (tmp_path / RESULTS).read_text().splitlines()
    assert len(rows) == 1 + len(plan_study(load_study(quick=True)))


def test_bad_study_settings_are_refused(tmp_path, capsys):
    data = yaml.safe_load(open(load_study().source))
    data['axes']['tire_pressure'] = [1.0, 2.0]
    with pytest.raises(ConfigError, match='axes.tire_pressure: unknown axis'):
        parse_study(Fields(data, 'study.yaml'))
    data['axes'].pop('tire_pressure')
    bad = [('axes', 'sensor_noise', [0.0, -0.5], r'sensor_noise must lie in \[0, 100\]'),
           ('axes', 'actuator_bandwidth', [0.0, 2.0e4], r'must lie in \[0, 10000\]'),
           ('axes', 'actuator_delay', [0, 2.5], r'\(samples\): expected an integer'),
           ('nominal', 'actuator_delay', -1, r'\(samples\): must be at least 0'),
           ('nominal', 'sensor_noise', True, 'must be numbers'),
           ('nominal', 'mass_estimate_ratio', 2.5, '')]
    for section, axis, value, problem in bad:
        changed = dict(data, **{section: dict(data[section], **{axis: value})})
        with pytest.raises(ConfigError, match=f'study.yaml: {section}.{axis}: .*{problem}'):
            parse_study(Fields(changed, 'study.yaml'))
    assert main(['study', '--quick', '--workers', '0', '--out', str(tmp_path)]) == 2
    assert '--workers 0' in capsys.readouterr().err


def test_runs_on_the_sensor_and_actuator_axes_equal_simulate():
    # A task of runs off the nominal point on the new axes: each row's scores are those of
    # simulate with the member's sensors, loop and plant, and those are what the axes say.
    config = replace(load_study(quick=True), duration=0.3)
    wanted = [{'sensor_noise': 1.0}, {'actuator_bandwidth': 20.0}, {'actuator_delay': 5}]
    runs = [run for run in plan_study(config) if run.controller == 'tdc' and run.replicate == 1
            and any(dict(run.settings) == dict(config.nominal, **w) for w in wanted)]
    assert len(runs) == 3
    task = Task('tdc', tuple(runs), load_scenario(BASE_SCENARIO), load_plant(),
                config.duration, config.seed, load_sensors(NOISY_SENSORS))
    rows = run_task(task)
    scenario = replace(task.scenario, duration=task.duration, score_start=0.0,
                       score_end=task.duration)
    realistic = load_sensors('realistic')
    for run, row in zip(runs, rows):
        settings = dict(run.settings)
        member, _, road_seed = apply_condition(task, settings, run.replicate)
        assert member.plant.actuator_bandwidth == settings['actuator_bandwidth']
        assert member.plant.actuator_delay == settings['actuator_delay']
        noisy = settings['sensor_noise'] > 0.0
        assert member.sensors.ideal != noisy
        assert member.loop.mode('tdc') == ('estimated' if noisy else 'ideal')
        if noisy:
            assert member.sensors.seed == road_seed
            assert member.sensors.body_acceleration == realistic.body_acceleration
        ref = score_result(simulate(replace(scenario, road=member.road), 'tdc', member.gains,
                                    plant=member.plant, mass=member.mass,
                                    sensors=member.sensors, loop=member.loop))
        assert row['acc_rms'] == pytest.approx(ref['acc_rms'], rel=1e-9)
        assert row['fdyn_max'] == pytest.approx(ref['fdyn_max'], rel=1e-9)
