"""
Validated configuration files, and the typed checks every validator of the project uses.

Every parameter of the project lives in a YAML file under ``config/``. This module loads such
a file and reads its fields through :class:`Fields`, which refuses a missing field, a wrong
type, a non-finite or out-of-range value with a :class:`ConfigError` whose one-line message
names the file, the field and the value. The checks themselves (:func:`check_number` and its
siblings) are shared: the controllers' gain table uses the same ones.
"""

from __future__ import annotations

import copy
import functools
import math
import os
from pathlib import Path
import re
import sys
from typing import Any, Iterable, Mapping

import yaml

CONFIG_ENV = 'SUSPENSION_CONFIG_DIR'
_MISSING = object()
_YAML11_EXPONENT = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)[eE]\d+')


class ConfigError(ValueError):
    """A configuration value was refused; the message is one line for the user."""


class Invalid(ValueError):
    """A value refused by a typed check: ``problem`` says why, ``value`` is what was given."""

    def __init__(self, problem: str, value: Any) -> None:
        super().__init__(f'{problem} (got {value!r})')
        self.problem = problem
        self.value = value


def check_number(value: Any, *, positive: bool = False, nonnegative: bool = False,
                 minimum: float | None = None, maximum: float | None = None,
                 exclusive_minimum: bool = False) -> float:
    """``value`` as a finite float within the bounds, or :class:`Invalid`."""
    if isinstance(value, str) and _YAML11_EXPONENT.fullmatch(value.strip()):
        # PyYAML follows YAML 1.1, which reads 1.0e6 (no exponent sign) as a string.
        value = float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid('expected a number', value)
    value = float(value)
    if not math.isfinite(value):
        raise Invalid('must be finite', value)
    if positive and value <= 0.0:
        raise Invalid('must be positive', value)
    if nonnegative and value < 0.0:
        raise Invalid('must not be negative', value)
    if minimum is not None:
        if exclusive_minimum and value <= minimum:
            raise Invalid(f'must be greater than {minimum:g}', value)
        if value < minimum:
            raise Invalid(f'must be at least {minimum:g}', value)
    if maximum is not None and value > maximum:
        raise Invalid(f'must be at most {maximum:g}', value)
    return value


def check_integer(value: Any, *, minimum: int | None = None,
                  maximum: int | None = None) -> int:
    """``value`` as an integer within the bounds (a bool is not one), or :class:`Invalid`."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise Invalid('expected an integer', value)
    if minimum is not None and value < minimum:
        raise Invalid(f'must be at least {minimum:g}', value)
    if maximum is not None and value > maximum:
        raise Invalid(f'must be at most {maximum:g}', value)
    return value


def check_boolean(value: Any) -> bool:
    """``value`` if it is true or false, else :class:`Invalid`."""
    if not isinstance(value, bool):
        raise Invalid('expected true or false', value)
    return value


def check_string(value: Any, choices: Iterable[str] | None = None) -> str:
    """``value`` if it is a string (one of ``choices`` when given), else :class:`Invalid`."""
    if not isinstance(value, str):
        raise Invalid('expected a string', value)
    if choices is not None:
        choices = list(choices)
        if value not in choices:
            raise Invalid(f'must be one of {", ".join(choices)}', value)
    return value


def config_dir(explicit: str | os.PathLike | None = None) -> Path:
    """
    Return the directory holding ``plant.yaml``, ``controllers.yaml`` and ``scenarios/``.

    Looked up in order: the explicit argument, ``$SUSPENSION_CONFIG_DIR``, the source tree
    beside the Python packages (a checkout), then ``share/active_suspension/config`` under
    the install prefix this module lives in (pip: ``sys.prefix``; colcon: the package's own
    install space), and under each ``AMENT_PREFIX_PATH`` entry.
    """
    if explicit is not None:
        candidates = [Path(explicit)]
    elif os.environ.get(CONFIG_ENV):
        candidates = [Path(os.environ[CONFIG_ENV])]
    else:
        here = Path(__file__).resolve()
        candidates = [here.parent.parent / 'config']
        share = Path('share') / 'active_suspension' / 'config'
        # <prefix>/lib/pythonX.Y/site-packages/suspension_msgs_py/config.py -> <prefix>
        candidates += [parent / share for parent in here.parents[2:6]]
        candidates.append(Path(sys.prefix) / share)
        candidates += [Path(prefix) / share
                       for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
                       if prefix]
    for candidate in candidates:
        if (candidate / 'plant.yaml').is_file():
            return candidate
    tried = ', '.join(dict.fromkeys(str(c) for c in candidates))
    raise ConfigError(f'no configuration directory with plant.yaml found (tried {tried})')


def load_yaml(path: str | os.PathLike) -> 'Fields':
    """Read a YAML mapping from ``path`` and return it wrapped as :class:`Fields`."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read: {exc.strerror or exc}') from None
    return parse_yaml(text, path)


def parse_yaml(text: str, source: str | os.PathLike) -> 'Fields':
    """
    Return the YAML mapping of ``text`` as :class:`Fields`; ``source`` names it in errors.

    For a configuration file carried elsewhere than in a file (one a bag holds).
    """
    path = source
    try:
        data = copy.deepcopy(_parsed(text))
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ConfigError(f'{path}: not valid YAML{where}') from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f'{path}: expected a mapping at top level, got {type(data).__name__}')
    return Fields(data, str(path))


@functools.lru_cache(maxsize=64)
def _parsed(text: str) -> Any:
    """
    Return ``yaml.safe_load(text)``, parsed once per text in this process.

    A run reads the same few files again and again (``simulate`` alone parses six; a tune
    or a test suite runs it thousands of times), and the pure-Python parser took about a
    quarter of a 3 s ``simulate`` run. The callers get a deep copy, so nothing they change
    reaches the cache; a text that does not parse is not cached.
    """
    return yaml.safe_load(text)


class Fields:
    """
    Typed, validated access to one mapping of a configuration file.

    Parameters
    ----------
    data : Mapping
        The mapping read from the file.
    source : str
        The file name, used in error messages.
    prefix : str
        Dotted path of this mapping inside the file ('' at top level).

    """

    def __init__(self, data: Mapping[str, Any], source: str, prefix: str = '') -> None:
        self._data = dict(data)
        self.source = source
        self.prefix = prefix
        self._used: set[str] = set()

    def path(self, name: str) -> str:
        return f'{self.prefix}.{name}' if self.prefix else name

    def fail(self, name: str, problem: str, value: Any = _MISSING) -> ConfigError:
        """Build the one-line error for field ``name``."""
        shown = '' if value is _MISSING else f' (got {value!r})'
        return ConfigError(f'{self.source}: {self.path(name)}: {problem}{shown}')

    def has(self, name: str) -> bool:
        return name in self._data

    def keys(self) -> Iterable[str]:
        return self._data.keys()

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        self._used.add(name)
        if name not in self._data:
            if default is _MISSING:
                raise self.fail(name, 'missing field')
            return default
        return self._data[name]

    def _checked(self, name: str, default: Any, check, **bounds) -> Any:
        try:
            return check(self.raw(name, default), **bounds)
        except Invalid as exc:
            raise self.fail(name, exc.problem, exc.value) from None

    def number(self, name: str, default: Any = _MISSING, **bounds) -> float:
        """Return a finite real number; ``bounds`` as for :func:`check_number`."""
        return self._checked(name, default, check_number, **bounds)

    def integer(self, name: str, default: Any = _MISSING, **bounds) -> int:
        """Return an integer; ``bounds`` as for :func:`check_integer`."""
        return self._checked(name, default, check_integer, **bounds)

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        return self._checked(name, default, check_boolean)

    def string(self, name: str, default: Any = _MISSING, *,
               choices: Iterable[str] | None = None) -> str:
        return self._checked(name, default, check_string, choices=choices)

    def section(self, name: str, default: Any = _MISSING) -> 'Fields':
        """Return a nested mapping, wrapped for the same checks."""
        value = self.raw(name, default)
        if not isinstance(value, Mapping):
            raise self.fail(name, 'expected a mapping', value)
        return Fields(value, self.source, self.path(name))

    def reject_unknown(self) -> None:
        """Refuse fields nobody read: a misspelt name must not be ignored silently."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            raise self.fail(unknown[0], 'unknown field', self._data[unknown[0]])
