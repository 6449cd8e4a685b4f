"""The networks fit a small dataset, and the train command writes a usable checkpoint."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
import typer
from typer.testing import CliRunner

from models import load_checkpoint, load_dataset, propose
from models.cli import register
from models.ranking import ranking_metrics
from models.training import TrainConfig, epoch_batches, evaluate, held_out_split, m2_step

from models_synthetic import tiny_train_args


def test_networks_overfit_small_dataset(overfit_model):
    model, history, data = overfit_model
    stats = evaluate(model, m2_step, data, TrainConfig(seed=5))
    assert stats["val_c2_acc"] > 0.95, stats
    assert stats["val_a1_geo_deg"] < 10 and stats["val_a2_geo_deg"] < 10, stats
    phases = [r["phase"] for r in history]
    assert phases.index("m2") < phases.index("c1") < phases.index("affordance")  # reversed dataflow order
    for phase in dict.fromkeys(phases):  # each phase's wall time, rising to its end
        seconds = [r["seconds"] for r in history if r["phase"] == phase]
        assert seconds[0] > 0 and seconds == sorted(seconds), (phase, seconds)


def test_c1_tracks_how_well_m2_completes(overfit_model):
    """C1 is trained on expected C2; it should rank the data's u1 by that, i.e. swapped
    contacts (gripper 1 on the moving part) lower than correct ones."""
    model, _, data = overfit_model
    from models.batch import encode_trials

    with torch.no_grad():
        e = encode_trials(model, data, torch.arange(len(data)), torch.Generator().manual_seed(0))
        c1 = torch.sigmoid(model.m1.score_logit(e.ctx1, e.r1))
    assert float(c1[data.success > 0.5].mean()) > float(c1[data.success < 0.5].mean())


def test_held_out_instances_are_whole_and_a_zero_fraction_holds_none_out(synthetic_dir):
    data = load_dataset(synthetic_dir, "opening")
    train, val = data.split(0.25, seed=0)
    assert len(train) + len(val) == len(data) and len(val) > 0
    assert not set(train.group) & set(val.group)  # an instance is on one side only
    train, val = data.split(0.0, seed=0)
    assert (len(train), len(val)) == (len(data), 0)


def test_balanced_batches_group_by_observation(synthetic_dir):
    data = load_dataset(synthetic_dir, "opening")
    data = data.subset(
        np.r_[np.flatnonzero(data.success.numpy() > 0.5), np.flatnonzero(data.success.numpy() < 0.5)[:10]]
    )
    batches = epoch_batches(
        data, TrainConfig(batch_obs=2, max_trials_per_obs=1000), np.random.default_rng(0), balanced=True
    )
    idx = torch.cat(batches)
    assert abs(float(data.success[idx].mean()) - 0.5) < 1e-6
    assert all(len(torch.unique(data.obs_index[b])) <= 2 for b in batches)


@pytest.mark.parametrize("variant", ["ours", "m-where2act"])
def test_train_command_writes_checkpoint_and_curves(synthetic_dir, tmp_path, variant):
    app, bench = typer.Typer(), typer.Typer()
    app.add_typer(bench, name="bench")
    register(app, bench)
    out = tmp_path / "ckpt"
    res = CliRunner().invoke(
        app,
        tiny_train_args(
            synthetic_dir, out, "--variant", variant, "--json", "--progress-file", str(tmp_path / "progress.json")
        ),
    )
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "progress.json").read_text()) == {"phase": "affordance", "step": 2, "steps": 2}
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert (out / "curves.png").stat().st_size > 1000 and (out / "model.safetensors").is_file()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["task"] == "opening" and meta["data_fingerprint"] and meta["metrics"]["m2/epochs"] == 2
    assert meta["metrics"]["affordance/steps"] == 2 and meta["validation"]["n_trials"] > 0
    assert summary["checkpoint"] == str(out)
    model = load_checkpoint(out)
    # The ranking figures are the saved model's on the held-out instances the train config names.
    data = load_dataset(synthetic_dir, "opening")
    _, held_out = held_out_split(data, TrainConfig(**meta["train_config"]))
    assert meta["validation"]["instances"] == sorted(set(held_out.group)) and meta["validation"]["n_trials"] == len(
        held_out
    )
    recomputed = ranking_metrics(model, held_out, seed=0)
    assert all(isinstance(recomputed[k], float) for k in recomputed), recomputed  # both outcomes held out
    for key in ("c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc"):
        assert meta["metrics"][key] == pytest.approx(recomputed[key], abs=1e-6), key
    assert len(propose(model, data.clouds[0].numpy(), "opening", top_k=2)) == 2


@pytest.mark.subprocess
def test_the_experiment_shows_its_training_childs_progress_and_keeps_its_log(synthetic_dir, tmp_path, monkeypatch):
    """``biadapt experiment`` trains in ``biadapt train`` children: it polls their progress
    file while they run, keeps their output in ``<run>/logs/``, and a failed child's error
    names that log."""
    import experiments.pipeline as pipeline
    from experiments.config import ExperimentConfig

    monkeypatch.setattr(pipeline, "PROGRESS_POLL_S", 0.05)
    experiment = pipeline.Experiment(ExperimentConfig("x", tasks=("opening",)), tmp_path / "run")
    seen: list[dict] = []
    args = ["train", "--task", "opening", "--data", str(synthetic_dir), "--out", str(tmp_path / "ckpt")]
    small = ["--epochs", "2", "--c1-steps", "40", "--affordance-steps", "40", "--n-points", "512", "--threads", "1"]
    experiment._biadapt(*args, *small, log="train-x", progress=seen.append)
    assert seen and {s["phase"] for s in seen} <= {"m2", "c1", "affordance"}
    assert all(0 <= s["step"] <= s["steps"] for s in seen)
    log = tmp_path / "run" / "logs" / "train-x.log"
    assert "checkpoint:" in log.read_text() and not log.with_suffix(".progress.json").exists()
    with pytest.raises(RuntimeError, match="train-bad.log"):
        experiment._biadapt(*args, "--epochs", "0", log="train-bad")


@pytest.mark.subprocess
def test_openmps_wait_policy_changes_no_weight(synthetic_dir, tmp_path):
    """The command's default (PASSIVE waiting) is safe only because waiting is not computing:
    the same training with spinning and with sleeping idle threads gives the same bytes."""
    trained = {}
    for policy in ("ACTIVE", "PASSIVE"):
        out = tmp_path / policy
        args = tiny_train_args(synthetic_dir, out, threads=2)
        env = {**os.environ, "OMP_WAIT_POLICY": policy}
        done = subprocess.run([sys.executable, "-m", "biadapt.cli", *args], env=env, capture_output=True, timeout=600)
        assert done.returncode == 0, done.stdout[-2000:]
        trained[policy] = (out / "model.safetensors").read_bytes()
    assert trained["ACTIVE"] == trained["PASSIVE"]


def test_the_wait_policy_is_passive_unless_the_user_chose_one(monkeypatch):
    from biadapt.openmp import prefer_passive_waiting

    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    prefer_passive_waiting()
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    prefer_passive_waiting()
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE"
