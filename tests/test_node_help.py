"""Every node executable answers ``--help`` with its parameters and exits; ``--version``."""

import re
import subprocess
import sys

import pytest
from suspension_msgs_py.ros.node_help import declared_parameters, format_help, wants_help
from suspension_sim.app import cli
from suspension_sim.app.graph import MODULES

#: A parameter each node declares, with its type and default as --help must show them.
EXPECTED = {
    'road': '  chunk_steps (integer, read-only, default 250)',
    'plant': '  command_timeout (double, default 0.5)',
    'controller': '  skyhook.c_sky (double, default 2000.0)',
    'recorder': "  bag (string, read-only, default '')",
    'player': '  rate (double, read-only, default 1.0)',
    'sensors': "  config (string, read-only, default 'ideal')",
}


@pytest.mark.parametrize('node', sorted(MODULES))
def test_node_executable_lists_its_parameters_and_exits(node):
    proc = subprocess.run([sys.executable, '-m', MODULES[node], '--help'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f'usage: {node} [--help] [--ros-args -p NAME:=VALUE ...]'
    assert EXPECTED[node] in lines
    # Each parameter line is followed by its description (the ROS built-ins excepted).
    own = [i for i, line in enumerate(lines) if re.match(r'  \S', line)
           and not line.startswith(('  use_sim_time', '  start_type_description'))]
    assert own and all(lines[i + 1].startswith('      ') for i in own), proc.stdout
    assert '[INFO]' not in proc.stdout + proc.stderr     # built, never started


def test_help_shows_ranges_and_constraints_of_gains():
    from suspension_control.nodes.controller import ControllerNode

    params = {p.name: p for p in declared_parameters(ControllerNode)}
    xi = params['tdannc.xi']
    assert xi.kind == 'double' and xi.default == 1200.0 and not xi.read_only
    assert 'range 0..1e+09' in xi.constraints and 'adaptation' in xi.description
    text = format_help('controller', 'summary', [xi])
    assert text.splitlines()[-3:] == ['  tdannc.xi (double, default 1200.0)',
                                      f'      {xi.description}', f'      {xi.constraints}']


def test_help_flags_before_ros_args_only():
    assert wants_help(['--help']) and wants_help(['-h', '--ros-args', '-p', 'a:=1'])
    assert not wants_help(['--ros-args', '-p', 'x:=--help'])
    assert not wants_help([])


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(['--version'])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f'suspension {cli.version()}'
    assert cli.version()[0].isdigit()


def test_the_composed_loop_answers_help_and_exits_0():
    proc = subprocess.run([sys.executable, '-m', 'suspension_sim.app.composed', '--help'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith('usage: python -m suspension_sim.app.composed [--help]')
    assert 'plant:scenario:=bump' in proc.stdout and proc.stderr == ''


def test_sensor_fields_are_doubles_but_the_delay_is_an_integer():
    from suspension_sim.nodes.sensors import SensorsNode

    params = {p.name: p for p in declared_parameters(SensorsNode)}
    assert params['body_acceleration.noise_density'].kind == 'double'
    assert params['deflection.range'].kind == 'double'
    assert params['body_acceleration.delay'].kind == 'integer'
    assert params['seed'].kind == 'integer'


def test_the_controller_names_its_laws_once_the_vehicle_laws_too():
    from suspension_control.nodes.controller import ControllerNode
    from suspension_control.registry import controller_names
    from suspension_control.vehicle_registry import VEHICLE_LAWS

    law = {p.name: p for p in declared_parameters(ControllerNode)}['controller']
    text = format_help('controller', 'summary', [law])
    assert text.count('one of') == 1
    listed = set(re.findall(r'[a-z_]+', law.constraints))
    assert set(controller_names()) | set(VEHICLE_LAWS) <= listed, law.constraints
