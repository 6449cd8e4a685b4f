"""Each setting has one declaration (``biadapt.configuration``); every other place that
spells it (a command's option, an HTTP schema, a model's config, a client method, the
experiment config) must agree with it.  A second literal that drifts fails here."""

import dataclasses
import inspect
from typing import cast

import pytest

from biadapt.configuration import BatchingSettings, CollectSettings, DeviceSettings, FinetuneRecipe, TrainSettings


def _option_defaults(command) -> dict:
    return {name: getattr(p.default, "default", p.default) for name, p in inspect.signature(command).parameters.items()}


def _signature_defaults(fn) -> dict:
    return {
        name: p.default
        for name, p in inspect.signature(fn).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def test_training_settings_agree():
    from experiments.config import ExperimentConfig
    from models.cli import train_cmd
    from models.training import TrainConfig

    declared = dataclasses.asdict(TrainSettings())
    assert ExperimentConfig("x").train == TrainSettings()
    options = _option_defaults(train_cmd)
    assert {k: options[k] for k in declared} == declared, "`biadapt train` options"
    model_side = dataclasses.asdict(TrainConfig())
    assert {k: model_side[k] for k in declared if k in model_side} == {
        k: v for k, v in declared.items() if k in model_side
    }


def test_collection_settings_agree():
    from sim_harness.cli import collect_command
    from sim_harness.collect import CollectConfig

    declared = CollectSettings()
    assert CollectConfig(task="opening").n_interactions == declared.n_interactions
    assert CollectConfig(task="opening").interactions_per_state == declared.interactions_per_state
    options = _option_defaults(collect_command)
    assert (options["n"], options["per_state"], options["workers"]) == (
        declared.n_interactions,
        declared.interactions_per_state,
        declared.workers,
    )


def test_finetuning_settings_agree():
    from client import BiAdaptClient
    from contract.schemas import AdaptRequest
    from experiments.adaptation import AdaptConfig
    from models.finetune import finetune

    declared = dataclasses.asdict(FinetuneRecipe())
    schema = {k: AdaptRequest.model_fields[k].default for k in declared}
    assert schema == declared, "/adapt's defaults"
    loop = dataclasses.asdict(AdaptConfig())
    assert {k: loop[k] for k in declared} == declared, "the adaptation loop's"
    assert {k: v for k, v in _signature_defaults(finetune).items() if k in declared} == declared, "models.finetune's"
    client_side = _signature_defaults(BiAdaptClient.adapt)
    assert (client_side["steps"], client_side["lr"]) == (FinetuneRecipe.steps, FinetuneRecipe.lr), "the client's"


def test_device_and_batching_settings_agree():
    from models.cli import bench_train_cmd, train_cmd
    from service.cli import serve
    from service.settings import ServiceSettings

    fields = ServiceSettings.model_fields
    for declared in (DeviceSettings(), BatchingSettings()):
        assert {k: fields[k].default for k in dataclasses.asdict(declared)} == dataclasses.asdict(declared)
    for command in (train_cmd, bench_train_cmd):
        options = _option_defaults(command)
        assert (options["device"], options["amp"]) == (DeviceSettings.device, DeviceSettings.amp), command.__name__
    assert {"device", "amp"} <= set(_option_defaults(serve))  # None there: BIADAPT_* or ServiceSettings' default


def test_environment_switches_agree():
    """``dual_check`` and ``depth_noise`` are declared by ``EnvConfig``; the commands, the
    experiment config and ``robot_env_config`` only switch them."""
    from experiments.config import ExperimentConfig
    from sim_harness.cli import collect_command, eval_command
    from sim_harness.collect import CollectConfig
    from sim_harness.env import EnvConfig, env_switches, robot_env_config

    declared = env_switches(EnvConfig())
    assert _signature_defaults(robot_env_config) == declared and robot_env_config() == EnvConfig()
    for command in (collect_command, eval_command):
        options = _option_defaults(command)
        assert {k: options[k] for k in declared} == declared, command.__name__
    assert ExperimentConfig("x").depth_noise == declared["depth_noise"]
    assert CollectConfig(task="opening").env == EnvConfig()


def test_the_train_stage_hands_its_subprocess_every_training_setting(tmp_path, monkeypatch):
    """The experiment's train stage passes its ``TrainSettings`` whole (``--settings``), as
    ``biadapt train`` parses them; a flag given by hand still wins over the file's field."""
    import typer
    from typer.main import get_command

    from experiments.config import ExperimentConfig
    from experiments.pipeline import Experiment
    from models.cli import train_cmd, train_settings

    app = typer.Typer()
    app.command("train")(train_cmd)
    train = get_command(app)  # the one command, as `biadapt train` parses its arguments
    changed = TrainSettings(
        **{f.name: getattr(TrainSettings, f.name) + 1 for f in dataclasses.fields(TrainSettings)}
    )  # each field off its default: a dropped one would come back as the default
    experiment = Experiment(ExperimentConfig("x", tasks=("opening",), seed=7, train=changed), tmp_path)
    parsed = []

    def run(*args: str, log: str, progress=None) -> None:  # parse as the child would, while the settings file exists
        ctx, by_hand = (
            cast(typer.Context, train.make_context("train", [*args[1:], *extra])) for extra in ([], ["--epochs", "3"])
        )
        parsed.append(
            (
                ctx.params,
                train_settings(ctx, ctx.params["settings"]),
                train_settings(by_hand, by_hand.params["settings"]),
            )
        )

    monkeypatch.setattr(experiment, "_biadapt", run)
    experiment.train()
    assert {params["variant"] for params, _, _ in parsed} == {"dualafford", "m-where2act"}  # base and m2a networks
    for params, settings, by_hand in parsed:
        assert settings == changed and by_hand == dataclasses.replace(changed, epochs=3)
        assert (params["task"], params["seed"]) == ("opening", 7)
    typo = tmp_path / "typo.json"
    typo.write_text('{"epoch": 3}')
    with pytest.raises(typer.BadParameter, match=r"unknown keys \['epoch'\]; known: epochs"):
        train_settings(
            cast(typer.Context, train.make_context("train", ["--task", "opening", "--data", ".", "--out", "."])), typo
        )
