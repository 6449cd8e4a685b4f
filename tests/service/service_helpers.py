"""Helpers of the service tests: small real checkpoints (through models' own API) and
synthetic RGB-D observations."""

from __future__ import annotations

import numpy as np
import torch

from models.checkpoint import save_checkpoint
from models.correspondence import Source
from models.correspondence.synthetic import synthetic_observation
from models.networks import PerceptionConfig, PerceptionModel
from models.pointnet2 import PointNet2Config
from service.store import VersionStore

TOKEN = "test-token-1234567890"
TASK = "unfolding"
IMAGE = 96  # side of the synthetic test images


def tiny_model(task: str = TASK, seed: int = 0) -> PerceptionModel:
    torch.manual_seed(seed)
    cfg = PerceptionConfig(
        task=task,
        n_points=128,
        hidden=32,
        z_dim=8,
        point_dim=16,
        rot_dim=16,
        backbone=PointNet2Config(
            npoints=(64, 32, 16, 8),
            nsample=8,
            sa_channels=((16, 16), (16, 32), (32, 32), (32, 32)),
            fp_channels=((32,), (32,), (32,), (32,)),
            feat_dim=32,
        ),
    )
    return PerceptionModel(cfg)


def add_version(store: VersionStore, name: str, model: PerceptionModel, activate: bool = False) -> None:
    store.create(name, lambda d: save_checkpoint(model, d, {"note": name}))
    if activate:
        store.set_active(model.task, name)


def observation(category: str = "syn-pliers", seed: int = 0, angle: float = 0.5):
    return synthetic_observation(category, angle=angle, size=IMAGE, n_points=512, seed=seed)


def source_of(obs, source_id: str = "src") -> Source:
    kp = obs.meta["keypoints_px"]
    return Source(
        source_id,
        obs.rgb,
        obs.depth,
        obs.intrinsics,
        obs.part_mask,
        np.asarray(kp["base_grip"], int),
        np.asarray(kp["moving_grip"], int),
    )
