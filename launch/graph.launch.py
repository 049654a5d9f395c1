"""
``ros2 launch active_suspension graph.launch.py``: road, plant and controller nodes.

The launch counterpart of ``suspension graph`` (which also scores the run): the same three
nodes with the same parameters, the run over when the plant exits after its ``finished``
event. Arguments: ``scenario`` (default bump), ``controller`` (passive), ``mass`` ('' = the
scenario's or nominal), ``mode`` (lockstep | realtime), ``duration`` (0 = the scenario's).
Example::

    ros2 launch active_suspension graph.launch.py scenario:=bump controller:=tdannc
"""

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, RegisterEventHandler,
                            TimerAction)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from suspension_control.registry import controller_names

PACKAGE = 'active_suspension'


def generate_launch_description():
    scenario = LaunchConfiguration('scenario')
    controller = LaunchConfiguration('controller')
    mass = LaunchConfiguration('mass')
    mode = LaunchConfiguration('mode')
    # Typed explicitly: a substitution is otherwise read as YAML, and '' or '3' would not
    # give the string and double parameters the nodes declare.
    duration = ParameterValue(LaunchConfiguration('duration'), value_type=float)
    as_text = {'scenario': ParameterValue(scenario, value_type=str)}

    road = Node(package=PACKAGE, executable='road', name='road', output='screen',
                parameters=[{**as_text, 'duration': duration}])
    plant = Node(package=PACKAGE, executable='plant', name='plant', output='screen',
                 parameters=[{**as_text, 'duration': duration,
                              'mass': ParameterValue(mass, value_type=str),
                              'mode': ParameterValue(mode, value_type=str),
                              # The controller is the one state subscriber to wait for;
                              # a recorder joining later still gets the events.
                              'wait_for_subscribers': 1}])
    law = Node(package=PACKAGE, executable='controller', name='controller', output='screen',
               parameters=[{'controller': ParameterValue(controller, value_type=str)}])

    # The plant exits by itself once the run is over; the others are then stopped (SIGINT,
    # then SIGTERM after sigterm_timeout) by the launch shutdown. The road ends by itself on
    # the plant's 'finished' event: a moment's wait keeps the SIGINT out of its clean-up.
    end_with_plant = RegisterEventHandler(OnProcessExit(
        target_action=plant,
        on_exit=[LogInfo(msg='plant exited: shutting the graph down'),
                 TimerAction(period=1.0, actions=[
                     EmitEvent(event=Shutdown(reason='plant exited'))])]))

    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='bump',
                              description='scenario name in config/scenarios or a YAML path'),
        DeclareLaunchArgument('controller', default_value='passive',
                              choices=controller_names(), description='control law'),
        DeclareLaunchArgument('mass', default_value='',
                              description="sprung-mass schedule of plant.yaml ('' = the "
                                          "scenario's or nominal)"),
        DeclareLaunchArgument('mode', default_value='lockstep',
                              choices=['lockstep', 'realtime'],
                              description='lockstep (deterministic) or realtime'),
        DeclareLaunchArgument('duration', default_value='0.0',
                              description="sim time to run, s (0 = the scenario's)"),
        road,
        plant,
        law,
        end_with_plant,
    ])
