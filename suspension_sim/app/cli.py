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
import sys
from typing import Sequence
import warnings

from suspension_control.base import GainError
from suspension_control.registry import controller_names
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.cli_common import (add_mass_option, add_set_option, EXIT_USAGE,
                                           format_table, gain_overrides)
from suspension_sim.app.graph_cli import add_parser as _add_graph


def version() -> str:
    """Return the version of the installed package, or a note when it is not installed."""
    try:
        return metadata.version('active_suspension')
    except metadata.PackageNotFoundError:
        return 'unknown (not installed)'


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
    add_mass_option(simulate)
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
