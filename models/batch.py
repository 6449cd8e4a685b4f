"""What the model computes for a batch of trials: normalised, subsampled clouds, their
point features (once per observation) and each gripper's input f_in.  Shared by training,
fine-tuning and inference so the three see the same inputs."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from models.data import InteractionSet
from models.networks import PerceptionModel


def subsample(clouds: torch.Tensor, n: int, generator: torch.Generator | None) -> torch.Tensor:
    """A random subset of n points of each cloud (B, N, 3) (all points, shuffled, if N == n)."""
    b, total, _ = clouds.shape
    if total < n:
        raise ValueError(f"the network needs {n} points per cloud, got {total}")
    idx = torch.rand(b, total, generator=generator).argsort(-1)[:, :n].to(clouds.device)  # drawn on the CPU
    return torch.gather(clouds, 1, idx[..., None].expand(-1, -1, 3))


@dataclass
class Encoded:
    xyz: torch.Tensor  # (B, n, 3) normalised network points
    feats: torch.Tensor  # (B, n, C)
    rows: torch.Tensor  # (M,) cloud row of each trial
    p1: torch.Tensor  # (M, 3) normalised
    p2: torch.Tensor
    r1: torch.Tensor  # (M, 3, 3)
    r2: torch.Tensor
    success: torch.Tensor  # (M,)
    f1: torch.Tensor  # (M, C) point features at p1
    f2: torch.Tensor
    ctx1: torch.Tensor  # (M, D1) f_in of M1
    ctx2: torch.Tensor  # (M, D2) f_in of M2 (conditioned on the trial's u1)


def normalise_clouds(
    model: PerceptionModel, clouds: torch.Tensor, generator: torch.Generator | None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(xyz, centre, scale): the network's subsampled, normalised view of full clouds."""
    clouds = clouds.to(model.device)
    centre, scale = model.normaliser(clouds)
    return subsample((clouds - centre) / scale, model.cfg.n_points, generator), centre, scale


@dataclass
class FeatureCache:
    """Backbone outputs for every cloud of a dataset, for phases that keep the backbone
    frozen (in eval mode): one subsample per cloud, computed once instead of every step."""

    xyz: torch.Tensor  # (n_obs, n, 3)
    feats: torch.Tensor  # (n_obs, n, C)
    centre: torch.Tensor  # (n_obs, 1, 3)
    scale: torch.Tensor  # (n_obs, 1, 1)

    @classmethod
    @torch.no_grad()
    def build(
        cls, model: PerceptionModel, clouds: torch.Tensor, generator: torch.Generator | None, chunk: int = 16
    ) -> FeatureCache:
        model.eval()
        parts = []
        for start in range(0, clouds.shape[0], chunk):
            xyz, centre, scale = normalise_clouds(model, clouds[start : start + chunk], generator)
            parts.append((xyz, model.point_features(xyz), centre, scale))
        return cls(*(torch.cat(p) for p in zip(*parts, strict=True)))


def encode_trials(
    model: PerceptionModel,
    data: InteractionSet,
    trials: torch.Tensor,
    generator: torch.Generator | None,
    cache: FeatureCache | None = None,
) -> Encoded:
    """Run the backbone once per distinct observation of ``trials`` (or read its outputs
    from ``cache``, built on ``data.clouds``) and build f_in of both grippers for each trial
    (gradients flow wherever the model's parameters allow)."""
    obs, rows = torch.unique(data.obs_index[trials], return_inverse=True)  # the data stay on the CPU
    device = model.device
    if cache is None:
        xyz, centre, scale = normalise_clouds(model, data.clouds[obs], generator)
        feats = model.point_features(xyz)
    else:
        on = obs.to(cache.xyz.device)
        xyz, feats, centre, scale = cache.xyz[on], cache.feats[on], cache.centre[on], cache.scale[on]
    rows = rows.to(device)
    p1 = (data.p1[trials].to(device) - centre[rows, 0]) / scale[rows, 0]
    p2 = (data.p2[trials].to(device) - centre[rows, 0]) / scale[rows, 0]
    f1 = model.features_at(xyz, feats, rows, p1[:, None])[:, 0]
    f2 = model.features_at(xyz, feats, rows, p2[:, None])[:, 0]
    r1, r2 = data.r1[trials].to(device), data.r2[trials].to(device)
    ctx1 = model.m1.context(f1, p1, None)
    ctx2 = model.m2.context(f2, p2, model.m2.condition(f1, p1, r1))
    return Encoded(xyz, feats, rows, p1, p2, r1, r2, data.success[trials].to(device), f1, f2, ctx1, ctx2)
