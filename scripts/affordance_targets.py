"""Is an affordance head that does not rank undertrained, or does its target not rank?

An affordance head regresses the expected critic score of its module's sampled orientations
at a contact (``models.ranking.expected_score``).  On the instances each checkpoint held out
in training, this prints, per checkpoint, the ROC AUC against the trials' outcomes of each
head, of its target, and of the critic at the executed action, plus how closely the head
follows its target (Pearson r).  A head with r near 1 is trained; if it still ranks badly,
its target does:

    python scripts/affordance_targets.py runs/paper-cpu/seed-0 --tasks opening,uncapping --out targets.jsonl
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer


def main(
    run: Path = typer.Argument(..., help="a seed's run folder (models/<model>-<task>/ and data/<task>/)"),
    tasks: str = typer.Option("unfolding,opening,uncapping,closing,capping", help="comma-separated tasks"),
    models: str = typer.Option(
        "base,m2a", help="comma-separated model names (base: Ours/DualAfford, m2a: M-Where2Act)"
    ),
    samples: int = typer.Option(32, help="orientations per contact for each target"),
    seed: int = typer.Option(1, help="seed of the point subsample and the sampled orientations"),
    threads: int = typer.Option(1, help="torch CPU threads"),
    out: Path | None = typer.Option(None, help="also append each JSON line to this file"),
) -> None:
    """One JSON line per checkpoint."""
    import torch

    from models import load_checkpoint, load_dataset
    from models.ranking import roc_auc, trial_scores
    from models.training import TrainConfig, held_out_split

    missing = [
        str(run / d / name)
        for task in tasks.split(",")
        for d, name in [("data", task), *(("models", f"{m}-{task}") for m in models.split(","))]
        if not (run / d / name).exists()
    ]
    if missing:
        raise typer.BadParameter(f"{run} is not a trained seed's run folder: missing {', '.join(missing)}")
    torch.set_num_threads(threads)
    fields = TrainConfig.__dataclass_fields__  # a meta.json may hold keys of another code version
    for task in tasks.split(","):
        data = load_dataset(run / "data" / task, task)
        for name in models.split(","):
            path = run / "models" / f"{name}-{task}"
            meta = json.loads((path / "meta.json").read_text())
            _, held_out = held_out_split(
                data, TrainConfig(**{k: v for k, v in meta["train_config"].items() if k in fields})
            )
            scores = trial_scores(load_checkpoint(path), held_out, seed, target_samples=samples)
            labels = held_out.success.numpy()
            row = {
                "run": str(run),
                "model": name,
                "task": task,
                "n_trials": len(labels),
                "n_successes": int(labels.sum()),
                **{f"{k}_auc": roc_auc(v, labels) for k, v in scores.items()},
                **{
                    f"affordance{g}_follows_target_r": float(
                        np.corrcoef(scores[f"affordance{g}"], scores[f"affordance{g}_target"])[0, 1]
                    )
                    for g in (1, 2)
                },
            }
            line = json.dumps(row)
            typer.echo(line)
            if out:
                with out.open("a") as f:
                    f.write(line + "\n")


if __name__ == "__main__":
    typer.run(main)
