"""--device and --amp: the CPU path is the default and refuses what it cannot do with a clear
message; checkpoints load on either device; a CUDA step runs where a CUDA device is present."""

import json

import numpy as np
import pytest
import torch
import typer
from typer.testing import CliRunner

from models import load_checkpoint, load_dataset, propose, save_checkpoint
from models.cli import register
from models.device import check_amp, resolve_device
from models.networks import PerceptionModel
from models.training import TrainConfig, train

from models_synthetic import small_config, tiny_train_args

HAS_CUDA = torch.cuda.is_available()
TINY = TrainConfig(epochs=1, c1_steps=2, affordance_steps=2, eval_every=2, seed=0)


def _cli():
    app, bench = typer.Typer(), typer.Typer()
    app.add_typer(bench, name="bench")
    register(app, bench)
    return app


def test_device_names_resolve_and_bad_ones_are_refused():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if HAS_CUDA else "cpu")
    with pytest.raises(ValueError, match="one of auto, cpu, cuda"):
        resolve_device("tpu")
    with pytest.raises(ValueError, match="amp.*needs a CUDA device"):
        check_amp(torch.device("cpu"), True)
    if HAS_CUDA:
        assert resolve_device("cuda").type == "cuda"
    else:
        with pytest.raises(ValueError, match="torch sees no CUDA device"):
            resolve_device("cuda")


def test_train_command_on_cpu_records_its_device_and_refuses_what_it_cannot_do(synthetic_dir, tmp_path):
    app = _cli()
    res = CliRunner().invoke(app, tiny_train_args(synthetic_dir, tmp_path / "cpu", "--device", "cpu", epochs=1))
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "cpu" / "meta.json").read_text())["trained_on"] == {"device": "cpu", "amp": False}
    res = CliRunner().invoke(
        app, tiny_train_args(synthetic_dir, tmp_path / "amp", "--device", "cpu", "--amp", epochs=1)
    )
    assert res.exit_code == 2 and "needs a CUDA device" in res.output and not (tmp_path / "amp").exists()
    if not HAS_CUDA:
        res = CliRunner().invoke(app, tiny_train_args(synthetic_dir, tmp_path / "cuda", "--device", "cuda", epochs=1))
        assert res.exit_code == 2 and "torch sees no CUDA device" in res.output and not (tmp_path / "cuda").exists()


def test_train_on_cpu_is_the_default_and_the_same_as_before_devices(synthetic_dir):
    """``device="cpu"`` is what ``train`` did before it had a device: the same weights."""
    torch.set_num_threads(1)
    data = load_dataset(synthetic_dir, "opening")
    default, _ = train(data, small_config(), TINY)
    on_cpu, _ = train(data, small_config(), TINY, device="cpu")
    assert default.device == on_cpu.device == torch.device("cpu")
    for (k, a), (_, b) in zip(default.state_dict().items(), on_cpu.state_dict().items(), strict=True):
        assert torch.equal(a, b), k


def test_a_checkpoint_round_trips_to_the_cpu_with_the_same_answers(tmp_path, synthetic_dir):
    torch.manual_seed(4)
    model = PerceptionModel(small_config()).eval()
    loaded = load_checkpoint(save_checkpoint(model, tmp_path / "ckpt"), device="cpu")
    assert loaded.device == torch.device("cpu")
    for (k, a), (_, b) in zip(model.state_dict().items(), loaded.state_dict().items(), strict=True):
        assert torch.equal(a, b), k
    cloud = load_dataset(synthetic_dir, "opening").clouds[0].numpy()
    before = propose(model, cloud, "opening", n_samples=4, top_k=3, seed=2)
    after = propose(loaded, cloud, "opening", n_samples=4, top_k=3, seed=2)
    assert [a.score for a in before] == [a.score for a in after]


@pytest.mark.skipif(not HAS_CUDA, reason="needs a CUDA device")
def test_train_propose_and_checkpoint_on_cuda(synthetic_dir, tmp_path):
    """A tiny training run on CUDA (with and without bf16 autocast); its checkpoint holds CPU
    tensors, loads on the CPU, and proposes there what it proposes on CUDA (to float error)."""
    data = load_dataset(synthetic_dir, "opening")
    model, history = train(data, small_config(), TINY, device="cuda")
    assert model.device.type == "cuda" and np.isfinite(history[-1]["val_loss"])
    _, amp_history = train(data, small_config(), TINY, device="cuda", amp=True)
    assert np.isfinite(amp_history[-1]["val_loss"])
    path = save_checkpoint(model, tmp_path / "ckpt")
    from safetensors.torch import load_file

    assert {t.device.type for t in load_file(str(path / "model.safetensors")).values()} == {"cpu"}
    on_cpu = load_checkpoint(path, device="cpu")
    cloud = data.clouds[0].numpy()
    gpu = propose(model, cloud, "opening", n_samples=8, top_k=3, seed=1)
    cpu = propose(on_cpu, cloud, "opening", n_samples=8, top_k=3, seed=1)
    np.testing.assert_allclose([a.score for a in gpu], [a.score for a in cpu], atol=1e-3)
