"""The Perception Module's networks: a PointNet++ backbone and two gripper modules.

Each gripper module j holds an Action Proposal cVAE A_j (orientation given a contact), an
Action Scoring critic C_j (will this action succeed?) and a per-point affordance head (how
actionable is each point?).  M2 sees the first action u1 = (p1, R1) as a condition, except in
the M-Where2Act variant, where the two modules are independent single-gripper models.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from itertools import pairwise

import torch
from torch import nn

from biadapt.tasks import get_task
from models.device import randn
from models.pointnet2 import Grouping, PointNet2Config, PointNet2Seg, three_nn
from models.rotations import matrix_to_rot6d, rot6d_to_matrix

VARIANTS = ("ours", "dualafford", "m-where2act")


@dataclass(frozen=True)
class PerceptionConfig:
    """Everything that fixes the network's shapes and behaviour; stored in each checkpoint.

    ``ours`` and ``dualafford`` share the architecture and training (collaborative,
    reversed dataflow); they differ in where contacts come from at inference (mapped
    candidates vs. the affordance heads).  ``m-where2act`` drops the u1 conditioning and
    trains each gripper's critic on ground truth, independently of the other gripper.
    """

    task: str
    variant: str = "ours"
    n_points: int = 1024  # points the network sees (subsampled from the observation)
    backbone: PointNet2Config = field(default_factory=PointNet2Config)
    point_dim: int = 32
    rot_dim: int = 32
    hidden: int = 128
    z_dim: int = 32
    kl_weight: float = 0.02
    n_affordance_contacts: int = 16  # contacts taken from the affordance map without candidates

    def __post_init__(self) -> None:
        get_task(self.task)
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; expected one of {', '.join(VARIANTS)}")
        if self.n_points < self.backbone.npoints[0]:
            raise ValueError(
                f"n_points={self.n_points} is below the first set-abstraction size {self.backbone.npoints[0]}"
            )

    @property
    def conditioned(self) -> bool:
        return self.variant != "m-where2act"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> PerceptionConfig:
        data = dict(data)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown PerceptionConfig fields {sorted(unknown)}")
        bb = data.pop("backbone", {})
        bb = {
            k: tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
            for k, v in bb.items()
        }
        return cls(backbone=PointNet2Config(**bb), **data)


def mlp(sizes: list[int], final_activation: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2 or final_activation:
            layers.append(nn.LeakyReLU(0.01))
    return nn.Sequential(*layers)


class ActionProposal(nn.Module):
    """cVAE over orientations: q(z | f_R, f_in) and a decoder (f_in, z) -> 6D -> R."""

    def __init__(self, in_dim: int, rot_dim: int, hidden: int, z_dim: int):
        super().__init__()
        self.z_dim = z_dim
        self.encoder = mlp([in_dim + rot_dim, hidden, hidden, 2 * z_dim])
        self.decoder = mlp([in_dim + z_dim, hidden, hidden, 6])

    def encode(self, f_in: torch.Tensor, f_rot: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, logvar = self.encoder(torch.cat([f_in, f_rot], -1)).chunk(2, -1)
        return mu, logvar.clamp(-10.0, 10.0)

    def decode(self, f_in: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return rot6d_to_matrix(self.decoder(torch.cat([f_in, z], -1)))


class GripperModule(nn.Module):
    """One gripper's encoders, proposal, critic and affordance head."""

    def __init__(self, cfg: PerceptionConfig, conditioned: bool):
        super().__init__()
        feat = cfg.backbone.feat_dim
        self.conditioned = conditioned
        self.point_enc = mlp([3, cfg.point_dim, cfg.point_dim], final_activation=True)
        self.rot_enc = mlp([6, cfg.rot_dim, cfg.rot_dim], final_activation=True)
        cond_dim = feat + cfg.point_dim + cfg.rot_dim if conditioned else 0
        in_dim = feat + cfg.point_dim + cond_dim
        self.proposal = ActionProposal(in_dim, cfg.rot_dim, cfg.hidden, cfg.z_dim)
        self.critic = mlp([in_dim + cfg.rot_dim, cfg.hidden, cfg.hidden, 1])
        self.affordance = mlp([in_dim, cfg.hidden, 1])

    def encode_rot(self, rotation: torch.Tensor) -> torch.Tensor:
        return self.rot_enc(matrix_to_rot6d(rotation))

    def context(self, feat_p: torch.Tensor, p: torch.Tensor, cond: torch.Tensor | None) -> torch.Tensor:
        """f_in: the point feature and encoded point, plus the encoded u1 when conditioned."""
        parts = [feat_p, self.point_enc(p)]
        if self.conditioned:
            if cond is None:
                raise ValueError("this gripper module is conditioned on u1 but got no condition")
            parts.append(cond.expand(*feat_p.shape[:-1], cond.shape[-1]))
        return torch.cat(parts, -1)

    def condition(self, feat_p1: torch.Tensor, p1: torch.Tensor, r1: torch.Tensor) -> torch.Tensor | None:
        """Encoding of u1 that M2 is conditioned on (None for an unconditioned module)."""
        if not self.conditioned:
            return None
        return torch.cat([feat_p1, self.point_enc(p1), self.encode_rot(r1)], -1)

    def score_logit(self, f_in: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
        return self.critic(torch.cat([f_in, self.encode_rot(rotation)], -1))[..., 0]

    def sample(self, f_in: torch.Tensor, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """(..., D) -> (..., n, 3, 3): orientations decoded from prior samples z ~ N(0, I)."""
        z = randn(*f_in.shape[:-1], n, self.proposal.z_dim, generator=generator, device=f_in.device)
        return self.proposal.decode(f_in[..., None, :].expand(*f_in.shape[:-1], n, f_in.shape[-1]), z)


class PerceptionModel(nn.Module):
    """Backbone + M1 + M2 for one task. Points are normalised per observation (centred on
    the centroid, scaled to unit radius) so the SSG radii mean the same on every object."""

    meta: dict  # the checkpoint's meta.json, set by models.checkpoint.load_checkpoint

    def __init__(self, cfg: PerceptionConfig):
        super().__init__()
        self.cfg = cfg
        self.backbone = PointNet2Seg(cfg.backbone)
        self.m1 = GripperModule(cfg, conditioned=False)
        self.m2 = GripperModule(cfg, conditioned=cfg.conditioned)

    @property
    def task(self) -> str:
        return self.cfg.task

    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    @staticmethod
    def normaliser(points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Centre (B, 1, 3) and scale (B, 1, 1) of full clouds (B, N, 3)."""
        centre = points.mean(1, keepdim=True)
        scale = (points - centre).norm(dim=-1).amax(1, keepdim=True)[..., None].clamp_min(1e-6)
        return centre, scale

    def point_features(self, xyz: torch.Tensor, grouping: Grouping | None = None) -> torch.Tensor:
        """(B, n, 3) normalised cloud -> (B, n, feat_dim); ``grouping``: ``self.group(xyz)``
        if already computed."""
        return self.backbone(xyz, grouping)

    def group(self, xyz: torch.Tensor) -> Grouping:
        """The backbone's grouping of ``xyz`` (the same for every network with this layout)."""
        return self.backbone.group(xyz)

    @staticmethod
    def features_at(xyz: torch.Tensor, feats: torch.Tensor, rows: torch.Tensor, queries: torch.Tensor) -> torch.Tensor:
        """Interpolated features (M, Q, C) at normalised query points (M, Q, 3), where query
        row m belongs to cloud ``rows[m]`` of ``xyz`` (B, n, 3) / ``feats`` (B, n, C)."""
        idx, weight = three_nn(queries, xyz[rows])
        return (feats[rows[:, None, None], idx] * weight[..., None]).sum(-2)
