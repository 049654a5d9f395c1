"""The vehicle models by name (``quarter_car``, ``half_car``), and their parameter files."""

from __future__ import annotations

import os
from typing import Any, Callable

from suspension_msgs_py.config import ConfigError
from suspension_sim.models.base import VehicleModel
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.half_car_params import half_car_from_text, load_half_car
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.params import load_plant, plant_from_text

#: Each model's class, the loader of its parameter file (``path`` None: ``config/``) and the
#: parser of that file's text (``(text, source)``: the text a bag carries).
MODELS: dict[str, tuple[type[VehicleModel], Callable[..., Any], Callable[[str, str], Any]]] = {
    QuarterCarModel.NAME: (QuarterCarModel, load_plant, plant_from_text),
    HalfCarModel.NAME: (HalfCarModel, load_half_car, half_car_from_text),
}


def model_names() -> list[str]:
    """Return the registered model names, the quarter car first."""
    return list(MODELS)


def model_class(name: str) -> type[VehicleModel]:
    """Return the model registered as ``name``; an unknown name lists the known ones."""
    try:
        return MODELS[name][0]
    except KeyError:
        raise ConfigError(f'unknown vehicle model {name!r} (known: '
                          f'{", ".join(model_names())})') from None


def load_model_params(name: str, path: str | os.PathLike | None = None):
    """Return the parameters of model ``name`` from ``path`` (default its ``config/`` file)."""
    model_class(name)
    return MODELS[name][1](path)


def model_params_from_text(name: str, text: str, source: str):
    """Return the parameters of model ``name`` from its file's ``text`` (``source`` names it)."""
    model_class(name)
    return MODELS[name][2](text, source)
