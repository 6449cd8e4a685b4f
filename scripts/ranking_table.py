"""How well checkpoints rank the outcomes of an offline dataset: the AUC of C1, C2 and the
two affordance heads against ground-truth outcomes (``models.ranking``), and the spread of
C1's outputs (a constant C1 has AUC 0.5 and std 0).  Used to compare training recipes on
the same data, e.g. held-out instances of training categories (``--split train-test``):

    python scripts/ranking_table.py --checkpoint runs/x/models/base-uncapping --data data/uncapping/train-test
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer


def main(
    checkpoint: list[Path] = typer.Option(..., help="checkpoint folder(s) (`biadapt train --out`)"),
    data: list[Path] = typer.Option(..., help="offline dataset folder(s) to score (all their valid trials)"),
    seed: int = typer.Option(0, help="seed of the network's point subsample"),
    threads: int = typer.Option(2, help="torch CPU threads"),
) -> None:
    """One JSON line per checkpoint: the four AUCs, C1's mean and std, and the data size."""
    import torch

    from models import load_checkpoint, load_dataset
    from models.ranking import ranking_metrics, trial_scores

    torch.set_num_threads(threads)
    for path in checkpoint:
        model = load_checkpoint(path)
        dataset = load_dataset(list(data), model.task)
        c1 = trial_scores(model, dataset, seed)["c1"]
        row = {
            "checkpoint": str(path),
            "variant": model.cfg.variant,
            **ranking_metrics(model, dataset, seed),
            "c1_mean": float(np.mean(c1)),
            "c1_std": float(np.std(c1)),
            "n_trials": len(dataset),
            "n_successes": int(dataset.success.sum()),
        }
        print(json.dumps(row))


if __name__ == "__main__":
    typer.run(main)
