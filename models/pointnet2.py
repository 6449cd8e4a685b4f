"""PointNet++ (segmentation, single-scale grouping) in pure PyTorch.

The reference implementations (Where2Act, DualAfford) rely on custom CUDA kernels that do
not run on CPU.  Everything here is plain tensor algebra, vectorised over points, so the
same code runs on CPU and CUDA.  Semantics follow the CUDA ops: FPS starts at index 0,
ball query takes the first ``nsample`` points (in index order) inside the radius and pads
with the first one found, interpolation uses inverse-distance weights of three neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import cast

import torch
from torch import nn


def farthest_point_sample(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """(B, N, 3) -> (B, npoint) indices; the loop runs over samples, never over points."""
    b, n, _ = xyz.shape
    if npoint > n:
        raise ValueError(f"cannot sample {npoint} points from a cloud of {n}")
    idx = torch.zeros(b, npoint, dtype=torch.long, device=xyz.device)
    min_d2 = torch.full((b, n), float("inf"), device=xyz.device, dtype=xyz.dtype)
    farthest = torch.zeros(b, dtype=torch.long, device=xyz.device)
    rows = torch.arange(b, device=xyz.device)
    for i in range(npoint):
        idx[:, i] = farthest
        d2 = ((xyz - xyz[rows, farthest][:, None, :]) ** 2).sum(-1)
        min_d2 = torch.minimum(min_d2, d2)
        farthest = min_d2.argmax(-1)
    return idx


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x (B, N, C), idx (B, ...) -> (B, ..., C)."""
    b = x.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(x, 1, flat[..., None].expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


def ball_query(radius: float, nsample: int, xyz: torch.Tensor, new_xyz: torch.Tensor) -> torch.Tensor:
    """Indices (B, S, nsample) of the first ``nsample`` points of ``xyz`` within ``radius``
    of each centre in ``new_xyz``; padded with the first hit (centres must lie in xyz's hull
    of hits, as FPS centres do: each centre finds at least itself)."""
    n = xyz.shape[1]
    d2 = torch.cdist(new_xyz, xyz, compute_mode="donot_use_mm_for_euclid_dist").square()
    order = torch.arange(n, device=xyz.device).expand_as(d2)
    candidates = torch.where(d2 <= radius * radius, order, torch.full_like(order, n))
    k = min(nsample, n)
    first = candidates.topk(k, dim=-1, largest=False, sorted=True).values
    if k < nsample:
        first = torch.cat([first, first.new_full((*first.shape[:-1], nsample - k), n)], dim=-1)
    pad = first[..., :1]
    if bool((pad == n).any()):
        raise ValueError("ball query found no point within the radius of a centre")
    return torch.where(first == n, pad.expand_as(first), first)


def three_nn(unknown: torch.Tensor, known: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices (B, n, 3) of the three nearest ``known`` (B, m, 3) points of each ``unknown``
    (B, n, 3) point and their normalised inverse-distance weights; a point that coincides
    with a known one gets that point's weight 1, so interpolation is exact there."""
    k = min(3, known.shape[1])
    dist, idx = torch.cdist(unknown, known, compute_mode="donot_use_mm_for_euclid_dist").topk(k, dim=-1, largest=False)
    weight = 1.0 / (dist + 1e-8)
    onehot = torch.zeros_like(weight)
    onehot[..., 0] = 1.0
    weight = torch.where(dist[..., :1] < 1e-7, onehot, weight)
    return idx, weight / weight.sum(-1, keepdim=True)


def interpolate(neighbours: tuple[torch.Tensor, torch.Tensor], known_feats: torch.Tensor) -> torch.Tensor:
    """Features at the unknown points from ``known_feats`` (B, m, C), given their ``three_nn``."""
    idx, weight = neighbours
    return (gather_points(known_feats, idx) * weight[..., None]).sum(-2)


def _mlp2d(channels: list[int]) -> nn.Sequential:
    """Shared point-wise MLP.  GroupNorm rather than the reference's BatchNorm: batches here
    hold a few observations, and BatchNorm's running statistics then differ enough from the
    batch statistics that train- and eval-mode features disagree (measured: the cVAE could
    not fit below 40 degrees with BatchNorm on a tiny set; it fits with GroupNorm)."""
    layers: list[nn.Module] = []
    for c_in, c_out in pairwise(channels):
        layers += [nn.Conv2d(c_in, c_out, 1, bias=False), nn.GroupNorm(_groups(c_out), c_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


def _groups(channels: int) -> int:
    return next(g for g in (8, 4, 2, 1) if channels % g == 0)


class SetAbstraction(nn.Module):
    """FPS centres, ball-query groups, a shared MLP on relative coordinates + features, max pool."""

    def __init__(self, npoint: int, radius: float, nsample: int, channels: list[int]):
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        self.mlp = _mlp2d(channels)

    def group(self, xyz: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The layer's centre indices (B, S) and each centre's neighbour indices (B, S, nsample)."""
        centre_idx = farthest_point_sample(xyz, self.npoint)
        return centre_idx, ball_query(self.radius, self.nsample, xyz, gather_points(xyz, centre_idx))

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor | None, grouped_as: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        centre_idx, idx = grouped_as if grouped_as is not None else self.group(xyz)
        centres = gather_points(xyz, centre_idx)
        grouped = gather_points(xyz, idx) - centres[:, :, None, :]
        if feats is not None:
            grouped = torch.cat([grouped, gather_points(feats, idx)], dim=-1)
        out = self.mlp(grouped.permute(0, 3, 1, 2)).amax(-1)  # (B, C, S)
        return centres, out.transpose(1, 2)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features to finer points, concatenate skip features, shared MLP."""

    def __init__(self, channels: list[int]):
        super().__init__()
        self.mlp = _mlp2d(channels)

    def forward(
        self,
        neighbours: tuple[torch.Tensor, torch.Tensor],
        feats: torch.Tensor | None,
        coarse_feats: torch.Tensor,
    ) -> torch.Tensor:
        """``neighbours``: ``three_nn`` of the fine points among the coarse ones."""
        up = interpolate(neighbours, coarse_feats)
        if feats is not None:
            up = torch.cat([up, feats], dim=-1)
        return self.mlp(up.transpose(1, 2)[..., None])[..., 0].transpose(1, 2)


@dataclass(frozen=True)
class Grouping:
    """The index work of one forward pass: per set-abstraction layer its FPS centres and
    ball-query neighbours, per feature-propagation layer the three nearest coarse points and
    their weights (``three_nn``)."""

    set_abstraction: tuple[tuple[torch.Tensor, torch.Tensor], ...]
    feature_propagation: tuple[tuple[torch.Tensor, torch.Tensor], ...]


@dataclass(frozen=True)
class PointNet2Config:
    """DualAfford's SSG layout (4 SA layers, radii 0.1/0.2/0.4/0.8, nsample 32, 128-d out);
    the centre counts scale with the network's input size (they are 1024/256/64/16 there)."""

    npoints: tuple[int, ...] = (512, 128, 32, 8)
    radii: tuple[float, ...] = (0.1, 0.2, 0.4, 0.8)
    nsample: int = 32
    sa_channels: tuple[tuple[int, ...], ...] = ((32, 32, 64), (64, 64, 128), (128, 128, 256), (256, 256, 512))
    fp_channels: tuple[tuple[int, ...], ...] = ((256, 256), (256, 256), (256, 128), (128, 128, 128))
    feat_dim: int = 128


class PointNet2Seg(nn.Module):
    """(B, N, 3) normalised cloud -> (B, N, feat_dim) per-point features."""

    def __init__(self, cfg: PointNet2Config):
        super().__init__()
        if not (len(cfg.npoints) == len(cfg.radii) == len(cfg.sa_channels) == len(cfg.fp_channels)):
            raise ValueError("PointNet2Config: npoints, radii, sa_channels and fp_channels need equal lengths")
        self.cfg = cfg
        sa_out = []
        self.sa = nn.ModuleList()
        c_in = 0
        for npoint, radius, chans in zip(cfg.npoints, cfg.radii, cfg.sa_channels, strict=True):
            self.sa.append(SetAbstraction(npoint, radius, cfg.nsample, [c_in + 3, *chans]))
            c_in = chans[-1]
            sa_out.append(c_in)
        self.fp = nn.ModuleList()
        skips = [0, *sa_out[:-1]][::-1]  # skip channels from fine to coarse, reversed
        for skip, chans in zip(skips, cfg.fp_channels, strict=True):
            self.fp.append(FeaturePropagation([c_in + skip, *chans]))
            c_in = chans[-1]
        self.head = nn.Conv1d(c_in, cfg.feat_dim, 1)

    def group(self, xyz: torch.Tensor) -> Grouping:
        """Which points every layer groups for ``xyz``: a function of the coordinates and the
        layout alone, so one cloud's grouping serves every network with this layout."""
        sa_groups, levels = [], [xyz]
        for sa in cast(list[SetAbstraction], list(self.sa)):
            sa_groups.append(sa.group(levels[-1]))
            levels.append(gather_points(levels[-1], sa_groups[-1][0]))
        fp_neighbours = [three_nn(fine, coarse) for fine, coarse in zip(levels[-2::-1], levels[:0:-1], strict=True)]
        return Grouping(tuple(sa_groups), tuple(fp_neighbours))

    def forward(self, xyz: torch.Tensor, grouping: Grouping | None = None) -> torch.Tensor:
        """Features of ``xyz``; ``grouping``: ``self.group(xyz)``, if already computed (the
        same features, bit for bit, without the sampling and neighbour searches)."""
        grouping = grouping if grouping is not None else self.group(xyz)
        levels: list[tuple[torch.Tensor, torch.Tensor | None]] = [(xyz, None)]
        for sa, grouped_as in zip(self.sa, grouping.set_abstraction, strict=True):
            levels.append(sa(*levels[-1], grouped_as))
        coarse_feats = levels[-1][1]
        for fp, (_, fine_feats), neighbours in zip(self.fp, levels[-2::-1], grouping.feature_propagation, strict=True):
            coarse_feats = fp(neighbours, fine_feats, coarse_feats)
        assert coarse_feats is not None  # every feature-propagation level outputs features
        return self.head(coarse_feats.transpose(1, 2)).transpose(1, 2)
