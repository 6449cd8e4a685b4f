"""The Perception Module: PointNet++ features, per-gripper cVAE proposals and critics,
reversed-dataflow training, batched inference and few-shot fine-tuning.

Public API (docs/contracts.md, "Perception API"): ``propose``, ``finetune``,
``load_checkpoint``, ``save_checkpoint``, ``ProposedAction``, ``Interaction``, and the
model/config types.  Importing this package needs torch but never sapien or fastapi.
"""

from models.checkpoint import load_checkpoint, save_checkpoint
from models.data import Interaction, load_dataset
from models.finetune import finetune
from models.inference import ProposedAction, propose
from models.networks import VARIANTS, PerceptionConfig, PerceptionModel
from models.pointnet2 import PointNet2Config

__all__ = [
    "Interaction",
    "PerceptionConfig",
    "PerceptionModel",
    "PointNet2Config",
    "ProposedAction",
    "VARIANTS",
    "finetune",
    "load_checkpoint",
    "load_dataset",
    "propose",
    "save_checkpoint",
]
