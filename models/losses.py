"""Losses of the gripper modules: cVAE (geodesic + weighted KL) and BCE for critics."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from models.device import randn
from models.networks import GripperModule
from models.rotations import geodesic_distance


def proposal_loss(
    module: GripperModule,
    ctx: torch.Tensor,
    rotation: torch.Tensor,
    kl_weight: float,
    generator: torch.Generator | None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(loss, per-sample geodesic error in radians) of reconstructing ``rotation`` through
    the cVAE with a reparameterised posterior sample."""
    mu, logvar = module.proposal.encode(ctx, module.encode_rot(rotation))
    eps = randn(*mu.shape, generator=generator, device=mu.device)
    recon = module.proposal.decode(ctx, mu + eps * torch.exp(0.5 * logvar))
    geo = geodesic_distance(recon, rotation)
    kl = -0.5 * (1 + logvar - mu.square() - logvar.exp()).sum(-1)
    return geo.mean() + kl_weight * kl.mean(), geo.detach()


@torch.no_grad()
def reconstruction_error(module: GripperModule, ctx: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Geodesic error (radians) of the posterior-mean reconstruction."""
    mu, _ = module.proposal.encode(ctx, module.encode_rot(rotation))
    return geodesic_distance(module.proposal.decode(ctx, mu), rotation)


def critic_loss(logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """BCE against hard (ground truth) or soft (expected success) targets."""
    return F.binary_cross_entropy_with_logits(logits, target, weight=weight)
