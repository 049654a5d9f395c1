"""
Message definitions and type hashes of installed interfaces, as rosbag2 records them.

A bag's schemas are the ``ros2msg`` text of each type (its ``.msg`` file followed by its
dependencies) and its channels carry the type's RIHS01 hash; both are read from the
installed interface files, never through rclpy.
"""

from __future__ import annotations

from functools import lru_cache
import json
import os
from pathlib import Path
import re
import sys

from suspension_msgs_py.bag.layout import BagError

DEFINITION_SEPARATOR = '=' * 80
#: .msg field types that are not messages, as rosbag2 lists them (``wstring`` is missing
#: there: a type with a wstring field has no ros2msg definition in rosbag2 either).
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'})
#: The first word of a .msg line, rosbag2's MSG_FIELD_TYPE_REGEX: a line whose type is
#: followed by '<=' (a bounded string) or starts with '#' names no dependency.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')


def share_directories() -> list[Path]:
    """
    Where installed interfaces are looked for.

    ``sys.prefix/share``, then each ``AMENT_PREFIX_PATH`` entry's ``share``.
    """
    candidates = [Path(sys.prefix) / 'share']
    candidates += [Path(p) / 'share'
                   for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    seen: list[Path] = []
    for candidate in candidates:
        if candidate not in seen and candidate.is_dir():
            seen.append(candidate)
    return seen


def _split_type(type_name: str) -> tuple[str, str]:
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    return match.group(1), match.group(2)


def normalize_type(type_name: str) -> str:
    """``pkg/msg/Type`` of ``pkg/Type`` or ``pkg/msg/Type``."""
    package, name = _split_type(type_name)
    return f'{package}/msg/{name}'


def _interface_file(type_name: str, suffix: str) -> Path:
    package, name = _split_type(type_name)
    for share in share_directories():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise BagError(f'message type {type_name}: no {package}/msg/{name}{suffix} under '
                   f'{", ".join(str(s) for s in share_directories()) or "any share directory"}')


def _field_types(text: str, package: str) -> list[str]:
    """
    List the message types a .msg text uses, as rosbag2 finds them, sorted, each once.

    A type is named as the field writes it, ``pkg/Type`` (``Type`` alone is of ``package``),
    never ``pkg/msg/Type``; sorted as rosbag2's ``std::set`` orders them (byte order).
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        base = match.group(1)
        if base not in PRIMITIVE_TYPES:
            found.add(base if '/' in base else f'{package}/{base}')
    return sorted(found)


def compose_definition(type_name: str, msg_text) -> str:
    """
    Compose the ``ros2msg`` text of ``type_name``, reading ``.msg`` texts with ``msg_text``.

    ``msg_text(name)`` gives the ``.msg`` text of a type; the layout is rosbag2's
    ``LocalMessageDefinitionSource::get_full_text`` (Jazzy): the type's ``.msg``
    text, then each message type it uses, recursively (depth first, each level in name
    order, each once in the whole text), as a newline, a line of 80 ``=``, a line
    ``MSG: pkg/Type`` and that type's ``.msg`` text. The dependency is named as the field
    writes it (rosbag2's tests expect ``MSG: rosbag2_test_msgdefs/BasicMsg``; Foxglove's
    parser refuses ``MSG: pkg/msg/Type``, the form of the example in rosbag2's
    ``docs/message_definition_encoding.md``, which its code never writes).
    """
    seen: set[str] = set()

    def expand(name: str) -> str:
        package, _ = _split_type(name)
        text = msg_text(name)
        for dependency in _field_types(text, package):
            if dependency not in seen:
                seen.add(dependency)
                text += f'\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n' + expand(dependency)
        return text

    return expand(type_name)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``), as rosbag2 writes it.

    Composed from the installed ``.msg`` files by :func:`compose_definition`.

    Raises
    ------
    BagError
        If a ``.msg`` file is not installed in any share directory.

    """
    return compose_definition(normalize_type(type_name), lambda name: _interface_file(
        name, '.msg').read_text(encoding='utf-8'))


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """
    Return the RIHS01 type hash of ``type_name`` from its installed ``.json`` type description.

    Returns '' when the description is missing (pre-Jazzy installs), as rosbag2 does.
    """
    try:
        path = _interface_file(type_name, '.json')
        described = json.loads(path.read_text(encoding='utf-8'))
    except (BagError, OSError, ValueError):
        return ''
    wanted = normalize_type(type_name)
    for entry in described.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''
