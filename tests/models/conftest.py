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
    """A small model trained to overfit the synthetic set. 120 epochs at 3e-3 fit it as 200 at
    2e-3 did (C2 accuracy 1.0; A1 / A2 within 6.8 / 5.1 deg of the truth against the tests' 10,
    6.5 / 4.4 before) in 40% fewer steps; 100 epochs leave A1 at 8.0 deg."""
    torch.set_num_threads(1)
    data = load_dataset(synthetic_dir, "opening")
    cfg = TrainConfig(
        epochs=120,
        c1_steps=100,
        affordance_steps=50,
        eval_every=50,
        val_fraction=0.0,
        lr=3e-3,
        patience=1000,
        batch_obs=6,
        seed=0,
    )
    model, history = train(data, small_config(), cfg)
    return model, history, data
