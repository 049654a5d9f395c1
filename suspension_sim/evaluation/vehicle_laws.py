"""
A vehicle law in the model runner: one law over every actuator, from the whole sample.

Written once in :mod:`suspension_control.nodes.vehicle_laws` (below the evaluation layer,
so that the controller node runs a vehicle law as :func:`~.model_run.run_model` does); its
names are the evaluation's here.
"""

from suspension_control.nodes.vehicle_laws import (  # noqa: F401 (the evaluation's names)
    is_vehicle_law, linear_vehicle, LINEARISATIONS, vehicle_context, vehicle_loop,
    VehicleLoop)
