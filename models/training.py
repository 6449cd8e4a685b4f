"""Reversed-dataflow training of the Perception Module on offline interactions.

Phase 1 ("m2"): the backbone, M2 (critic C2 on balanced ground truth, proposal A2 on
successes) and A1 (on successes), with M2 conditioned on the diverse u1 of the data.
Phase 2 ("c1"): C1 learns how well the trained M2 completes each u1: the target is the best,
over candidate p2, of the mean C2 score of orientations sampled from A2.  (M-Where2Act
instead trains C1 on ground truth in phase 1: its grippers never see each other.)
Phase 3 ("affordance"): per-point heads regress the expected critic score of sampled
actions (Where2Act's actionability), for contacts without mapped candidates.

Phase 1 runs ``epochs`` epochs; phases 2 and 3 train small heads on the frozen backbone
and are budgeted in optimizer steps (an epoch of a few thousand trials is only a few dozen
steps, too few for a head to leave its initial 0.5).  Phases 2 and 3 keep the state that
ranks the held-out instances best: the AUC, against ground-truth outcomes, of the scores
they train (``models.ranking``); phase 1 keeps its lowest validation loss (see SELECTION).
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
import torch

from biadapt.configuration import TrainSettings
from models.batch import Encoded, FeatureCache, encode_trials
from models.data import InteractionSet
from models.device import autocast, check_amp, randint
from models.losses import critic_loss, proposal_loss, reconstruction_error
from models.networks import PerceptionConfig, PerceptionModel
from models.ranking import expected_score, ranking_metrics

Progress = Callable[[str, int, int], None]  # (phase, optimizer steps done, steps planned)
StepFn = Callable[..., tuple[torch.Tensor, dict[str, float]]]  # (model, data, trials, gen, cache=None) -> (loss, stats)


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = TrainSettings.epochs  # phase 1, before early stopping
    c1_steps: int = TrainSettings.c1_steps  # phase 2 optimizer steps (C1 on a frozen backbone)
    affordance_steps: int = TrainSettings.affordance_steps  # phase 3 optimizer steps (affordance heads)
    eval_every: int = TrainSettings.eval_every  # steps between validations in phases 2 and 3
    batch_obs: int = 8  # observations per batch (one backbone pass each)
    max_trials_per_obs: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-5
    val_fraction: float = 0.15  # share of the training instances held out for selection
    patience: int = TrainSettings.patience  # validations without a better ranking before a phase stops
    seed: int = 0
    completion_points: int = 8  # candidate p2 when scoring how well M2 completes a u1
    completion_samples: int = 8  # A2 samples per candidate p2
    affordance_points: int = (
        8  # points per trial whose actionability is regressed (each costs 2 x affordance_samples decodes)
    )
    affordance_samples: int = 8

    def __post_init__(self) -> None:
        for name in ("epochs", "c1_steps", "affordance_steps", "eval_every", "batch_obs", "patience"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")


def epoch_batches(
    data: InteractionSet, cfg: TrainConfig, rng: np.random.Generator, balanced: bool
) -> list[torch.Tensor]:
    """Trial indices grouped by observation; with ``balanced`` the minority outcome is
    resampled so successes and failures are equally frequent."""
    idx = np.arange(len(data))
    if balanced:
        ok = data.success.numpy() > 0.5
        pos, neg = idx[ok], idx[~ok]
        if len(pos) and len(neg):
            n = max(len(pos), len(neg))
            idx = np.concatenate(
                [rng.choice(pos, n) if len(pos) < n else pos, rng.choice(neg, n) if len(neg) < n else neg]
            )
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


def m2_step(
    model: PerceptionModel,
    data: InteractionSet,
    trials: torch.Tensor,
    gen: torch.Generator,
    cache: FeatureCache | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Phase 1 loss: C2 (+ C1 for M-Where2Act) on ground truth, A1 and A2 on successes."""
    e = encode_trials(model, data, trials, gen, cache)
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
    pick = randint(e.xyz.shape[1], (len(e.rows), k), gen, e.xyz.device)
    return e.xyz[e.rows[:, None], pick]


@torch.no_grad()
def completion_target(model: PerceptionModel, e: Encoded, cfg: TrainConfig, gen: torch.Generator) -> torch.Tensor:
    """How well M2 completes each trial's u1: max over candidate p2 (the trial's own and
    random ones) of the expected C2 score of A2's orientations."""
    cand = torch.cat([e.p2[:, None], _random_network_points(e, cfg.completion_points - 1, gen)], 1)
    feats = model.features_at(e.xyz, e.feats, e.rows, cand)
    cond = model.m2.condition(e.f1, e.p1, e.r1)
    assert cond is not None  # phase 2 (C1) runs only for a conditioned M2 (see train)
    cond = cond[:, None]
    ctx = model.m2.context(feats, cand, cond)
    return expected_score(model.m2, ctx, cfg.completion_samples, gen).amax(-1)


def make_c1_step(cfg: TrainConfig) -> StepFn:
    """Phase 2 loss: BCE of C1 against the soft completion target (its error is reported as
    an MAE; accuracy at 0.5 means nothing for soft targets, ranking is judged by AUC)."""

    def step(model, data, trials, gen, cache=None):
        with torch.no_grad():
            e = encode_trials(model, data, trials, gen, cache)
            target = completion_target(model, e, cfg, gen)
        logits = model.m1.score_logit(e.ctx1, e.r1)
        return critic_loss(logits, target), {"c1_mae": float((torch.sigmoid(logits.detach()) - target).abs().mean())}

    return step


def make_affordance_step(cfg: TrainConfig) -> StepFn:
    def step(model, data, trials, gen, cache=None):
        with torch.no_grad():
            e = encode_trials(model, data, trials, gen, cache)
            q = _random_network_points(e, cfg.affordance_points, gen)
            fq = model.features_at(e.xyz, e.feats, e.rows, q)
            ctx1 = model.m1.context(fq, q, None)
            condition = model.m2.condition(e.f1, e.p1, e.r1)  # None when M2 is unconditioned (M-Where2Act)
            ctx2 = model.m2.context(fq, q, None if condition is None else condition[:, None])
            t1 = expected_score(model.m1, ctx1, cfg.affordance_samples, gen)
            t2 = expected_score(model.m2, ctx2, cfg.affordance_samples, gen)
        a1, a2 = model.m1.affordance(ctx1)[..., 0], model.m2.affordance(ctx2)[..., 0]
        loss = critic_loss(a1, t1) + critic_loss(a2, t2)
        mae = 0.5 * float(
            (torch.sigmoid(a1.detach()) - t1).abs().mean() + (torch.sigmoid(a2.detach()) - t2).abs().mean()
        )
        return loss, {"aff_mae": mae}

    return step


def set_trainable(model: PerceptionModel, modules: list[torch.nn.Module]) -> list[torch.nn.Parameter]:
    model.requires_grad_(False)
    for m in modules:
        m.requires_grad_(True)
    return [p for m in modules for p in m.parameters()]


# The held-out AUCs each head phase is selected on: the scores it trains.  Phase 1 keeps
# its lowest validation loss instead (BCE of C2 plus the proposals' losses): selected by C2's
# AUC on 68 held-out trials it stopped at epoch 3 of 12 with C2 ranking well but nearly flat
# (accuracy 0.52), which made C1's targets, hence C1, constant again.
SELECTION = {"m2": (), "c1": ("c1_auc",), "affordance": ("affordance1_auc", "affordance2_auc")}


def selection_score(row: dict, keys: tuple[str, ...]) -> float:
    """Mean held-out AUC of ``keys``; minus the validation loss without keys or where an AUC
    is undefined (validation with one outcome only)."""
    aucs = [row[f"val_{k}"] for k in keys]
    return float(np.mean(aucs)) if aucs and all(a is not None for a in aucs) else -row["val_loss"]


def better(row: dict, best: dict | None, tol: float = 1e-4) -> bool:
    """A higher selection score, or an equal one (an AUC at its ceiling) with a lower
    validation loss."""
    if best is None or row["selection"] > best["selection"] + tol:
        return True
    return row["selection"] >= best["selection"] - tol and row["val_loss"] < best["val_loss"] - tol


def run_phase(
    name: str,
    model: PerceptionModel,
    modules: list[torch.nn.Module],
    step: StepFn,
    train: InteractionSet,
    val: InteractionSet,
    cfg: TrainConfig,
    train_backbone: bool,
    select: tuple[str, ...],
    progress: Progress | None,
    epochs: int | None = None,
    steps: int | None = None,
    caches: tuple[FeatureCache, FeatureCache | None] | None = None,
    amp: bool = False,
) -> list[dict]:
    """Adam on ``modules``' parameters for ``epochs`` epochs (validated after each) or
    ``steps`` optimizer steps (validated every ``cfg.eval_every``), stopping after
    ``cfg.patience`` validations without a better ``selection_score``; the model ends at its
    best validated state (``better``).  ``caches`` (train, val) stand in for a frozen backbone.
    ``amp``: bf16 autocast of the forward passes (CUDA only).  Returns one history row per
    validation (``seconds``: the phase's wall time up to the end of that validation)."""
    if (epochs is None) == (steps is None):
        raise ValueError("give a phase either epochs or steps")
    params = set_trainable(model, modules)
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    rng = np.random.default_rng([cfg.seed, len(name)])
    gen = torch.Generator().manual_seed(cfg.seed)
    train_cache, val_cache = caches or (None, None)
    best, best_state, bad, history = None, None, 0, []
    planned = (
        steps
        if steps is not None
        else cast(int, epochs) * len(epoch_batches(train, cfg, np.random.default_rng(0), balanced=True))
    )
    done, epoch, finished = 0, 0, False
    sums: defaultdict[str, float]
    t0, total, seen, sums = time.perf_counter(), 0.0, 0, defaultdict(float)
    started = t0
    while not finished:
        model.train(train_backbone)
        batches = epoch_batches(train, cfg, rng, balanced=True)
        for b, trials in enumerate(batches):
            with autocast(model.device, amp):
                loss, stats = step(model, train, trials, gen, train_cache)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            done += 1
            total += float(loss.detach()) * len(trials)
            seen += len(trials)
            for k, v in stats.items():
                sums[k] += v * len(trials)
            if progress:
                progress(name, done, planned)
            end_of_epoch = b == len(batches) - 1
            if end_of_epoch if epochs is not None else (done % cfg.eval_every == 0 or done == steps):
                row = {
                    "phase": name,
                    "epoch": epoch,
                    "step": done,
                    "train_loss": total / max(seen, 1),
                    "samples_per_s": seen / (time.perf_counter() - t0),
                    **{f"train_{k}": v / seen for k, v in sums.items()},
                }
                with autocast(model.device, amp):
                    row.update(
                        validate(model, step, val if len(val) else train, cfg, val_cache if len(val) else train_cache)
                    )
                row["selection"] = selection_score(row, select)
                row["seconds"] = time.perf_counter() - started  # the phase so far, validations included
                history.append(row)
                if better(row, best):
                    best, bad = row, 0
                    best_state = {k: v.clone() for k, v in model.state_dict().items()}
                else:
                    bad += 1
                finished = bad >= cfg.patience or done == steps or (end_of_epoch and epoch + 1 == epochs)
                if finished:
                    break
                model.train(train_backbone)
                t0, total, seen, sums = time.perf_counter(), 0.0, 0, defaultdict(float)
        epoch += 1
    if best_state is not None:
        assert best is not None  # kept with best_state
        model.load_state_dict(best_state)
        best["selected"] = True
    model.requires_grad_(True)
    model.eval()
    return history


@torch.no_grad()
def validate(
    model: PerceptionModel, step: StepFn, data: InteractionSet, cfg: TrainConfig, cache: FeatureCache | None = None
) -> dict:
    """The phase's validation loss and statistics, plus the held-out AUCs (``val_c1_auc``, ...)."""
    model.eval()
    if cache is None:  # one backbone pass serves both
        cache = FeatureCache.build(model, data.clouds, torch.Generator().manual_seed(cfg.seed + 1))
    row: dict[str, float | None] = dict(evaluate(model, step, data, cfg, cache))
    row.update({f"val_{k}": v for k, v in ranking_metrics(model, data, cfg.seed + 1, cache).items()})
    return row


@torch.no_grad()
def evaluate(
    model: PerceptionModel, step: StepFn, data: InteractionSet, cfg: TrainConfig, cache: FeatureCache | None = None
) -> dict[str, float]:
    """Validation loss and statistics (fixed seed, balanced, eval mode)."""
    model.eval()
    rng, gen = np.random.default_rng(cfg.seed + 1), torch.Generator().manual_seed(cfg.seed + 1)
    sums: defaultdict[str, float] = defaultdict(float)
    counts: defaultdict[str, int] = defaultdict(int)
    total, seen = 0.0, 0
    for trials in epoch_batches(data, cfg, rng, balanced=True):
        loss, stats = step(model, data, trials, gen, cache)
        total += float(loss) * len(trials)
        seen += len(trials)
        for k, v in stats.items():
            sums[k] += v * len(trials)
            counts[k] += len(trials)
    return {"val_loss": total / max(seen, 1), **{f"val_{k}": sums[k] / counts[k] for k in sums}}


def held_out_split(data: InteractionSet, cfg: TrainConfig) -> tuple[InteractionSet, InteractionSet]:
    """(train, held-out): ``cfg.val_fraction`` of the data's instances, chosen by ``cfg.seed``,
    are held out for validation and checkpoint selection; each part keeps only its clouds."""
    train_set, val_set = data.split(cfg.val_fraction, cfg.seed)
    return train_set.compact(), val_set.compact()


def train(
    data: InteractionSet,
    model_cfg: PerceptionConfig,
    cfg: TrainConfig,
    progress: Progress | None = None,
    device: torch.device | str = "cpu",
    amp: bool = False,
) -> tuple[PerceptionModel, list[dict]]:
    """Train a Perception Module for ``data.task`` in the reversed dataflow order, on
    ``device`` (the data stay on the CPU; each batch moves), with bf16 autocast if ``amp``."""
    if data.task != model_cfg.task:
        raise ValueError(f"data is for task {data.task!r}, the model config for {model_cfg.task!r}")
    device = torch.device(device)
    check_amp(device, amp)
    torch.manual_seed(cfg.seed)
    model = PerceptionModel(model_cfg).to(device)  # initialised on the CPU: the same weights on every device
    train_set, val_set = held_out_split(data, cfg)
    m1, m2 = model.m1, model.m2
    phase1 = [model.backbone, m2.point_enc, m2.rot_enc, m2.proposal, m2.critic, m1.point_enc, m1.rot_enc, m1.proposal]
    if not model_cfg.conditioned:
        phase1.append(m1.critic)
    history = run_phase(
        "m2",
        model,
        phase1,
        m2_step,
        train_set,
        val_set,
        cfg,
        True,
        SELECTION["m2"],
        progress,
        epochs=cfg.epochs,
        amp=amp,
    )
    gen = torch.Generator().manual_seed(cfg.seed + 2)  # the backbone is frozen from here on: features once
    with autocast(device, amp):
        caches = (
            FeatureCache.build(model, train_set.clouds, gen),
            FeatureCache.build(model, val_set.clouds, gen) if len(val_set) else None,
        )
    if model_cfg.conditioned:
        history += run_phase(
            "c1",
            model,
            [m1.critic],
            make_c1_step(cfg),
            train_set,
            val_set,
            cfg,
            False,
            SELECTION["c1"],
            progress,
            steps=cfg.c1_steps,
            caches=caches,
            amp=amp,
        )
    history += run_phase(
        "affordance",
        model,
        [m1.affordance, m2.affordance],
        make_affordance_step(cfg),
        train_set,
        val_set,
        cfg,
        False,
        SELECTION["affordance"],
        progress,
        steps=cfg.affordance_steps,
        caches=caches,
        amp=amp,
    )
    return model, history


def summarise(history: list[dict]) -> dict[str, float]:
    """Validation figures of each phase's selected (best-ranking) state, its length in
    epochs / steps, and its training throughput."""
    out: dict[str, float] = {}
    for phase in dict.fromkeys(r["phase"] for r in history):
        rows = [r for r in history if r["phase"] == phase]
        best = next(r for r in rows if r.get("selected"))
        out.update({f"{phase}/{k}": v for k, v in best.items() if k.startswith("val_")})
        out[f"{phase}/selected_step"] = best["step"]
        out[f"{phase}/steps"] = rows[-1]["step"]
        out[f"{phase}/epochs"] = rows[-1]["epoch"] + 1
        out[f"{phase}/samples_per_s"] = float(np.mean([r["samples_per_s"] for r in rows]))
    return out


def plot_curves(history: list[dict], path) -> None:
    """Loss, accuracy/error and held-out AUC curves over optimizer steps, one column per
    phase, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phases = list(dict.fromkeys(r["phase"] for r in history))
    fig, axes = plt.subplots(3, len(phases), figsize=(4.5 * len(phases), 9), squeeze=False)
    for col, phase in enumerate(phases):
        rows = [r for r in history if r["phase"] == phase]
        x = [r["step"] for r in rows]
        ax = axes[0, col]
        ax.plot(x, [r["train_loss"] for r in rows], label="train")
        ax.plot(x, [r["val_loss"] for r in rows], label="val")
        ax.set_title(f"{phase}: loss")
        ax.legend()
        ax = axes[1, col]
        for k in sorted(
            {k for r in rows for k in r if k.startswith(("val_", "train_")) and not k.endswith(("loss", "_auc"))}
        ):
            ax.plot(x, [r.get(k, np.nan) for r in rows], label=k)
        ax.set_title(f"{phase}: accuracy / error")
        ax.legend(fontsize=7)
        ax = axes[2, col]
        for k in sorted({k for r in rows for k in r if k.endswith("_auc")}):
            ax.plot(x, [np.nan if r.get(k) is None else r[k] for r in rows], label=k)
        ax.set_title(f"{phase}: held-out AUC vs outcomes")
        ax.set_xlabel("optimizer step")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
