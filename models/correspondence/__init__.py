"""Affordance transfer by semantic correspondence: backbones, supporting set, mapping.

Public API (see docs/contracts.md, "Correspondence API"):
``get_backbone``, ``Backbone``, ``SupportingSet``, ``Source``, ``map_contacts``, ``describe_target``,
``CandidatePair``, ``candidate_spread``.  Heavy dependencies (transformers, diffusers) load only with their
backbones.
"""

from models.correspondence.backbone import BACKBONE_NAMES, Backbone, WeightsNotFoundError, get_backbone
from models.correspondence.mapping import CandidatePair, candidate_spread, describe_target, map_contacts
from models.correspondence.supporting_set import Source, SupportingSet

__all__ = [
    "BACKBONE_NAMES",
    "Backbone",
    "CandidatePair",
    "Source",
    "candidate_spread",
    "describe_target",
    "SupportingSet",
    "WeightsNotFoundError",
    "get_backbone",
    "map_contacts",
]
