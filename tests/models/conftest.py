"""Shared fixtures: a small synthetic dataset on disk and a quickly trained small model."""

import pytest
import torch

from models import load_dataset
from models.training import TrainConfig, train

from models_synthetic import small_config, write_synthetic_dataset


@pytest.fixture(scope="session")
def synthetic_dir(tmp_path_factory):
    return write_synthetic_dataset(
        tmp_path_factory.mktemp("synthetic"), n_obs=6, trials_per_obs=16, n_points=512, seed=0
    )


@pytest.fixture(scope="session")
def overfit_model(synthetic_dir):
    """A small model trained to overfit the synthetic set (about half a minute)."""
    torch.set_num_threads(1)
    data = load_dataset(synthetic_dir, "opening")
    cfg = TrainConfig(
        epochs=200,
        c1_steps=100,
        affordance_steps=50,
        eval_every=50,
        val_fraction=0.0,
        lr=2e-3,
        patience=1000,
        batch_obs=6,
        seed=0,
    )
    model, history = train(data, small_config(), cfg)
    return model, history, data
