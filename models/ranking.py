"""How well the critics rank actions, against the executed pairs' outcomes.

Inference ranks candidate pairs by C1 * C2, so what matters is ordering, not calibration:
each critic is judged by its ROC AUC on trials with known outcomes (0.5 is chance or a
constant output, 1.0 a perfect ranking of successes above failures).
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.stats import rankdata

from models.batch import encode_trials
from models.data import Interaction, InteractionSet, interactions_to_set
from models.networks import PerceptionModel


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
def critic_scores(model: PerceptionModel, data: InteractionSet, seed: int = 0) -> dict[str, np.ndarray]:
    """Per trial of ``data``, in order: C1 of u1 and C2 of the pair (given u1), as probabilities."""
    model.eval()
    e = encode_trials(model, data, torch.arange(len(data)), torch.Generator().manual_seed(seed))
    return {"c1": torch.sigmoid(model.m1.score_logit(e.ctx1, e.r1)).numpy(),
            "c2": torch.sigmoid(model.m2.score_logit(e.ctx2, e.r2)).numpy()}


def critic_metrics(model: PerceptionModel, interactions: list[Interaction], seed: int = 0) -> dict[str, float | None]:
    """``{"c1_auc", "c2_auc", "score_auc"}`` (score = C1 * C2, the ranking key) on executed
    trials, and the critics' mean probability on their successes and failures (None where
    one outcome is missing); ``n`` and ``n_successes`` say how many trials that is."""
    data = interactions_to_set(interactions, model.task)
    s = critic_scores(model, data, seed)
    s["score"] = s["c1"] * s["c2"]
    labels = data.success.numpy() > 0.5
    out: dict[str, float | None] = {f"{k}_auc": roc_auc(v, labels) for k, v in s.items()}
    for k in ("c1", "c2"):
        out[f"{k}_success_mean"] = float(s[k][labels].mean()) if labels.any() else None
        out[f"{k}_failure_mean"] = float(s[k][~labels].mean()) if (~labels).any() else None
    return out | {"n": len(labels), "n_successes": int(labels.sum())}
