"""
``ros2 launch active_suspension graph.launch.py``: the node graph of ``suspension graph``.

The launch counterpart of ``suspension graph`` (which also scores the run): the same nodes
with the same parameters, each node reading its ROS parameter file of ``config/ros``
(generated from ``config/``), the run over when the plant has exited after its
``finished`` event and, when recording, the recorder too. Arguments:

- ``scenario`` (default bump), ``controller`` (passive), ``mass`` ('' = the scenario's or
  nominal), ``mode`` (lockstep | realtime), ``duration`` (0 = the scenario's);
- ``sensors`` ('' = none): a sensor set of ``config/sensors`` (ideal, realistic); the
  sensors node sits between plant and controller, which reads the measured state;
- ``recorder`` (false) and ``bag`` ('' = ``runs/<scenario>_<controller>_<time>``): record
  the run into a new bag directory; a ``bag`` alone turns the recorder on;
- ``controller_cmd`` ('' = the project's controller node): start your own controller with
  this command instead; ``controller:=external`` starts none (you start yours yourself),
  ``external:NAME`` expects it under that node name. A ``controller_watch`` node names the
  node publishing the force in a ``controller_active`` event, as ``suspension graph``
  does; the plant waits for it before step 0 and a bag of the run keeps it;
- ``namespace`` ('' = none): every node in this namespace and so every topic under it
  (``/car1/suspension/state``, the sim clock ``/car1/clock``), so that two graphs share one
  ROS domain; the bag holds the topics under their root names all the same.

Example::

    ros2 launch active_suspension graph.launch.py controller:=tdannc bag:=runs/bump_tdannc
"""

import shlex
import time

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, ExecuteProcess, LogInfo,
                            OpaqueFunction, RegisterEventHandler, TimerAction)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from suspension_control.registry import controller_names
from suspension_msgs_py import topics
from suspension_msgs_py.config import config_dir
from suspension_sim.app.controller_watch import NAME as WATCH
from suspension_sim.app.external import ACTIVE_EVENT, ExternalController, is_external
from suspension_sim.params import load_plant

PACKAGE = 'active_suspension'
TRUE = ('true', '1', 'yes', 'on')
#: s the plant waits for a controller started by hand (``suspension graph``'s run timeout).
USER_STARTUP_TIMEOUT = 600.0

#: The arguments: name, default, description.
ARGUMENTS = (
    ('scenario', 'bump', 'scenario name in config/scenarios or a YAML path'),
    ('controller', 'passive', f"control law: one of {', '.join(controller_names())}, or "
                              'external[:NAME] (a controller you start yourself)'),
    ('mass', '', "sprung-mass schedule of plant.yaml ('' = the scenario's or nominal)"),
    ('mode', 'lockstep', 'lockstep (deterministic) or realtime'),
    ('duration', '0.0', "sim time to run, s (0 = the scenario's)"),
    ('sensors', '', "sensor set of config/sensors between plant and controller ('' = none)"),
    ('recorder', 'false', 'record every topic of the run into a new bag directory'),
    ('bag', '', "the bag directory ('' = runs/<scenario>_<controller>_<time>); turns the "
                'recorder on'),
    ('controller_cmd', '', "start your own controller with this command ('' = the "
                           "project's controller node)"),
    ('namespace', '', "put every node and topic under this namespace ('' = none)"),
)


def params_file(name):
    """Return the path of ``config/ros/<name>`` (the nodes' generated parameter files)."""
    return str(config_dir() / 'ros' / name)


def graph_actions(scenario='bump', controller='passive', mass='', mode='lockstep',
                  duration='0.0', sensors='', recorder='false', bag='', controller_cmd='',
                  namespace=''):
    """Return the launch actions of one graph for these (text) argument values."""
    # The contract's names are relative: the node's namespace moves them all.
    namespace = topics.namespace_name(namespace)
    where = {'namespace': namespace} if namespace else {}
    duration = float(duration)
    recording = recorder.lower() in TRUE or bool(bag)
    if recording and not bag:
        bag = (f"runs/{scenario.rsplit('/', 1)[-1]}_{controller.replace(':', '_')}_"
               f"{time.strftime('%Y%m%d-%H%M%S')}")
    external = bool(controller_cmd) or is_external(controller)
    state_topic = topics.MEASURED_STATE if sensors else topics.STATE

    def node(executable, files, params):
        return Node(package=PACKAGE, executable=executable, name=executable, output='screen',
                    parameters=[*map(params_file, files), params], **where)

    # The plant waits for its state subscribers (the controller, or the sensors node, and a
    # recorder) and for the recorder's 'recorder_ready' before step 0: nothing is lost.
    plant_params = {'scenario': scenario, 'duration': duration, 'mass': mass, 'mode': mode,
                    'wait_for_subscribers': 1 + recording,
                    'wait_for_recorders': int(recording)}
    if external:
        # Step 0 waits for the watch's controller_active event, which names the controller
        # (learnt from discovery); one started by hand may come as late as the run may last.
        plant_params['wait_for_controller_name'] = True
        if not controller_cmd:
            plant_params['startup_timeout'] = USER_STARTUP_TIMEOUT
    # The processes whose exit ends the run (see below).
    ending = {'plant': node('plant', ['plant.yaml'], plant_params)}
    actions = [node('road', [], {'scenario': scenario, 'duration': duration}),
               ending['plant']]
    if sensors:
        # A set of config/sensors has its parameter file; a YAML path of one's own has none.
        shipped = (config_dir() / 'ros' / f'sensors_{sensors}.yaml').is_file()
        actions.append(node('sensors', [f'sensors_{sensors}.yaml'] if shipped else [],
                            {'config': sensors}))
    if recording:
        recorded = topics.ALL_TOPIC_TYPES if sensors else topics.TOPIC_TYPES
        recording_params = {'bag': bag, 'topics': list(recorded), 'step': load_plant().step}
        if external:
            # Ready once it has recorded the controller's name: the bag names it.
            recording_params['wait_for_event'] = ACTIVE_EVENT
        ending['recorder'] = node('recorder', [], recording_params)
        actions.append(ending['recorder'])
    if controller_cmd:
        # In the namespace, reading the measured state with sensors, as `suspension graph`
        # starts it (suspension_sim/app/external.py).
        user = ExternalController(None, tuple(shlex.split(controller_cmd)), state_topic,
                                  namespace)
        actions.append(ExecuteProcess(cmd=user.argv(), name='controller', output='screen'))
    if external:
        actions.append(node(WATCH, [], {'name': controller.partition(':')[2],
                                        'command': controller_cmd, 'state_topic': state_topic}))
    else:
        actions.append(node('controller', ['controller.yaml'],
                            {'controller': controller, 'sensors': bool(sensors),
                             'realtime.enabled': mode == 'realtime'}))
    # The run is over once the plant has exited and, when recording, the recorder too (it
    # ends by itself after the plant's 'finished', once it has every topic's last samples,
    # within its bounded tail wait): a shutdown before that would cut the bag's end. The
    # others are then stopped (SIGINT, then SIGTERM after sigterm_timeout) by the launch
    # shutdown. The road ends by itself on the plant's 'finished' event: a moment's wait
    # keeps the SIGINT out of its clean-up.
    exited: set[str] = set()

    def ended(name: str):
        def on_exit(event, context):
            exited.add(name)
            if exited != set(ending):
                return None
            return [LogInfo(msg=f'{" and ".join(sorted(exited))} exited: shutting the graph '
                                'down'),
                    TimerAction(period=1.0, actions=[
                        EmitEvent(event=Shutdown(reason='the run is over'))])]
        return on_exit

    for name, action in ending.items():
        actions.append(RegisterEventHandler(OnProcessExit(target_action=action,
                                                          on_exit=ended(name))))
    return actions


def _setup(context):
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return graph_actions(**values)


def generate_launch_description():
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in ARGUMENTS],
        OpaqueFunction(function=_setup),
    ])
