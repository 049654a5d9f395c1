"""
``suspension bag info|repair|upgrade DIR``: inspect, repair and upgrade a recorded bag.

Without ROS (:mod:`suspension_msgs_py.bag`). ``info`` checks every chunk: the bag's files,
messages, duration and topics, then one line per damaged part; status 1 for a truncated
file, 2 (with one line on standard error saying what to do) for damage. ``repair``
rewrites a cut or damaged file from every intact chunk (keeping a backup); ``upgrade``
rewrites older schemas as rosbag2 writes them. A bad bag is one line and status 2.
"""

from __future__ import annotations

import argparse
import sys

from suspension_msgs_py.bag import BagError, BagReader, repair
from suspension_msgs_py.bag.integrity import advice
from suspension_msgs_py.bag.upgrade import upgrade
from suspension_sim.evaluation.analysis import (AnalysisError, bag_run_config, load_run,
                                                NO_RUN_CONFIG_WHY, STATE)
from suspension_sim.evaluation.bag_stream import NotStreamable, stream_coverage

EXIT_USAGE = 2


def format_bag_info(reader) -> str:
    """``suspension bag info``: files, messages, duration, summary, then one line per topic."""
    size = sum(path.stat().st_size for path in reader.files)
    files = f'{len(reader.files)} file' + ('s' if len(reader.files) != 1 else '')
    summary = 'summary present' if reader.summary_present else 'summary missing'
    lines = [f'bag {reader.directory}: {files}, {size} bytes, {summary}',
             f'{reader.count()} messages, duration {reader.duration_ns / 1e9:.3f} s '
             f'(log time {reader.start_ns / 1e9:.3f} to {reader.end_ns / 1e9:.3f} s)']
    info = reader.topic_info()
    width = max([len(name) for name in info] + [5])
    type_width = max([len(t.type_name) for t in info.values()] + [4])
    lines.append(f'{"topic":<{width}} {"type":<{type_width}} {"messages":>8}')
    for name, topic in info.items():
        lines.append(f'{name:<{width}} {topic.type_name:<{type_width}} '
                     f'{topic.message_count:>8}')
    if reader.truncation:
        lines.append(reader.truncation)
    return '\n'.join(lines)


def states_coverage_line(path: str, reader) -> str:
    """``suspension bag info``'s line on the run's states: expected, present, gaps, time."""
    if STATE not in reader.topics():
        return f'{STATE}: none (not a recorded run)'
    try:
        try:
            covered = stream_coverage(path)      # the stamps alone, chunk by chunk
        except (NotStreamable, AnalysisError):
            covered = load_run(path, salvage=True).meta['coverage']    # damage: read whole
        return f'{STATE}: {covered.describe()}'
    except BagError as exc:
        return f'{STATE}: cannot count the samples ({exc})'


def run_config_lines(path: str, reader) -> str:
    """``suspension bag info``'s lines on the run configuration the bag carries."""
    try:
        config = bag_run_config(path, reader)
    except BagError as exc:
        return f'run configuration: cannot be used ({exc})'
    if config is None:
        return (f'run configuration: none in the bag ({NO_RUN_CONFIG_WHY}); score and plot '
                'take the scenario and plant.yaml from the configuration folder')
    return '\n'.join(config.describe())


def _info(path: str) -> int:
    reader = BagReader(path, allow_truncated=True, salvage=True)
    damage = reader.verify()
    print(format_bag_info(reader))
    for part in damage:
        print(f'damaged: {part.describe()}')
    print(run_config_lines(path, reader))
    print(states_coverage_line(path, reader))
    if damage:
        more = f' (and {len(damage) - 1} more damaged parts)' if len(damage) > 1 else ''
        print(f'suspension bag info: error: {damage[0].describe()}{more}; '
              f'{advice(reader.directory)}', file=sys.stderr)
        return EXIT_USAGE
    return 1 if reader.truncation else 0


def cmd_bag(args: argparse.Namespace) -> int:
    """Run ``suspension bag ACTION DIR``; status 2 with one line for a bad bag."""
    try:
        if args.bag_command == 'info':
            return _info(args.path)
        action = upgrade if args.bag_command == 'upgrade' else repair
        print('\n'.join(action(args.path).lines()))
        return 0
    except BagError as exc:
        print(f'suspension bag {args.bag_command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE


def add_parser(commands) -> None:
    """Add the ``bag`` subcommand."""
    bag = commands.add_parser('bag', help='inspect, repair or upgrade a recorded bag '
                                          '(rosbag2, MCAP)')
    actions = bag.add_subparsers(dest='bag_command', required=True, metavar='ACTION')
    info = actions.add_parser('info', help='topics, types, counts, duration, whether the MCAP '
                                           'summary is present, and every damaged chunk '
                                           '(status 1: truncated, 2: damaged)')
    info.add_argument('path', metavar='DIR', help='the bag directory (or an .mcap file)')
    fix = actions.add_parser('repair', help='rewrite a bag cut short or damaged from every '
                                            'intact chunk, with a fresh summary (keeps a '
                                            '.orig backup)')
    fix.add_argument('path', metavar='DIR', help='the bag directory')
    lift = actions.add_parser('upgrade', help="rewrite an older bag's schemas as rosbag2 "
                                              'writes them (Foxglove reads them), messages '
                                              'unchanged (keeps a .pre-upgrade backup)')
    lift.add_argument('path', metavar='DIR', help='the bag directory')
    bag.set_defaults(handler=cmd_bag)
