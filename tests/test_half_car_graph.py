"""The half car on the node graph: road, plant and controller nodes equal ``run_model``."""

import contextlib
import dataclasses
import io
import json
from pathlib import Path
import subprocess
import sys

from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.testing import assert_allclose
import pytest
import rclpy
from rclpy.parameter import Parameter
from ros_harness import private_context, recorded_steps, spin_until
from sensor_msgs.msg import JointState
from suspension_control.base import GainError
from suspension_control.nodes.controller import ControllerNode
from suspension_msgs_py import bag as bags, road_layout, topics
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.nodes.recorder import RecorderNode
from suspension_msgs_py.ros import convert, qos
from suspension_msgs_py.timebase import grid_interval
from suspension_sim.app import cli
from suspension_sim.app.graph import run_graph
from suspension_sim.app.graph_plan import node_parameters, plan_graph
from suspension_sim.evaluation.model_bags import bag_model, score_model_bag
from suspension_sim.evaluation.model_run import command_column, run_model
from suspension_sim.evaluation.model_scores import model_scores, score_units
from suspension_sim.model_stepper import ModelStepper
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params
from suspension_sim.models.tracks import track_delays, track_road
from suspension_sim.nodes.model_io import model_io
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.road import chunk_of, RoadNode
from suspension_sim.scenario import load_scenario
from trajectory_msgs.msg import JointTrajectory

ROOT = Path(__file__).resolve().parent.parent
MODEL = HalfCarModel
MODEL_PARAMETER = Parameter('model', value=MODEL.NAME)


class ModelTap:
    """A test node recording a model's states, commands, applied forces, road and events."""

    def __init__(self, context):
        self.node = rclpy.create_node('model_tap', context=context)
        self.states, self.forces, self.applied, self.roads = [], [], [], []
        self.events: list[dict] = []
        subscribe = self.node.create_subscription
        subscribe(JointState, topics.STATE, self.states.append, qos.DATA_QOS)
        subscribe(JointState, topics.FORCES, self.forces.append, qos.DATA_QOS)
        subscribe(JointState, topics.APPLIED_FORCES, self.applied.append, qos.DATA_QOS)
        subscribe(JointTrajectory, topics.ROAD, self.roads.append, qos.ROAD_QOS, raw=True)
        subscribe(type(convert.event_msg(0, 'x', 'x')), topics.EVENTS,
                  lambda m: self.events.extend(convert.event_from_msg(m)), qos.EVENTS_QOS)

    def kinds(self, node: str = 'plant') -> list[str]:
        return [e['kind'] for e in self.events if e['node'] == node]

    @staticmethod
    def by_stamp(messages, names) -> tuple[np.ndarray, np.ndarray]:
        """Return the stamps (ns) and values of labelled vectors, once per stamp, in order."""
        first = {}
        for msg in messages:
            first.setdefault(convert.stamp_ns(msg.header.stamp), msg)
        stamps = sorted(first)
        return (np.array(stamps),
                np.array([convert.channel_values(first[s], names) for s in stamps]))


def run_half_car_graph(controller: str, scenario: str = 'bump', bag=None):
    """
    Spin road, plant, controller (all on the half car) and a tap; return (tap, plant).

    With ``bag`` (a new directory) a recorder records the half car's graph topics there.
    """
    with private_context() as (context, executor):
        recorders = [] if bag is None else [RecorderNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('step', value=0.001),
            Parameter('topics', value=list(topics.graph_topic_types(len(MODEL.ACTUATORS))))])]
        road = RoadNode(context=context, parameter_overrides=[
            MODEL_PARAMETER, Parameter('scenario', value=scenario)])
        plant = PlantNode(context=context, parameter_overrides=[
            MODEL_PARAMETER, Parameter('scenario', value=scenario),
            Parameter('wait_for_subscribers', value=2 + len(recorders)),
            Parameter('wait_for_recorders', value=len(recorders)),
            # The comparison needs every step answered: a stalled machine gets time.
            Parameter('command_timeout', value=30.0)])
        law = ControllerNode(context=context, parameter_overrides=[
            MODEL_PARAMETER, Parameter('controller', value=controller)])
        tap = ModelTap(context)
        nodes = (*recorders, road, plant, law, tap.node)
        for node in nodes:
            executor.add_node(node)
        assert spin_until(executor, lambda: plant.done, 180), plant.counts
        steps = plant.stepper.steps

        def stamps(messages):
            return len({convert.stamp_ns(m.header.stamp) for m in messages})

        # Every state, and the commands the plant stepped on (the last state's may follow).
        assert spin_until(executor, lambda: 'finished' in tap.kinds()
                          and stamps(tap.states) == steps + 1 and stamps(tap.forces) >= steps
                          and stamps(tap.applied) == steps, 20)
        if recorders:
            assert spin_until(executor, lambda: recorders[0].done, 60)
        for node in nodes:
            node.destroy_node()
        return tap, plant


@pytest.mark.ros
@pytest.mark.parametrize('controller', ['passive', 'skyhook', 'tdc', 'tdannc', 'vehicle_lqr',
                                        'vehicle_mpc'])
def test_the_half_car_graph_is_run_model_bit_for_bit(controller):
    tap, plant = run_half_car_graph(controller)
    reference = run_model(MODEL, 'bump', controller)
    stamps, states = tap.by_stamp(tap.states, MODEL.CHANNELS)
    assert np.array_equal(stamps, np.round(reference.t * 1e9).astype(np.int64))
    for i, name in enumerate(MODEL.CHANNELS):
        assert np.array_equal(states[:, i], reference[name]), name
    # A command answers every sample (the last one's may be in flight at the end); the
    # forces applied are run_model's.
    steps = len(stamps) - 1
    _, commands = tap.by_stamp(tap.forces, MODEL.ACTUATORS)
    _, applied = tap.by_stamp(tap.applied, MODEL.ACTUATORS)
    for i, name in enumerate(MODEL.ACTUATORS):
        assert np.array_equal(commands[:steps, i], reference[command_column(name)][:steps]), \
            name
        assert np.array_equal(applied[:, i], reference[name][:-1]), name
    if controller != 'passive':
        assert np.any(applied != 0.0)
    counts = plant.counts
    assert counts['timeouts'] == 0 and counts['steps'] == steps
    started = next(e for e in tap.events if e['node'] == 'plant' and e['kind'] == 'started')
    assert started['model'] == MODEL.NAME
    assert started['channels'].split(',') == list(MODEL.CHANNELS)
    assert started['actuators'].split(',') == list(MODEL.ACTUATORS)
    # The road carries both tracks; the rear is the front a wheelbase later.
    chunk = road_layout.decode_road(tap.roads[0], plant.stepper.grid_ns)
    assert chunk.tracks == tuple(track.name for track in MODEL.TRACKS)


def test_the_model_stepper_on_the_road_nodes_chunks_is_run_model():
    # Without ROS: the stepper fed the road node's chunks and a force per actuator, here
    # the passive 0 N, steps as run_model's loop.
    params = load_model_params(MODEL.NAME)
    scenario = load_scenario('bump')
    reference = run_model(MODEL, scenario, 'passive')
    stepper = ModelStepper(MODEL, params, params.mass_schedule(scenario.mass),
                           scenario.duration)
    roads = [track_road(scenario.road, delay)
             for delay in track_delays(MODEL, params, scenario.vehicle_speed)]
    count = 2 * params.substeps * stepper.steps + 1
    for first in range(0, count, 500):
        stepper.add_road(first, *chunk_of(roads, first, min(500, count - first),
                                          grid_interval(params.step, params.substeps)))
    values = []
    while True:
        values.append(stepper.sample().values)
        if stepper.finished:
            break
        stepper.advance((0.0, 0.0))
    values = np.array(values)
    assert not np.all(values == 0.0)
    for i, name in enumerate(MODEL.CHANNELS):
        assert np.array_equal(values[:, i], reference[name]), name


def test_the_model_stepper_refuses_a_wrong_number_of_forces_or_tracks():
    params = load_model_params(MODEL.NAME)
    stepper = ModelStepper(MODEL, params, params.mass_schedule(), 0.01)
    with pytest.raises(ValueError, match='1 road tracks for the 2'):
        stepper.add_road(0, ([0.0, 0.0, 0.0],), ([0.0, 0.0, 0.0],))
    stepper.add_road(0, ([0.0] * 3, [0.0] * 3), ([0.0] * 3, [0.0] * 3))
    with pytest.raises(ValueError, match='3 forces for the 2 actuators'):
        stepper.advance((0.0, 0.0, 0.0))


@pytest.mark.ros
def test_a_recorded_half_car_run_names_its_model_and_scores_as_run_model(tmp_path):
    path = tmp_path / 'half_car_skyhook'
    _, plant = run_half_car_graph('skyhook', bag=path)
    reader = bags.BagReader(path)
    assert reader.topics() == {topics.absolute(name): kind for name, kind in
                               topics.graph_topic_types(len(MODEL.ACTUATORS)).items()}
    assert reader.counts()[topics.absolute(topics.APPLIED_FORCES)] == plant.counts['steps']
    assert bag_model(path) == MODEL.NAME
    record = score_model_bag(path)
    # A recorder started without run_config: the configuration folder's files, said so.
    assert record.meta['config_note'] == (
        f'{path}: the bag carries no run configuration (an older bag, or a recorder started '
        f"without run_config): scenario 'bump' and {MODEL.CONFIG} taken from {config_dir()}")
    reference = run_model(MODEL, 'bump', 'skyhook')
    assert record.model == MODEL.NAME and record.controller == 'skyhook'
    # The bag's times are its stamps over 1e9, run_model's k * step: equal to rounding.
    assert np.array_equal(record.meta['t_ns'], np.round(reference.t * 1e9).astype(np.int64))
    for name in MODEL.CHANNELS:
        assert np.array_equal(record[name], reference[name]), name
    expected = model_scores(reference, MODEL, load_model_params(MODEL.NAME))
    assert record.scores.keys() == expected.keys()
    for name, value in expected.items():
        assert_allclose(record.scores[name], value, rtol=1e-9, atol=0, err_msg=name)
    assert expected['front_force_rms'] > 0.0 and expected['rear_force_rms'] > 0.0
    # suspension score reads the model from the bag and prints the model's scores.
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(['score', '--json', str(path)]) == 0
    printed = json.loads(out.getvalue())
    assert [doc['model'] for doc in printed] == [MODEL.NAME]
    assert printed[0]['scores'] == record.scores
    # A quarter-car bag beside it is refused (each model's scores apart), not mis-scored.
    assert cli.main(['score', str(path), str(ROOT / 'bags' / 'bump_passive')]) == cli.EXIT_USAGE
    assert cli.main(['score', '--window', '0.5:1', str(path)]) == cli.EXIT_USAGE


def test_the_half_car_graph_plan_gives_every_node_the_model():
    plan = plan_graph('bump', 'skyhook', model=MODEL.NAME, bag='/nonexistent/bag')
    params = node_parameters(plan, 'bump')
    assert {node: values.get('model') for node, values in params.items()} == {
        'road': MODEL.NAME, 'plant': MODEL.NAME, 'controller': MODEL.NAME, 'recorder': None}
    assert params['recorder']['topics'] == list(topics.graph_topic_types(2))
    assert topics.FORCES in params['recorder']['topics']
    assert plan.mass_text == load_model_params(MODEL.NAME).mass_schedule().describe()
    # The quarter car's plan is as before: no model named, the default topics.
    quarter = node_parameters(plan_graph('bump', 'skyhook', bag='/nonexistent/bag'), 'bump')
    assert all('model' not in values for values in quarter.values())
    assert 'topics' not in quarter['recorder']


@pytest.mark.parametrize('options, word', [
    ({'sensors': 'ideal'}, '--sensors'),
    # A quarter car's recorded road has one track, not the half car's two.
    ({'road_from': 'bags/bump_passive'}, 'tracks road, the half_car runs on front, rear'),
    ({'controller': 'external'}, 'external controller'),
    ({'controller': 'mpc_preview'}, 'road ahead'), ({'model': 'no_car'}, 'unknown')])
def test_the_half_car_graph_refuses_what_it_does_not_run(options, word):
    arguments = {'scenario': 'bump', 'controller': 'skyhook', 'model': MODEL.NAME, **options}
    with pytest.raises(ConfigError, match=word):
        plan_graph(**arguments)


def test_the_half_car_graph_plans_real_time_as_the_quarter_car_does():
    # The plant's loop at SCHED_FIFO on its core, road and recorder off it: the same
    # real-time parameters as the quarter car's graph, with the model named.
    planned = {model: node_parameters(plan_graph('bump', 'skyhook', mode='realtime',
                                                 bag='/nonexistent/bag', **options), 'bump')
               for model, options in (('half', {'model': MODEL.NAME}), ('quarter', {}))}
    for node, values in planned['quarter'].items():
        realtime = {k: v for k, v in values.items() if k.startswith('realtime.')}
        assert {k: planned['half'][node][k] for k in realtime} == realtime, node
    assert planned['half']['plant']['mode'] == 'realtime'
    assert planned['half']['plant']['model'] == MODEL.NAME


def test_a_vehicle_law_runs_on_the_half_cars_graph_only():
    plan = plan_graph('bump', 'vehicle_lqr', model=MODEL.NAME)
    assert node_parameters(plan, 'bump')['controller']['controller'] == 'vehicle_lqr'
    with pytest.raises(GainError, match="unknown controller 'vehicle_lqr'"):
        plan_graph('bump', 'vehicle_lqr')


@pytest.mark.e2e
def test_suspension_graph_model_half_car_scores_as_run_model():
    proc = subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', 'graph', '--model',
                           MODEL.NAME, '--controller', 'tdc', '--duration', '1', '--timeout',
                           '120', '--json'], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-4000:]
    report = json.loads(proc.stdout)
    assert report['finished']['steps'] == 1000 and report['finished']['timeouts'] == 0
    scenario = dataclasses.replace(load_scenario('bump'), duration=1.0, score_end=1.0)
    reference = run_model(MODEL, scenario, 'tdc')
    expected = model_scores(reference, MODEL, load_model_params(MODEL.NAME))
    assert report['scores'].keys() == expected.keys()
    for name, value in expected.items():
        assert_allclose(report['scores'][name], value, rtol=1e-9, atol=0, err_msg=name)


def test_the_plants_messages_of_the_half_car_carry_its_channels_and_actuators():
    io_ = model_io(MODEL)
    assert (io_.force_topic, io_.applied_topic) == (topics.FORCES, topics.APPLIED_FORCES)
    forces = convert.channels_msg(MODEL.ACTUATORS, (12.5, -3.0), 7_000_000)
    assert io_.force_from_msg(forces) == (7_000_000, (12.5, -3.0))
    # A command naming other actuators (or a quarter car's layout) is refused, not guessed.
    with pytest.raises(ValueError, match='force_front'):
        io_.force_from_msg(convert.channels_msg(('force',), (1.0,), 0))
    chunk = road_layout.decode_road(road_layout.encode_road(
        4, 250_000, ('front', 'rear'), ([0.1, 0.2], [0.3, 0.4]), ([1.0, 2.0], [3.0, 4.0])),
        250_000)
    assert io_.road_of(chunk) == (([0.1, 0.2], [0.3, 0.4]), ([1.0, 2.0], [3.0, 4.0]))
    # The quarter car keeps its messages.
    quarter = model_io(QuarterCarModel)
    assert (quarter.force_topic, quarter.FORCE_TYPE) == (topics.FORCE, WrenchStamped)


@pytest.mark.e2e
def test_the_half_car_runs_in_real_time_and_its_bag_scores(tmp_path):
    bag = tmp_path / 'bag'
    result = run_graph('bump', 'skyhook', mode='realtime', duration=2.0, timeout=90,
                       progress=False, bag=str(bag), model=MODEL.NAME)
    assert result.ok, (result.exit_codes, result.notes)
    finished = result.finished
    assert int(finished['steps']) == 2000
    started = next(e for e in result.record.events
                   if e['node'] == 'plant' and e['kind'] == 'started')
    assert (started['mode'], started['model']) == ('realtime', MODEL.NAME)
    # The deadlines missed are reported as counts and milliseconds (not asserted to be
    # none: the machine may be loaded).
    for key in ('late', 'missed', 'controller_misses', 'plant_held_commands', 'passive_steps'):
        assert int(finished[key]) >= 0, key
    for key in ('jitter_p50_ms', 'jitter_p99_ms', 'jitter_max_ms', 'lateness_p99_ms'):
        assert float(finished[key]) >= 0.0, key
    # 2 s of sim time on wall-clock deadlines took at least 2 s of wall time.
    assert result.loop_seconds >= 1.9
    setups = {e['node'] for e in result.record.events if e['kind'] == 'realtime_setup'}
    assert setups == {'plant', 'controller', 'road', 'recorder'}
    # The recorder, off the loop's core, got every state; the bag scores as the model's.
    assert recorded_steps(bag) == list(range(2001))
    record = score_model_bag(bag)
    assert record.model == MODEL.NAME and record.controller == 'skyhook'
    assert record.t.size == 2001
    assert list(record.scores) == list(score_units(MODEL, load_model_params(MODEL.NAME)))
    assert all(np.isfinite(value) for value in record.scores.values())
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(['score', '--json', str(bag)]) == 0
    assert json.loads(out.getvalue())[0]['scores'] == record.scores
    # suspension plot draws it from the model's declarations (tests/test_half_car_plot.py).
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(['plot', str(bag), '--out', str(tmp_path / 'figs')]) == 0
    assert (tmp_path / 'figs' / f'plot_{MODEL.NAME}_time.png').is_file()


#: The composed and road-from runs: 1 s of bump under tdc (a law per corner).
GRAPH_CONTROLLER = 'tdc'
GRAPH_DURATION = 1.0


def short_reference():
    """Return run_model's half car of GRAPH_CONTROLLER over GRAPH_DURATION s of bump."""
    scenario = dataclasses.replace(load_scenario('bump'), duration=GRAPH_DURATION,
                                   score_end=GRAPH_DURATION)
    return run_model(MODEL, scenario, GRAPH_CONTROLLER)


def assert_same_run(record, reference):
    """Assert a graph run's record has the stamps and every channel of ``reference``."""
    assert np.array_equal(np.round(record.t * 1e9), np.round(reference.t * 1e9))
    for name in MODEL.CHANNELS:
        assert np.array_equal(record[name], reference[name]), name


@pytest.fixture(scope='module')
def composed_half_car(tmp_path_factory):
    """Run the half car composed in lockstep with a recorder; return (result, bag)."""
    bag = tmp_path_factory.mktemp('composed_half_car') / 'bag'
    result = run_graph('bump', GRAPH_CONTROLLER, duration=GRAPH_DURATION, timeout=300,
                       progress=False, composed=True, bag=str(bag), model=MODEL.NAME)
    return result, bag


@pytest.mark.e2e
def test_the_composed_half_car_is_run_model_bit_for_bit(composed_half_car):
    result, bag = composed_half_car
    assert result.ok, (result.exit_codes, result.notes)
    # Road, plant and controller in the one 'plant' process.
    assert set(result.exit_codes) == {'recorder', 'plant'}
    assert result.finished['timeouts'] == 0
    reference = short_reference()
    assert_same_run(result.record, reference)
    assert np.any(reference['force_front'] != 0.0) and np.any(reference['force_rear'] != 0.0)
    # Its bag holds the half car's road, both tracks.
    assert recorded_steps(bag) == list(range(int(round(GRAPH_DURATION * 1000)) + 1))
    assert_same_run(score_model_bag(bag), reference)


@pytest.mark.e2e
@pytest.mark.parametrize('together', [False, True], ids=['separate', 'composed'])
def test_a_half_car_road_replayed_from_its_bag_drives_the_same_run(
        composed_half_car, together):
    original, bag = composed_half_car
    assert original.ok, (original.exit_codes, original.notes)
    # The scenario is the bag's; the road is the player's, beside the loop's processes or
    # the one composed of plant and controller.
    result = run_graph(None, GRAPH_CONTROLLER, duration=GRAPH_DURATION, timeout=300,
                       progress=False, road_from=str(bag), composed=together,
                       model=MODEL.NAME)
    assert result.ok, (result.exit_codes, result.notes)
    assert set(result.exit_codes) == {'player', 'plant'} | (set() if together
                                                            else {'controller'})
    assert result.record.scenario == 'bump'
    assert np.array_equal(result.record.t, original.record.t)
    for name in MODEL.CHANNELS:
        assert np.array_equal(result.record[name], original.record[name]), name
    assert result.record.scores == original.record.scores
    # The half car's road drives the half car only: the quarter car refuses it.
    with pytest.raises(ConfigError, match='tracks front, rear, the quarter_car runs on road '
                                          r'\(run it with --model half_car\)'):
        plan_graph('bump', GRAPH_CONTROLLER, road_from=str(bag))
