"""
``suspension graph``: the node graph of a run from the command line, and its report.

:func:`add_parser` adds the subcommand to ``suspension`` (:mod:`suspension_sim.app.cli`);
:func:`cmd_graph` runs :func:`~suspension_sim.app.graph.run_graph` with the states folded
as they arrive (bounded memory) and prints :func:`format_graph_report`.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from typing import Any, Sequence

from suspension_control.registry import controller_names
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.cli_common import (add_mass_option, add_set_option, format_table,
                                           gain_overrides)


def format_graph_report(result) -> str:
    """Return the text report of a graph run: scores, the plant's summary, events, exit codes."""
    from suspension_sim.evaluation.criteria import format_whole_run

    record = result.record
    lo, hi = record.window
    title = (f'{record.scenario} / {record.controller} ({result.mode} graph, mass '
             f'{record.mass}, scored over {lo:g}..{hi:g} s)')
    if record.model and record.scores:    # another model than the quarter car: its scores
        from suspension_sim.app.model_cli import format_model_scores
        from suspension_sim.models.registry import model_class

        lines = [format_model_scores(f'{record.model} / {title}', record.scores,
                                     model_class(record.model))]
    else:
        lines = [format_table(title, record.scores) if record.scores
                 else f'{title}: no states']
    done = result.finished
    if done is not None:
        lines.append(f"plant: {done.get('steps')} steps, saturated {done.get('saturated')}, "
                     f"timeouts {done.get('timeouts')}, stale commands "
                     f"{done.get('stale_commands')}, late commands "
                     f"{done.get('late_commands')}, late steps {done.get('late')}, missed "
                     f"{done.get('missed')}")
        if 'controller_misses' in done:
            # Real time: the controller's deadline misses apart from the plant's own.
            lines[-1] += (f", controller deadline misses {done['controller_misses']} (command "
                          f"held), held by the plant's lateness {done['plant_held_commands']}")
        if 'first_answer_wait_s' in done:
            # Real time: the clock started at the controller's first answer to sample 0.
            lines[-1] += (f"; clock started at the controller's first answer, "
                          f"{float(done['first_answer_wait_s']):.3f} s after the first state")
    else:
        lines.append('plant: did not finish')
    whole = record.meta.get('whole_run')
    if whole is not None:
        lines.append(format_whole_run(whole, 'paper'))
    elif record.meta.get('whole_run_note'):
        lines.append(record.meta['whole_run_note'])
    if record.meta.get('limits_broken'):
        command = record.meta.get('controller_cmd')
        lines.append(f"warning: the controller broke the testbed's limits "
                     f"({record.meta['limits_broken']}): the run completed, but this law "
                     'is not fit for the car'
                     + ('' if command is None else
                        '; check it with: suspension check-controller --controller-cmd '
                        + (shlex.quote(command) if command else "'CMD ...'")))
    if 'coverage' in record.meta:
        lines.append(f"states: {record.meta['coverage'].describe()}")
    if result.untrusted:
        lines.append('not ok: the plant got inputs from outside this run: '
                     + ', '.join(result.untrusted))
    seen = ', '.join(f"{e['kind']} ({e['node']}, {e['t']:.3f} s)" for e in record.events)
    lines.append(f'events: {seen or "none"}')
    lines.append('exit codes: ' + ', '.join(f'{name} {code}'
                                            for name, code in result.exit_codes.items()))
    startup = '' if result.startup_seconds is None else \
        f' ({result.startup_seconds:.2f} s to the first state)'
    lines.append(f'wall time {result.wall_seconds:.2f} s{startup}, loop '
                 f'{result.loop_seconds:.2f} s at {result.steps_per_second:.0f} steps/s')
    return '\n'.join(lines)


def cmd_graph(args: argparse.Namespace) -> int:
    # Imported here: rclpy is only needed by this command.
    from suspension_sim.app.graph import GraphInterrupted, run_graph

    controller = args.controller or ('external' if args.controller_cmd else 'passive')
    # Gains from a file (suspension tune's gains.yaml) and --set reach the controller node
    # as its parameters <law>.<gain>, checked here first as simulate checks them.
    extra = None
    if args.gains or args.set:
        extra = {'controller': {f'{controller}.{name}': value for name, value in
                                graph_gains(controller, args.gains, args.set).items()}}
    try:
        result = run_graph(args.scenario, controller, mass=args.mass, mode=args.mode,
                           duration=args.duration, timeout=args.timeout, bag=args.bag,
                           road_from=args.road_from, sensors=args.sensors,
                           controller_cmd=args.controller_cmd, foxglove_port=args.foxglove,
                           extra_params=extra, composed=args.composed,
                           namespace=args.namespace, keep_states=False, model=args.model,
                           **({'foxglove_host': args.foxglove_host} if args.foxglove_host
                              else {}))
        status = 0 if result.ok else 1
    except GraphInterrupted as exc:
        result, status = exc.result, 130
        print('suspension graph: interrupted; nodes stopped', file=sys.stderr)
    if args.json:
        print(json.dumps(result.report(), indent=2))
    else:
        print(format_graph_report(result))
    return status


def graph_gains(controller: str, gains_file: str | None, sets: Sequence[str]
                ) -> dict[str, Any]:
    """Return graph's gain overrides, typed as the law declares them; refuse a bad one."""
    from suspension_control.base import PlantContext
    from suspension_control.registry import controller_class, load_gains
    from suspension_sim.app.external import is_external
    from suspension_sim.params import load_plant

    if is_external(controller):
        raise ConfigError('--gains, --set: set the gains of a built-in law; an external '
                          'controller takes its own on its command line (--controller-cmd)')
    overrides = gain_overrides(controller, gains_file, sets)
    typed = controller_class(controller).validate(
        {**load_gains(controller), **overrides}, PlantContext.of(load_plant()))
    # As ROS parameters: a sequence gain (tdannc.gamma) as a list.
    return {name: list(typed[name]) if isinstance(typed[name], tuple) else typed[name]
            for name in overrides}


def add_parser(commands) -> None:
    """Add the ``graph`` subcommand."""
    graph = commands.add_parser(
        'graph', help='run road, plant and controller as separate ROS processes and score '
                      'the run')
    graph.add_argument('--scenario', default=None,
                       help='scenario name in config/scenarios or a YAML path (default: '
                       "the --road-from bag's, else bump)")
    graph.add_argument('--controller', default=None,
                       help=f'one of {", ".join(controller_names())}, or external[:NAME] for '
                            'a controller node of your own on suspension/force (default: '
                            'passive; external with --controller-cmd)')
    graph.add_argument('--controller-cmd', default=None, metavar="'CMD ...'",
                       help='start your controller with this command as a node of the graph '
                            '(started, watched and stopped with the others)')
    add_mass_option(graph)
    graph.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                       help='lockstep (deterministic, as fast as possible) or realtime '
                            '(default: lockstep)')
    graph.add_argument('--duration', type=float, default=None, metavar='SECONDS',
                       help="sim time to run (default: the scenario's)")
    graph.add_argument('--composed', action='store_true',
                       help='road, plant and built-in controller in one process, on one '
                            'executor (not with --sensors or an external controller)')
    graph.add_argument('--timeout', type=float, default=600.0, metavar='SECONDS',
                       help='wall time after which the nodes are stopped (default: 600)')
    graph.add_argument('--bag', default=None, metavar='DIR',
                       help='record every topic of the run into this new bag directory')
    graph.add_argument('--road-from', default=None, metavar='BAG',
                       help="replay this bag's /road instead of the scenario's road node")
    graph.add_argument('--sensors', default=None, metavar='CONFIG',
                       help='run the sensors node with this sensor set of config/sensors '
                            "('ideal', 'realistic') between plant and controller")
    graph.add_argument('--foxglove', nargs='?', type=int, const=8765, default=None,
                       metavar='PORT',
                       help='stream every topic live to Foxglove on ws://127.0.0.1:PORT '
                            '(default port 8765)')
    graph.add_argument('--foxglove-host', default=None, metavar='HOST',
                       help='the interface the Foxglove server listens on (default: '
                            '127.0.0.1, this machine only)')
    graph.add_argument('--namespace', default=None, metavar='NAME',
                       help='run the whole car (every node and topic, the sim clock too) in '
                            'this ROS namespace, e.g. car1: two cars share one ROS domain')
    graph.add_argument('--model', default='quarter_car',
                       help='vehicle model: quarter_car (default) or half_car, whose corners '
                            'each run the controller (docs/half-car.md)')
    graph.add_argument('--gains', default=None, metavar='FILE',
                       help="the controller's gains from this file (as suspension tune "
                            "writes), set as the controller node's parameters")
    add_set_option(graph)
    graph.add_argument('--json', action='store_true', help='print the report as JSON')
    graph.set_defaults(handler=cmd_graph)
