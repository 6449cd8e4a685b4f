"""Reversed-dataflow training of the Perception Module on offline interactions.

Phase 1 ("m2"): the backbone, M2 (critic C2 on balanced ground truth, proposal A2 on
successes) and A1 (on successes), with M2 conditioned on the diverse u1 of the data.
Phase 2 ("c1"): C1 learns how well the trained M2 completes each u1: the target is the best,
over candidate p2, of the mean C2 score of orientations sampled from A2.  (M-Where2Act
instead trains C1 on ground truth in phase 1: its grippers never see each other.)
Phase 3 ("affordance"): per-point heads regress the expected critic score of sampled
actions (Where2Act's actionability), for contacts without mapped candidates.
Each phase keeps its best validation state (early stopping on validation loss).
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch

from models.batch import Encoded, encode_trials
from models.data import InteractionSet
from models.losses import critic_loss, proposal_loss, reconstruction_error
from models.networks import PerceptionConfig, PerceptionModel

Progress = Callable[[str, int, int, int], None]  # (phase, epoch, batch, n_batches)
StepFn = Callable[[PerceptionModel, InteractionSet, torch.Tensor, torch.Generator], tuple[torch.Tensor, dict[str, float]]]


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 40  # phase 1, before early stopping
    head_epochs: int = 8  # phases 2 and 3 (small heads on a frozen backbone)
    batch_obs: int = 8  # observations per batch (one backbone pass each)
    max_trials_per_obs: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-5
    val_fraction: float = 0.15
    patience: int = 6
    seed: int = 0
    completion_points: int = 8  # candidate p2 when scoring how well M2 completes a u1
    completion_samples: int = 8  # A2 samples per candidate p2
    affordance_points: int = 32  # points per trial whose actionability is regressed
    affordance_samples: int = 8


def epoch_batches(data: InteractionSet, cfg: TrainConfig, rng: np.random.Generator, balanced: bool) -> list[torch.Tensor]:
    """Trial indices grouped by observation; with ``balanced`` the minority outcome is
    resampled so successes and failures are equally frequent."""
    idx = np.arange(len(data))
    if balanced:
        ok = data.success.numpy() > 0.5
        pos, neg = idx[ok], idx[~ok]
        if len(pos) and len(neg):
            n = max(len(pos), len(neg))
            idx = np.concatenate([rng.choice(pos, n) if len(pos) < n else pos, rng.choice(neg, n) if len(neg) < n else neg])
    by_obs: dict[int, list[int]] = defaultdict(list)
    for i in rng.permutation(idx):
        by_obs[int(data.obs_index[i])].append(int(i))
    order = rng.permutation(sorted(by_obs))
    batches = []
    for start in range(0, len(order), cfg.batch_obs):
        trials = [t for o in order[start : start + cfg.batch_obs] for t in by_obs[int(o)][: cfg.max_trials_per_obs]]
        batches.append(torch.tensor(trials, dtype=torch.long))
    return batches


def _accuracy(logits: torch.Tensor, target: torch.Tensor) -> float:
    return float(((logits > 0) == (target > 0.5)).float().mean())


def m2_step(model: PerceptionModel, data: InteractionSet, trials: torch.Tensor, gen: torch.Generator) -> tuple[torch.Tensor, dict[str, float]]:
    """Phase 1 loss: C2 (+ C1 for M-Where2Act) on ground truth, A1 and A2 on successes."""
    e = encode_trials(model, data, trials, gen)
    kl = model.cfg.kl_weight
    logits2 = model.m2.score_logit(e.ctx2, e.r2)
    loss = critic_loss(logits2, e.success)
    stats = {"c2_acc": _accuracy(logits2, e.success)}
    if not model.cfg.conditioned:
        logits1 = model.m1.score_logit(e.ctx1, e.r1)
        loss = loss + critic_loss(logits1, e.success)
        stats["c1_acc"] = _accuracy(logits1, e.success)
    ok = e.success > 0.5
    if ok.any():
        l1, _ = proposal_loss(model.m1, e.ctx1[ok], e.r1[ok], kl, gen)
        l2, _ = proposal_loss(model.m2, e.ctx2[ok], e.r2[ok], kl, gen)
        loss = loss + l1 + l2
        if not model.training:
            stats["a1_geo_deg"] = float(reconstruction_error(model.m1, e.ctx1[ok], e.r1[ok]).rad2deg().mean())
            stats["a2_geo_deg"] = float(reconstruction_error(model.m2, e.ctx2[ok], e.r2[ok]).rad2deg().mean())
    return loss, stats


def _random_network_points(e: Encoded, k: int, gen: torch.Generator) -> torch.Tensor:
    """(M, k, 3): k random network points of each trial's own cloud."""
    pick = torch.randint(e.xyz.shape[1], (len(e.rows), k), generator=gen)
    return e.xyz[e.rows[:, None], pick]


@torch.no_grad()
def expected_score(module, ctx: torch.Tensor, n: int, gen: torch.Generator) -> torch.Tensor:
    """Mean critic probability over n orientations sampled from the module's proposal."""
    rots = module.sample(ctx, n, gen)
    ctx_n = ctx[..., None, :].expand(*ctx.shape[:-1], n, ctx.shape[-1])
    return torch.sigmoid(module.score_logit(ctx_n, rots)).mean(-1)


@torch.no_grad()
def completion_target(model: PerceptionModel, e: Encoded, cfg: TrainConfig, gen: torch.Generator) -> torch.Tensor:
    """How well M2 completes each trial's u1: max over candidate p2 (the trial's own and
    random ones) of the expected C2 score of A2's orientations."""
    cand = torch.cat([e.p2[:, None], _random_network_points(e, cfg.completion_points - 1, gen)], 1)
    feats = model.features_at(e.xyz, e.feats, e.rows, cand)
    cond = model.m2.condition(e.f1, e.p1, e.r1)[:, None]
    ctx = model.m2.context(feats, cand, cond)
    return expected_score(model.m2, ctx, cfg.completion_samples, gen).amax(-1)


def make_c1_step(cfg: TrainConfig) -> StepFn:
    def step(model, data, trials, gen):
        with torch.no_grad():
            e = encode_trials(model, data, trials, gen)
            target = completion_target(model, e, cfg, gen)
        logits = model.m1.score_logit(e.ctx1, e.r1)
        return critic_loss(logits, target), {"c1_mae": float((torch.sigmoid(logits.detach()) - target).abs().mean()), "c1_acc_gt": _accuracy(logits, e.success)}

    return step


def make_affordance_step(cfg: TrainConfig) -> StepFn:
    def step(model, data, trials, gen):
        with torch.no_grad():
            e = encode_trials(model, data, trials, gen)
            q = _random_network_points(e, cfg.affordance_points, gen)
            fq = model.features_at(e.xyz, e.feats, e.rows, q)
            ctx1 = model.m1.context(fq, q, None)
            condition = model.m2.condition(e.f1, e.p1, e.r1)  # None when M2 is unconditioned (M-Where2Act)
            ctx2 = model.m2.context(fq, q, None if condition is None else condition[:, None])
            t1 = expected_score(model.m1, ctx1, cfg.affordance_samples, gen)
            t2 = expected_score(model.m2, ctx2, cfg.affordance_samples, gen)
        a1, a2 = model.m1.affordance(ctx1)[..., 0], model.m2.affordance(ctx2)[..., 0]
        loss = critic_loss(a1, t1) + critic_loss(a2, t2)
        mae = 0.5 * float((torch.sigmoid(a1.detach()) - t1).abs().mean() + (torch.sigmoid(a2.detach()) - t2).abs().mean())
        return loss, {"aff_mae": mae}

    return step


def set_trainable(model: PerceptionModel, modules: list[torch.nn.Module]) -> list[torch.nn.Parameter]:
    model.requires_grad_(False)
    for m in modules:
        m.requires_grad_(True)
    return [p for m in modules for p in m.parameters()]


def run_phase(name: str, model: PerceptionModel, modules: list[torch.nn.Module], step: StepFn, train: InteractionSet,
              val: InteractionSet, cfg: TrainConfig, epochs: int, train_backbone: bool, progress: Progress | None) -> list[dict]:
    """Adam on ``modules``' parameters with early stopping; the model ends at its best
    validation state. Returns one history row per epoch."""
    params = set_trainable(model, modules)
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng([cfg.seed, len(name)])
    gen = torch.Generator().manual_seed(cfg.seed)
    best, best_state, bad, history = float("inf"), None, 0, []
    for epoch in range(epochs):
        model.train(train_backbone)
        batches = epoch_batches(train, cfg, rng, balanced=True)
        t0, total, seen, sums = time.perf_counter(), 0.0, 0, defaultdict(float)
        for b, trials in enumerate(batches):
            loss, stats = step(model, train, trials, gen)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(trials)
            seen += len(trials)
            for k, v in stats.items():
                sums[k] += v * len(trials)
            if progress:
                progress(name, epoch, b + 1, len(batches))
        row = {"phase": name, "epoch": epoch, "train_loss": total / max(seen, 1),
               "samples_per_s": seen / (time.perf_counter() - t0), **{f"train_{k}": v / seen for k, v in sums.items()}}
        row.update(evaluate(model, step, val if len(val) else train, cfg))
        history.append(row)
        if row["val_loss"] < best - 1e-4:
            best, bad = row["val_loss"], 0
            best_state = {k: v.clone() for k, v in model.state_dict().items()}
        else:
            bad += 1
            if bad >= cfg.patience:
                break
    if best_state is not None:
        model.load_state_dict(best_state)
    model.requires_grad_(True)
    model.eval()
    return history


@torch.no_grad()
def evaluate(model: PerceptionModel, step: StepFn, data: InteractionSet, cfg: TrainConfig) -> dict[str, float]:
    """Validation loss and statistics (fixed seed, balanced, eval mode)."""
    model.eval()
    rng, gen = np.random.default_rng(cfg.seed + 1), torch.Generator().manual_seed(cfg.seed + 1)
    total, seen, sums, counts = 0.0, 0, defaultdict(float), defaultdict(int)
    for trials in epoch_batches(data, cfg, rng, balanced=True):
        loss, stats = step(model, data, trials, gen)
        total += float(loss) * len(trials)
        seen += len(trials)
        for k, v in stats.items():
            sums[k] += v * len(trials)
            counts[k] += len(trials)
    return {"val_loss": total / max(seen, 1), **{f"val_{k}": sums[k] / counts[k] for k in sums}}


def train(data: InteractionSet, model_cfg: PerceptionConfig, cfg: TrainConfig, progress: Progress | None = None) -> tuple[PerceptionModel, list[dict]]:
    """Train a Perception Module for ``data.task`` in the reversed dataflow order."""
    if data.task != model_cfg.task:
        raise ValueError(f"data is for task {data.task!r}, the model config for {model_cfg.task!r}")
    torch.manual_seed(cfg.seed)
    model = PerceptionModel(model_cfg)
    train_set, val_set = data.split(cfg.val_fraction, cfg.seed)
    m1, m2 = model.m1, model.m2
    phase1 = [model.backbone, m2.point_enc, m2.rot_enc, m2.proposal, m2.critic, m1.point_enc, m1.rot_enc, m1.proposal]
    if not model_cfg.conditioned:
        phase1.append(m1.critic)
    history = run_phase("m2", model, phase1, m2_step, train_set, val_set, cfg, cfg.epochs, True, progress)
    if model_cfg.conditioned:
        history += run_phase("c1", model, [m1.critic], make_c1_step(cfg), train_set, val_set, cfg, cfg.head_epochs, False, progress)
    history += run_phase("affordance", model, [m1.affordance, m2.affordance], make_affordance_step(cfg), train_set, val_set, cfg, cfg.head_epochs, False, progress)
    return model, history


def summarise(history: list[dict]) -> dict[str, float]:
    """Best-epoch validation figures of each phase, plus phase-1 training throughput."""
    out: dict[str, float] = {}
    for phase in dict.fromkeys(r["phase"] for r in history):
        rows = [r for r in history if r["phase"] == phase]
        best = min(rows, key=lambda r: r["val_loss"])
        out.update({f"{phase}/{k}": v for k, v in best.items() if k.startswith("val_")})
        out[f"{phase}/epochs"] = len(rows)
        out[f"{phase}/samples_per_s"] = float(np.mean([r["samples_per_s"] for r in rows]))
    return out


def plot_curves(history: list[dict], path) -> None:
    """Loss and accuracy/error curves, one column per phase, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phases = list(dict.fromkeys(r["phase"] for r in history))
    fig, axes = plt.subplots(2, len(phases), figsize=(4.5 * len(phases), 6), squeeze=False)
    for col, phase in enumerate(phases):
        rows = [r for r in history if r["phase"] == phase]
        ep = [r["epoch"] for r in rows]
        ax = axes[0, col]
        ax.plot(ep, [r["train_loss"] for r in rows], label="train")
        ax.plot(ep, [r["val_loss"] for r in rows], label="val")
        ax.set_title(f"{phase}: loss")
        ax.legend()
        ax = axes[1, col]
        for k in sorted({k for r in rows for k in r if k.startswith(("val_", "train_")) and not k.endswith("loss")}):
            ax.plot(ep, [r.get(k, np.nan) for r in rows], label=k)
        ax.set_title(f"{phase}: accuracy / error")
        ax.set_xlabel("epoch")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
