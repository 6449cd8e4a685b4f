"""The networks overfit a small real dataset from the harness (SAPIEN physics and renders)."""

import dataclasses

import pytest
import torch

from models import load_dataset
from models.training import TrainConfig, evaluate, m2_step, train
from models_synthetic import small_config

TASK = "uncapping"


@pytest.fixture(scope="module")
def real_dir(tmp_path_factory):
    from sim_harness.collect import CollectConfig, collect

    root = tmp_path_factory.mktemp("real")
    collect(CollectConfig(task=TASK, split="train", n_interactions=128, interactions_per_state=16, workers=1, seed=3), root)
    return root


def test_networks_overfit_a_small_real_dataset(real_dir):
    torch.set_num_threads(1)
    data = load_dataset(real_dir, TASK)
    assert int(data.success.sum()) >= 5 and int((data.success < 0.5).sum()) >= 5, "the collection should hold both outcomes"
    # A light KL term lets the posterior carry each trial's orientation: this tests capacity to fit.
    config = dataclasses.replace(small_config(), task=TASK, kl_weight=1e-3, hidden=128)
    model, _ = train(data, config, TrainConfig(epochs=300, head_epochs=2, val_fraction=0.0, lr=2e-3, patience=1000, batch_obs=2, seed=0))
    stats = evaluate(model, m2_step, data, TrainConfig(seed=5))
    assert stats["val_c2_acc"] > 0.95, stats
    assert stats["val_a1_geo_deg"] < 10 and stats["val_a2_geo_deg"] < 10, stats
