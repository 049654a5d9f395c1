"""
A controller of the user's own in the node graph.

``suspension graph --controller external[:NAME]`` runs the road and the plant (and the
recorder) without the project's controller node and waits for a controller of the user's
on ``/suspension/force``; ``--controller-cmd 'CMD ...'`` starts that controller as a node
process of the graph, watched and stopped like the others. The run is labelled with the
name of the node that publishes the force (NAME when given), and the graph announces it as
a ``controller_active`` event, so a bag of the run keeps it. With a sensors node the user's
controller reads the measured state: the command gets ``--ros-args -r
/suspension/state:=/suspension/measured_state`` and the event says which state it read.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
import re
import shlex
import shutil

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from suspension_msgs_py import topics
from suspension_msgs_py.config import ConfigError
from suspension_msgs_py.ros import qos
from suspension_msgs_py.ros.events import publish_event

EXTERNAL = 'external'
#: The event that names the controller; a plant and a recorder of the run wait for it.
ACTIVE_EVENT = 'controller_active'
NODE_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')
#: The programs of the example controller (examples/external_controller), and how a
#: checkout installs them (docs/controller-contract.md).
EXAMPLE_PROGRAMS = ('skyhook', 'skyhook_realtime')
EXAMPLE_INSTALL = ('.venv/bin/pip install --no-build-isolation --no-deps '
                   './examples/external_controller')


@dataclass(frozen=True)
class ExternalController:
    """
    The user's controller: the node name expected (None: any) and the command to start.

    ``state_topic`` is the state it must read: ``suspension/state`` (the plant's, true),
    or with a sensors node ``suspension/measured_state``. A controller is written against
    ``suspension/state``; :meth:`argv` remaps that name to ``state_topic``. In a
    ``namespace`` (``/car1``) the node is started in it, and the contract's absolute root
    names (``/suspension/state``, as a controller written for one car may spell them) are
    remapped into it too.
    """

    name: str | None = None
    command: tuple[str, ...] = ()
    state_topic: str = topics.STATE
    namespace: str = ''

    @property
    def describe(self) -> str:
        return shlex.join(self.command) if self.command else 'started by the user'

    @property
    def remapped(self) -> bool:
        return self.state_topic != topics.STATE

    def ros_args(self) -> list[str]:
        """Return the remap rules that put it in the namespace, reading ``state_topic``."""
        state = (topics.absolute(self.state_topic, self.namespace) if self.namespace
                 else self.state_topic)
        rules = [f'__ns:={self.namespace}'] if self.namespace else []
        if self.remapped:
            rules.append(f'{topics.STATE}:={state}')
        if self.namespace:
            # rcl applies the first rule that matches a name: the state's comes first.
            rules += [f'{topics.absolute(name)}:='
                      + (state if name == topics.STATE else topics.absolute(name, self.namespace))
                      for name in topics.ALL_TOPIC_TYPES]
        return [a for rule in rules for a in ('-r', rule)]

    def argv(self) -> list[str]:
        """Return the command line that starts it, reading ``state_topic``."""
        rules = self.ros_args()
        # A second --ros-args section is as good as the first (the user's own may follow).
        return [*self.command, '--ros-args', *rules] if rules else list(self.command)


def is_external(controller: str) -> bool:
    """Tell whether ``controller`` names an external one (``external[:NAME]``)."""
    return controller == EXTERNAL or controller.startswith(EXTERNAL + ':')


def parse_external(controller: str, command: str | None) -> ExternalController | None:
    """
    Return the external controller asked for; None for a built-in law.

    Raises ConfigError (one line) for a bad node name, an empty command, a command whose
    program is not found, or a command given with a built-in law.
    """
    if not is_external(controller):
        if command:
            raise ConfigError(f'--controller-cmd: runs an external controller, not the '
                              f'built-in {controller!r} (use --controller external[:NAME])')
        return None
    name = controller.partition(':')[2] or None
    if name is not None and not NODE_NAME.match(name):
        raise ConfigError(f'controller: {name!r} is not a ROS node name (letters, digits, _)')
    if command is None:
        return ExternalController(name)
    try:
        argv = tuple(shlex.split(command))
    except ValueError as exc:
        raise ConfigError(f'--controller-cmd: {exc}') from None
    if not argv:
        raise ConfigError('--controller-cmd: empty command')
    if shutil.which(argv[0]) is None and not os.access(argv[0], os.X_OK):
        hint = (f' (the example controller: install it with {EXAMPLE_INSTALL})'
                if os.path.basename(argv[0]) in EXAMPLE_PROGRAMS else '')
        raise ConfigError(f'--controller-cmd: {argv[0]!r}: no such program{hint}')
    return ExternalController(name, argv)


#: What the ROS graph calls a node whose name is not known yet (rmw's placeholder).
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


class ExternalWatch:
    """
    Finds the node publishing the force on the monitor's graph and announces it.

    :meth:`poll` is called until then (the graph: on a timer, from before the nodes start;
    the plant waits for the event before step 0); once a publisher of ``/suspension/force``
    is seen (the expected NAME, or any node), it publishes a ``controller_active`` event
    that names it (transient-local: a recorder keeps it) and ``label`` becomes its name.
    ``seen`` holds the named publishers of the last look, to say why none was taken.
    """

    def __init__(self, node: Node, external: ExternalController) -> None:
        self.node = node
        self.external = external
        self.found: str | None = None
        self.others: set[str] = set()
        self.seen: set[str] = set()
        self.events = node.create_publisher(DiagnosticArray, topics.EVENTS, qos.EVENTS_QOS)

    @property
    def label(self) -> str:
        """Return the controller node's name (NAME, or ``external``, until one is seen)."""
        return self.found or self.external.name or EXTERNAL

    def poll(self, *unused) -> None:
        if self.found is not None:
            return
        # A publisher whose node's name has not been discovered yet is named
        # '_NODE_NAME_UNKNOWN_' (its endpoint came before its participant's node list, as on
        # a busy machine): not a name to report; a later poll sees the real one.
        names = {info.node_name for info in
                 self.node.get_publishers_info_by_topic(topics.FORCE)
                 if not info.node_name.startswith(UNKNOWN_NODE)}
        self.seen = names
        wanted = self.external.name
        if wanted in names or (wanted is None and names):
            self.found = wanted or sorted(names)[0]
            self.others = names - {self.found}
            publish_event(self.node, self.events, 0, ACTIVE_EVENT, 'ok', {
                'controller': self.found, 'external': 'true',
                'command': self.external.describe, 'state_topic': self.external.state_topic})
