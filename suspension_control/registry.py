"""Controllers by name, and their gains from ``config/controllers.yaml``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from suspension_control.base import Controller, GainError, PlantContext
from suspension_control.groundhook import GroundhookController
from suspension_control.hinf import HinfController
from suspension_control.hybrid import HybridController
from suspension_control.lqg import LQGController
from suspension_control.lqr import LQRController
from suspension_control.mpc import MPCController
from suspension_control.mpc_preview import MPCPreviewController
from suspension_control.nnc import NNCController
from suspension_control.passive import PassiveController
from suspension_control.pid import PIDController
from suspension_control.skyhook import SkyhookController
from suspension_control.smc import SlidingModeController
from suspension_control.tdannc import TDANNCController
from suspension_control.tdc import TDCController
from suspension_msgs_py.config import config_dir, ConfigError, load_yaml

CONTROLLERS: dict[str, type[Controller]] = {
    cls.NAME: cls
    for cls in (PassiveController, PIDController, TDCController, NNCController,
                TDANNCController, SkyhookController, SlidingModeController, LQRController,
                LQGController, HinfController, MPCController, MPCPreviewController,
                GroundhookController, HybridController)
}
#: Sections of ``controllers.yaml`` that are not a law's gains (the control loop's settings).
OTHER_SECTIONS = ('loop',)


def controller_names() -> list[str]:
    """Return the registered names, in the order the paper lists its comparators."""
    return list(CONTROLLERS)


def controller_class(name: str) -> type[Controller]:
    """Return the class registered as ``name``; an unknown name lists the valid ones."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise GainError(f'unknown controller {name!r} (valid: '
                        f'{", ".join(controller_names())})') from None


def create_controller(name: str, gains: Mapping[str, Any],
                      context: PlantContext | None = None,
                      previous_force: float = 0.0) -> Controller:
    """Build, configure and activate a controller."""
    controller = controller_class(name)()
    controller.configure(gains, context)
    controller.activate(previous_force)
    return controller


def create_controller_batch(name: str, gains: Sequence[Mapping[str, Any]],
                            contexts: Sequence[PlantContext],
                            previous_force=0.0) -> Controller:
    """
    Build, configure and activate a batch of ``len(gains)`` controllers of law ``name``.

    Member ``i`` has ``gains[i]``, validated against ``contexts[i]`` as
    :func:`create_controller` validates one (the same message for the same refusal).
    """
    controller = controller_class(name)()
    controller.configure_batch(gains, contexts)
    controller.activate(previous_force)
    return controller


def load_gains(name: str, path: str | os.PathLike | None = None,
               law_class=None) -> dict[str, Any]:
    """
    Return the gains of controller ``name`` from ``controllers.yaml``, each of its type and range.

    A refused gain raises a ConfigError naming the file, the law and the gain; the checks
    across gains (stability) are the law's, on configure. ``law_class``: the law's class
    when it is not a registered quarter-car law (the vehicle laws, read from their own file).
    """
    law_class = law_class or controller_class(name)
    path = Path(path) if path is not None else config_dir() / 'controllers.yaml'
    fields = load_yaml(path)
    if not fields.has(name):
        if not law_class.GAINS:
            return {}
        # A misspelt law (tdcc:) is the likely cause: name what the file has instead.
        unknown = [key for key in fields.keys() if key not in controller_names()
                   and key not in OTHER_SECTIONS]
        if unknown:
            raise ConfigError(f'{path}: {unknown[0]}: unknown section (controllers: '
                              f'{", ".join(controller_names())}; the file has no {name} '
                              'section)')
        raise ConfigError(f'{path}: {name}: missing section for controller {name!r}')
    section = fields.raw(name)
    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise ConfigError(f'{path}: {name}: expected a mapping of gains (got {section!r})')
    specs = {spec.name: spec for spec in law_class.GAINS}
    for gain, value in section.items():
        if gain not in specs:
            raise ConfigError(f'{path}: {name}.{gain}: unknown gain for controller {name!r} '
                              f'(known: {", ".join(specs) or "none"})')
        try:
            specs[gain].check(value)
        except GainError as exc:
            raise ConfigError(f'{path}: {name}.{exc}') from None
    return dict(section)


def gains_over_printed(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """
    Return the gains of each controller with a section in ``path``, over controllers.yaml's.

    ``path`` is a gains file as ``suspension tune`` writes it; a gain it does not set keeps
    its ``controllers.yaml`` value. Controllers without a section are not in the result.
    """
    sections = load_yaml(path)
    return {name: {**load_gains(name), **load_gains(name, path)}
            for name in controller_names() if sections.has(name)}
