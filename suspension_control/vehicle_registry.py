"""The vehicle laws by name (:mod:`.vehicle`): one law over every actuator of a model."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from suspension_control.base import GainError
from suspension_control.registry import load_gains
from suspension_control.vehicle import VehicleController
from suspension_control.vehicle_lqr import VehicleLQRController
from suspension_control.vehicle_mpc import VehicleMPCController, VehicleMPCPreviewController
from suspension_msgs_py.config import config_dir

#: The vehicle laws' defaults, beside ``controllers.yaml`` (in the same config folder).
VEHICLE_GAINS_FILE = 'vehicle_controllers.yaml'

VEHICLE_LAWS: dict[str, type[VehicleController]] = {
    cls.NAME: cls for cls in (VehicleLQRController, VehicleMPCController,
                              VehicleMPCPreviewController)
}


def is_vehicle_law(name: str) -> bool:
    """Tell whether ``name`` is a vehicle law (else a quarter-car law, run per corner)."""
    return name in VEHICLE_LAWS


def vehicle_law_class(name: str) -> type[VehicleController]:
    """Return the vehicle law ``name``; an unknown name lists the known ones."""
    try:
        return VEHICLE_LAWS[name]
    except KeyError:
        raise GainError(f'unknown vehicle law {name!r} (valid: '
                        f'{", ".join(VEHICLE_LAWS)})') from None


def load_vehicle_gains(name: str, path: str | os.PathLike | None = None) -> dict[str, Any]:
    """
    Return the gains of the vehicle law ``name`` from ``vehicle_controllers.yaml``.

    Each gain of its type and range; a refused one names the file, the law and the gain.
    """
    path = Path(path) if path is not None else config_dir() / VEHICLE_GAINS_FILE
    return load_gains(name, path, law_class=vehicle_law_class(name))
