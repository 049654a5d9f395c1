"""``suspension param list|get|set``: a running node's parameters without ros2cli."""

import os
import signal
import subprocess
import sys

import pytest
from suspension_sim.app.cli import main
from suspension_sim.app.params_client import parse_value, run_param

pytestmark = pytest.mark.e2e


@pytest.fixture(scope='module')
def controller_node():
    """Run a controller node process on the test run's domain; stop it afterwards."""
    proc = subprocess.Popen([sys.executable, '-m', 'suspension_control.nodes.controller'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    yield proc
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=30) == 0, proc.stderr.read()


def _lines(*args, timeout=60.0):
    out = []
    status = run_param(*args, timeout=timeout, out=out.append)
    return status, out


def test_list_get_set_and_a_refusal_with_its_reason(controller_node):
    status, names = _lines('list', 'controller')
    assert status == 0
    assert '  controller' in names and '  tdannc.xi' in names and '  skyhook.c_sky' in names
    assert _lines('get', '/controller', 'controller') == (0, ['controller (string): passive'])
    # An integer is taken for a float gain, as from `ros2 param set`.
    assert _lines('set', 'controller', 'skyhook.c_sky', '1500') == (
        0, ['Set parameter successful'])
    assert _lines('get', 'controller', 'skyhook.c_sky') == (
        0, ['skyhook.c_sky (double): 1500.0'])
    status, out = _lines('set', 'controller', 'tdannc.xi', '-1.0')
    assert status == 1 and out[0].startswith('Setting parameter failed: ')
    assert 'xi' in out[0]
    assert _lines('get', 'controller', 'no_such')[0] == 1
    assert _lines('set', 'controller', 'skyhook.c_skyy', '1500') == (1, [
        'Setting parameter failed: /controller has no parameter skyhook.c_skyy (did you mean '
        'skyhook.c_sky, smc.c_sky?)'])


def test_an_absent_node_is_one_line(capfd):
    # capfd: rclpy's EventsExecutor enables faulthandler, which needs a real stderr.
    assert main(['param', 'list', 'nobody_here', '--timeout', '1']) == 1
    assert capfd.readouterr().err.strip().splitlines()[-1] == (
        'suspension param: error: /nobody_here: no such node (its parameter services did '
        'not appear within 1 s); suspension graph runs in a ROS domain of its own: set '
        'ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE as its first line says')
    assert main(['param', 'set', 'controller', 'x']) == 2


def test_values_are_typed_as_ros2_param_set_types_them():
    assert parse_value('600') == 600 and parse_value('600.0') == 600.0
    assert parse_value('true') is True and parse_value('[1.0, 2.0]') == [1.0, 2.0]
    assert parse_value('tdannc') == 'tdannc' and parse_value('{a: 1}') == '{a: 1}'
