"""How well the critics and affordance heads rank actions, against ground-truth outcomes.

Inference ranks candidate pairs by C1 * C2 and picks contacts by the affordance heads, so
what matters is ordering, not calibration: C1 and the heads are trained on soft targets
(expected C2 scores), for which accuracy at a 0.5 threshold says nothing.  Each score is
therefore judged by its ROC AUC against the executed pairs' outcomes on held-out instances:
0.5 is chance (or a constant output), 1.0 a perfect ranking of successes above failures.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import torch
from scipy.stats import rankdata

from models.batch import FeatureCache, encode_trials
from models.data import Interaction, InteractionSet, interactions_to_set
from models.networks import PerceptionModel

SCORES = ("c1", "c2", "affordance1", "affordance2")


def roc_auc(scores: np.ndarray, labels: np.ndarray) -> float | None:
    """Probability that a random success scores above a random failure (ties count half);
    None when one outcome is missing."""
    labels = np.asarray(labels) > 0.5
    n_pos, n_neg = int(labels.sum()), int((~labels).sum())
    if n_pos == 0 or n_neg == 0:
        return None
    ranks = rankdata(np.asarray(scores, dtype=np.float64))
    return float((ranks[labels].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


@torch.no_grad()
def expected_score(module, ctx: torch.Tensor, n: int, gen: torch.Generator) -> torch.Tensor:
    """Mean critic probability over n orientations sampled from the module's proposal: the
    actionability an affordance head regresses (Where2Act)."""
    rots = module.sample(ctx, n, gen)
    ctx_n = ctx[..., None, :].expand(*ctx.shape[:-1], n, ctx.shape[-1])
    return torch.sigmoid(module.score_logit(ctx_n, rots)).mean(-1)


@torch.no_grad()
def trial_scores(
    model: PerceptionModel,
    data: InteractionSet,
    seed: int = 0,
    batch_obs: int = 16,
    cache: FeatureCache | None = None,
    target_samples: int = 0,
) -> dict[str, np.ndarray]:
    """Per trial of ``data`` (every trial, in order): C1 of u1, C2 of the pair, affordance 1 at
    p1 and affordance 2 at p2 (given u1 where M2 is conditioned), as probabilities.  With
    ``target_samples``, also what each affordance head was trained to output there
    (``affordance1_target``, ``affordance2_target``: ``expected_score`` over that many
    orientations), which tells a head that missed its target from a target that does not rank."""
    model.eval()
    gen = torch.Generator().manual_seed(seed)
    by_obs: dict[int, list[int]] = defaultdict(list)
    for i, o in enumerate(data.obs_index.tolist()):
        by_obs[o].append(i)
    observations = sorted(by_obs)
    keys = SCORES + (("affordance1_target", "affordance2_target") if target_samples else ())
    out = {k: np.zeros(len(data), np.float32) for k in keys}
    for start in range(0, len(observations), batch_obs):
        trials = torch.tensor([t for o in observations[start : start + batch_obs] for t in by_obs[o]], dtype=torch.long)
        e = encode_trials(model, data, trials, gen, cache)
        m1, m2 = model.m1, model.m2
        logits = {
            "c1": m1.score_logit(e.ctx1, e.r1),
            "c2": m2.score_logit(e.ctx2, e.r2),
            "affordance1": m1.affordance(e.ctx1)[:, 0],
            "affordance2": m2.affordance(e.ctx2)[:, 0],
        }
        for k, v in logits.items():
            out[k][trials.numpy()] = torch.sigmoid(v).float().cpu().numpy()
        if target_samples:
            out["affordance1_target"][trials.numpy()] = (
                expected_score(m1, e.ctx1, target_samples, gen).float().cpu().numpy()
            )
            out["affordance2_target"][trials.numpy()] = (
                expected_score(m2, e.ctx2, target_samples, gen).float().cpu().numpy()
            )
    return out


def ranking_metrics(
    model: PerceptionModel, data: InteractionSet, seed: int = 0, cache: FeatureCache | None = None
) -> dict[str, float | None]:
    """``{"c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc"}`` on ``data`` (None where
    it holds only one outcome)."""
    scores = trial_scores(model, data, seed, cache=cache)
    labels = data.success.numpy()
    return {f"{k}_auc": roc_auc(v, labels) for k, v in scores.items()}


def critic_metrics(model: PerceptionModel, interactions: list[Interaction], seed: int = 0) -> dict[str, float | None]:
    """``{"c1_auc", "c2_auc", "score_auc"}`` (score = C1 * C2, the ranking key) on executed
    trials (a fine-tuning loop's, or held-out ones), and the critics' mean probability on
    their successes and failures (None where one outcome is missing); ``n`` and
    ``n_successes`` say how many trials that is."""
    data = interactions_to_set(interactions, model.task)
    all_scores = trial_scores(model, data, seed)
    s = {"c1": all_scores["c1"], "c2": all_scores["c2"], "score": all_scores["c1"] * all_scores["c2"]}
    labels = data.success.numpy() > 0.5
    out: dict[str, float | None] = {f"{k}_auc": roc_auc(v, labels) for k, v in s.items()}
    for k in ("c1", "c2"):
        out[f"{k}_success_mean"] = float(s[k][labels].mean()) if labels.any() else None
        out[f"{k}_failure_mean"] = float(s[k][~labels].mean()) if (~labels).any() else None
    return out | {"n": len(labels), "n_successes": int(labels.sum())}
