"""The networks fit a small real dataset from the harness (SAPIEN physics and renders), and
C1, trained only on how well M2 completes each u1, ranks the real outcomes."""

import dataclasses

import numpy as np
import pytest
import torch

from models import load_dataset
from models.ranking import ranking_metrics, trial_scores
from models.training import TrainConfig, evaluate, m2_step, train

from models_synthetic import small_config

pytestmark = pytest.mark.scene

TASK = "uncapping"


@pytest.fixture(scope="module")
def real_dir(tmp_path_factory):
    from sim_harness.collect import CollectConfig, collect

    root = tmp_path_factory.mktemp("real")
    collect(
        CollectConfig(task=TASK, split="train", n_interactions=128, interactions_per_state=16, workers=1, seed=3), root
    )
    return root


@pytest.fixture(scope="module")
def real_fit(real_dir):
    torch.set_num_threads(1)
    data = load_dataset(real_dir, TASK)
    assert int(data.success.sum()) >= 5 and int((data.success < 0.5).sum()) >= 5, (
        "the collection should hold both outcomes"
    )
    # A light KL term lets the posterior carry each trial's orientation: this tests capacity to fit.
    config = dataclasses.replace(small_config(), task=TASK, kl_weight=1e-3, hidden=128)
    cfg = TrainConfig(
        epochs=300,
        c1_steps=300,
        affordance_steps=100,
        eval_every=100,
        val_fraction=0.0,
        lr=2e-3,
        patience=1000,
        batch_obs=2,
        seed=0,
    )
    model, _ = train(data, config, cfg)
    return model, data


def test_networks_overfit_a_small_real_dataset(real_fit):
    model, data = real_fit
    stats = evaluate(model, m2_step, data, TrainConfig(seed=5))
    assert stats["val_c2_acc"] > 0.95, stats
    assert stats["val_a1_geo_deg"] < 10 and stats["val_a2_geo_deg"] < 10, stats


def test_c1_ranks_real_outcomes(real_fit):
    """C1's target is soft (expected C2 of A2's samples), so a constant 0.5 was once its
    whole output after a few dozen steps; trained for its step budget it spreads out and
    orders the real successes above the failures."""
    model, data = real_fit
    c1 = trial_scores(model, data, seed=1)["c1"]
    assert np.std(c1) > 0.05, f"C1 is nearly constant: {np.mean(c1):.3f} +- {np.std(c1):.4f}"
    metrics = ranking_metrics(model, data, seed=1)
    assert metrics["c1_auc"] > 0.7, metrics


def test_affordance_heads_follow_the_targets_they_regress(real_fit):
    """``target_samples`` returns what each head was trained to output at the executed
    contacts; after the affordance phase the heads track it (scripts/affordance_targets.py
    uses this to tell an undertrained head from a target that does not rank)."""
    model, data = real_fit
    scores = trial_scores(model, data, seed=1, target_samples=64)
    for g in (1, 2):
        head, target = scores[f"affordance{g}"], scores[f"affordance{g}_target"]
        assert head.shape == target.shape == (len(data),) and 0.0 <= target.min() <= target.max() <= 1.0
        # 100 affordance steps of this small model: r = 0.50 for head 1 (measured); near 0 would be a head that learned nothing
        assert np.corrcoef(head, target)[0, 1] > 0.3, (g, np.corrcoef(head, target)[0, 1])
    assert set(trial_scores(model, data, seed=1)) == {"c1", "c2", "affordance1", "affordance2"}
