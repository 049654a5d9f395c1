"""
A graph run's plan: the checked inputs, the node processes and the parameters of each.

:func:`plan_graph` refuses bad inputs before any process starts (one line naming the
field); :func:`node_parameters` gives every node its parameters, from one place:
how long the road is kept ahead of a law with preview, which readers a player waits for,
the recorder's topics, the real-time placement.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import os
import sys
from typing import Any, Mapping

from suspension_control.estimators import load_loop
from suspension_control.nodes.corner_control import VehicleControl
from suspension_control.registry import controller_class
from suspension_control.vehicle_registry import is_vehicle_law
from suspension_msgs_py import topics
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.external import (ACTIVE_EVENT, ExternalController, is_external,
                                         parse_external)
from suspension_sim.app.inputs import check_gains, check_road_bag, preview_steps
from suspension_sim.app.placement import realtime_parameters
from suspension_sim.app.processes import param_arg
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params, model_class
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
from suspension_sim.sensors import load_sensors
from suspension_sim.supervisor import MODES, SupervisorSettings

MODULES = {'road': 'suspension_sim.nodes.road', 'plant': 'suspension_sim.nodes.plant',
           'sensors': 'suspension_sim.nodes.sensors',
           'controller': 'suspension_control.nodes.controller',
           'player': 'suspension_msgs_py.nodes.player',
           'recorder': 'suspension_msgs_py.nodes.recorder'}
#: Plant steps the /clock the road node follows may lag behind the plant.
CLOCK_LAG_STEPS = SupervisorSettings().clock_every
#: The longest preview the road node can serve: its deepest lead, less a chunk and the lag.
MAX_PREVIEW_STEPS = (topics.ROAD_QOS.depth - 1) * topics.ROAD_CHUNK_STEPS - CLOCK_LAG_STEPS


@dataclass(frozen=True)
class GraphPlan:
    """A validated run: what to start and how to score it."""

    scenario: Any
    controller: str
    mode: str
    mass_name: str | None
    mass_text: str
    duration: float
    window: tuple[float, float]
    step: float
    bag: str | None = None
    road_from: str | None = None
    composed: bool = False      # road, plant and controller in one process named 'plant'
    sensors: str | None = None
    external: ExternalController | None = None
    namespace: str = ''         # '/car1': every node and topic of the run under it
    preview_steps: int = 0      # plant steps of road ahead the controller reads
    model: str = QuarterCarModel.NAME   # the vehicle model every node runs

    @property
    def namespace_args(self) -> list[str]:
        """Return the ROS arguments that put a node in the run's namespace (none at the root)."""
        return ['-r', f'__ns:={self.namespace}'] if self.namespace else []

    @property
    def nodes(self) -> tuple[str, ...]:
        """Return the node processes of this run, in start order."""
        road = 'player' if self.road_from else 'road'
        # An external controller started by the user is no process of the graph.
        own = self.external is None or self.external.command
        controller = ('controller',) if own else ()
        loop = ('plant',) if self.composed else (
            (road, 'plant') + (('sensors',) if self.sensors else ()) + controller)
        if self.composed and self.road_from:
            loop = (road,) + loop
        return (('recorder',) if self.bag else ()) + loop

    def command(self, name: str, params: Mapping[str, Any]) -> list[str]:
        """Return the command line that starts node ``name`` with ``params``."""
        if name == 'controller' and self.external is not None:
            return self.external.argv()
        return [sys.executable, '-m', MODULES[name], '--ros-args', *self.namespace_args,
                *[a for k, v in params.items() for a in ('-p', param_arg(k, v))]]


def check_vehicle_law(controller: str, model) -> None:
    """Build vehicle law ``controller`` on ``model`` (GainError); refuse one with preview."""
    corners = VehicleControl(model, load_model_params(model.NAME), controller,
                             load_loop(load_model_params(model.NAME).step))
    if corners.preview:
        raise ConfigError(f'--model {model.NAME}: {controller} reads the road ahead, which '
                          'the graph gives a quarter car only')


def plan_graph(scenario: str, controller: str, mass: str | None = None,
               mode: str = 'lockstep', duration: float | None = None,
               timeout: float = 600.0, bag: str | None = None,
               road_from: str | None = None, sensors: str | None = None,
               controller_cmd: str | None = None, namespace: str | None = None,
               model: str = QuarterCarModel.NAME) -> GraphPlan:
    """Check every user input before any process starts (ConfigError / GainError)."""
    loaded = load_scenario(scenario)
    vehicle = model_class(model)      # an unknown name lists the known ones
    if vehicle is not QuarterCarModel:
        given = [option for option, value in (
            ('--sensors', sensors),
            ('an external controller', is_external(controller))) if value]
        if given:
            raise ConfigError(f'--model {vehicle.NAME}: {", ".join(given)} only run on the '
                              "quarter car's graph")
    try:
        namespace = topics.namespace_name(namespace or '')
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    external = parse_external(controller, controller_cmd)
    if external is not None:
        external = replace(external, namespace=namespace)
    # A vehicle law (one law over a model's every actuator) is checked as the node builds it.
    vehicle_law = vehicle is not QuarterCarModel and is_vehicle_law(controller)
    if vehicle_law:
        check_vehicle_law(controller, vehicle)
    elif external is None:
        controller_class(controller)
    if mode not in MODES:
        raise ConfigError(f"mode: must be one of {', '.join(MODES)} (got {mode!r})")
    plant = load_plant()
    preview = 0
    if external is None and not vehicle_law:
        check_gains(controller, plant)
        preview = preview_steps(controller, plant)
        if preview > MAX_PREVIEW_STEPS:
            raise ConfigError(f'{controller}: reads {preview * plant.step:g} s of road ahead; '
                              f'the road is published at most {MAX_PREVIEW_STEPS * plant.step:g}'
                              ' s ahead of the plant')
    if vehicle is not QuarterCarModel and preview:
        raise ConfigError(f'--model {vehicle.NAME}: {controller} reads the road ahead, which '
                          'the graph gives a quarter car only')
    mass_name = mass or loaded.mass
    if vehicle is not QuarterCarModel:
        plant = load_model_params(vehicle.NAME)
    mass_text = plant.mass_schedule(mass_name).describe()
    duration = loaded.duration if duration is None else float(duration)
    if not 0.0 < duration <= 1e6:
        raise ConfigError(f'duration: must be positive (got {duration!r})')
    if not timeout > 0.0:
        raise ConfigError(f'timeout: must be positive (got {timeout!r})')
    if duration <= loaded.score_start:
        raise ConfigError(f'duration: {duration:g} s ends before the scoring window of '
                          f'{loaded.name} starts ({loaded.score_start:g} s)')
    if bag is not None and os.path.exists(bag):
        raise ConfigError(f'{bag}: already exists; the recorder writes a new bag directory')
    if road_from is not None:
        check_road_bag(road_from, duration, plant.step, plant.substeps, vehicle)
    # A shorter run is scored up to its end.
    window = (loaded.score_start, min(loaded.score_end, duration))
    if sensors is not None:
        load_sensors(sensors)     # refused here, before any process starts
        if external is not None:
            # The user's controller reads what the sensors measure, as the built-in ones do.
            external = replace(external, state_topic=topics.MEASURED_STATE)
    return GraphPlan(loaded, controller, mode, mass, mass_text, duration, window, plant.step,
                     bag=bag, road_from=road_from, sensors=sensors, external=external,
                     namespace=namespace, preview_steps=preview, model=vehicle.NAME)


def node_parameters(plan: GraphPlan, scenario: str, wait_for_subscribers: int = 2,
                    extra_params: Mapping[str, Mapping[str, Any]] | None = None,
                    timeout: float = 600.0) -> dict[str, dict[str, Any]]:
    """Return the parameters each node is started with; ``extra_params`` (by node) win."""
    params = {
        'road': {'scenario': scenario, 'duration': plan.duration},
        'plant': {'scenario': scenario, 'mode': plan.mode, 'duration': plan.duration,
                  'wait_for_subscribers': wait_for_subscribers},
        # The plant takes its real-time measures in real-time mode by default; the
        # controller, which has no mode, is told.
        'controller': {'controller': plan.controller,
                       'realtime.enabled': plan.mode == 'realtime'},
    }
    if plan.external is not None:
        # The user's own node takes its own arguments; the plant waits for it as long as
        # the run may last when the user starts it by hand.
        params['controller'] = {}
        # Step 0 waits until the graph's watch has named the node publishing the force:
        # learnt from discovery, which a loaded machine can delay past a short run's end.
        params['plant']['wait_for_controller_name'] = True
        if not plan.external.command:
            params['plant']['startup_timeout'] = float(timeout)
    if plan.model != QuarterCarModel.NAME:
        # Every node runs the model: its state, force and road topics are the model's.
        for node in ('road', 'plant', 'controller'):
            params[node]['model'] = plan.model
    if plan.road_from:
        # The recorded road, replayed in step with the live plant, instead of the road node.
        del params['road']
        # It may publish its whole road at once and exit (all of it within its lead):
        # it first waits for every reader of the road (plant, recorder) for as long as
        # the run may last, so none misses a message once its writer is gone.
        params['player'] = {'bag': str(plan.road_from),
                            'topics': [topics.absolute(topics.ROAD)], 'mode': 'lockstep',
                            'wait_for_subscribers': (1 + bool(plan.bag)
                                                     + bool(plan.preview_steps)),
                            'startup_timeout': float(timeout)}
    if plan.preview_steps:
        # A law with preview answers a sample once the road ahead has come: the road is
        # kept published far enough ahead of the plant (road chunks, or the player's lead).
        ahead = plan.preview_steps + topics.ROAD_CHUNK_STEPS + CLOCK_LAG_STEPS
        if 'road' in params:
            params['road']['lead_chunks'] = max(topics.ROAD_LEAD_CHUNKS,
                                                -(-ahead // topics.ROAD_CHUNK_STEPS) + 1)
        else:
            params['player']['lead'] = max(1.0, ahead * plan.step)
    if plan.bag:
        # The plant starts only once the recorder has matched every topic: nothing is lost.
        params['recorder'] = {'bag': str(plan.bag), 'step': plan.step}
        params['plant']['wait_for_subscribers'] = wait_for_subscribers + 1
        params['plant']['wait_for_recorders'] = 1
        if plan.external is not None:
            # Ready once it has recorded that name: the bag names the controller.
            params['recorder']['wait_for_event'] = ACTIVE_EVENT
        if plan.model != QuarterCarModel.NAME:
            params['recorder']['topics'] = list(topics.graph_topic_types(
                len(model_class(plan.model).ACTUATORS)))
    if plan.sensors:
        # The sensors node reads the plant's state; the controller reads the sensors'.
        params['sensors'] = {'config': plan.sensors}
        params['controller']['sensors'] = True
        if plan.bag:
            params['recorder']['topics'] = list(topics.ALL_TOPIC_TYPES)
    if plan.mass_name:
        params['plant']['mass'] = plan.mass_name
    if plan.mode == 'realtime':
        # The loop on one core at SCHED_FIFO, recorder and road off it (app/placement.py).
        for node, values in realtime_parameters(plan.composed).items():
            if node in params and not (node == 'controller' and plan.external is not None):
                params[node].update(values)
    for node, values in (extra_params or {}).items():
        if node not in params:
            raise ConfigError(f'extra_params: unknown node {node!r} (nodes: '
                              f'{", ".join(params)})')
        params[node].update(values)
    return params
