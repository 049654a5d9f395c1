"""
ROS conventions at the command line: parameter files of ``config/ros``, and argument errors.

The files of ``config/ros`` are generated from ``config/`` (``make ros-params``): one source
of truth, checked here, and read by the nodes as any ROS parameter file. A bad
``--ros-args`` argument ends a node with one line naming the file and the field, never an
``RCLError`` traceback.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
import rclpy
from rclpy.context import Context
from suspension_control.nodes.controller import ControllerNode
from suspension_msgs_py.ros.ros_args import check_declared, check_ros_args, RosArgsError
from suspension_sim.app import ros_params
from suspension_sim.nodes.sensors import SensorsNode
import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config'


def test_the_shipped_parameter_files_are_the_configs_as_the_nodes_declare_them():
    assert ros_params.stale(CONFIG) == []
    assert sorted(p.name for p in (CONFIG / 'ros').glob('*.yaml')) == sorted(
        spec.file for spec in ros_params.FILES)


def test_a_change_in_config_makes_the_parameter_file_stale(tmp_path, monkeypatch):
    copy = tmp_path / 'config'
    shutil.copytree(CONFIG, copy)
    text = (copy / 'controllers.yaml').read_text()
    assert 'c_sky: 2000.0' in text
    (copy / 'controllers.yaml').write_text(text.replace('c_sky: 2000.0', 'c_sky: 1500.0'))
    monkeypatch.setenv('SUSPENSION_CONFIG_DIR', str(copy))
    assert ros_params.stale(copy) == ['controller.yaml']
    assert ros_params.main(['--config-dir', str(copy)]) == 0
    assert ros_params.stale(copy) == []
    generated = yaml.safe_load((copy / 'ros' / 'controller.yaml').read_text())
    assert generated['controller']['ros__parameters']['skyhook'] == {'c_sky': 1500.0}


def flat(tree, prefix=''):
    out = {}
    for name, value in tree.items():
        if isinstance(value, dict):
            out.update(flat(value, f'{prefix}{name}.'))
        else:
            out[f'{prefix}{name}'] = value
    return out


@pytest.mark.ros
@pytest.mark.parametrize('factory, file', [(ControllerNode, 'controller.yaml'),
                                           (SensorsNode, 'sensors_realistic.yaml')])
def test_a_node_started_with_its_parameter_file_has_every_value_of_it(factory, file):
    path = CONFIG / 'ros' / file
    [(node_name, section)] = yaml.safe_load(path.read_text()).items()
    expected = flat(section['ros__parameters'])
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context,
               domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        node = factory(context=context)
        got = {name: node.get_parameter(name).value for name in expected}
        name = node.get_name()
        node.destroy_node()
    finally:
        context.try_shutdown()
    assert name == node_name
    assert {k: list(v) if isinstance(v, tuple) else v for k, v in got.items()} == expected


def test_parameter_overrides_and_files_are_checked_naming_the_file_and_the_field(tmp_path):
    check_ros_args(['x', '--ros-args', '-p', 'tdc.lp:=20.0', '--params-file',
                    str(CONFIG / 'ros' / 'controller.yaml')], 'controller')
    bad_list = tmp_path / 'bad.yaml'
    bad_list.write_text('controller:\n  ros__parameters:\n    tdc:\n      lp: [1, two]\n')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('controller:\n  ros__parameters:\n    tdc: [1,\n')
    mistyped = tmp_path / 'mistyped.yaml'
    mistyped.write_text("'/**':\n  ros__parameters:\n    use_sim_time: false\n"
                        'contoller:\n  ros__parameters:\n    controller: tdannc\n')
    for args, words in [
            (['-p', 'tdc.lp'], '-p tdc.lp: expected NAME:=VALUE'),
            (['-p', 'tdc.lp:=[1,'], 'tdc.lp: the value is not valid YAML'),
            (['-p'], '-p: a value must follow'),
            (['--params-file', 'config/controllers.yaml'],
             'config/controllers.yaml: passive: no ros__parameters'),
            (['--params-file', str(tmp_path / 'none.yaml')], 'none.yaml: no such file'),
            (['--params-file', str(bad_list)], 'controller.ros__parameters.tdc.lp: a list'),
            (['--params-file', str(broken)], 'broken.yaml: not valid YAML (line 4'),
            (['--params-file', str(CONFIG / 'ros' / 'plant.yaml')],
             "no section for node 'controller'"),
            (['--params-file', str(mistyped)],
             "section 'contoller' is not node 'controller': a typo? rcl would ignore")]:
        with pytest.raises(RosArgsError) as caught:
            check_ros_args(['x', '--ros-args', *args], 'controller')
        assert words in str(caught.value), (args, str(caught.value))
        assert '\n' not in str(caught.value)


@pytest.mark.parametrize('args, words', [
    (['--params-file', 'config/controllers.yaml'], 'config/controllers.yaml: passive: no '
                                                   'ros__parameters'),
    (['--params-file', 'no_such_params.yaml'], 'no_such_params.yaml: no such file'),
    (['-p', 'tdc.lp'], '-p tdc.lp: expected NAME:=VALUE'),
    (['-r', 'a'], "Couldn't parse remap rule: '-r a'"),    # what rcl says, in one line
])
def test_a_node_refuses_a_bad_ros_argument_in_one_line_with_status_2(args, words):
    done = subprocess.run([sys.executable, '-m', 'suspension_control.nodes.controller',
                           '--ros-args', *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if 'error:' in line]
    assert len(lines) == 1 and words in lines[0], done.stderr
    assert 'Traceback' not in done.stderr


def test_where_a_parameter_was_set_is_the_last_override_or_file_that_sets_it(tmp_path):
    from suspension_msgs_py.ros.ros_args import parameter_source, with_source

    plant = tmp_path / 'plant.yaml'
    plant.write_text('plant:\n  ros__parameters:\n    duration: abc\n')
    args = ['x', '--ros-args', '-p', 'duration:=1.0', '--params-file', str(plant)]
    assert parameter_source(args, 'duration') == str(plant)
    assert parameter_source([*args, '-p', 'plant:duration:=2'], 'duration') == (
        '-p plant:duration:=2')
    assert parameter_source(args, 'mode') is None
    assert with_source('duration: bad', args) == f'{plant}: duration: bad'
    assert with_source('mode: bad', args) == 'mode: bad'


@pytest.mark.parametrize('module, args, words', [
    ('suspension_sim.nodes.plant', ['-p', 'duration:=abc'],
     "-p duration:=abc: duration: expected a double, got a string ('abc')"),
    ('suspension_sim.nodes.plant', ['--params-file', 'PLANT'],
     "plant.yaml: duration: expected a double, got a string ('abc')"),
    ('suspension_sim.nodes.road', ['-p', 'duration:=[1]'],
     'duration: expected a double, got an integer_array'),
    ('suspension_control.nodes.controller', ['-p', 'controller:=5'],
     "-p controller:=5: controller: expected a string, got an integer ('5')"),
    ('suspension_control.nodes.controller', ['--params-file', 'CONTROLLER'],
     "controller.yaml: tdc.lp: expected a number (got 'hello')"),
])
def test_a_value_of_the_wrong_type_is_refused_in_one_line_naming_where_it_was_set(
        module, args, words, tmp_path):
    files = {'PLANT': ('plant', 'duration: abc'), 'CONTROLLER': ('controller', 'tdc:\n'
                                                                 '      lp: hello')}
    for placeholder, (node, body) in files.items():
        (tmp_path / f'{node}.yaml').write_text(f'{node}:\n  ros__parameters:\n    {body}\n')
    args = [str(tmp_path / f'{files[a][0]}.yaml') if a in files else a for a in args]
    done = subprocess.run([sys.executable, '-m', module, '--ros-args', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if 'error:' in line]
    assert len(lines) == 1 and words in lines[0], done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.ros
def test_a_parameter_name_the_node_does_not_declare_is_refused_with_the_closest_names(
        tmp_path):
    typo = tmp_path / 'typo.yaml'
    typo.write_text('controller:\n  ros__parameters:\n    skyhook:\n      c_skyy: 1500.0\n')
    wildcard = tmp_path / 'wildcard.yaml'
    wildcard.write_text("'/**':\n  ros__parameters:\n    tdc.lpp: 20.0\n")
    other_node = tmp_path / 'other.yaml'
    other_node.write_text('controller:\n  ros__parameters:\n    tdc.lp: 20.0\n'
                          'plant:\n  ros__parameters:\n    scenario: bump\n')
    cases = [
        (['-p', 'controler:=tdannc'],
         '-p controler:=tdannc: no such parameter of node controller (did you mean '
         'controller?)'),
        (['-p', 'controller:tdc.lpp:=20.0'], '-p controller:tdc.lpp:=20.0: no such '),
        (['--params-file', str(typo)],
         f'{typo}: controller.ros__parameters.skyhook.c_skyy: no such parameter of node '
         'controller (did you mean skyhook.c_sky'),
        (['--params-file', str(wildcard)],
         f'{wildcard}: /**.ros__parameters.tdc.lpp: no such parameter of node controller '
         '(did you mean tdc.lp'),
        (['-p', 'zzzz:=1'], '-p zzzz:=1: no such parameter of node controller (--help '
                            'lists its parameters)'),
        # Another node's name and section are not this node's.
        (['-p', 'plant:scenario:=bump', '--params-file', str(other_node)], None)]
    for args, words in cases:
        argv = ['controller', '--ros-args', *args]
        context = Context()
        rclpy.init(args=argv, context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
        try:
            node = ControllerNode(context=context)
            try:
                if words is None:
                    check_declared(node, argv)
                    continue
                with pytest.raises(RosArgsError) as caught:
                    check_declared(node, argv)
            finally:
                node.destroy_node()
        finally:
            context.try_shutdown()
        assert str(caught.value).startswith(words), (args, str(caught.value))
        assert '\n' not in str(caught.value)


def test_a_mistyped_parameter_ends_the_node_with_status_2_before_it_runs():
    done = subprocess.run([sys.executable, '-m', 'suspension_control.nodes.controller',
                           '--ros-args', '-p', 'controler:=tdannc'], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines()[-1] == (
        'ControllerNode: error: -p controler:=tdannc: no such parameter of node controller '
        '(did you mean controller?)')
