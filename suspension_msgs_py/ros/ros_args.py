"""
A node's ``--ros-args`` checked before rclpy reads them: one line naming file and field.

rcl refuses a bad argument with an ``RCLError`` traceback whose message names neither the
file's line nor, often, the field (``Cannot have a value before ros__parameters at line
9``). :func:`check_ros_args` reads the arguments rcl would read, ``-p NAME:=VALUE`` and
``--params-file FILE``, first and raises :class:`RosArgsError` with one line; what it lets
through and rcl still refuses, :func:`explain` turns into one line; a value of the wrong
type, refused by rclpy only when the node declares it, :func:`explain_parameter` says with
the override or file that set it (:func:`parameter_source`). Once the node is built,
:func:`check_declared` refuses a name given for it that it does not declare (a typo rclpy
would ignore, the run going ahead with the default), naming the closest declared names.
"""

from __future__ import annotations

import difflib
from pathlib import Path
import re
import sys
from typing import Any, Sequence

import yaml

PARAM_FLAGS = ('-p', '--param')
FILE_FLAGS = ('--params-file',)
#: The ``--ros-args`` flags that take a value (rcl's own list).
VALUE_FLAGS = PARAM_FLAGS + FILE_FLAGS + ('-r', '--remap', '-e', '--enclave', '--log-level',
                                          '--log-config-file')
WILDCARDS = ('/**', '**')


class RosArgsError(ValueError):
    """A ``--ros-args`` argument rcl would refuse; the message is one line."""


def ros_sections(argv: Sequence[str]) -> list[list[str]]:
    """Return the arguments of each ``--ros-args`` section (up to ``--`` or the next one)."""
    sections: list[list[str]] = []
    current: list[str] | None = None
    for arg in argv:
        if arg == '--ros-args':
            current = []
            sections.append(current)
        elif arg == '--' and current is not None:
            current = None
        elif current is not None:
            current.append(arg)
    return sections


def check_ros_args(args: Sequence[str] | None, node: str | None = None) -> None:
    """
    Check the ``-p`` overrides and parameter files of ``args`` (default ``sys.argv``).

    ``node`` (the node's name) is the section of a parameter file that must be there
    (or a wildcard); None accepts any. Raises :class:`RosArgsError`.
    """
    for section in ros_sections(list(sys.argv if args is None else args)):
        i = 0
        while i < len(section):
            flag = section[i]
            if flag in VALUE_FLAGS:
                if i + 1 >= len(section):
                    raise RosArgsError(f'{flag}: a value must follow (e.g. {_example(flag)})')
                value = section[i + 1]
                if flag in PARAM_FLAGS:
                    check_override(flag, value)
                elif flag in FILE_FLAGS:
                    check_params_file(value, node)
                i += 2
            else:
                i += 1


def _example(flag: str) -> str:
    return {'-p': '-p name:=value', '--param': '--param name:=value',
            '--params-file': '--params-file config/ros/controller.yaml',
            '-r': '-r /from:=/to', '--remap': '--remap /from:=/to'}.get(flag, f'{flag} VALUE')


def check_override(flag: str, text: str) -> None:
    """Check one ``NAME:=VALUE`` override (the value is YAML, as rcl reads it)."""
    name, sep, value = text.partition(':=')
    if not sep or not name:
        raise RosArgsError(f'{flag} {text}: expected NAME:=VALUE (e.g. -p tdc.lp:=20.0)')
    if not re.fullmatch(r'([A-Za-z_][\w/~]*:)?[A-Za-z_][\w.]*', name):
        raise RosArgsError(f'{flag} {text}: {name!r} is not a parameter name')
    try:
        yaml.safe_load(value)
    except yaml.YAMLError as exc:
        raise RosArgsError(f'{flag} {text}: {name}: the value is not valid YAML '
                           f'({_yaml_reason(exc)})') from None


def _yaml_reason(exc: yaml.YAMLError) -> str:
    problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
    mark = getattr(exc, 'problem_mark', None)
    return f'line {mark.line + 1}: {problem}' if mark is not None else problem


def check_params_file(path: str, node: str | None = None) -> dict[str, Any]:
    """Check a ROS parameter file (``NODE: {ros__parameters: {...}}``); return its data."""
    file = Path(path)
    if not file.is_file():
        raise RosArgsError(f'--params-file {path}: no such file')
    try:
        data = yaml.safe_load(file.read_text(encoding='utf-8'))
    except OSError as exc:
        raise RosArgsError(f'--params-file {path}: cannot read it ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise RosArgsError(f'{path}: not valid YAML ({_yaml_reason(exc)})') from None
    shape = ('a ROS parameter file maps node names to {ros__parameters: {...}}; the '
             "project's own are in config/ros/")
    if not isinstance(data, dict) or not data:
        raise RosArgsError(f'{path}: not a ROS parameter file ({shape})')
    for key, section in data.items():
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise RosArgsError(f'{path}: {key}: no ros__parameters ({shape})')
        params = section['ros__parameters']
        if not isinstance(params, dict):
            raise RosArgsError(f'{path}: {key}.ros__parameters: must be a mapping of '
                               'parameter names to values')
        for name, value in _flat(params):
            if isinstance(value, list) and len({type(v) for v in value}) > 1 and not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                raise RosArgsError(f'{path}: {key}.ros__parameters.{name}: a list must hold '
                                   'values of one type')
    if node is not None and not any(_names(key, node) for key in data):
        raise RosArgsError(f'{path}: no section for node {node!r} (sections: '
                           f"{', '.join(map(str, data))})")
    if node is not None:
        # A wildcard section lets this node start; a section meant for it but mistyped
        # (plnt: beside /**:) would then be dropped by rcl without a word.
        for key in data:
            short = str(key).rsplit('/', 1)[-1]
            if not _names(key, node) and difflib.get_close_matches(short, [node], 1, 0.85):
                raise RosArgsError(f'{path}: section {key!r} is not node {node!r}: a typo? '
                                   'rcl would ignore its parameters (for a node of that name, '
                                   'give it its own file)')
    return data


def _flat(params: dict, prefix: str = '') -> list[tuple[str, Any]]:
    out = []
    for name, value in params.items():
        if isinstance(value, dict):
            out += _flat(value, f'{prefix}{name}.')
        else:
            out.append((f'{prefix}{name}', value))
    return out


def _names(key: Any, node: str) -> bool:
    key = str(key)
    return key in WILDCARDS or key.lstrip('/') == node or key.rsplit('/', 1)[-1] == node


def closest(name: str, names: Sequence[str]) -> str:
    """Return ``' (did you mean a, b?)'`` for the names of ``names`` nearest ``name``, or ''."""
    near = difflib.get_close_matches(name, list(names), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(near)}?)" if near else ''


def check_declared(node, args: Sequence[str] | None) -> None:
    """
    Refuse a parameter given to the built ``node`` at start that it does not declare.

    rclpy keeps an override it has no declaration for and never uses it: a mistyped
    ``-p controler:=tdannc`` would run the default law. Which overrides apply to this node
    is rcl's own matching of file sections and ``NODE:`` prefixes (the node's
    ``_parameter_overrides``); the argument that gave the name is found in ``args`` for the
    message. Raises :class:`RosArgsError` (one line: the file or ``-p``, the name, the
    closest declared names).
    """
    given = getattr(node, '_parameter_overrides', {})
    unknown = [name for name in given if not node.has_parameter(name)]
    if not unknown:
        return
    name = unknown[0]
    declared = node.list_parameters([], 0).names
    where = _source(name, node, list(sys.argv if args is None else args))
    raise RosArgsError(f'{where}: no such parameter of node {node.get_name()}'
                       f'{closest(name, declared) or " (--help lists its parameters)"}')


def _source(name: str, node, args: list[str]) -> str:
    """Return the argument that gave ``name`` to ``node``: ``-p ...`` or ``FILE: KEY...``."""
    found = f'parameter {name}'
    for section in ros_sections(args):
        for flag, value in zip(section, section[1:]):
            if flag in PARAM_FLAGS:
                target, _, rest = value.partition(':=')
                prefix, _, bare = target.rpartition(':')
                if bare == name and (not prefix or _names(prefix, node.get_name())):
                    found = f'{flag} {value}'
            elif flag in FILE_FLAGS and Path(value).is_file():
                try:
                    data = yaml.safe_load(Path(value).read_text(encoding='utf-8'))
                except (OSError, yaml.YAMLError):
                    continue
                for key, part in (data.items() if isinstance(data, dict) else ()):
                    params = part.get('ros__parameters') if isinstance(part, dict) else None
                    if isinstance(params, dict) and _names(key, node.get_name()) and any(
                            each == name for each, _ in _flat(params)):
                        found = f'{value}: {key}.ros__parameters.{name}'
    return found


def explain(exc: BaseException) -> str:
    """Return rcl's refusal of the arguments as one line, without its source locations."""
    text = str(exc).strip()
    if type(exc).__name__ == 'UnknownROSArgsError':
        return f'unknown --ros-args argument {text}'
    text = text.replace('failed to initialize rcl: ', '')
    text = re.sub(r', at [^,]*:\d+', '', text)
    return ' '.join(text.split())


#: rclpy's InvalidParameterTypeException message (rclpy keeps the parts in no attribute).
_WRONG_TYPE = re.compile(r"Trying to set parameter '(?P<name>[^']*)' to '(?P<value>.*)' of "
                         r"type '(?P<given>\w+)', expecting type '(?:\w+\.)?(?P<wanted>\w+)'")


def parameter_source(args: Sequence[str] | None, name: str) -> str | None:
    """
    Return where ``args`` set parameter ``name``: ``-p NAME:=VALUE`` or the file's path.

    The last setting wins, as in rcl; None when no ``-p`` and no parameter file sets it.
    """
    found = None
    for section in ros_sections(list(sys.argv if args is None else args)):
        for flag, value in zip(section, section[1:]):
            if flag in PARAM_FLAGS and value.partition(':=')[0].rsplit(':', 1)[-1] == name:
                found = f'{flag} {value}'
            elif flag in FILE_FLAGS:
                try:
                    data = yaml.safe_load(Path(value).read_text(encoding='utf-8'))
                except (OSError, yaml.YAMLError):
                    continue
                if isinstance(data, dict) and any(
                        isinstance(s, dict) and isinstance(s.get('ros__parameters'), dict)
                        and name in dict(_flat(s['ros__parameters'])) for s in data.values()):
                    found = value
    return found


def explain_parameter(exc: BaseException, args: Sequence[str] | None) -> str:
    """Return rclpy's refusal of a parameter as one line naming where it was set."""
    text = ' '.join(str(exc).split())
    wrong = _WRONG_TYPE.match(text)
    if wrong is None:
        return text
    name = wrong['name']
    source = parameter_source(args, name)
    where = f'{source}: ' if source else ''
    wanted, given = wrong['wanted'].lower(), wrong['given'].lower()
    return (f'{where}{name}: expected {_article(wanted)} {wanted}, got {_article(given)} '
            f"{given} ({wrong['value']!r})")


def _article(word: str) -> str:
    return 'an' if word[:1] in 'aeiou' else 'a'


def with_source(message: str, args: Sequence[str] | None) -> str:
    """Prefix a node's ``FIELD: reason`` refusal with where ``args`` set that field."""
    field = re.match(r'([A-Za-z_][\w.]*): ', message)
    source = parameter_source(args, field[1]) if field else None
    return f'{source}: {message}' if source and source not in message else message
