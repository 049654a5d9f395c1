"""
The ROS parameter files of ``config/ros/``, generated from the validated configuration.

``config/*.yaml`` are the project's configuration, checked field by field when loaded; a
ROS 2 user hands a node ``--params-file`` with ``NODE: {ros__parameters: {...}}`` instead.
The files here are that second form, made from the first: each node is built once offline
(:func:`~suspension_msgs_py.ros.node_help.declared_parameters`, as for ``--help``) and what
it declares from a configuration file, with the default the validated file gave, is
written out. So there is one source of truth: edit ``config/``, then regenerate::

    make ros-params     # .venv/bin/python -m suspension_sim.app.ros_params --config-dir config

``tests/test_ros_params.py`` runs the check. The launch file passes these files.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
import sys
from typing import Any, Callable, Sequence

from suspension_control.nodes.controller import ControllerNode
from suspension_msgs_py.config import config_dir
from suspension_msgs_py.ros.node_help import declared_parameters
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.sensors import SensorsNode
import yaml


#: What rclpy declares on every node: not configuration.
RCLPY_OWN = ('use_sim_time', 'start_type_description_service')


@dataclass(frozen=True)
class ParamsFile:
    """One generated file: the node, its configuration source and which parameters."""

    file: str
    node: str
    factory: Callable
    source: str
    keep: Callable[[str], bool]
    args: tuple[str, ...] = ()
    fixed: tuple[tuple[str, Any], ...] = ()


def _sensor_set(name: str) -> ParamsFile:
    return ParamsFile(f'sensors_{name}.yaml', 'sensors', SensorsNode, f'sensors/{name}.yaml',
                      lambda p: p not in ('config', 'config_dir'),
                      ('-p', f'config:={name}'), (('config', name),))


FILES = (
    ParamsFile('controller.yaml', 'controller', ControllerNode, 'controllers.yaml',
               # The gains of every law and the loop; not which law runs (a launch argument).
               lambda p: p not in ('controller', 'config_dir', 'sensors')
               and not p.startswith('realtime.')),
    ParamsFile('plant.yaml', 'plant', PlantNode, 'plant.yaml',
               lambda p: p.split('.')[0] in ('actuator', 'bump_stop', 'tire')),
    _sensor_set('ideal'),
    _sensor_set('realistic'),
)


def _nested(flat: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for name, value in flat:
        *parents, leaf = name.split('.')
        here = tree
        for part in parents:
            here = here.setdefault(part, {})
        here[leaf] = value
    return tree


def render(spec: ParamsFile) -> str:
    """Return the text of ``config/ros/<spec.file>`` as the node declares it now."""
    declared = declared_parameters(spec.factory, spec.args)
    flat = list(spec.fixed) + [(p.name, p.default) for p in declared
                               if spec.keep(p.name) and p.name not in RCLPY_OWN]
    header = (f'# {spec.node} node parameters from config/{spec.source}, as the node declares '
              'them.\n# Generated: edit config/ and run `make ros-params`.\n'
              '# tests/test_ros_params.py checks that the '
              'two agree.\n')
    body = yaml.safe_dump({spec.node: {'ros__parameters': _nested(flat)}},
                          sort_keys=False, default_flow_style=False, width=99)
    return header + body


def ros_dir(directory: Path | None = None) -> Path:
    return (directory or config_dir()) / 'ros'


def stale(directory: Path | None = None) -> list[str]:
    """Return the files of ``config/ros`` that are missing or differ from :func:`render`."""
    out = ros_dir(directory)
    return [spec.file for spec in FILES
            if not (out / spec.file).is_file() or (out / spec.file).read_text() != render(spec)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m suspension_sim.app.ros_params',
        description='write (or --check) the ROS parameter files of config/ros')
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 if a file is missing or stale')
    parser.add_argument('--config-dir', type=Path, default=None,
                        help='the configuration directory (default: the lookup)')
    args = parser.parse_args(argv)
    out = ros_dir(args.config_dir)
    if args.check:
        old = stale(args.config_dir)
        for name in old:
            print(f'{out / name}: stale; regenerate with python -m '
                  'suspension_sim.app.ros_params', file=sys.stderr)
        return 1 if old else 0
    out.mkdir(exist_ok=True)
    for spec in FILES:
        (out / spec.file).write_text(render(spec))
        print(out / spec.file)
    return 0


if __name__ == '__main__':
    sys.exit(main())
