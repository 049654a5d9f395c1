"""
``suspension``: the project's command line, one console script with subcommands.

``suspension simulate --scenario bump --controller tdannc [--mass heavy] [--json]`` runs a
scenario in-process (no ROS) and prints its scores; ``suspension graph`` runs the same as
road, plant and controller node processes (:mod:`suspension_sim.app.graph`);
``suspension bag info DIR``, ``suspension bag repair DIR`` and ``suspension bag upgrade DIR``
inspect, repair and upgrade (schemas as rosbag2 writes them) a recorded bag, without ROS
(:mod:`suspension_sim.app.bag_cli`); ``suspension score BAG...`` scores recorded runs
(:mod:`suspension_sim.evaluation.bag_scores`). A user error (unknown name, bad value) prints
one line and exits with status 2; it never shows a traceback.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from importlib import metadata
import json
import os
import shlex
import sys
from typing import Any, Sequence
import warnings

from suspension_control.base import GainError
from suspension_control.registry import controller_names
from suspension_msgs_py.config import ConfigError
import yaml

EXIT_USAGE = 2


def parse_assignment(text: str) -> tuple[str, Any]:
    """``name=value`` with a YAML value (``xi=600``, ``gamma=[10,0,0,10]``)."""
    name, sep, value = text.partition('=')
    if not sep or not name:
        raise ConfigError(f'--set {text!r}: expected NAME=VALUE')
    try:
        return name.strip(), yaml.safe_load(value)
    except yaml.YAMLError:
        raise ConfigError(f'--set {text!r}: value is not valid YAML') from None


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--set GAIN=VALUE`` (repeatable), as ``simulate`` and ``graph`` both take it."""
    parser.add_argument('--set', action='append', default=[], metavar='GAIN=VALUE',
                        help='override one controller gain (repeatable)')


def gain_overrides(controller: str, gains_file: str | None, sets: Sequence[str]
                   ) -> dict[str, Any]:
    """Return the gains ``--gains FILE`` then ``--set GAIN=VALUE`` put over the defaults."""
    from suspension_control.registry import load_gains

    gains = load_gains(controller, gains_file) if gains_file else {}
    gains.update(parse_assignment(item) for item in sets)
    return gains


def version() -> str:
    """Return the version of the installed package, or a note when it is not installed."""
    try:
        return metadata.version('active_suspension')
    except metadata.PackageNotFoundError:
        return 'unknown (not installed)'


def format_table(title: str, scores: dict[str, float]) -> str:
    from suspension_sim.evaluation.scores import SCORES

    lines = [title, '-' * len(title)]
    for name, value in scores.items():
        unit, description = SCORES.get(name, ('', ''))
        lines.append(f'{name:<10} {value:>12.5g} {unit:<6} {description}')
    return '\n'.join(lines)


def cmd_simulate(args: argparse.Namespace) -> int:
    if args.model != 'quarter_car':
        from suspension_sim.app.model_cli import simulate_model

        return simulate_model(args)
    from suspension_control.estimators import load_loop
    from suspension_control.registry import load_gains
    from suspension_sim.params import load_plant
    from suspension_sim.scenario import load_scenario
    from suspension_sim.evaluation.criteria import format_whole_run, load_criteria
    from suspension_sim.evaluation.scores import score_result
    from suspension_sim.evaluation.nonfinite import diagnose
    from suspension_sim.evaluation.simulate import run

    scenario = load_scenario(args.scenario)
    criteria = load_criteria()
    plant = load_plant(args.plant)
    plant = criteria.plant(plant) if args.testbed else plant
    mass_name = args.mass or scenario.mass
    mass = plant.mass_schedule(mass_name)
    gains = load_gains(args.controller)
    gains.update(gain_overrides(args.controller, args.gains, args.set))
    loop = load_loop(plant.step)
    if args.estimated:
        loop = replace(loop, measurement={**loop.measurement, args.controller: 'estimated'})
    result = run(scenario, args.controller, gains, plant=plant, mass=mass,
                 sensors=args.sensors, loop=loop)
    diverged = diagnose(result.t, result.channels, plant, args.controller)
    if diverged is not None:        # never scores of NaN and inf with status 0
        print(f'suspension simulate: error: {diverged}', file=sys.stderr)
        return 1
    scores = score_result(result)
    report = {
        'scenario': scenario.name,
        'controller': args.controller,
        'mass': mass.describe(),
        'score_window': [scenario.score_start, scenario.score_end],
        'steps': int(result.t.size - 1),
        'saturated_steps': result.counts['saturated_steps'],
        'clipped_steps': result.counts['clipped_steps'],
        'stop_contacts': result.counts['stop_contacts'],
        'airborne_samples': result.counts['airborne_samples'],
        'scores': scores,
        'whole_run': whole_run_document(result, plant, criteria, scenario),
        'plant': 'testbed (tire lift-off, bump stops)' if args.testbed else 'paper',
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        title = (f'{scenario.name} / {args.controller} (mass {mass.describe()}, scored over '
                 f'{scenario.score_start:g}..{scenario.score_end:g} s)')
        print(format_table(title, scores))
        if result.counts['saturated_steps']:
            print(f"actuator saturated on {result.counts['saturated_steps']} of "
                  f'{result.t.size - 1} steps')
        if result.counts['clipped_steps']:
            print('semi-active damper could not give the command on '
                  f"{result.counts['clipped_steps']} of {result.t.size - 1} steps")
        print(format_whole_run(report['whole_run'], report['plant']))
    return 0


def whole_run_document(result, plant, criteria, scenario) -> dict:
    """Return the whole-run scores of a ``simulate`` result and the limits they break."""
    from suspension_sim.evaluation.criteria import is_random, whole_run_verdict

    return whole_run_verdict(result, plant, criteria,
                             is_random(scenario.road_spec.get('kind', '')))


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
    return {name: typed[name] for name in overrides}


def cmd_score(args: argparse.Namespace) -> int:
    # Imported here: scoring bags needs neither rclpy nor the node graph.
    from suspension_msgs_py.bag import BagError
    from suspension_sim.app.plot import parse_window
    from suspension_sim.evaluation.bag_scores import score_bags
    from suspension_sim.evaluation.nonfinite import non_finite_scores
    from suspension_sim.evaluation.score_output import (format_scores, scores_document,
                                                        write_scores)
    from suspension_sim.evaluation.model_bags import bag_model
    from suspension_sim.evaluation.scores import BASIC_SCORES

    models = [path for path in args.bags if bag_model(path)]
    if models:      # another model than the quarter car (the half car): its own scores
        from suspension_sim.app.model_cli import score_model_bags

        if len(models) < len(args.bags):
            print('suspension score: error: score the bags of another model than the '
                  f'quarter car ({", ".join(map(str, models))}) apart', file=sys.stderr)
            return EXIT_USAGE
        try:
            return score_model_bags(models, args)
        except (BagError, ConfigError) as exc:
            print(f'suspension score: error: {exc}', file=sys.stderr)
            return EXIT_USAGE
    failures: list[tuple[str, str]] = []
    try:
        # Non-finite states make numpy warn on every operation; such a run is said in one
        # line below instead (status 1).
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            runs = score_bags(args.bags, failures=failures, window=parse_window(args.window),
                              salvage=args.salvage)
        written = write_scores(runs, args.out) if args.out and runs else []
    except BagError as exc:
        print(f'suspension score: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    for _, reason in failures:      # each unreadable bag in one line; the others scored
        print(f'suspension score: error: {reason}', file=sys.stderr)
    for run in runs:                # an older bag: scored with today's configuration folder
        if run.config_note:
            print(f'suspension score: note: {run.config_note}', file=sys.stderr)
    if args.json:
        print(json.dumps(scores_document(runs), indent=2))
    else:
        print(format_scores(runs))
    if written:
        print(f"wrote {', '.join(str(p) for p in written)}",
              file=sys.stderr if args.json else sys.stdout)
    diverged = [(run.path, names) for run in runs
                if (names := non_finite_scores(run.scores, BASIC_SCORES))]
    for path, names in diverged:    # a run gone non-finite never passes as scored
        print(f"suspension score: error: {path}: {', '.join(names)} not finite: the recorded "
              f'states went non-finite (the run diverged)', file=sys.stderr)
    return EXIT_USAGE if failures else 1 if diverged else 0


def cmd_plot(args: argparse.Namespace) -> int:
    # Imported here: matplotlib is only needed by this command.
    from suspension_msgs_py.bag import BagError
    from suspension_sim.app.plot import parse_window, plot_bags

    try:
        written = plot_bags(args.bags, args.out, parse_window(args.window))
    except BagError as exc:
        print(f'suspension plot: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {', '.join(written)}")
    return 0


def cmd_param(args: argparse.Namespace) -> int:
    # Imported here: rclpy is only needed by this command.
    from suspension_sim.app.params_client import main_param

    return main_param(args)


def cmd_check_controller(args: argparse.Namespace) -> int:
    # Imported here: rclpy is only needed by this command.
    from suspension_sim.app.check_run import check_controller
    from suspension_sim.app.conformance import parse_rules

    rules = parse_rules(args.rules, args.untimed)
    if not args.startup_timeout > 0:
        raise ConfigError(f'--startup-timeout: must be positive (got {args.startup_timeout!r})')
    result = check_controller(args.controller_cmd, rules, args.log_dir, args.startup_timeout)
    print(json.dumps(result.report(), indent=2) if args.json else result.text())
    return 0 if result.ok else 1


def cmd_experiment(args: argparse.Namespace) -> int:
    from suspension_sim.app.experiment import run_experiment

    if args.controller and not args.controller_cmd:
        raise ConfigError('--controller: names the node of --controller-cmd, which is missing')

    written = run_experiment(args.out, quick=args.quick, keep_bags=not args.no_bags,
                             composed=not args.separate, realistic=args.realistic,
                             controller_cmd=args.controller_cmd,
                             controller=args.controller or 'external', gains_file=args.gains,
                             tune=not args.no_tune, atlas=not args.no_atlas,
                             scheduler=args.scheduler)
    return 1 if written['failed'] else 0


def cmd_half_car(args: argparse.Namespace) -> int:
    from suspension_sim.app.half_car_stage import cmd_half_car as run

    return run(args)


def _add_half_car(commands) -> None:
    """Add the ``half-car`` subcommand: the experiment's half-car section alone."""
    half_car = commands.add_parser(
        'half-car', help="the experiment report's half-car section alone: the bump front "
        'then rear and random roads, a law per corner')
    half_car.add_argument('--out', default='results/half_car', metavar='DIR',
                          help='folder of half_car.md, scores.json and the figures')
    half_car.add_argument('--quick', action='store_true',
                          help='the named laws, a short bump and two short random roads')
    half_car.set_defaults(handler=cmd_half_car)


def cmd_semi_active(args: argparse.Namespace) -> int:
    from suspension_sim.app.semi_active_stage import cmd_semi_active as run

    return run(args)


def _add_semi_active(commands) -> None:
    """Add the ``semi-active`` subcommand: the experiment's semi-active section alone."""
    semi = commands.add_parser(
        'semi-active', help="the experiment report's semi-active section alone: each law "
        'on the active car and on two damper layouts')
    semi.add_argument('--out', default='results/semi_active', metavar='DIR',
                      help='folder of semi_active.md and semi_active.json')
    semi.add_argument('--gains', metavar='FILE',
                      help='a gains file as tune writes it (default: controllers.yaml)')
    semi.add_argument('--controller', action='append', metavar='NAME',
                      help='a law to run (repeatable; default: every registered law)')
    semi.add_argument('--quick', action='store_true', help='the bump alone')
    semi.set_defaults(handler=cmd_semi_active)


def _add_simulate(commands) -> None:
    """Add the ``simulate`` subcommand."""
    simulate = commands.add_parser(
        'simulate', help='run a scenario in-process (no ROS) and print its scores')
    simulate.add_argument('--scenario', default='bump',
                          help='scenario name in config/scenarios or a YAML path '
                               '(default: bump)')
    simulate.add_argument('--model', default='quarter_car',
                          help='vehicle model: quarter_car (default) or half_car, whose '
                               'corners each run the controller (docs/half-car.md)')
    simulate.add_argument('--controller', default='passive',
                          help=f'one of {", ".join(controller_names())} (default: passive)')
    simulate.add_argument('--mass', default=None,
                          help='sprung-mass schedule from plant.yaml (nominal, heavy, ramp), '
                               'or a constant mass in kg within its bounds')
    add_set_option(simulate)
    simulate.add_argument('--sensors', default=None, metavar='CONFIG',
                          help="sensor set of config/sensors ('ideal', 'realistic') between "
                               'plant and controller (default: ideal)')
    simulate.add_argument('--estimated', action='store_true',
                          help="the controller reads the estimator's body position and "
                               'velocity (measurement: estimated)')
    simulate.add_argument('--gains', default=None, metavar='FILE',
                          help="the controller's gains from this file (a controllers.yaml "
                               'section, as suspension tune writes), over the defaults')
    simulate.add_argument('--plant', default=None, metavar='FILE',
                          help='plant parameters from this file instead of config/plant.yaml '
                               '(e.g. config/plant_semi_active.yaml: a semi-active damper)')
    simulate.add_argument('--testbed', action='store_true',
                          help="the testbed's plant (config/criteria.yaml: tire lift-off and "
                               "bump stops on) instead of the paper's")
    simulate.add_argument('--json', action='store_true',
                          help="print the scores as JSON (the window's, and the whole run's "
                               "with the testbed's limits)")
    simulate.set_defaults(handler=cmd_simulate)


def _add_graph(commands) -> None:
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
    graph.add_argument('--mass', default=None,
                       help='sprung-mass schedule from plant.yaml (nominal, heavy, ramp), or '
                            'a constant mass in kg within its bounds')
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


def _add_score(commands) -> None:
    """Add the ``score`` subcommand."""
    score = commands.add_parser(
        'score', help='score recorded runs (every score of docs/model.md), with gains against '
                      'the passive '
                      'run on the same road; no ROS needed')
    score.add_argument('bags', nargs='+', metavar='BAG',
                       help='bag directories (or .mcap files) recorded from the graph')
    score.add_argument('--json', action='store_true',
                       help='print one JSON document (a list of runs, spectra included)')
    score.add_argument('--out', default=None, metavar='DIR',
                       help='also write scores.json and scores.csv (one row per run) there')
    score.add_argument('--window', default=None, metavar='A:B',
                       help="score over A..B s instead of the scenario's scoring window")
    score.add_argument('--salvage', action='store_true',
                       help='score what a damaged bag still holds: its intact chunks, over '
                            'the longest stretch without a gap, flagged PARTIAL with the '
                            'missing time ranges (default: refuse a damaged bag)')
    score.set_defaults(handler=cmd_score)


def _add_plot(commands) -> None:
    """Add the ``plot`` subcommand."""
    plot = commands.add_parser(
        'plot', help='figures of recorded runs: time responses, PSD, actuator force, gains '
                     'against passive (when a passive bag is given); no ROS needed')
    plot.add_argument('bags', nargs='+', metavar='BAG', help='bag directories (or .mcap files)')
    plot.add_argument('--out', default='plots', metavar='DIR',
                      help='output folder for the PNG files (default: plots)')
    plot.add_argument('--window', default=None, metavar='A:B',
                      help="plot and score over A..B s instead of the scenario's window")
    plot.set_defaults(handler=cmd_plot)


def _add_param(commands) -> None:
    """Add the ``param`` subcommand."""
    param = commands.add_parser(
        'param', help="list, get or set a running node's parameters (what `ros2 param` does, "
                      'without ros2cli)')
    param.add_argument('action', choices=('list', 'get', 'set'))
    param.add_argument('node', metavar='NODE', help='node name, e.g. controller')
    param.add_argument('name', nargs='?', default=None, metavar='NAME')
    param.add_argument('value', nargs='?', default=None, metavar='VALUE',
                       help='the new value, read as YAML (600.0, true, [1.0, 2.0])')
    param.add_argument('--timeout', type=float, default=10.0, metavar='SECONDS',
                       help='wall time to wait for the node (default: 10)')
    param.set_defaults(handler=cmd_param)


def _add_experiment(commands) -> None:
    """Add the ``experiment`` subcommand."""
    experiment = commands.add_parser(
        'experiment', help="the paper's experiment on the node graph: every road and "
                           'controller, recorded, scored and reported')
    experiment.add_argument('--out', default='results', metavar='DIR',
                            help='output folder for bags, scores and the report '
                                 '(default: results)')
    experiment.add_argument('--quick', action='store_true',
                            help='two roads, short runs, the heavy-mass study only '
                                 '(about a minute)')
    experiment.add_argument('--gains', default=None, metavar='FILE',
                            help='run the controllers this file has a section for (as '
                                 'suspension tune writes) with its gains')
    experiment.add_argument('--no-bags', action='store_true',
                            help='delete the recorded bags after scoring')
    experiment.add_argument('--separate', action='store_true',
                            help='road, plant and controller as separate processes (default: '
                                 'composed in one process, on one executor)')
    experiment.add_argument('--realistic', action='store_true',
                            help='also run every road with the realistic sensors and '
                                 'estimated body states (config/sensors/realistic.yaml)')
    experiment.add_argument('--controller-cmd', default=None, metavar="'CMD ...'",
                            help='add your controller node, started with this command, to '
                                 'the comparison on every road')
    experiment.add_argument('--controller', default=None, metavar='external[:NAME]',
                            help='the node name to wait for with --controller-cmd '
                                 '(default: any node publishing /suspension/force)')
    experiment.add_argument('--no-tune', action='store_true',
                            help="skip tuning every controller by PSO (the report's tuned "
                                 'comparison)')
    experiment.add_argument('--no-atlas', action='store_true',
                            help='skip the Monte Carlo robustness atlas')
    experiment.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                            help='Dask scheduler of the tune and the atlas (default: an '
                                 "embedded LocalCluster on this machine's cores)")
    experiment.set_defaults(handler=cmd_experiment)


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog='suspension', description='Active suspension: TDANNC reference implementation.')
    parser.add_argument('--version', action='version', version=f'%(prog)s {version()}')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    _add_simulate(commands)
    _add_graph(commands)
    from suspension_sim.app import bag_cli

    bag_cli.add_parser(commands)
    _add_score(commands)
    _add_plot(commands)
    _add_param(commands)
    _add_experiment(commands)
    _add_half_car(commands)
    _add_semi_active(commands)
    # tune and study bring numpy-only cores; their optimiser and scheduler load when used.
    from suspension_sim.app import conformance, study, tune

    tune.add_parser(commands)
    study.add_parser(commands)
    conformance.add_parser(commands, cmd_check_controller)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # argparse would print the top-level usage for a subcommand's stray argument.
        [commands] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        commands.choices[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return args.handler(args)
    except (ConfigError, GainError) as exc:
        print(f'suspension {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (`suspension simulate | head`): end quietly, as a
        # shell tool does; stdout goes to /dev/null so that the exit's flush cannot fail.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == '__main__':
    sys.exit(main())
