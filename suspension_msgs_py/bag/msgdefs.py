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
#: .msg field types that are not messages (rosidl's primitive types).
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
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
    """Return the message types a .msg text uses, as ``pkg/msg/Type``, sorted, each once."""
    found = set()
    for line in text.splitlines():
        words = line.split('#', 1)[0].split()
        if len(words) < 2:
            continue
        base = words[0].split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVE_TYPES:
            continue
        dependency_package, _, name = base.rpartition('/')
        found.add(f'{dependency_package or package}/msg/{name}')
    return sorted(found)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``), as rosbag2 builds it.

    The installed ``.msg`` text of the type comes first; then each message type it uses,
    recursively (depth first, each level in name order, each once), as a line of 80 ``=``,
    a line ``MSG: pkg/msg/Type`` and that type's ``.msg`` text. (rosbag2's own writer
    names a dependency as the ``.msg`` spells it, ``std_msgs/Header``; the documented
    encoding, followed here, and every reader take the full name.)

    Raises
    ------
    BagError
        If a ``.msg`` file is not installed in any share directory.

    """
    seen = {normalize_type(type_name)}

    def expand(name: str) -> str:
        package, _ = _split_type(name)
        text = _interface_file(name, '.msg').read_text(encoding='utf-8')
        for dependency in _field_types(text, package):
            if dependency not in seen:
                seen.add(dependency)
                text += f'\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n' + expand(dependency)
        return text

    return expand(normalize_type(type_name))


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
