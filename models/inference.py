"""Inference: ranked bimanual action pairs for one observation (the service calls this).

Batched: the backbone runs once; all candidates and all orientation samples are decoded
and scored in single tensor passes. Contacts come from the given candidate pairs (mapped by
semantic correspondence) or, without them, from the affordance heads (DualAfford style).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from biadapt.tasks import get_task, pull_direction_world
from models.batch import normalise_clouds
from models.data import check_cloud
from models.networks import PerceptionModel


@dataclass
class ProposedAction:
    p1: np.ndarray
    R1: np.ndarray
    p2: np.ndarray
    R2: np.ndarray
    pull1: np.ndarray
    pull2: np.ndarray
    score1: float  # C1: how likely M2 can complete u1
    score2: float  # C2: success probability of the pair
    score: float  # score1 * score2, the ranking key
    candidate_index: int | None


def _check_candidates(candidates) -> np.ndarray:
    arr = np.asarray(candidates)
    if arr.ndim != 3 or arr.shape[1:] != (2, 3) or arr.shape[0] == 0:
        raise ValueError(f"candidates must have shape (K, 2, 3) with K >= 1, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("candidates contain NaN or infinite values")
    return arr.astype(np.float32)


def _best_orientations(
    module, ctx: torch.Tensor, n: int, keep: int, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample n orientations per row of ctx (K, D), score them, keep the ``keep`` best:
    (K, keep, 3, 3), (K, keep), best first."""
    rots = module.sample(ctx, n, gen)
    scores = torch.sigmoid(module.score_logit(ctx[:, None].expand(-1, n, -1), rots))
    best = scores.topk(min(keep, n), dim=-1).indices
    rows = torch.arange(ctx.shape[0], device=ctx.device)[:, None]
    return rots[rows, best], scores[rows, best]


# Without candidates the second contact is the affordance argmax among points at least this
# far from the first: two Panda hands (palms 0.2 m wide) cannot hold points closer together.
MIN_PAIR_DISTANCE = 0.12


@torch.no_grad()
def propose(
    model: PerceptionModel,
    points: np.ndarray,
    task: str,
    candidates: np.ndarray | None = None,
    n_samples: int = 32,
    top_k: int = 5,
    seed: int = 0,
    min_pair_distance: float = MIN_PAIR_DISTANCE,
    orientations: int = 1,
    point_features: Callable[[torch.Tensor], torch.Tensor] | None = None,
) -> list[ProposedAction]:
    """Up to ``top_k`` action pairs, best first (see the Perception API in docs/contracts.md).
    Each contact gets its ``orientations`` best-scored first-hand orientations (each with
    the second hand's best given it), so an exploring caller can also try other directions.
    ``point_features`` computes the backbone's features of the (1, n, 3) network cloud in
    place of ``model.point_features`` (the service's batcher stacks concurrent requests'
    clouds into one pass; every random draw stays this call's own)."""
    task = get_task(task).name
    if task != model.task:
        raise ValueError(f"this model was trained for task {model.task!r}, not {task!r}")
    if n_samples < 1 or top_k < 1 or orientations < 1:
        raise ValueError("n_samples, top_k and orientations must be at least 1")
    device = model.device
    cloud = torch.from_numpy(check_cloud(points)).float()[None]
    if cloud.shape[1] < model.cfg.n_points:
        raise ValueError(f"points has {cloud.shape[1]} points; the model needs at least {model.cfg.n_points}")
    model.eval()
    gen = torch.Generator().manual_seed(int(seed))
    xyz, centre, scale = normalise_clouds(model, cloud, gen)
    feats = (point_features or model.point_features)(xyz)
    m1, m2 = model.m1, model.m2

    if candidates is not None:
        pairs = (torch.from_numpy(_check_candidates(candidates)).to(device) - centre) / scale  # (K, 2, 3)
        p1 = pairs[:, 0]
    else:
        aff1 = m1.affordance(m1.context(feats[0], xyz[0], None))[:, 0]
        p1 = xyz[0, aff1.topk(min(model.cfg.n_affordance_contacts, xyz.shape[1])).indices]
    rows = torch.zeros(p1.shape[0], dtype=torch.long, device=device)
    f1 = model.features_at(xyz, feats, rows, p1[:, None])[:, 0]
    r1, s1 = _best_orientations(m1, m1.context(f1, p1, None), n_samples, orientations, gen)
    per = r1.shape[1]  # orientations kept per contact: the rows below are contact-major
    contact = torch.arange(p1.shape[0], device=device).repeat_interleave(per)
    p1, f1, r1, s1 = p1[contact], f1[contact], r1.reshape(-1, 3, 3), s1.reshape(-1)
    k = p1.shape[0]
    rows = torch.zeros(k, dtype=torch.long, device=device)
    cond = m2.condition(f1, p1, r1)

    if candidates is not None:
        p2 = pairs[contact, 1]
        f2 = model.features_at(xyz, feats, rows, p2[:, None])[:, 0]
    else:  # the best second contact given each u1, over all network points
        ctx_all = m2.context(
            feats[0][None].expand(k, -1, -1), xyz[0][None].expand(k, -1, -1), None if cond is None else cond[:, None]
        )
        affordance = m2.affordance(ctx_all)[..., 0]
        too_close = torch.cdist(p1, xyz[0]) * scale[0] < min_pair_distance  # (k, N), in metres
        best = torch.where(
            too_close.all(-1), affordance.argmax(-1), affordance.masked_fill(too_close, float("-inf")).argmax(-1)
        )
        p2, f2 = xyz[0, best], feats[0, best]
    r2, s2 = (x[:, 0] for x in _best_orientations(m2, m2.context(f2, p2, cond), n_samples, 1, gen))

    score = s1 * s2
    order = score.argsort(descending=True)[:top_k].tolist()
    world1 = (p1 * scale[0] + centre[0]).double().cpu().numpy()
    world2 = (p2 * scale[0] + centre[0]).double().cpu().numpy()
    r1, r2, contact = r1.cpu(), r2.cpu(), contact.cpu()
    if candidates is not None:  # return the caller's points exactly, not a float round trip
        world1, world2 = (np.asarray(candidates, float)[contact.numpy(), j] for j in range(2))
    out = []
    for i in order:
        rot1, rot2 = r1[i].double().numpy(), r2[i].double().numpy()
        out.append(
            ProposedAction(
                p1=world1[i],
                R1=rot1,
                p2=world2[i],
                R2=rot2,
                pull1=pull_direction_world(task, rot1),
                pull2=pull_direction_world(task, rot2),
                score1=float(s1[i]),
                score2=float(s2[i]),
                score=float(score[i]),
                candidate_index=int(contact[i]) if candidates is not None else None,
            )
        )
    return out


@torch.no_grad()
def point_features_of_many(model: PerceptionModel, clouds: list[torch.Tensor]) -> list[torch.Tensor]:
    """Backbone features of several (1, n, 3) network clouds in one pass, one (1, n, C) each."""
    return list(model.point_features(torch.cat(clouds)).split(1))
