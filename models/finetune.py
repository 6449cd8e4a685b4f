"""Few-shot adaptation: update A and C of both grippers on online interactions (the
service's /adapt calls this). The backbone and affordance heads stay fixed: a few dozen
trials cannot retrain the point features, but they can re-shape which actions are
proposed and how they are scored. C1 learns from the pair outcome directly here, since
online trials were executed by the current M2.

What the recipe does, and why:
- the critics learn the loop's outcomes (class-balanced BCE); invalid trials (a collision
  before the pull, which the offline critics never saw: offline data drops them) count as
  failures unless ``invalid_negatives`` is off;
- the proposals learn the successes' orientations (the cVAE loss) and are pushed away from
  the failures' (``push_weight``: a hinge on the geodesic distance of their samples to a
  failed orientation, below ``push_margin`` radians);
- the weights are held near the base model, by ``regulariser``: ``anchor`` holds the
  critics to the base critics' own scores on orientations sampled from the base proposals
  at the same contacts (a distillation term); ``l2`` pulls every trainable weight towards
  its base value (sum of squares); ``none``.  Unregularised, a few dozen outcomes of one
  kind (the first 20 interactions of an easy category are often all successes) teach a
  critic that everything succeeds, and the ranking it was trained for is lost (measured:
  94 -> 68% on capping after 1-20 successes).
- ``rehearsal`` (optional, beside any regulariser): offline training trials of the same
  task join every step, ``rehearsal_batch`` of them drawn from a seeded pool (the trials of
  ``models.rehearsal.REHEARSAL_OBSERVATIONS`` observations: one backbone pass each; a
  checkpoint's stored sample is such a pool, which is how ``/adapt`` rehearses), weighted by
  ``rehearsal_weight``: C2 learns their outcomes, C1 the completion target it was trained
  on (``models.training.completion_target``, computed once with the base networks: their
  second hand was random, so the pair outcome does not say how well M2 completes u1; the
  outcome for M-Where2Act, as in its training), the proposals their successes.  It holds
  the networks to the task they were trained for on training inputs, not the loop's own.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable

import torch

from biadapt.configuration import REGULARISERS, FinetuneRecipe
from models.batch import Encoded, FeatureCache, encode_trials
from models.data import Interaction, InteractionSet, interactions_to_set
from models.device import autocast, check_amp
from models.losses import critic_loss, proposal_loss
from models.networks import PerceptionModel
from models.rehearsal import rehearsal_sample
from models.rotations import geodesic_distance
from models.training import TrainConfig, completion_target

ANCHOR_SAMPLES = 16  # base-proposal orientations per trial and gripper that anchor the critics
PUSH_SAMPLES = 8  # proposal samples per failed trial and gripper that are pushed away from it
_PER_TRIAL = ("rows", "p1", "p2", "r1", "r2", "success", "f1", "f2", "ctx1", "ctx2")  # Encoded's per-trial fields


def finetune(
    model: PerceptionModel,
    interactions: list[Interaction],
    steps: int = FinetuneRecipe.steps,
    lr: float = FinetuneRecipe.lr,
    seed: int = 0,
    progress: Callable[[int, int, float], None] | None = None,
    regulariser: str = FinetuneRecipe.regulariser,
    reg_weight: float = FinetuneRecipe.reg_weight,
    invalid_negatives: bool = FinetuneRecipe.invalid_negatives,
    push_weight: float = FinetuneRecipe.push_weight,
    push_margin: float = 0.5,
    amp: bool = False,
    rehearsal: InteractionSet | None = None,
    rehearsal_weight: float = FinetuneRecipe.rehearsal_weight,
    rehearsal_batch: int = 64,
) -> PerceptionModel:
    """A new model adapted on ``interactions`` (successes and failures); ``model`` is not
    modified. ``progress(step, steps, loss)`` is called after each step; the other options
    are the recipe's (see the module docstring; ``rehearsal``: offline trials of the task,
    learnt with ``rehearsal_weight``, so only when that is > 0 (the recipe's default, 0, is off),
    e.g. ``models.load_dataset`` of its training data, or a checkpoint's sample,
    ``models.rehearsal.load_rehearsal``).  It runs on ``model``'s device, with
    bf16 autocast of the forward passes if ``amp`` (CUDA only)."""
    if steps < 0 or lr <= 0:
        raise ValueError("steps must be >= 0 and lr > 0")
    if regulariser not in REGULARISERS:
        raise ValueError(f"regulariser must be one of {', '.join(REGULARISERS)}, got {regulariser!r}")
    if reg_weight < 0 or push_weight < 0 or push_margin <= 0:
        raise ValueError("reg_weight and push_weight must be >= 0, push_margin > 0")
    if rehearsal is not None and (rehearsal_weight < 0 or rehearsal_batch < 1):
        raise ValueError("rehearsal_weight must be >= 0 and rehearsal_batch >= 1")
    if rehearsal is not None and rehearsal.task != model.task:
        raise ValueError(f"rehearsal trials are for task {rehearsal.task!r}, the model for {model.task!r}")
    used = interactions if invalid_negatives else [it for it in interactions if it.valid]
    if not used:
        raise ValueError("no interactions left to fine-tune on (all were invalid and invalid_negatives is off)")
    check_amp(model.device, amp)
    data = interactions_to_set(used, model.task)
    new = copy.deepcopy(model)
    m1, m2 = new.m1, new.m2
    trainable = [m1.point_enc, m1.rot_enc, m1.proposal, m1.critic, m2.point_enc, m2.rot_enc, m2.proposal, m2.critic]
    new.requires_grad_(False)
    for m in trainable:
        m.requires_grad_(True)
    params = [p for m in trainable for p in m.parameters()]
    start = [p.detach().clone() for p in params]
    opt = torch.optim.Adam(params, lr=lr)
    gen = torch.Generator().manual_seed(int(seed))
    new.eval()  # batch norm statistics stay those of training
    with torch.no_grad():  # the backbone is fixed: point features once per observation
        base = encode_trials(new, data, torch.arange(len(data)), gen)
        anchors = _critic_anchors(new, base, gen) if regulariser == "anchor" and reg_weight > 0 else None
        pool = _rehearsal_pool(new, rehearsal, gen) if rehearsal is not None and rehearsal_weight > 0 else None
    weight = _balance_weights(base.success)
    ok = base.success > 0.5
    for step in range(steps):
        with autocast(new.device, amp):
            ctx1, ctx2 = _contexts(new, base)  # the encoders are trainable: f_in rebuilt each step
            loss = critic_loss(m1.score_logit(ctx1, base.r1), base.success, weight) + critic_loss(
                m2.score_logit(ctx2, base.r2), base.success, weight
            )
            if anchors is not None:
                (r1a, t1), (r2a, t2) = anchors
                loss = loss + reg_weight * (
                    critic_loss(_scores_at(m1, ctx1, r1a), t1) + critic_loss(_scores_at(m2, ctx2, r2a), t2)
                )
            if regulariser == "l2" and reg_weight > 0:
                loss = loss + reg_weight * sum((p - p0).square().sum() for p, p0 in zip(params, start, strict=True))
            if ok.any():
                loss = loss + proposal_loss(m1, ctx1[ok], base.r1[ok], new.cfg.kl_weight, gen)[0]
                loss = loss + proposal_loss(m2, ctx2[ok], base.r2[ok], new.cfg.kl_weight, gen)[0]
            if push_weight > 0 and (~ok).any():
                loss = loss + push_weight * (
                    _push_loss(m1, ctx1[~ok], base.r1[~ok], push_margin, gen)
                    + _push_loss(m2, ctx2[~ok], base.r2[~ok], push_margin, gen)
                )
            if pool is not None:
                loss = loss + rehearsal_weight * _rehearsal_loss(new, pool, rehearsal_batch, gen)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if progress:
            progress(step + 1, steps, float(loss.detach()))
    new.requires_grad_(True)
    new.eval()
    return new


@dataclasses.dataclass
class _RehearsalPool:
    """Offline trials encoded once (the backbone is fixed), with C1's targets."""

    trials: Encoded
    c1_target: torch.Tensor  # (M,) the base networks' completion target of each trial's u1
    c2_weight: torch.Tensor  # (M,) class-balancing weights of the outcomes


def _rehearsal_pool(model: PerceptionModel, data: InteractionSet, gen: torch.Generator) -> _RehearsalPool:
    chosen = rehearsal_sample(data, gen)
    cache = FeatureCache.build(model, chosen.clouds, gen)
    trials = encode_trials(model, chosen, torch.arange(len(chosen)), gen, cache)
    # M-Where2Act's C1 learned the outcomes (its M2 is not conditioned on u1)
    target = completion_target(model, trials, TrainConfig(), gen) if model.cfg.conditioned else trials.success
    return _RehearsalPool(trials, target, _balance_weights(trials.success))


def _rehearsal_loss(model: PerceptionModel, pool: _RehearsalPool, batch: int, gen: torch.Generator) -> torch.Tensor:
    """The offline losses (C2 on outcomes, C1 on its completion target, A1 and A2 on the
    successes) on ``batch`` trials of the pool."""
    idx = torch.randint(len(pool.c1_target), (batch,), generator=gen).to(pool.c1_target.device)
    e = dataclasses.replace(pool.trials, **{k: getattr(pool.trials, k)[idx] for k in _PER_TRIAL})
    m1, m2 = model.m1, model.m2
    ctx1, ctx2 = _contexts(model, e)
    loss = critic_loss(m2.score_logit(ctx2, e.r2), e.success, pool.c2_weight[idx])
    loss = loss + critic_loss(m1.score_logit(ctx1, e.r1), pool.c1_target[idx])
    ok = e.success > 0.5
    if ok.any():
        loss = loss + proposal_loss(m1, ctx1[ok], e.r1[ok], model.cfg.kl_weight, gen)[0]
        loss = loss + proposal_loss(m2, ctx2[ok], e.r2[ok], model.cfg.kl_weight, gen)[0]
    return loss


def _push_loss(module, ctx: torch.Tensor, failed: torch.Tensor, margin: float, gen: torch.Generator) -> torch.Tensor:
    """Hinge on how close the proposal's samples at failed contacts come to the failed
    orientation (0 once they all lie ``margin`` radians or more away)."""
    samples = module.sample(ctx, PUSH_SAMPLES, gen)
    return torch.relu(margin - geodesic_distance(samples, failed[:, None].expand_as(samples))).mean()


def _scores_at(module, ctx: torch.Tensor, rotations: torch.Tensor) -> torch.Tensor:
    """Critic logits of (B, n) orientations at the B contexts."""
    return module.score_logit(ctx[:, None].expand(-1, rotations.shape[1], -1), rotations)


def _contexts(model: PerceptionModel, base) -> tuple[torch.Tensor, torch.Tensor]:
    """f_in of both grippers at the executed trials (M2 conditioned on the executed u1)."""
    m1, m2 = model.m1, model.m2
    return (m1.context(base.f1, base.p1, None), m2.context(base.f2, base.p2, m2.condition(base.f1, base.p1, base.r1)))


def _critic_anchors(model: PerceptionModel, base, gen: torch.Generator):
    """Per gripper: orientations from the base proposal at each trial's contact, and the
    base critic's probabilities for them (the targets that keep the ranking)."""
    out = []
    for module, ctx in zip((model.m1, model.m2), _contexts(model, base), strict=True):
        rotations = module.sample(ctx, ANCHOR_SAMPLES, gen)
        out.append((rotations, torch.sigmoid(_scores_at(module, ctx, rotations))))
    return out


def _balance_weights(success: torch.Tensor) -> torch.Tensor:
    """Per-trial weights that give successes and failures equal total weight."""
    pos = float(success.sum())
    neg = float(len(success)) - pos
    if pos == 0 or neg == 0:
        return torch.ones_like(success)
    return torch.where(success > 0.5, len(success) / (2 * pos), len(success) / (2 * neg))
