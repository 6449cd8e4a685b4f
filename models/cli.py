"""``biadapt train`` and ``biadapt bench propose`` / ``biadapt bench train``."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from biadapt.child_progress import write_progress
from biadapt.configuration import DeviceSettings, TrainSettings, known_keys

console = Console(stderr=True)
TRAIN_FLAGS = tuple(f.name for f in dataclasses.fields(TrainSettings))  # train_cmd's options of the same names
SETTINGS_HELP = (
    f"JSON object of training settings (biadapt.configuration.TrainSettings: {', '.join(TRAIN_FLAGS)}; "
    'an experiment config\'s "train"); a flag given on the command line wins over its field'
)


def register(app: typer.Typer, bench: typer.Typer) -> None:
    app.command("train")(train_cmd)
    app.command("rehearsal-sample")(rehearsal_sample_cmd)
    bench.command("propose")(bench_propose_cmd)
    bench.command("train")(bench_train_cmd)


def train_cmd(
    ctx: typer.Context,
    task: str = typer.Option(..., help="unfolding | opening | uncapping | closing | capping"),
    data: list[Path] = typer.Option(..., help="offline dataset folder(s) written by `biadapt collect`"),
    out: Path = typer.Option(..., help="checkpoint folder to write"),
    variant: str = typer.Option("ours", help="ours | dualafford | m-where2act"),
    epochs: int = typer.Option(
        TrainSettings.epochs, min=1, help="phase-1 epochs (backbone, M2, A1) before early stopping"
    ),
    c1_steps: int = typer.Option(
        TrainSettings.c1_steps, min=1, help="optimizer steps of the C1 phase (frozen backbone)"
    ),
    affordance_steps: int = typer.Option(
        TrainSettings.affordance_steps, min=1, help="optimizer steps of the affordance-head phase"
    ),
    eval_every: int = typer.Option(
        TrainSettings.eval_every, min=1, help="steps between validations in the C1 and affordance phases"
    ),
    n_points: int = typer.Option(TrainSettings.n_points, help="points per cloud the network sees"),
    patience: int = typer.Option(
        TrainSettings.patience,
        min=1,
        help="validations without a better held-out score (loss in phase 1, AUC after) before a phase stops",
    ),
    val_fraction: float = typer.Option(
        0.15, min=0.0, max=0.9, help="share of the training instances held out for checkpoint selection"
    ),
    seed: int = typer.Option(0),
    threads: int = typer.Option(TrainSettings.threads, help="torch CPU threads"),
    settings: Path = typer.Option(
        None,
        "--settings",
        exists=True,
        dir_okay=False,
        help=SETTINGS_HELP,
    ),
    device: str = typer.Option(
        DeviceSettings.device, help="auto | cpu | cuda: where the networks run (auto: CUDA when torch sees one)"
    ),
    amp: bool = typer.Option(DeviceSettings.amp, "--amp/--no-amp", help="bf16 mixed precision (CUDA only)"),
    json_out: bool = typer.Option(False, "--json", help="print one JSON object (the metrics) last"),
    progress_file: Path = typer.Option(
        None,
        help="also keep this JSON file at the current phase and step ({phase, step, steps}): "
        "how `biadapt experiment` shows a child's progress",
    ),
) -> None:
    """Train the Perception Module for one task (reversed dataflow). A share of the data's
    instances is held out; each phase keeps the state that ranks their outcomes best (AUC),
    and meta.json records c1_auc, c2_auc, affordance1_auc and affordance2_auc on them.
    Writes a safetensors checkpoint, history.json and curves.png."""
    import torch

    from models.checkpoint import save_checkpoint
    from models.data import load_dataset
    from models.networks import PerceptionConfig
    from models.ranking import ranking_metrics
    from models.rehearsal import write_rehearsal_sample
    from models.training import TrainConfig, held_out_split, plot_curves, summarise, train

    chosen = train_settings(ctx, settings)
    torch.set_num_threads(chosen.threads)
    on = _device_or_exit(device, amp)
    dataset = load_dataset(list(data), task)
    cfg = PerceptionConfig(task=task, variant=variant, n_points=chosen.n_points)
    tcfg = TrainConfig(
        epochs=chosen.epochs,
        c1_steps=chosen.c1_steps,
        affordance_steps=chosen.affordance_steps,
        eval_every=chosen.eval_every,
        patience=chosen.patience,
        val_fraction=val_fraction,
        seed=seed,
    )
    n_ok = int(dataset.success.sum())
    console.print(
        f"{task}: {len(dataset)} valid trials ({n_ok} successes) on {dataset.clouds.shape[0]} observations, on {on}"
        + (" (bf16 autocast)" if amp else "")
    )
    start = time.perf_counter()
    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=console
    ) as bar:
        job = bar.add_task("training", total=None)

        def progress(phase: str, step: int, steps: int) -> None:
            bar.update(job, description=f"{phase} steps", completed=step, total=steps)
            if progress_file is not None:
                write_progress(progress_file, {"phase": phase, "step": step, "steps": steps})

        model, history = train(dataset, cfg, tcfg, progress, device=on, amp=amp)
    train_seconds = time.perf_counter() - start
    _, held_out = held_out_split(dataset, tcfg)
    if not len(held_out):  # nothing held out (one instance, or --val-fraction 0): the figures are on training data
        held_out = dataset
    metrics = (
        ranking_metrics(model, held_out, seed)
        | summarise(history)
        | {"train_seconds": train_seconds, "n_trials": len(dataset), "n_successes": n_ok}
    )
    validation = {
        "data": "held-out training instances" if held_out is not dataset else "the training data (nothing held out)",
        "instances": sorted(set(held_out.group)),
        "n_trials": len(held_out),
        "n_successes": int(held_out.success.sum()),
    }
    save_checkpoint(
        model,
        out,
        {
            "data_fingerprint": dataset.fingerprint,
            "metrics": metrics,
            "validation": validation,
            "train_config": tcfg.__dict__,
            "trained_on": {"device": str(on), "amp": amp},
            "data": [str(d) for d in data],
        },
    )
    write_rehearsal_sample(dataset, seed, out)
    (out / "history.json").write_text(json.dumps(history, indent=1))
    plot_curves(history, out / "curves.png")
    for k, v in metrics.items():
        console.print(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
    console.print(f"checkpoint: {out}")
    if json_out:
        print(json.dumps({"checkpoint": str(out), **metrics}))


def rehearsal_sample_cmd(
    checkpoint: Path = typer.Argument(..., metavar="CHECKPOINT", help="checkpoint folder (written by `biadapt train`)"),
    data: list[Path] | None = typer.Option(
        None, help="its offline training data (default: the folders its meta.json says it was trained on)"
    ),
    seed: int | None = typer.Option(None, help="draws the observations (default: the seed it was trained with)"),
) -> None:
    """Add a rehearsal sample (rehearsal.safetensors: the trials of a few offline training
    observations of the task) to a checkpoint trained before `biadapt train` wrote one, so
    that /adapt can rehearse them (rehearsal_weight > 0).  The data must be what the
    checkpoint was trained on (its meta.json's data_fingerprint); import the folder again
    afterwards."""
    from biadapt.checkpoint_layout import REHEARSAL_FILE
    from models.rehearsal import add_rehearsal_sample

    try:
        sample = add_rehearsal_sample(checkpoint, data, seed)
    except (FileNotFoundError, ValueError) as err:  # not a checkpoint, no data, or not its data
        raise typer.BadParameter(str(err), param_hint="CHECKPOINT / --data") from None
    console.print(
        f"{checkpoint / REHEARSAL_FILE}: {len(sample)} {sample.task} trials "
        f"({int(sample.success.sum())} successes) on {sample.clouds.shape[0]} observations"
    )


def train_settings(ctx: typer.Context, path: Path | None) -> TrainSettings:
    """``biadapt train``'s settings: ``TrainSettings``' defaults, then the ``--settings`` file's
    fields (checked as their flags are), then each of its flags given on the command line."""
    values: dict = {}
    if path is not None:
        try:
            data = known_keys(TrainSettings, json.loads(path.read_text()), str(path))
        except ValueError as err:  # JSONDecodeError is one
            raise typer.BadParameter(str(err), param_hint="--settings") from None
        options = {p.name: p for p in ctx.command.params}
        for name, value in data.items():
            try:
                values[name] = options[name].process_value(ctx, value)
            except typer.BadParameter as err:
                raise typer.BadParameter(f"{path}: {name}: {err.message}", param_hint="--settings") from None
    given = {name: ctx.params[name] for name in TRAIN_FLAGS if _on_command_line(ctx, name)}
    return TrainSettings(**(values | given))


def _on_command_line(ctx: typer.Context, name: str) -> bool:
    # By the source's name: newer typer vendors click (typer._click), so click's enum is another class.
    source = ctx.get_parameter_source(name)
    return source is not None and source.name == "COMMANDLINE"


def _device_or_exit(name: str, amp: bool):
    """The torch device ``name`` resolves to; a clear message and exit code 2 when it cannot
    be had (``cuda`` without one) or ``amp`` is asked for off CUDA."""
    from models.device import check_amp, resolve_device

    try:
        device = resolve_device(name)
        check_amp(device, amp)
    except ValueError as err:
        console.print(f"[red]{err}[/red]")
        raise typer.Exit(2) from None
    return device


def bench_propose_cmd(
    checkpoint: Path | None = typer.Option(
        None, help="a checkpoint (default: untrained weights of the default config)"
    ),
    points: int = typer.Option(8192),
    candidates: int = typer.Option(16),
    samples: int = typer.Option(32),
    repeats: int = typer.Option(30),
    threads: int = typer.Option(2),
    device: str = typer.Option(DeviceSettings.device, help="auto | cpu | cuda"),
    json_out: bool = typer.Option(False, "--json"),
) -> None:
    """Latency, peak memory and batched vs unbatched throughput of ``propose``."""
    import torch

    from models.bench import bench_propose
    from models.checkpoint import load_checkpoint
    from models.networks import PerceptionConfig, PerceptionModel

    torch.set_num_threads(threads)
    on = _device_or_exit(device, False)
    model = load_checkpoint(checkpoint, device=on) if checkpoint else PerceptionModel(PerceptionConfig(task="opening"))
    result = bench_propose(model.to(on).eval(), points, candidates, samples, repeats) | {"device": str(on)}
    console.print(
        f"propose: p50 {result['p50_ms']:.1f} ms, p95 {result['p95_ms']:.1f} ms, peak RSS {result['peak_rss_mb']:.0f} MB; "
        f"throughput {result['batched_actions_per_s']:.0f} actions/s batched vs {result['unbatched_actions_per_s']:.0f} unbatched"
    )
    if json_out:
        print(json.dumps(result))


def bench_train_cmd(
    steps: int = typer.Option(10),
    n_points: int = typer.Option(1024),
    trials_per_obs: int = typer.Option(16),
    threads: int = typer.Option(2),
    device: str = typer.Option(DeviceSettings.device, help="auto | cpu | cuda"),
    amp: bool = typer.Option(DeviceSettings.amp, "--amp/--no-amp", help="bf16 mixed precision (CUDA only)"),
    json_out: bool = typer.Option(False, "--json"),
) -> None:
    """Phase-1 training samples per second (backbone forward + backward)."""
    import torch

    from models.bench import bench_train
    from models.networks import PerceptionConfig
    from models.training import TrainConfig

    torch.set_num_threads(threads)
    on = _device_or_exit(device, amp)
    result = bench_train(
        PerceptionConfig(task="opening", n_points=n_points),
        TrainConfig(),
        16,
        trials_per_obs,
        steps,
        device=on,
        amp=amp,
    )
    console.print(f"training: {result['train_samples_per_s']:.1f} trials/s ({result['obs_per_s']:.1f} observations/s)")
    if json_out:
        print(json.dumps(result))
