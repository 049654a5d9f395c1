"""What the ``suspension`` subcommands share: the usage exit status, ``--set``, the table."""

from __future__ import annotations

import argparse
from typing import Any, Sequence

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


def add_mass_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--mass``, as ``simulate`` and ``graph`` both take it."""
    parser.add_argument('--mass', default=None,
                        help='sprung-mass schedule from plant.yaml (nominal, heavy, ramp), '
                             'or a constant mass in kg within its bounds')


def gain_overrides(controller: str, gains_file: str | None, sets: Sequence[str]
                   ) -> dict[str, Any]:
    """Return the gains ``--gains FILE`` then ``--set GAIN=VALUE`` put over the defaults."""
    from suspension_control.registry import load_gains

    gains = load_gains(controller, gains_file) if gains_file else {}
    gains.update(parse_assignment(item) for item in sets)
    return gains


def format_table(title: str, scores: dict[str, float]) -> str:
    from suspension_sim.evaluation.scores import SCORES

    lines = [title, '-' * len(title)]
    for name, value in scores.items():
        unit, description = SCORES.get(name, ('', ''))
        lines.append(f'{name:<10} {value:>12.5g} {unit:<6} {description}')
    return '\n'.join(lines)
