"""
Controller node: a thin ROS shell over the pure control laws of ``suspension_control``.

Every ``/suspension/state`` sample is answered with one ``/suspension/force`` command
stamped like the sample. The ``controller`` parameter picks the law; every gain of every
registered law is a parameter ``<controller>.<gain>`` (defaults from ``controllers.yaml``).
A change is checked by the law's own ``validate`` (its GainSpec table plus cross-gain
checks against the plant's mass range) and, when accepted, applied bumplessly. The law runs
in a :class:`~suspension_control.estimators.ControlLoop` (its rate and measurement mode,
from the ``loop`` section of ``controllers.yaml``); with ``sensors:=true`` it reads the
sensors node's measured state instead of the plant's. Like the road and the recorder, it
ends by itself (status 0) once the plant reports ``finished``: a run's node stops with it.

The ``model`` parameter names the plant's vehicle model (default the quarter car). For a
model with several corners (the half car) every corner runs its own instance of the law on
its own quarter car (:mod:`suspension_control.nodes.corner_control`, as ``suspension
simulate --model`` does), and each state message (the model's channels) is answered with
one force per actuator on ``topics.FORCES``; the law and its gains are then fixed for the
run (a change is refused), and laws that read the road ahead are refused at start-up.
"""

from __future__ import annotations

import math
import sys
from typing import Any, Mapping

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from suspension_control.base import GainError, GainSpec, PlantContext
from suspension_control.estimators import (ControlLoop, ESTIMATORS, load_loop, loop_settings,
                                           MODES)
from suspension_control.measurement import Measurement
from suspension_control.nodes.corner_control import CornerControl, VehicleControl
from suspension_control.preview import RoadAhead
from suspension_control.registry import (controller_class, controller_names, create_controller,
                                         load_gains)
from suspension_control.vehicle_registry import is_vehicle_law, load_vehicle_gains, VEHICLE_LAWS
from suspension_msgs_py import road_layout, timebase, topics
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.ros import convert, qos, realtime_node
from suspension_msgs_py.ros.events import publish_event
from suspension_msgs_py.ros.runner import run_node, StartupError
from suspension_msgs_py.topics import PASSIVE_FORCE
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params, model_class, model_names
from suspension_sim.params import load_plant
from trajectory_msgs.msg import JointTrajectory

#: The ROS parameter type each GainSpec kind is declared as.
ROS_TYPES = {'float': Parameter.Type.DOUBLE, 'int': Parameter.Type.INTEGER,
             'bool': Parameter.Type.BOOL, 'str': Parameter.Type.STRING,
             'float_list': Parameter.Type.DOUBLE_ARRAY}
FAULT_REPORT_PERIOD = timebase.NS_PER_S  # ns of sim time between two fault events
#: The road track a law's preview reads: the quarter car's one (its model's ``TRACKS``).
ROAD_TRACK = QuarterCarModel.TRACKS[0].name


def gain_descriptor(controller: str, spec: GainSpec) -> ParameterDescriptor:
    """Return the descriptor of parameter ``<controller>.<gain>``, built from the gain's spec."""
    bounds = []
    if spec.minimum is not None:
        bounds.append(f'{">" if spec.exclusive_minimum else ">="} {spec.minimum:g}')
    if spec.maximum is not None:
        bounds.append(f'<= {spec.maximum:g}')
    if spec.kind == 'float_list':
        bounds = [f'each element {b}' for b in bounds]
        if spec.length is not None:
            bounds.append(f'exactly {spec.length} elements')
    if spec.choices:
        bounds.append(f'one of: {", ".join(spec.choices)}')
    bounds.append(f'checked together with the other {controller}.* gains')
    # GainSpec does the typing (dynamic_typing): rclpy's own type check refuses without
    # naming the parameter. ``type`` still tells clients what is expected.
    descriptor = ParameterDescriptor(
        description=spec.description, type=ROS_TYPES[spec.kind].value, dynamic_typing=True,
        additional_constraints='; '.join(bounds), read_only=False)
    if spec.minimum is not None and spec.maximum is not None:
        # A ROS range needs both ends; a single bound is stated in the constraints only.
        if spec.kind == 'float':
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
        elif spec.kind == 'int':
            descriptor.integer_range = [IntegerRange(
                from_value=math.ceil(spec.minimum), to_value=math.floor(spec.maximum), step=1)]
    return descriptor


def as_declared(spec: GainSpec | None, param: Parameter) -> Parameter:
    """
    ``param`` with integers turned into the floats a float gain takes, else unchanged.

    ``ros2 param set`` and ``-p name:=150`` send a bare number as an integer.
    """
    if spec is None:
        return param
    if spec.kind == 'float' and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if spec.kind == 'float_list' and param.type_ in (Parameter.Type.INTEGER_ARRAY,
                                                     Parameter.Type.BYTE_ARRAY) \
            and all(isinstance(v, int) for v in param.value):
        # An empty list arrives as a byte array.
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value])
    return param


class ControllerNode(Node):
    """
    Answers each plant state with a force command; switches laws on a parameter change.

    ``controller`` is the active law's name, ``law`` the running instance and ``gains`` the
    validated gains of every registered law.
    """

    # Ending by itself after 'finished', it does not wait for acknowledgements as the road
    # does (FLUSH_ON_EXIT): its events come long before the end, and a graph that runs it
    # as a user's controller stops it with SIGINT, then SIGKILL 7 s later, while it waits.

    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self.destroyed = False
        self.done = False       # the plant finished its run: run_node ends this node
        names = controller_names()
        self.specs: dict[str, GainSpec] = {}      # parameter name -> its gain's spec
        try:
            self.declare_parameter('config_dir', '', ParameterDescriptor(
                description="configuration directory ('' = default lookup)", read_only=True))
            self.declare_parameter('controller', 'passive', ParameterDescriptor(
                description='the active control law, switched bumplessly',
                additional_constraints=f'one of: {", ".join(names)}; with a model other '
                f'than {QuarterCarModel.NAME} also a law over every actuator: '
                f'{", ".join(VEHICLE_LAWS)}'))
            self.declare_parameter('model', QuarterCarModel.NAME, ParameterDescriptor(
                description="the plant's vehicle model: one law per corner",
                additional_constraints=f'one of: {", ".join(model_names())}',
                read_only=True))
            directory = config_dir(self.get_parameter('config_dir').value or None)
            self.model = model_class(self.get_parameter('model').value)
            plant = load_plant(directory / 'plant.yaml')
            self.plant_context = PlantContext.of(plant)
            self.gains = {name: self._declare_gains(name, directory / 'controllers.yaml')
                          for name in names}
            self.controller = self.get_parameter('controller').value
            # A vehicle law (one over a model's every actuator) has no quarter-car law: the
            # quarter car's loop, unused then, holds the passive one.
            vehicle = self.model is not QuarterCarModel and is_vehicle_law(self.controller)
            quarter_law = 'passive' if vehicle else self.controller
            try:
                controller_class(quarter_law)
            except GainError as exc:
                raise GainError(f'controller: {exc}') from None
            self.law = create_controller(quarter_law, self.gains[quarter_law],
                                         self.plant_context)
            loop_settings = self._declare_loop(directory, names)
            self.loop = ControlLoop(self.law, loop_settings, self.plant_context.step)
            self.corners = None if self.model is QuarterCarModel else self._corner_control(
                directory, loop_settings)
            realtime_node.declare(self, enabled=False)
            hygiene = realtime_node.settings(self)
        except (ConfigError, GainError, ParameterException, ValueError) as exc:
            self.destroy_node()
            raise StartupError(str(exc)) from None

        self.step_ns = round(self.plant_context.step * timebase.NS_PER_S)
        # The road ahead, for a law with preview: read from /road once one runs.
        self.realtime = hygiene.enabled
        self.grid_ns = self.step_ns // (2 * plant.substeps)
        self.road = RoadAhead(2 * plant.substeps)
        self.loop.road = self.road
        self.reading_road = False
        self.waiting: tuple[int, Measurement] | None = None   # a sample awaiting its road
        self.preview_short = 0      # real time: samples answered without their road ahead
        self.stamp_ns = 0                 # sim time of the latest state: events are put there
        self.applied_force = PASSIVE_FORCE    # what the plant applied last: a new law starts there
        self.answered: tuple[int, float] | None = None    # (stamp, force) of the last answer
        self.fault_ns: int | None = None
        self.foreign_warned = False
        self.pending_switch: tuple | None = None   # (controller, event kind, details)
        if self.corners is None:
            self.force_pub = self.create_publisher(WrenchStamped, topics.FORCE, qos.DATA_QOS)
        else:
            self.force_pub = self.create_publisher(
                JointState, topics.force_topics(len(self.model.ACTUATORS))[0], qos.DATA_QOS)
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS,
                                                qos.EVENTS_QOS)
        self.create_subscription(
            JointState, topics.MEASURED_STATE if self.get_parameter('sensors').value
            else topics.STATE, self._on_state, qos.DATA_QOS)
        # The plant's 'started' tells a law with preview where the road ends; its 'finished'
        # ends this node, as it ends the road's.
        self.create_subscription(DiagnosticArray, topics.EVENTS, self._on_event,
                                 qos.EVENTS_QOS)
        # Registered after the declarations: rclpy would call them once per declared gain,
        # before the other gains they are checked with exist.
        self.add_pre_set_parameters_callback(self._coerce)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._force_msg: WrenchStamped | None = None     # made once, then refilled
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._read_road_if_needed()
        # Transient-local: a recorder started before the run keeps which law ran, and how.
        self._event('controller_active', 'ok', {
            'controller': self.controller,
            **({} if self.corners is None else {'model': self.model.NAME}),
            **{f'{self.controller}.{k}': v for k, v in self._active_gains().items()}})
        realtime_node.setup(self, self.events_pub, hygiene, 'controller')

    def _active_gains(self) -> Mapping[str, Any]:
        """Return the running law's gains: a vehicle law's are its file's (no parameters)."""
        if self.controller in self.gains:
            return self.gains[self.controller]
        return load_vehicle_gains(self.controller)

    def _corner_control(self, directory, loop_settings) -> CornerControl | VehicleControl:
        """Return the laws per corner of the node's model (not the quarter car)."""
        params = load_model_params(self.model.NAME, directory / self.model.CONFIG)
        if is_vehicle_law(self.controller):
            corners = VehicleControl(self.model, params, self.controller, loop_settings)
        else:
            corners = CornerControl(self.model, params, self.controller,
                                    self.gains[self.controller], loop_settings)
        if corners.preview:
            raise ConfigError(f'controller: {self.controller} reads the road ahead, which the '
                              f'graph gives a quarter car only (model {self.model.NAME})')
        return corners

    def _declare_loop(self, directory, names):
        """Declare ``sensors``, ``rate``, ``crossover``, ``estimator``, ``measurement.<law>``."""
        step = self.plant_context.step
        defaults = load_loop(step, directory / 'controllers.yaml')

        def declare(name, value, description):
            return self.declare_parameter(name, value, ParameterDescriptor(
                description=description, read_only=True)).value

        declare('sensors', False, 'read /suspension/measured_state (the sensors node) '
                                  "instead of the plant's state")
        rate = float(declare('rate', 1.0 / (defaults.divider * step),
                             'updates per second (Hz); divides the plant rate; the force is '
                             'held in between'))
        divider = round(1.0 / (rate * step)) if rate > 0.0 else 0
        if divider < 1 or abs(divider * rate * step - 1.0) > 1e-9:
            raise ConfigError(f'rate: must divide the plant rate {1.0 / step:g} Hz '
                              f'(got {rate!r})')
        crossover = float(declare('crossover', defaults.crossover,
                                  'complementary filter crossover (Hz)'))
        estimator = declare('estimator', defaults.estimator, 'the velocities of the '
                            f'estimated mode: one of {", ".join(ESTIMATORS)}')
        modes = {name: declare(f'measurement.{name}', defaults.mode(name),
                               f'{name} reads: one of {", ".join(MODES)}')
                 for name in names}
        return loop_settings(divider, crossover, modes, estimator)

    def _declare_gains(self, name: str, path) -> dict[str, Any]:
        """Declare ``<name>.<gain>`` for each gain; return the start values, validated."""
        cls = controller_class(name)
        try:
            # The file's defaults are refused when bad, even if an override would fix them.
            defaults = cls.validate(load_gains(name, path), self.plant_context)
        except GainError as exc:
            raise ConfigError(f'{path}: {name}.{exc}') from None
        values = {}
        for spec in cls.GAINS:
            key = f'{name}.{spec.name}'
            self.specs[key] = spec
            declared = self.declare_parameter(key, defaults[spec.name],
                                              gain_descriptor(name, spec))
            typed = as_declared(spec, declared)
            if typed is not declared:
                # No callbacks yet: this only stores the float and checks its range.
                result = self.set_parameters([typed])[0]
                if not result.successful:
                    raise GainError(result.reason)
            values[spec.name] = typed.value
        try:
            return cls.validate(values, self.plant_context)
        except GainError as exc:
            raise GainError(f'{name}.{exc}') from None

    # -- parameters ----------------------------------------------------------------------
    def _coerce(self, parameters: list[Parameter]) -> list[Parameter]:
        return [as_declared(self.specs.get(p.name), p) for p in parameters]

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        # rclpy stamps a dynamically typed descriptor with the type of every value offered,
        # refused or not: keep the declared type.
        for key, spec in self.specs.items():
            self.describe_parameter(key).type = ROS_TYPES[spec.kind].value
        try:
            controller, validated = self._candidate(parameters)
        except GainError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if self.corners is not None and (controller != self.controller
                                         or controller in validated):
            return SetParametersResult(successful=False, reason=(
                f'the law and its gains are fixed for a run of {self.model.NAME} (one law per '
                'corner); start the node with the ones wanted'))
        return SetParametersResult(successful=True)

    def _candidate(self, parameters: list[Parameter]) -> tuple[str, dict[str, dict]]:
        """
        Return the controller and the validated gains of each law ``parameters`` touch.

        Raises :class:`GainError` naming the parameter when the change is refused.
        """
        controller = self.controller
        touched: dict[str, dict[str, Any]] = {}
        for param in parameters:
            if param.name == 'controller':
                controller_class(param.value)   # an unknown name lists the valid ones
                controller = param.value
            elif param.name in self.specs:
                law, gain = param.name.split('.', 1)
                touched.setdefault(law, dict(self.gains[law]))[gain] = param.value
        validated = {}
        for law, gains in touched.items():
            try:
                validated[law] = controller_class(law).validate(gains, self.plant_context)
            except GainError as exc:
                raise GainError(f'{law}.{exc}') from None
        return controller, validated

    def _on_parameters_set(self, parameters: list[Parameter]) -> None:
        controller, validated = self._candidate(parameters)   # accepted by the on-set check
        changed = {}
        for law, gains in validated.items():
            changed[law] = {f'{law}.{k}': v for k, v in gains.items()
                            if v != self.gains[law][k]}
            self.gains[law] = gains
        if controller != self.controller:
            self._activate(controller, 'controller_switch',
                           {'from': self.controller, 'to': controller})
        elif changed.get(controller):
            # Gains of an inactive law are only stored; the active one restarts with them.
            self._activate(controller, 'gains_changed',
                           {'controller': controller, **changed[controller]})

    def _activate(self, controller: str, kind: str, details: Mapping[str, Any]) -> None:
        """
        Replace the running law at the next sample (the gains are already validated).

        The new law starts from the force acting at that sample, which the next state
        message reports; the force for the current sample has already been sent.
        """
        self.controller = controller
        self.pending_switch = (controller, kind, dict(details))

    def _switch_now(self, applied_force: float) -> None:
        controller, kind, details = self.pending_switch
        self.pending_switch = None
        law = create_controller(controller, self.gains[controller], self.plant_context,
                                previous_force=applied_force)
        self.law.deactivate()
        self.law = law
        self.loop.switch(law)
        self._read_road_if_needed()
        self._event(kind, 'ok', details)

    # -- the road ahead ------------------------------------------------------------------
    def _read_road_if_needed(self) -> None:
        """Subscribe to /road once a law with preview runs."""
        if self.reading_road or not self.loop.preview:
            return
        self.reading_road = True
        # Raw: the chunk's bytes are decoded at once (suspension_msgs_py/road_layout.py).
        self.create_subscription(JointTrajectory, topics.ROAD, self._on_road, qos.ROAD_QOS,
                                 raw=True)

    def _on_road(self, data: bytes) -> None:
        if self.destroyed:
            return
        try:
            chunk = road_layout.decode_road(data, self.grid_ns)
            heights, _ = chunk.track(ROAD_TRACK)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a road message: {exc}')
            return
        self.road.add_chunk(chunk.first_index, heights)
        self._answer_waiting()

    def _on_event(self, msg: DiagnosticArray) -> None:
        if self.destroyed:
            return
        for event in convert.event_from_msg(msg):
            if event['node'] != 'plant':
                continue
            if event['kind'] == 'started' and 'steps' in event:
                # Where the road ends (held beyond, as simulate holds it).
                self.road.end = int(event['steps'])
                self._answer_waiting()
            elif event['kind'] == 'finished':
                self.done = True

    def _answer_waiting(self) -> None:
        if self.waiting is not None and self.road.covers(self.waiting[0] // self.step_ns,
                                                         self.loop.preview):
            waiting, self.waiting = self.waiting, None
            self._answer(*waiting)

    def destroy_node(self) -> None:
        self.destroyed = True
        super().destroy_node()

    # -- the control loop ----------------------------------------------------------------
    def _on_state(self, msg: JointState) -> None:
        if self.destroyed:
            # The EventsExecutor still delivers a message taken before remove_node().
            return
        if self.corners is not None:
            self._on_model_state(msg)
            return
        try:
            measurement = measurement_from_state(msg)
        except ValueError as exc:
            self._warn_foreign(exc)
            return
        ns = convert.stamp_ns(msg.header.stamp)
        if self.answered is not None and self.answered[0] == ns:
            # The plant re-offers a sample until it is answered: step the law only once.
            self._force_msg = convert.force_msg(self.answered[1], ns, self._force_msg)
            self.force_pub.publish(self._force_msg)
            return
        self.stamp_ns, self.applied_force = ns, measurement.applied_force
        if self.pending_switch is not None:
            # First: the new law may read the road ahead, which this sample then waits for.
            self._switch_now(measurement.applied_force)
        if self.loop.preview and not self.road.covers(ns // self.step_ns, self.loop.preview):
            if not self.realtime:
                # Lockstep: answer once the road ahead has come (the plant waits for it).
                self.waiting = (ns, measurement)
                return
            self.preview_short += 1     # real time never waits: the unknown road is NaN
        self._answer(ns, measurement)

    def _warn_foreign(self, exc: ValueError) -> None:
        """Say once that state messages of another layout are ignored."""
        if not self.foreign_warned:
            self.get_logger().warning(f'ignoring state messages: {exc}')
            self.foreign_warned = True

    def _on_model_state(self, msg: JointState) -> None:
        """Answer a state of a model with several corners: one force per actuator."""
        try:
            values = convert.channel_values(msg, self.model.CHANNELS)
        except ValueError as exc:
            self._warn_foreign(exc)
            return
        ns = convert.stamp_ns(msg.header.stamp)
        if self.answered is None or self.answered[0] != ns:
            # The plant re-offers a sample until it is answered: step the laws only once.
            self.stamp_ns = ns
            faults = self.corners.faults
            self.answered = (ns, self.corners.update(ns // self.step_ns, values))
            if self.corners.faults > faults:
                self._report_fault(ns, self.corners.faults, self.corners.last_fault)
        self._force_msg = convert.channels_msg(self.model.ACTUATORS, self.answered[1], ns,
                                               self._force_msg)
        self.force_pub.publish(self._force_msg)

    def _report_fault(self, ns: int, faults: int, reason: str) -> None:
        """Report a law's fault: the first, then at most one per simulated second."""
        if self.fault_ns is None or not 0 <= ns - self.fault_ns < FAULT_REPORT_PERIOD:
            self.fault_ns = ns
            self._event('controller_fault', 'error',
                        {'controller': self.controller, 'reason': reason, 'faults': faults,
                         'action': 'passive force'})

    def _answer(self, ns: int, measurement: Measurement) -> None:
        """Step the law on the sample stamped ``ns`` and publish its force."""
        faults = self.law.faults
        force = self.loop.update(ns // self.step_ns, ns / timebase.NS_PER_S, measurement)
        self.answered = (ns, force)
        self._force_msg = convert.force_msg(force, ns, self._force_msg)
        self.force_pub.publish(self._force_msg)
        if self.law.faults > faults:
            # The first fault, then at most one per simulated second (or after a restart).
            self._report_fault(ns, self.law.faults, self.law.last_fault)

    def _event(self, kind: str, level: str, details: Mapping[str, Any]) -> None:
        publish_event(self, self.events_pub, self.stamp_ns, kind, level, details)


def measurement_from_state(msg: JointState) -> Measurement:
    """Return the controller's view of a state message (as ``Measurement.from_sample`` of it)."""
    (x_c, v_c, a_c, x_w, v_w, a_w, deflection, _tire, road, _road_v, applied,
     _mass) = convert.state_values(msg)
    return Measurement(x_c, v_c, a_c, x_w, v_w, a_w, deflection, v_c - v_w, applied, road)


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
