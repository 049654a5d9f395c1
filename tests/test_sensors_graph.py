"""Road, plant, sensors and controller nodes in one process equal ``simulate`` bit for bit."""

from dataclasses import replace

import numpy as np
from numpy.testing import assert_array_equal
import pytest
from rclpy.parameter import Parameter
from ros_harness import private_context, spin_until, Tap
from suspension_control.estimators import loop_settings
from suspension_control.nodes.controller import ControllerNode
from suspension_control.registry import controller_names
from suspension_sim.evaluation.simulate import run
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.road import RoadNode
from suspension_sim.nodes.sensors import SensorsNode
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import load_sensors

pytestmark = pytest.mark.ros

DURATION = 0.4      # s: long enough for the bump (0.2 s) and the filters to matter


def run_with_sensors(controller, mode, sensors='realistic', rate=1000.0, plant_options=()):
    """Spin road, plant, sensors, controller and a tap until the plant finishes."""
    with private_context() as (context, executor):
        common = [Parameter('scenario', value='bump'), Parameter('duration', value=DURATION)]
        nodes = [
            RoadNode(context=context, parameter_overrides=common),
            PlantNode(context=context, parameter_overrides=[
                *common, Parameter('wait_for_subscribers', value=2),
                *(Parameter(name, value=value) for name, value in plant_options)]),
            SensorsNode(context=context, parameter_overrides=[
                Parameter('config', value=sensors)]),
            ControllerNode(context=context, parameter_overrides=[
                Parameter('controller', value=controller), Parameter('sensors', value=True),
                Parameter('rate', value=rate),
                Parameter(f'measurement.{controller}', value=mode)]),
        ]
        plant = nodes[1]
        tap = Tap(context)
        for node in (*nodes, tap.node):
            executor.add_node(node)
        assert spin_until(executor, lambda: plant.done, 120), plant.counts
        steps = plant.stepper.steps
        assert spin_until(executor, lambda: 'finished' in tap.kinds()
                          and len(tap.state_arrays()['t_ns']) == steps + 1, 20)
        for node in (*nodes, tap.node):
            node.destroy_node()
        return tap, plant


def assert_equal_to_simulate(tap, controller, mode, sensors, divider=1, plant=None):
    scenario = replace(load_scenario('bump'), duration=DURATION, score_end=DURATION)
    reference = run(scenario, controller, sensors=sensors, plant=plant,
                    loop=loop_settings(divider, measurement={controller: mode}))
    states = tap.state_arrays()
    assert_array_equal(states['t_ns'], np.round(reference.t * 1e9).astype(int))
    for name in ('body_position', 'wheel_position', 'body_acceleration', 'deflection',
                 'tire_load', 'applied_force'):
        assert_array_equal(states[name], reference[name], err_msg=name)
    assert_array_equal(tap.applied_array(), reference['force'][:-1])


@pytest.mark.parametrize('mode', ['ideal', 'estimated'])
@pytest.mark.parametrize('controller', controller_names())
def test_graph_with_sensors_equals_simulate_bit_for_bit(controller, mode):
    tap, _ = run_with_sensors(controller, mode)
    assert_equal_to_simulate(tap, controller, mode, 'realistic')


def test_graph_with_sensors_at_200_hz_equals_simulate():
    tap, _ = run_with_sensors('tdc', 'estimated', rate=200.0)
    assert_equal_to_simulate(tap, 'tdc', 'estimated', 'realistic', divider=5)
    blocks = tap.applied_array().reshape(-1, 5)      # held for 5 plant steps
    assert np.all(blocks == blocks[:, :1]) and len(np.unique(blocks[:, 0])) > 10


def test_ideal_sensors_node_changes_nothing():
    tap, _ = run_with_sensors('tdannc', 'ideal', sensors='ideal')
    scenario = replace(load_scenario('bump'), duration=DURATION, score_end=DURATION)
    reference = run(scenario, 'tdannc')
    assert_array_equal(tap.state_arrays()['body_acceleration'], reference['body_acceleration'])


def test_graph_with_actuator_and_limits_set_on_the_plant_node_equals_simulate():
    options = (('actuator.bandwidth', 20), ('actuator.rate_limit', 5.0e4),
               ('actuator.delay', 2), ('bump_stop.enabled', True), ('tire.liftoff', True))
    tap, plant = run_with_sensors('tdc', 'estimated', plant_options=options)
    assert plant.stepper.params.actuator_bandwidth == 20.0 and plant.stepper.params.bump_stop
    params = replace(load_plant(), actuator_bandwidth=20.0, actuator_rate_limit=5.0e4,
                     actuator_delay=2, bump_stop=True, tire_liftoff=True)
    assert_equal_to_simulate(tap, 'tdc', 'estimated', 'realistic', plant=params)


def test_sensor_fields_set_on_the_node_equal_the_same_file(tmp_path):
    path = tmp_path / 'custom.yaml'
    path.write_text('seed: 5\nbody_acceleration: {noise_density: 300.0, bandwidth: 30.0, '
                    'delay: 2}\ndeflection: {resolution: 1.0e-4}\n')
    with private_context() as (context, _):
        node = SensorsNode(context=context, parameter_overrides=[
            Parameter('config', value='ideal'), Parameter('seed', value=5),
            Parameter('body_acceleration.noise_density', value=300.0),
            Parameter('body_acceleration.bandwidth', value=30),
            Parameter('body_acceleration.delay', value=2),
            Parameter('deflection.resolution', value=1.0e-4)])
        config = node.driver.sensors.config
        node.destroy_node()
    assert replace(config, name='custom') == load_sensors(path)
