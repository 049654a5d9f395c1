"""
``suspension study`` (issue 15): Dask scheduling, resumption and the atlas.

Checked: worker-count and batching independence, a worker killed mid-study, interrupt and
resume, the atlas written, the shared gains setting, and that a run's whole-run scores on
the testbed's plant are those of ``simulate``. The studies here are the quick sweep cut to
three controllers (and TDC with TDANNC's gains) and short runs, split into many small tasks
so that two workers really share them. Every cluster is a
context manager (closed on exit) and every wait is bounded by the study's timeout.
"""

import csv
from dataclasses import replace
import io
import os
import signal

import numpy as np
import pytest
from suspension_control.registry import load_gains
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.app.cli import main
from suspension_sim.app.study import (BASE_SCENARIO, embedded_cluster, RESULTS, run_study,
                                      study_gains)
from suspension_sim.app.study_config import load_study, parse_study, plan_study, tasks
from suspension_sim.evaluation import criteria
from suspension_sim.evaluation.simulate import run as simulate
from suspension_sim.evaluation.study_runs import (accel_noise_rms, apply_condition, MICRO_G,
                                                  NOISY_SENSORS, run_task, Task)
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import load_sensors
import yaml

TIMEOUT = 120.0


@pytest.fixture(scope='module')
def config():
    return replace(load_study(quick=True), controllers=('passive', 'tdc', 'tdannc'),
                   shared=('tdc',), duration=0.3, batch_size=8, timeout=TIMEOUT)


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
    assert {'study.md', 'study_degradation.png', 'study_road_holding.png', 'study_win_map.png',
            'study_nn_claim.png', 'study_distributions.png'} <= {
        p.name for p in tmp_path.iterdir()}
    # Figures are named relative to the output folder.
    assert '](study_win_map.png)' in (tmp_path / 'study.md').read_text()


def test_another_study_in_the_folder_is_refused(config, scheduler, tmp_path):
    run_study(replace(config, controllers=('passive',), shared=()), tmp_path, scheduler,
              show_progress=False, report=False)
    with pytest.raises(ConfigError, match='holds another study'):
        run_study(config, tmp_path, scheduler, show_progress=False, report=False)


def test_a_gains_file_changes_only_its_controllers_and_is_part_of_the_fingerprint(
        config, reference, scheduler, tmp_path):
    # TDC's own gains change TDC only: tdc_shared has TDANNC's Lambda and M_bar.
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
    assert 'Which controller wins where' in text and 'difference in differences' in text
    assert text.index('Which controller wins, by how much, how sure') < text.index(
        'At the nominal point')
    rows = (tmp_path / RESULTS).read_text().splitlines()
    assert len(rows) == 1 + len(plan_study(load_study(quick=True)))


def test_bad_study_settings_are_refused(tmp_path, capsys):
    data = yaml.safe_load(open(load_study().source))
    data['axes']['tire_pressure'] = [1.0, 2.0]
    with pytest.raises(ConfigError, match='axes.tire_pressure: unknown axis'):
        parse_study(Fields(data, 'study.yaml'))
    data['axes'].pop('tire_pressure')
    bad = [('axes', 'accel_noise_density', [0.0, -0.5],
            r'accel_noise_density must lie in \[0, 10000\]'),
           ('axes', 'actuator_bandwidth', [0.0, 2.0e4], r'must lie in \[0, 10000\]'),
           ('axes', 'actuator_delay', [0, 2.5], r'\(ms\) must be a whole number of plant steps'),
           ('nominal', 'actuator_delay', -1, r'must lie in \[0, 1000\]'),
           ('nominal', 'accel_noise_density', True, 'must be numbers'),
           ('nominal', 'mass_estimate_ratio', 2.5, '')]
    for section, axis, value, problem in bad:
        changed = dict(data, **{section: dict(data[section], **{axis: value})})
        with pytest.raises(ConfigError, match=f'study.yaml: {section}.{axis}: .*{problem}'):
            parse_study(Fields(changed, 'study.yaml'))
    for field, value, problem in (('shared', ['tdc', 'nosuch'], 'expected a list of distinct'),
                                  ('shared', ['tdannc'], 'cannot share its own gains'),
                                  ('shared_from', 'pid', 'pid is not among the controllers')):
        changed = dict(data, **{'controllers': ['passive', 'tdc', 'tdannc'],
                                'shared': ['tdc'], field: value})
        with pytest.raises(ConfigError, match=f'study.yaml: {field}: .*{problem}'):
            parse_study(Fields(changed, 'study.yaml'))
    assert main(['study', '--quick', '--workers', '0', '--out', str(tmp_path)]) == 2
    assert '--workers 0' in capsys.readouterr().err


def test_shared_setting_takes_the_donor_gains_and_m_bar_scales_each_laws_own(tmp_path):
    config = replace(load_study(quick=True), controllers=('passive', 'tdc', 'tdannc'),
                     shared=('tdc',))
    gains_file = tmp_path / 'gains.yaml'
    gains_file.write_text(yaml.safe_dump({'tdannc': {'lp': 40.0, 'ld': 6.0,
                                                     'mass_estimate': 110.0},
                                          'tdc': {'lp': 70.0, 'ld': 12.0}}))
    gains = study_gains(config, gains_file)
    assert gains['tdc_shared'] == dict(load_gains('tdc'), lp=40.0, ld=6.0, mass_estimate=110.0)
    assert gains['tdc'] == dict(load_gains('tdc'), lp=70.0, ld=12.0)
    runs = [run for run in plan_study(config) if run.replicate == 0
            and dict(run.settings)['mass_estimate_ratio'] == 0.6]
    assert {run.controller for run in runs} == {'passive', 'tdc', 'tdannc', 'tdc_shared'}
    for label, own in (('tdc_shared', 110.0), ('tdc', load_gains('tdc')['mass_estimate'])):
        task = Task(label, (), load_scenario(BASE_SCENARIO), load_plant(), 0.3, config.seed,
                    load_sensors(NOISY_SENSORS), gains[label], law='tdc')
        run = next(r for r in runs if r.controller == label)
        member, _, _ = apply_condition(task, dict(run.settings), 0)
        assert member.gains['mass_estimate'] == pytest.approx(0.6 * own)
        assert member.gains['lp'] == gains[label]['lp']


def test_a_run_whose_gains_the_law_refuses_is_not_run_and_counts_as_infeasible(tmp_path):
    # Tuned M_bar 150 kg x 1.6 = 240 kg is past 2 m_c for the lightest body (the TDC
    # estimate's stability bound): that run is refused, the others of the batch run.
    config = replace(load_study(quick=True), controllers=('passive', 'tdc', 'tdannc'),
                     shared=(), duration=0.1)
    runs = tuple(run for run in plan_study(config) if run.controller == 'tdc'
                 and run.replicate == 0 and dict(run.settings)['mass_estimate_ratio'] != 1.0)
    gains = dict(load_gains('tdc'), mass_estimate=150.0)
    testbed = criteria.load_criteria()
    task = Task('tdc', runs, load_scenario(BASE_SCENARIO), testbed.plant(load_plant()),
                config.duration, config.seed, load_sensors(NOISY_SENSORS), gains, testbed)
    rows = run_task(task)
    assert [r['index'] for r in rows] == [r.index for r in runs]
    for row in rows:
        high = row['mass_estimate_ratio'] * 150.0 >= 2.0 * load_plant().sprung_mass_min
        assert row['refused'] == int(high)
        assert np.isnan(row['acc_wk_rms']) == high and (not high or row['feasible'] == 0)
    assert {r['refused'] for r in rows} == {0, 1}


def test_noise_rms_of_the_axis_matches_the_sensor_it_builds():
    # The rms the report gives for a density is that of the noise the run's sensor adds.
    from suspension_sim.sensors import Channel

    sensors = load_sensors(NOISY_SENSORS)
    plant = load_plant()
    task = Task('tdc', (), load_scenario(BASE_SCENARIO), plant, 0.3, 1, sensors)
    noisy = next(dict(run.settings) for run in plan_study(load_study(quick=True))
                 if dict(run.settings)['accel_noise_density'] == 1000.0)
    member, _, _ = apply_condition(task, noisy, 0)
    body = member.sensors.body_acceleration
    assert body.noise_density == pytest.approx(1000.0 * MICRO_G)
    assert member.sensors.deflection == sensors.deflection
    channel = Channel(replace(body, bias=0.0, resolution=0.0, full_scale=0.0, delay=0),
                      plant.step, seed=3, index=0)
    out = np.array([channel.read(0.0) for _ in range(100000)])[1000:]
    assert np.std(out) == pytest.approx(accel_noise_rms(1000.0, sensors, plant.step), rel=0.02)


def test_runs_on_the_sensor_and_actuator_axes_equal_simulate():
    # A task of runs off the nominal point on the new axes: each row's scores are those of
    # simulate with the member's sensors, loop and plant, and those are what the axes say.
    config = replace(load_study(quick=True), duration=0.3)
    wanted = [{'accel_noise_density': 1000.0}, {'actuator_bandwidth': 10.0},
              {'actuator_delay': 10.0}]
    runs = [run for run in plan_study(config) if run.controller == 'tdc' and run.replicate == 1
            and any(dict(run.settings) == dict(config.nominal, **w) for w in wanted)]
    assert len(runs) == 3
    testbed = criteria.load_criteria()
    plant = testbed.plant(load_plant())
    assert plant.tire_liftoff and plant.bump_stop
    task = Task('tdc', tuple(runs), load_scenario(BASE_SCENARIO), plant,
                config.duration, config.seed, load_sensors(NOISY_SENSORS), criteria=testbed)
    rows = run_task(task)
    scenario = replace(task.scenario, duration=task.duration, score_start=0.0,
                       score_end=task.duration)
    realistic = load_sensors('realistic')
    for run, row in zip(runs, rows):
        settings = dict(run.settings)
        member, _, road_seed = apply_condition(task, settings, run.replicate)
        assert member.plant.actuator_bandwidth == settings['actuator_bandwidth']
        assert member.plant.actuator_delay == round(settings['actuator_delay'] * 1e-3
                                                    / plant.step)
        noisy = settings['accel_noise_density'] > 0.0
        assert member.sensors.ideal != noisy
        assert member.loop.mode('tdc') == ('estimated' if noisy else 'ideal')
        if noisy:
            assert member.sensors.seed == road_seed
            assert member.sensors.deflection == realistic.deflection
        ref = criteria.run_scores(simulate(replace(scenario, road=member.road), 'tdc',
                                           member.gains, plant=member.plant, mass=member.mass,
                                           sensors=member.sensors, loop=member.loop),
                                  member.plant, testbed)
        for name in ('acc_wk_rms', 'acc_rms', 'fdyn_rms_ratio', 'travel_sigma_ratio',
                     'saturated_fraction'):
            assert row[name] == pytest.approx(ref[name], rel=1e-9), name
        assert row['airborne_samples'] == ref['airborne_samples']
        g = criteria.constraints(ref, True, testbed)
        assert row['feasible'] == int(not criteria.broken(g))


def test_the_embedded_workers_are_gone_before_the_scheduler_closes(monkeypatch):
    # A worker still running when the scheduler stopped sent it a heartbeat and logged a
    # CommClosedError traceback (seen under load): the nannies stop them first.
    from distributed import Status
    from suspension_sim.app import study

    seen = {}
    close = study._close_workers

    def close_and_look(client, cluster):
        close(client, cluster)
        seen['nannies'] = [nanny.status for nanny in cluster.workers.values()]
        seen['scheduler'] = cluster.scheduler.status

    monkeypatch.setattr(study, '_close_workers', close_and_look)
    with study.dask_client(None, 2) as client:
        assert client.submit(sum, [1, 2]).result() == 3
    assert seen == {'nannies': [Status.closed, Status.closed], 'scheduler': Status.running}


def test_the_fingerprint_does_not_depend_on_where_the_config_folder_lies(
        config, tmp_path, monkeypatch):
    import shutil

    from suspension_msgs_py.config import CONFIG_ENV, config_dir
    from suspension_sim.app.study import _digest, study_gains

    here = _digest(config, study_gains(config))
    shutil.copytree(config_dir(), tmp_path / 'config')
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path / 'config'))
    assert _digest(config, study_gains(config)) == here
    # A changed limit is another study.
    path = tmp_path / 'config' / 'criteria.yaml'
    text = path.read_text()
    assert 'travel_ratio_max: 1.0' in text
    path.write_text(text.replace('travel_ratio_max: 1.0', 'travel_ratio_max: 0.9'))
    assert _digest(config, study_gains(config)) != here
