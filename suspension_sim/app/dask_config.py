"""
``config/dask.yaml``: the Dask settings of the embedded ``LocalCluster``.

The file maps Dask's own dotted setting names to values. Each key must be a setting Dask
knows and each value must have the type of Dask's default for it (a duration such as
``1s`` where Dask takes one), or the file is refused naming the key: a misspelt setting
would otherwise be ignored by Dask without a word.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from suspension_msgs_py.config import check_boolean, check_number, check_string, config_dir
from suspension_msgs_py.config import ConfigError, Invalid, load_yaml

DASK_FILE = 'dask.yaml'


def _is_duration(text: str) -> bool:
    from dask.utils import parse_timedelta

    try:
        parse_timedelta(text)
    except (ValueError, KeyError, TypeError):
        return False
    return True


def _check(default: Any, value: Any) -> Any:
    """Return ``value`` checked against the type of Dask's ``default`` (raise Invalid)."""
    if isinstance(default, bool):
        return check_boolean(value)
    if isinstance(default, (int, float)):
        return check_number(value, nonnegative=True)
    if isinstance(default, str):
        text = check_string(value)
        if _is_duration(default) and not _is_duration(text):
            raise Invalid('expected a duration such as 500ms or 1s', value)
        return text
    raise Invalid(f'a setting of type {type(default).__name__} is not supported here', value)


def load_dask_settings(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """
    Load ``dask.yaml`` (default: the one in :func:`config_dir`) as ``{setting: value}``.

    For ``dask.config.set``. Raises :class:`ConfigError` naming the file and the key.
    """
    import dask
    import distributed  # noqa: F401  (registers distributed's defaults: its keys are known)

    path = Path(path) if path is not None else config_dir() / DASK_FILE
    fields = load_yaml(path)
    settings = {}
    for key in fields.keys():
        raw = fields.raw(key)
        try:
            default = dask.config.get(key)
        except KeyError:
            raise fields.fail(key, 'not a Dask setting', raw) from None
        try:
            settings[key] = _check(default, raw)
        except Invalid as exc:
            raise fields.fail(key, exc.problem, exc.value) from None
    return settings


__all__ = ['ConfigError', 'DASK_FILE', 'load_dask_settings']
