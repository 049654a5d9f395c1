"""A controller of the user's own in the graph: the template's skyhook equals the built-in one."""

import dataclasses
import os
from pathlib import Path
import sys

import numpy as np
import pytest
from suspension_msgs_py import topics
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.external import ExternalController, parse_external
from suspension_sim.evaluation.analysis import load_run
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.plant import PlantSample
from suspension_sim.scenario import load_scenario

EXAMPLE = Path(__file__).resolve().parent.parent / 'examples' / 'external_controller'
DURATION = 1.0
C_SKY = 1500.0      # not the default: the gain really reaches both laws
# The plant's watchdog (0.5 s wall) fires when a loaded machine stalls the controller that
# long, and steps passive; comparing with simulate needs every step answered.
PATIENT_PLANT = {'plant': {'command_timeout': 30.0}}


def test_external_names_and_commands_are_checked_before_anything_starts():
    assert parse_external('tdannc', None) is None
    assert parse_external('external', None) == ExternalController()
    parsed = parse_external('external:my_law', f'{sys.executable} -m x --ros-args -p a:=1')
    assert parsed.name == 'my_law' and parsed.command[0] == sys.executable
    assert parsed.command[-2:] == ('-p', 'a:=1')
    for controller, command, words in [
            ('external:bad-name', None, 'not a ROS node name'),
            ('external', 'no_such_program_here --x', 'no such program'),
            ('external', '   ', 'empty command'),
            ('external', "python -c 'unclosed", 'quotation'),
            ('skyhook', 'python -m x', 'external controller, not the built-in')]:
        with pytest.raises(ConfigError, match=words):
            parse_external(controller, command)


def test_the_example_controller_not_installed_is_said_with_how_to_install_it(tmp_path):
    import re

    from suspension_sim.app.external import EXAMPLE_INSTALL, EXAMPLE_PROGRAMS

    root = Path(__file__).resolve().parent.parent
    setup = (root / 'examples' / 'external_controller' / 'setup.py').read_text()
    assert set(EXAMPLE_PROGRAMS) == set(re.findall(r"'(\w+) = external_controller\.", setup))
    for doc in ('docs/controller-contract.md', 'examples/external_controller/README.md'):
        assert EXAMPLE_INSTALL in (root / doc).read_text(), doc
    for program in EXAMPLE_PROGRAMS:
        with pytest.raises(ConfigError) as caught:
            parse_external('external', f'{tmp_path}/.venv/bin/{program}')
        assert str(caught.value) == (f"--controller-cmd: '{tmp_path}/.venv/bin/{program}': no "
                                     'such program (the example controller: install it with '
                                     f'{EXAMPLE_INSTALL})')
    with pytest.raises(ConfigError) as caught:
        parse_external('external', f'{tmp_path}/my_law')
    assert str(caught.value).endswith(': no such program')


@pytest.mark.e2e
def test_template_skyhook_through_controller_cmd_equals_the_builtin_bit_for_bit(
        tmp_path, monkeypatch):
    from suspension_sim.app.graph import run_graph

    # The template is not installed: its source folder on the path, as after `pip install -e`.
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        [str(EXAMPLE), *filter(None, [os.environ.get('PYTHONPATH')])]))
    bag = tmp_path / 'mine'
    result = run_graph('bump', 'external', duration=DURATION, timeout=300, progress=False,
                       bag=str(bag), controller_cmd=f'{sys.executable} -m '
                       f'external_controller.skyhook --ros-args -p c_sky:={C_SKY!r}',
                       extra_params=PATIENT_PLANT)
    assert result.ok, (result.exit_codes, result.notes)
    assert int(result.finished['timeouts']) == 0
    assert result.exit_codes == {'recorder': 0, 'road': 0, 'plant': 0, 'controller': 0}
    assert result.record.controller == 'my_skyhook'
    assert result.report()['controller'] == 'my_skyhook'
    scenario = dataclasses.replace(load_scenario('bump'), duration=DURATION,
                                   score_end=DURATION)
    reference = run(scenario, 'skyhook', {'c_sky': C_SKY})
    assert result.record.samples == reference.samples == 1001
    for name in topics.STATE_CHANNELS:
        np.testing.assert_array_equal(result.record[name], reference[name], err_msg=name)
    recorded = load_run(bag)
    assert recorded.controller == 'my_skyhook'
    np.testing.assert_array_equal(recorded['body_acceleration'],
                                  reference['body_acceleration'])


def test_an_external_controllers_run_starts_once_the_plant_and_the_bag_have_its_name(
        tmp_path):
    from suspension_sim.app.external import ACTIVE_EVENT
    from suspension_sim.app.graph import node_parameters, plan_graph

    def params(controller, **options):
        return node_parameters(plan_graph('bump', controller, bag=str(tmp_path / 'b'),
                                          **options), 'bump')

    mine = params('external', controller_cmd=f'{sys.executable} -m mine')
    assert mine['plant']['wait_for_controller_name'] is True
    assert mine['recorder']['wait_for_event'] == ACTIVE_EVENT
    assert params('external:mine')['plant']['wait_for_controller_name'] is True
    builtin = params('skyhook')
    assert 'wait_for_controller_name' not in builtin['plant']
    assert 'wait_for_event' not in builtin['recorder']


@pytest.mark.e2e
@pytest.mark.faults
def test_a_controller_not_of_the_name_given_ends_the_run_with_one_error(
        tmp_path, monkeypatch, capfd):
    from suspension_sim.app.graph import run_graph

    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        [str(EXAMPLE), *filter(None, [os.environ.get('PYTHONPATH')])]))
    result = run_graph('bump', 'external:not_mine', duration=0.3, timeout=120,
                       progress=False, bag=str(tmp_path / 'b'),
                       controller_cmd=f'{sys.executable} -m external_controller.skyhook',
                       extra_params={'plant': {'startup_timeout': 10.0}})
    assert not result.ok and result.exit_codes['plant'] == 1
    [unnamed] = [e for e in result.record.events if e['kind'] == 'controller_unnamed']
    assert unnamed['node'] == 'plant' and unnamed['action'] == 'run ended'
    assert not any(e['kind'] in ('started', 'finished') for e in result.record.events)
    assert 'no node publishing /suspension/force was named not_mine' in capfd.readouterr().err


def test_experiment_adds_the_users_controller_on_every_road_only():
    from suspension_sim.app.experiment import plan

    builtin = plan(quick=True)
    mine = plan(quick=True, controller_cmd='python -m mine', controller='external:mine')
    extra = [run for run in mine if run not in builtin]
    assert [run.scenario for run in extra] == ['bump', 'random_d']
    assert {(run.controller, run.command, run.mass) for run in extra} == {
        ('external:mine', 'python -m mine', 'nominal')}
    assert [run.label for run in extra] == ['bump_external_mine', 'random_d_external_mine']
    assert len({run.label for run in mine}) == len(mine)


def test_experiment_refuses_a_bad_controller_before_any_run(tmp_path, capsys):
    from suspension_sim.app.cli import main

    out = tmp_path / 'out'
    assert main(['experiment', '--out', str(out), '--controller-cmd', 'no_such_program']) == 2
    assert main(['experiment', '--out', str(out), '--controller', 'external:x']) == 2
    assert 'no such program' in capsys.readouterr().err and not out.exists()


def test_a_report_shows_an_external_controller_under_its_node_name(tmp_path):
    from suspension_sim.evaluation.report import write_report
    from suspension_sim.evaluation.scores import full_score_result, performance_gains

    scenario = dataclasses.replace(load_scenario('bump'), duration=1.5)
    runs = [run(scenario, 'passive'), run(scenario, 'skyhook')]
    runs[1].controller = 'my_skyhook'
    for record in runs:
        record.scores = full_score_result(record, load_plant())
        record.meta['mass_schedule'] = 'nominal'
    runs[1].meta['performance_gains'] = performance_gains(runs[1].scores, runs[0].scores)
    written = write_report(tmp_path, runs)
    markdown = Path(written['markdown']).read_text()
    assert 'my_skyhook' in markdown
    assert {'fig_bump_time.png', 'fig_gains_bump.png'} <= {
        Path(p).name for p in written['figures']}


def test_a_publisher_whose_name_is_not_yet_known_is_not_taken_for_the_controller():
    from types import SimpleNamespace

    from suspension_sim.app.external import ExternalWatch, UNKNOWN_NODE

    class Graph:
        """The monitor's node: the force's publishers as discovery reports them, in turn."""

        def __init__(self, *answers):
            self.answers = list(answers)
            self.sent = []

        def get_publishers_info_by_topic(self, topic):
            return [SimpleNamespace(node_name=n) for n in self.answers.pop(0)]

        def create_publisher(self, *args):
            return SimpleNamespace(publish=self.sent.append)

        def get_logger(self):
            return SimpleNamespace(info=lambda text: None, warning=lambda text: None)

        def get_name(self):
            return 'graph_monitor'

    graph = Graph([UNKNOWN_NODE], [UNKNOWN_NODE, 'my_skyhook'])
    watch = ExternalWatch(graph, parse_external('external', None))
    watch.poll()
    assert watch.found is None and watch.label == 'external' and not graph.sent
    watch.poll()
    assert watch.found == 'my_skyhook' and watch.label == 'my_skyhook' and len(graph.sent) == 1


def test_with_sensors_an_external_controller_is_remapped_to_the_measured_state():
    from suspension_sim.app.graph import plan_graph

    plan = plan_graph('bump', 'external', sensors='realistic',
                      controller_cmd=f'{sys.executable} -m mine --ros-args -p a:=1')
    assert plan.external.state_topic == topics.MEASURED_STATE
    assert plan.command('controller', {}) == [
        sys.executable, '-m', 'mine', '--ros-args', '-p', 'a:=1',
        '--ros-args', '-r', f'{topics.STATE}:={topics.MEASURED_STATE}']
    ideal = plan_graph('bump', 'external', controller_cmd=f'{sys.executable} -m mine')
    assert ideal.command('controller', {}) == [sys.executable, '-m', 'mine']
    assert ideal.external.state_topic == topics.STATE


@pytest.mark.e2e
def test_graph_with_realistic_sensors_gives_an_external_controller_the_measured_state(
        tmp_path):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from suspension_msgs_py.bag import BagReader
    from suspension_msgs_py.ros import convert
    from suspension_sim.app.graph import run_graph

    feedback = Path(__file__).resolve().parent / 'controllers' / 'accel_feedback.py'
    bag = tmp_path / 'run'
    result = run_graph('bump', 'external', duration=0.3, timeout=300, progress=False,
                       sensors='realistic', controller_cmd=f'{sys.executable} {feedback}',
                       bag=str(bag), extra_params=PATIENT_PLANT)
    assert result.ok, (result.exit_codes, result.notes)
    assert int(result.finished['timeouts']) == 0
    [active] = [e for e in result.record.events if e['kind'] == 'controller_active'
                and e.get('external') == 'true']
    assert active['controller'] == 'accel_feedback'
    assert active['state_topic'] == topics.MEASURED_STATE
    # The measured states as the recorder kept them: the plant starts only once the
    # recorder has matched every topic, so none is lost (a subscriber of the test's own,
    # which nothing waits for, missed them all on a loaded machine).
    measured = {}
    for message in BagReader(bag).messages([topics.absolute(topics.MEASURED_STATE)]):
        msg = deserialize_message(message.data, JointState)
        measured[convert.stamp_ns(msg.header.stamp)] = \
            convert.sample_from_state(msg, PlantSample).body_acceleration
    stamps = np.round(result.record.t * 1e9).astype(np.int64)[:-1]
    assert all(ns in measured for ns in stamps), sorted(set(stamps) - set(measured))[:5]
    read = np.array([measured[ns] for ns in stamps])
    applied = result.record['applied_force'][1:]    # held over the step after each
    np.testing.assert_array_equal(applied, -100.0 * read)
    true = result.record['body_acceleration'][:-1]
    assert np.abs(applied - -100.0 * true).max() > 1.0     # N: not the plant's true state


def test_in_a_namespace_an_external_controller_is_started_in_it():
    from suspension_sim.app.graph import plan_graph

    plan = plan_graph('bump', 'external', sensors='realistic', namespace='car1',
                      controller_cmd=f'{sys.executable} -m mine')
    argv = plan.command('controller', {})
    rules = [argv[i + 1] for i, a in enumerate(argv) if a == '-r']
    measured = topics.absolute(topics.MEASURED_STATE, 'car1')
    # Relative names follow __ns; a controller spelling the root names is moved as well,
    # its state straight to the measured one (rcl applies the first rule that matches).
    assert rules[:2] == ['__ns:=/car1', f'{topics.STATE}:={measured}']
    assert f'{topics.absolute(topics.FORCE)}:={topics.absolute(topics.FORCE, "car1")}' in rules
    assert [r for r in rules if r.startswith(topics.absolute(topics.STATE) + ':')] == [
        f'{topics.absolute(topics.STATE)}:={measured}']


def test_a_controller_failing_at_start_is_said_in_the_first_line_without_tracebacks(
        tmp_path):
    import subprocess

    missing = tmp_path / 'my_pdd.py'
    done = subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', 'graph',
                           '--controller-cmd', f'{sys.executable} {missing}'],
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 1, done.stderr
    said = [line for line in done.stderr.splitlines() if line.startswith('graph: ')]
    [first] = [line for line in said if 'exited with status 2 before' in line]
    assert first.startswith('graph: controller exited with status 2 before the plant '
                            'started: ') and f"can't open file '{missing}'" in first, first
    assert 'Traceback' not in done.stderr and 'KeyboardInterrupt' not in done.stderr
    # The nodes stopped as they started: no log tail of theirs (they may have got as far as
    # their node, and exited 0, on a fast machine).
    assert not [line for line in said if line.startswith(('graph: road exited',
                                                          'graph: plant exited'))]


@pytest.mark.e2e
def test_a_hand_started_controller_node_ends_with_the_plant_as_the_road_does():
    import subprocess

    from suspension_sim.app.graph import run_graph

    # Started by hand, as a user starts it for `graph --controller external:controller`.
    node = subprocess.Popen([sys.executable, '-m', 'suspension_control.nodes.controller',
                             '--ros-args', '-p', 'controller:=skyhook'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        result = run_graph('bump', 'external:controller', duration=0.2, timeout=300,
                           progress=False)
        assert result.ok, (result.exit_codes, result.notes)
        assert result.record.controller == 'controller'
        assert node.wait(timeout=120) == 0, node.stderr.read()
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
