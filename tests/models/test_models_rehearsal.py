"""A checkpoint's rehearsal sample: `biadapt train` writes it, `biadapt rehearsal-sample` adds
it to an older checkpoint (from its own training data only), it round-trips through
safetensors, and a broken one is refused with a reason."""

import json

import pytest
import torch
import typer
from typer.testing import CliRunner

from biadapt.checkpoint_layout import REHEARSAL_FILE
from models import load_dataset
from models.cli import register
from models.rehearsal import REHEARSAL_OBSERVATIONS, load_rehearsal, rehearsal_sample, save_rehearsal

from models_synthetic import tiny_train_args, write_synthetic_dataset


def _cli():
    app, bench = typer.Typer(), typer.Typer()
    app.add_typer(bench, name="bench")
    register(app, bench)
    return app


def _said(res) -> str:
    """The command's output as one line (rich wraps it inside a box)."""
    return " ".join(res.output.replace("\u2502", " ").split())


def test_a_sample_holds_every_trial_of_the_drawn_observations_and_round_trips(synthetic_dir, tmp_path):
    data = load_dataset(synthetic_dir, "opening")
    sample = rehearsal_sample(data, torch.Generator().manual_seed(0), observations=4)
    assert sample.clouds.shape[0] == 4
    drawn = torch.tensor([any(torch.equal(data.clouds[i], c) for c in sample.clouds) for i in data.obs_index])
    assert int(drawn.sum()) == len(sample), "every trial of a drawn cloud is in the sample, no other"
    assert torch.equal(data.p1[drawn], sample.p1)
    assert rehearsal_sample(data, torch.Generator().manual_seed(0)).clouds.shape[0] == min(
        REHEARSAL_OBSERVATIONS, data.clouds.shape[0]
    )

    save_rehearsal(sample, tmp_path)
    back = load_rehearsal(tmp_path)
    assert (back.task, back.group, back.fingerprint) == (sample.task, sample.group, sample.fingerprint)
    for name in ("clouds", "obs_index", "p1", "r1", "p2", "r2", "success"):
        assert torch.equal(getattr(back, name), getattr(sample, name)), name


def test_a_broken_sample_is_refused_with_a_reason(synthetic_dir, tmp_path):
    with pytest.raises(FileNotFoundError, match="holds no rehearsal sample"):
        load_rehearsal(tmp_path)
    (tmp_path / REHEARSAL_FILE).write_bytes(b"not safetensors")
    with pytest.raises(ValueError, match="not a safetensors file"):
        load_rehearsal(tmp_path)
    sample = rehearsal_sample(load_dataset(synthetic_dir, "opening"), torch.Generator().manual_seed(0))
    sample.obs_index = sample.obs_index + 100
    save_rehearsal(sample, tmp_path)
    with pytest.raises(ValueError, match="obs_index points outside"):
        load_rehearsal(tmp_path)


def test_train_writes_a_sample_and_the_command_adds_one_from_the_training_data_only(synthetic_dir, tmp_path):
    app = _cli()
    out = tmp_path / "ckpt"
    res = CliRunner().invoke(app, tiny_train_args(synthetic_dir, out, epochs=1))
    assert res.exit_code == 0, res.output
    written = load_rehearsal(out)
    assert (
        written.task == "opening"
        and written.fingerprint == json.loads((out / "meta.json").read_text())["data_fingerprint"]
    )

    (out / REHEARSAL_FILE).unlink()  # a checkpoint from before train wrote one
    res = CliRunner().invoke(app, ["rehearsal-sample", str(out)])  # data and seed from its meta.json
    assert res.exit_code == 0, res.output
    assert torch.equal(load_rehearsal(out).p1, written.p1), "the same draw as training made"

    other = write_synthetic_dataset(tmp_path / "other", n_obs=3, trials_per_obs=4, n_points=512, seed=5)
    (out / REHEARSAL_FILE).unlink()
    res = CliRunner().invoke(app, ["rehearsal-sample", str(out), "--data", str(other)])
    assert res.exit_code == 2 and "is not the data" in _said(res) and not (out / REHEARSAL_FILE).exists()
    res = CliRunner().invoke(app, ["rehearsal-sample", str(tmp_path / "nothing")])
    assert res.exit_code == 2 and "not a perception checkpoint folder" in _said(res)
