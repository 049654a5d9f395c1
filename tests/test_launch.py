"""
``launch/graph.launch.py``, inspected: its arguments, nodes, parameter files and remaps.

ROS 2's ``launch`` and ``launch_ros`` have no wheels on the package index, so the project
does not depend on them: small stand-ins for their classes record what the launch file
builds, and the file is loaded and inspected with them (installed or not).
"""

import importlib.util
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import types

import pytest
from suspension_msgs_py import topics
from suspension_msgs_py.ros.ros_args import check_params_file
from suspension_sim.app.external import ACTIVE_EVENT
from suspension_sim.app.graph import MODULES
from suspension_sim.evaluation.analysis import load_run
from suspension_sim.params import load_plant

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = ROOT / 'launch' / 'graph.launch.py'
EXAMPLE = ROOT / 'examples' / 'external_controller'


class Recorded:
    """A stand-in launch action: keeps the arguments it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


STAND_INS = {
    'launch': ['LaunchDescription'],
    'launch.actions': ['DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'LogInfo',
                       'OpaqueFunction', 'RegisterEventHandler', 'TimerAction'],
    'launch.event_handlers': ['OnProcessExit'],
    'launch.events': ['Shutdown'],
    'launch.substitutions': ['LaunchConfiguration'],
    'launch_ros': [],
    'launch_ros.actions': ['Node'],
}


@pytest.fixture
def launch_file(monkeypatch):
    """Load the launch file as a module, its launch classes the recording stand-ins."""
    for name, classes in STAND_INS.items():
        module = types.ModuleType(name)
        for cls in classes:
            setattr(module, cls, type(cls, (Recorded,), {}))
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('graph_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def nodes(actions):
    """Return the node (and process) actions by name, each as the keywords it was built with."""
    return {a.kwargs['name']: a.kwargs for a in actions
            if type(a).__name__ in ('Node', 'ExecuteProcess')}


def test_every_argument_is_declared_with_its_default(launch_file):
    description = launch_file.generate_launch_description()
    declared = [a for a in description.args[0] if type(a).__name__ == 'DeclareLaunchArgument']
    assert [a.args[0] for a in declared] == [
        'scenario', 'controller', 'mass', 'mode', 'duration', 'sensors', 'recorder', 'bag',
        'controller_cmd', 'namespace']
    assert {a.args[0]: a.kwargs['default_value'] for a in declared} == {
        name: default for name, default, _ in launch_file.ARGUMENTS}
    [setup] = [a for a in description.args[0] if type(a).__name__ == 'OpaqueFunction']
    assert setup.kwargs['function'] is launch_file._setup


def test_by_default_road_plant_and_controller_read_their_parameter_files(launch_file):
    actions = launch_file.graph_actions()
    graph = nodes(actions)
    assert list(graph) == ['road', 'plant', 'controller']
    for name, file in (('plant', 'plant.yaml'), ('controller', 'controller.yaml')):
        [path, params] = graph[name]['parameters']
        assert Path(path).name == file
        check_params_file(path, name)
    assert graph['plant']['parameters'][1]['wait_for_subscribers'] == 1
    assert graph['plant']['parameters'][1]['wait_for_recorders'] == 0
    assert graph['controller']['parameters'][1]['controller'] == 'passive'
    assert 'remappings' not in graph['controller'] and 'namespace' not in graph['plant']


def test_recorder_sensors_namespace_and_a_users_controller(launch_file, tmp_path):
    bag = str(tmp_path / 'run')
    actions = launch_file.graph_actions(sensors='realistic', bag=bag, namespace='car1',
                                        controller_cmd='python3 -m mine --ros-args -p a:=1')
    graph = nodes(actions)
    assert list(graph) == ['road', 'plant', 'sensors', 'recorder', 'controller',
                           'controller_watch']
    for name in ('road', 'plant', 'sensors', 'recorder'):
        # The contract's names are relative: the namespace alone moves every topic.
        assert graph[name]['namespace'] == '/car1' and 'remappings' not in graph[name]
    [path, params] = graph['sensors']['parameters']
    assert Path(path).name == 'sensors_realistic.yaml' and params == {'config': 'realistic'}
    check_params_file(path, 'sensors')
    assert graph['recorder']['parameters'][0] == {'bag': bag,
                                                  'topics': list(topics.ALL_TOPIC_TYPES),
                                                  'step': load_plant().step,
                                                  'wait_for_event': ACTIVE_EVENT}
    plant = graph['plant']['parameters'][1]
    assert plant['wait_for_subscribers'] == 2 and plant['wait_for_recorders'] == 1
    # The watch names the user's node; the plant waits for that name before step 0.
    assert plant['wait_for_controller_name'] is True and 'startup_timeout' not in plant
    assert graph['controller_watch']['namespace'] == '/car1'
    assert graph['controller_watch']['parameters'] == [{
        'name': '', 'command': 'python3 -m mine --ros-args -p a:=1',
        'state_topic': topics.MEASURED_STATE}]
    argv = graph['controller']['cmd']
    assert argv[:5] == ['python3', '-m', 'mine', '--ros-args', '-p']
    remaps = [argv[i + 1] for i, a in enumerate(argv) if a == '-r']
    # In the namespace; the first rule that matches wins: the state goes straight to the
    # namespaced measured one, also for a controller that spells the root names.
    measured = topics.absolute(topics.MEASURED_STATE, 'car1')
    assert remaps[:2] == ['__ns:=/car1', f'{topics.STATE}:={measured}']
    assert f'{topics.absolute(topics.STATE)}:={measured}' in remaps
    assert f'{topics.absolute(topics.FORCE)}:={topics.absolute(topics.FORCE, "car1")}' in remaps
    assert [r for r in remaps if r.startswith(topics.absolute(topics.STATE) + ':')] == [
        f'{topics.absolute(topics.STATE)}:={measured}']


def test_a_bag_turns_the_recorder_on_and_controller_external_starts_none(launch_file):
    graph = nodes(launch_file.graph_actions(recorder='true', controller='external:mine'))
    assert list(graph) == ['road', 'plant', 'recorder', 'controller_watch']
    assert graph['recorder']['parameters'][0]['bag'].startswith('runs/bump_external_mine_')
    assert graph['controller_watch']['parameters'][0]['name'] == 'mine'
    # Started by hand, the controller may come as late as a graph run may last.
    plant = graph['plant']['parameters'][1]
    assert plant['startup_timeout'] == launch_file.USER_STARTUP_TIMEOUT
    builtin = nodes(launch_file.graph_actions(recorder='true'))
    assert 'controller_watch' not in builtin
    assert 'wait_for_controller_name' not in builtin['plant']['parameters'][1]
    assert 'wait_for_event' not in builtin['recorder']['parameters'][0]


#: The module each node executable of the launch file runs (scripts/<executable>).
EXECUTABLES = {**MODULES, 'controller_watch': 'suspension_sim.app.controller_watch'}


def command_of(action):
    """Return the command line ``ros2 launch`` runs for a (stand-in) node or process action."""
    if type(action).__name__ == 'ExecuteProcess':
        return list(action.kwargs['cmd'])
    given = action.kwargs
    argv = [sys.executable, '-m', EXECUTABLES[given['executable']], '--ros-args',
            '-r', f"__node:={given['name']}"]
    if given.get('namespace'):
        argv += ['-r', f"__ns:={given['namespace']}"]
    for entry in given['parameters']:
        if isinstance(entry, str):
            argv += ['--params-file', entry]
        else:       # JSON is YAML, as rcl reads a -p value
            argv += [a for name, value in entry.items()
                     for a in ('-p', f'{name}:={json.dumps(value)}')]
    return argv


@pytest.mark.e2e
def test_a_bag_of_the_launch_file_names_the_external_controller_it_started(
        launch_file, tmp_path):
    # The template is not installed: its source folder on the path, as after `pip install -e`.
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(
        [str(EXAMPLE), str(ROOT), *filter(None, [os.environ.get('PYTHONPATH')])])}
    bag = tmp_path / 'run'
    actions = launch_file.graph_actions(
        duration='0.2', bag=str(bag), controller_cmd=f'{sys.executable} -m '
        'external_controller.skyhook')
    started = {}
    try:
        for action in actions:
            if type(action).__name__ in ('Node', 'ExecuteProcess'):
                started[action.kwargs['name']] = subprocess.Popen(
                    command_of(action), env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE, text=True)
        # As the launch file's exit handlers: the run is over once the plant and the
        # recorder have exited, each by itself.
        _, plant_err = started['plant'].communicate(timeout=240)
        assert started['plant'].returncode == 0, plant_err
        started['recorder'].wait(timeout=60)
    finally:
        for process in started.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in started.values():
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
    assert started['recorder'].returncode == 0, started['recorder'].stderr.read()
    recorded = load_run(bag)
    assert recorded.controller == 'my_skyhook'
    [active] = [e for e in recorded.events if e['kind'] == ACTIVE_EVENT
                and e.get('external') == 'true']
    assert active['node'] == 'controller_watch' and active['state_topic'] == topics.STATE
    assert recorded.meta['finished'] is not None


def shutdowns(launch_file, **arguments):
    """Return, per ending process in exit order, what its exit handler gives."""
    actions = launch_file.graph_actions(**arguments)
    handlers = {a.args[0].kwargs['target_action'].kwargs['name']: a.args[0].kwargs['on_exit']
                for a in actions if type(a).__name__ == 'RegisterEventHandler'}
    return {name: handlers[name](None, None) for name in sorted(handlers, key='plant'.__ne__)}


def test_the_graph_shuts_down_once_the_plant_and_the_recorder_have_exited(launch_file):
    alone = shutdowns(launch_file)
    assert list(alone) == ['plant'] and type(alone['plant'][1]).__name__ == 'TimerAction'
    recorded = shutdowns(launch_file, bag='runs/x')
    assert list(recorded) == ['plant', 'recorder']
    assert recorded['plant'] is None                  # the recorder may still be writing
    [_, timer] = recorded['recorder']
    [stop] = timer.kwargs['actions']
    assert type(stop.kwargs['event']).__name__ == 'Shutdown'


def test_the_watch_lists_its_parameters_and_refuses_a_bad_node_name():
    module = EXECUTABLES['controller_watch']
    shown = subprocess.run([sys.executable, '-m', module, '--help'], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
    assert shown.returncode == 0, shown.stderr
    assert "  name (string, read-only, default '')" in shown.stdout.splitlines()
    refused = subprocess.run([sys.executable, '-m', module, '--ros-args', '-p', 'name:=a-b'],
                             cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2
    assert refused.stderr.strip() == (
        "ControllerWatchNode: error: -p name:=a-b: name: 'a-b' is not a ROS node name "
        '(letters, digits, _)')
