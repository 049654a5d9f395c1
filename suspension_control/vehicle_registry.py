"""The vehicle laws by name (:mod:`.vehicle`): one law over every actuator of a model."""

from __future__ import annotations

from suspension_control.base import GainError
from suspension_control.vehicle import VehicleController
from suspension_control.vehicle_lqr import VehicleLQRController
from suspension_control.vehicle_mpc import VehicleMPCController, VehicleMPCPreviewController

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
