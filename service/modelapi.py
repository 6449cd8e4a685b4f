"""The only door from the service into ``models``: the contract's functions, looked up when
first used, so a missing piece turns into a clear 503 instead of a server that won't start."""

from __future__ import annotations

import importlib
from typing import Any

from service.errors import unavailable

# Where each contract name lives (docs/contracts.md, "Perception API", "Correspondence API").
LOCATIONS = {
    "load_checkpoint": "models.checkpoint",
    "save_checkpoint": "models.checkpoint",
    "propose": "models.inference",
    "point_features_of_many": "models.inference",
    "finetune": "models.finetune",
    "critic_metrics": "models.ranking",
    "Interaction": "models.data",
    "load_rehearsal": "models.rehearsal",
    "get_backbone": "models.correspondence",
    "map_contacts": "models.correspondence",
    "describe_target": "models.correspondence",
    "candidate_spread": "models.correspondence",
    "Source": "models.correspondence",
    "SupportingSet": "models.correspondence",
    "resolve_device": "models.device",
    "check_amp": "models.device",
}


def resolve(name: str) -> Any:
    """The contract object ``name``, or ApiError(503, "not available: ...") naming what is missing."""
    module = LOCATIONS[name]
    try:
        mod = importlib.import_module(module)
    except ImportError as err:
        raise unavailable(f"{module} cannot be imported ({err})") from None
    try:
        return getattr(mod, name)
    except AttributeError:
        raise unavailable(f"{module}.{name} is missing") from None
