"""The controller node: answers, bumpless switches, refused parameters, descriptors."""

import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
from types import SimpleNamespace

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from ros_harness import spin_until as harness_spin_until
from sensor_msgs.msg import JointState
from suspension_control.base import PlantContext
from suspension_control.measurement import Measurement
from suspension_control.nodes.controller import ControllerNode, ROS_TYPES
from suspension_control.registry import (controller_class, controller_names, create_controller,
                                         load_gains)
from suspension_msgs_py import topics
from suspension_msgs_py.config import config_dir
from suspension_msgs_py.ros import convert, qos
from suspension_msgs_py.ros.runner import StartupError
from suspension_sim.params import load_plant
from suspension_sim.plant import PlantSample
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.ros

STEP_NS = 1_000_000
REPO = Path(__file__).resolve().parent.parent


def needs(*names):
    missing = [n for n in names if n not in controller_names()]
    if missing:
        pytest.skip(f'controller(s) not registered: {", ".join(missing)}')


def sample(k, applied_force=0.0, **changes):
    """Return a plausible plant sample at step ``k``, different at every step."""
    values = {'t': k * 1e-3, 'body_position': 0.01 + 1e-3 * k, 'body_velocity': 0.2 - 0.01 * k,
              'body_acceleration': -1.5 + 0.1 * k, 'wheel_position': 0.004 * k,
              'wheel_velocity': 0.05, 'wheel_acceleration': 3.0,
              'deflection': 0.01 - 0.004 * k, 'tire_load': 1100.0, 'road_height': 0.002,
              'road_velocity': 0.1, 'applied_force': applied_force, 'sprung_mass': 94.38}
    values.update(changes)
    return PlantSample(**values)


@pytest.fixture
def ros():
    """Return a private context and executor; every node added is destroyed afterwards."""
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    executor = EventsExecutor(context=context)
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node

    def spin_until(done, timeout=10.0):
        return harness_spin_until(executor, done, timeout)

    def controller(**overrides):
        """Return a ControllerNode; dotted names pass as ``**{'tdc.lp': 12.0}``."""
        return add(ControllerNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()]))

    yield SimpleNamespace(context=context, add=add, spin_until=spin_until,
                          controller=controller)
    for node in nodes:
        node.destroy_node()
    executor.shutdown()
    context.try_shutdown()


class Probe:
    """A test node playing the plant: publishes states, records forces and events."""

    def __init__(self, ros, controller):
        self.ros = ros
        self.node = ros.add(rclpy.create_node('probe', context=ros.context))
        self.state_pub = self.node.create_publisher(JointState, topics.STATE, qos.DATA_QOS)
        self.forces = []
        self.events = []
        self.node.create_subscription(
            WrenchStamped, topics.FORCE,
            lambda m: self.forces.append(convert.force_from_msg(m)), qos.DATA_QOS)
        self.node.create_subscription(
            DiagnosticArray, topics.EVENTS,
            lambda m: self.events.extend(convert.event_from_msg(m)), qos.EVENTS_QOS)
        assert ros.spin_until(lambda: self.state_pub.get_subscription_count() >= 1
                              and controller.force_pub.get_subscription_count() >= 1
                              and controller.events_pub.get_subscription_count() >= 1)

    def flat_road(self, steps):
        """Publish a flat road over plant steps 0 .. ``steps`` (the road ahead of a preview)."""
        plant = load_plant()
        per = 2 * plant.substeps
        road_pub = self.node.create_publisher(JointTrajectory, topics.ROAD, qos.ROAD_QOS)
        zeros = [0.0] * (steps * per + 1)
        road_pub.publish(convert.road_msg(0, STEP_NS // per, ['road'], [zeros], [zeros]))

    def answer(self, msg):
        """Publish one state message and return the ``(stamp_ns, force)`` answering it."""
        count = len(self.forces)
        self.state_pub.publish(msg)
        assert self.ros.spin_until(lambda: len(self.forces) > count), 'no force answered'
        return self.forces[-1]

    def kinds(self):
        return [e['kind'] for e in self.events]


def pure_controller(name, previous_force=0.0):
    context = PlantContext.of(load_plant())
    return create_controller(name, load_gains(name), context, previous_force), context


# -- (1) answers -------------------------------------------------------------------------
@pytest.mark.parametrize('name', controller_names())
def test_answers_each_state_like_the_pure_controller(ros, name):
    node = ros.controller(controller=name)
    probe = Probe(ros, node)
    law, context = pure_controller(name)
    if law.preview_steps():
        # A law with preview answers once the road ahead has come: a flat one, for both.
        probe.flat_road(law.preview_steps() + 8)
        law.road_ahead = np.zeros(law.preview_steps())
    applied = 0.0
    for k in range(4):
        state = sample(k, applied_force=applied)
        expected = law.update(k * STEP_NS / 1e9, context.step, Measurement.from_sample(state))
        ns, force = probe.answer(convert.state_msg(state, k * STEP_NS))
        assert ns == k * STEP_NS
        assert force == expected                      # exactly: same law, same inputs
        if k == 0:
            # A re-offered sample is answered again without stepping the law twice.
            assert probe.answer(convert.state_msg(state, 0)) == (0, expected)
        applied = max(-context.force_limit, min(context.force_limit, force))


def test_a_foreign_state_layout_is_ignored(ros):
    node = ros.controller()
    probe = Probe(ros, node)
    probe.state_pub.publish(JointState(name=['x'], position=[1.0]))
    assert probe.answer(convert.state_msg(sample(3), 3 * STEP_NS))[0] == 3 * STEP_NS
    ros.spin_until(lambda: False, 0.3)
    assert len(probe.forces) == 1 and node.foreign_warned


@pytest.mark.faults
def test_faults_are_reported_first_then_once_per_simulated_second(ros):
    node = ros.controller()
    probe = Probe(ros, node)
    for t_ms in (0, 1, 500, 1000):
        ns = t_ms * STEP_NS
        bad = sample(t_ms, body_position=math.nan)
        assert probe.answer(convert.state_msg(bad, ns)) == (ns, 0.0)
    assert probe.answer(convert.state_msg(sample(1001), 1001 * STEP_NS))[1] == 0.0
    assert ros.spin_until(lambda: probe.kinds().count('controller_fault') == 2)
    ros.spin_until(lambda: False, 0.3)
    faults = [e for e in probe.events if e['kind'] == 'controller_fault']
    assert [e['t'] for e in faults] == [0.0, 1.0]
    assert faults[0]['reason'] == 'non-finite measurement' and faults[0]['level'] == 'error'
    assert node.law.faults == 4


# -- (2) switching -----------------------------------------------------------------------
def test_controller_switch_is_bumpless_and_announced(ros):
    needs('tdc')
    node = ros.controller(controller='passive')
    probe = Probe(ros, node)
    probe.answer(convert.state_msg(sample(0, applied_force=150.0), 0))
    probe.answer(convert.state_msg(sample(1, applied_force=150.0), STEP_NS))
    result, = node.set_parameters([Parameter('controller', value='tdc')])
    assert result.successful, result.reason
    # The force for sample 1 is already out: the new law takes over at the next sample,
    # from the force the plant reports applied there, as suspension_sim.run's Switch does.
    assert node.controller == 'tdc' and isinstance(node.law, controller_class('passive'))
    law, context = pure_controller('tdc', previous_force=150.0)
    state = sample(2, applied_force=150.0)
    expected = law.update(2e-3, context.step, Measurement.from_sample(state))
    assert probe.answer(convert.state_msg(state, 2 * STEP_NS)) == (2 * STEP_NS, expected)
    assert isinstance(node.law, controller_class('tdc'))
    assert ros.spin_until(lambda: 'controller_switch' in probe.kinds())
    event, = (e for e in probe.events if e['kind'] == 'controller_switch')
    assert (event['from'], event['to'], event['t'], event['node']) == \
        ('passive', 'tdc', 0.002, 'controller')
    # A fault after the switch: the same node logs and reports at another severity.
    bad = convert.state_msg(sample(3, body_position=math.nan), 3 * STEP_NS)
    assert probe.answer(bad) == (3 * STEP_NS, 0.0)
    assert ros.spin_until(lambda: 'controller_fault' in probe.kinds())


def test_gains_of_the_active_law_restart_it_those_of_another_are_stored(ros):
    needs('tdc', 'pid')
    node = ros.controller(controller='tdc')
    probe = Probe(ros, node)
    running = node.law
    result, = node.set_parameters([Parameter('pid.kp', value=1.0)])
    assert result.successful and node.law is running and node.gains['pid']['kp'] == 1.0
    result, = node.set_parameters([Parameter('tdc.lp', value=12.0)])
    assert result.successful and node.law is running      # takes effect at the next sample
    probe.answer(convert.state_msg(sample(0), 0))
    assert node.law is not running and node.law.gains['lp'] == 12.0
    assert not running.active
    assert ros.spin_until(lambda: 'gains_changed' in probe.kinds())
    event, = (e for e in probe.events if e['kind'] == 'gains_changed')
    assert event['controller'] == 'tdc' and float(event['tdc.lp']) == 12.0
    assert 'pid.kp' not in event


@pytest.mark.parametrize('at_start', [True, False])
def test_an_integer_is_taken_for_a_float_gain(ros, at_start):
    needs('tdc')
    if at_start:                                   # -p tdc.mass_estimate:=100
        node = ros.controller(**{'tdc.mass_estimate': 100})
    else:                                          # ros2 param set ... tdc.mass_estimate 100
        node = ros.controller()
        result, = node.set_parameters([Parameter('tdc.mass_estimate', value=100)])
        assert result.successful, result.reason
    param = node.get_parameter('tdc.mass_estimate')
    assert param.type_ == Parameter.Type.DOUBLE and param.value == 100.0
    assert node.gains['tdc']['mass_estimate'] == 100.0
    assert node.describe_parameter('tdc.mass_estimate').type == Parameter.Type.DOUBLE.value


# -- (3) refused parameters --------------------------------------------------------------
REFUSED = [
    # (needed controllers, parameter, text the reason must contain)
    ((), Parameter('controller', value='nonsense'), "unknown controller 'nonsense' (valid:"),
    (('tdc',), Parameter('tdc.mass_estimate', value=500.0), 'tdc.mass_estimate: M_bar'),
    (('tdannc',), Parameter('tdannc.xi', value=-1.0), 'tdannc.xi'),
    (('tdc',), Parameter('tdc.lp', value='fast'), 'tdc.lp: expected a number'),
    (('tdc',), Parameter('tdc.lp', value=True), 'tdc.lp'),
    (('tdc',), Parameter('tdc.lp'), 'tdc.lp'),                     # NOT_SET: undeclaring
    (('tdannc',), Parameter('tdannc.gamma', value=[1.0, 0.0]), 'tdannc.gamma'),
    (('tdannc',), Parameter('tdannc.gamma_preset', value='best'), 'tdannc.gamma_preset'),
]


@pytest.mark.parametrize('needed, param, reason', REFUSED,
                         ids=[f'{p.name}={p.value!r}' for _, p, _ in REFUSED])
@pytest.mark.faults
def test_refused_parameters_change_nothing(ros, needed, param, reason):
    needs('tdannc', *needed)
    node = ros.controller(controller='tdannc')
    law, gains = node.law, {k: dict(v) for k, v in node.gains.items()}
    before = {p: node.get_parameter(p) for p in node.specs}
    result, = node.set_parameters([param])
    assert not result.successful
    assert reason in result.reason
    assert node.controller == 'tdannc' and node.law is law and law.active
    assert node.gains == gains
    assert node.get_parameter('controller').value == 'tdannc'
    for name, spec in node.specs.items():
        assert node.get_parameter(name).value == before[name].value
        assert node.describe_parameter(name).type == ROS_TYPES[spec.kind].value


def test_an_atomic_set_with_one_bad_value_changes_nothing(ros):
    needs('tdc')
    node = ros.controller(controller='tdc')
    law = node.law
    result = node.set_parameters_atomically([Parameter('tdc.lp', value=20.0),
                                             Parameter('tdc.mass_estimate', value=500.0)])
    assert not result.successful and 'mass_estimate' in result.reason
    assert node.law is law and node.get_parameter('tdc.lp').value == law.gains['lp']


# -- (4) refused at start ----------------------------------------------------------------
@pytest.mark.parametrize('needed, overrides, message', [
    ('tdc', {'tdc.mass_estimate': 500.0}, 'tdc.mass_estimate: M_bar = 500 kg'),
    ('tdannc', {'tdannc.xi': -1.0}, 'tdannc.xi'),
    ('tdc', {'tdc.lp': 'fast'}, 'tdc.lp: expected a number'),
    ('passive', {'controller': 'nonsense'}, "controller: unknown controller 'nonsense'"),
    ('passive', {'controller': 5}, "'controller'"),
])
def test_invalid_start_values_are_refused(ros, needed, overrides, message):
    needs(needed)
    with pytest.raises(StartupError) as caught:
        ros.controller(**overrides)
    assert message in str(caught.value) and '\n' not in str(caught.value)


def test_a_bad_controllers_file_is_refused(ros, tmp_path):
    needs('tdc')
    shutil.copy(config_dir() / 'plant.yaml', tmp_path / 'plant.yaml')
    text = (config_dir() / 'controllers.yaml').read_text()
    (tmp_path / 'controllers.yaml').write_text(
        text.replace('mass_estimate: 94.38', 'mass_estimate: 500.0'))
    with pytest.raises(StartupError, match=r'controllers\.yaml: \w+\.mass_estimate: M_bar'):
        ros.controller(config_dir=str(tmp_path))


def test_start_refusal_exits_2_with_one_line():
    needs('tdc')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    proc = subprocess.run(
        [sys.executable, '-m', 'suspension_control.nodes.controller', '--ros-args',
         '-p', 'tdc.mass_estimate:=500.0'], env=env, capture_output=True, text=True,
        timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and 'tdc.mass_estimate' in proc.stderr


# -- (5) declared parameters -------------------------------------------------------------
def test_every_gain_is_declared_with_its_spec(ros):
    node = ros.controller()
    names = controller_names()
    described = node.describe_parameter('controller')
    # The laws are listed once, as the constraint (as a choice gain's are), not again in
    # the description: --help and ros2 param describe show both.
    assert all(name in described.additional_constraints for name in names)
    assert 'one of' not in described.description
    for name in names:
        defaults = controller_class(name).validate(load_gains(name), node.plant_context)
        for spec in controller_class(name).GAINS:
            key = f'{name}.{spec.name}'
            d = node.describe_parameter(key)
            assert spec.description in d.description, key
            assert d.type == ROS_TYPES[spec.kind].value and not d.read_only, key
            value = node.get_parameter(key).value
            assert (list(value) if spec.kind == 'float_list' else value) == \
                (list(defaults[spec.name]) if spec.kind == 'float_list'
                 else defaults[spec.name]), key
            bounded = spec.minimum is not None and spec.maximum is not None
            if spec.kind == 'float' and bounded:
                r, = d.floating_point_range
                assert (r.from_value, r.to_value) == (spec.minimum, spec.maximum), key
            elif spec.kind == 'int' and bounded:
                r, = d.integer_range
                assert (r.from_value, r.to_value) == (spec.minimum, spec.maximum), key
            else:
                assert not d.floating_point_range and not d.integer_range, key
            for bound in (spec.minimum, spec.maximum):
                if bound is not None:
                    assert f'{bound:g}' in d.additional_constraints, key
            for choice in spec.choices:
                assert choice in d.additional_constraints, key
