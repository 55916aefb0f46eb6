"""`HUMANS`: the one registry of simulated humans (entry-point group ``phri_data.humans``), and
`human_from_params`, which re-creates a registered model.

It is filled explicitly, by reference, when `phri_data.humans` is imported; third parties add
humans through the entry-point group (the entry point loads a `HumanFactory`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Final

from phri_data.errors import HumanModelError
from phri_data.registry import Registry

if TYPE_CHECKING:
    from phri_data.humans.base import HumanFactory, HumanModel, ParamValue

HUMANS: Final[Registry[HumanFactory]] = Registry("human", entry_point_group="phri_data.humans")
"""Registry of simulated humans: ``HUMANS.get("rational")(max_force_N=30.0)``."""


def human_from_params(params: Mapping[str, ParamValue]) -> HumanModel:
    """Re-create a model from its `HumanModel.params_dict` (e.g. read from session metadata)."""
    if "model" not in params:
        raise HumanModelError("human parameters lack the 'model' field (the registry name)")
    name = params["model"]
    if not isinstance(name, str):
        raise HumanModelError(f"human parameter 'model' must be a string, got {name!r}")
    overrides = {k: v for k, v in params.items() if k != "model"}
    return HUMANS.get(name)(**overrides)
