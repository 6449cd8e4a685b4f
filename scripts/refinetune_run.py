"""Prepares a run folder that redoes one finished seed's adaptation with another recipe or
exploration rule, and reuses everything they cannot change.

Every interaction of an adaptation loop is chosen and executed with the base model
(``experiments/adaptation.py``), so a recipe (``adapt``'s steps, lr, regulariser, reg_weight,
invalid_negatives, push_weight, rehearsal_weight) changes only the fine-tuned versions and
the episodes they answer, and an exploration rule (exploration, temperature, epsilon, top_k,
greedy_after, feasible_only) changes the loops too.  This copies from the source seed: the trained models
(with a rehearsal sample added from the seed's own training data when the recipe rehearses),
the supporting sets, the loops' interactions (not their bundles) unless the exploration rule
differs, the episodes of every cell no adapted version answers (scripted rows, base networks,
and the sources-only ablation when the loops are reused) and the done-markers of the stages
before adaptation.  Then

    biadapt experiment --config DST/config.json --run-dir DST

runs the loops the rule changed, refits every adapted version and evaluates the cells they
answer.  The variant config may differ from the source's only in the recipe, the exploration
rule, ``name`` and the cells it asks (``table1``, ``table2``, ``budgets``: fewer cells cost less):

    python scripts/refinetune_run.py configs/paper-cpu-rehearsal.json runs/paper-cpu-h4/seed-0 \\
        runs/paper-cpu-h4-rehearsal/seed-0
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import typer

from experiments.cells import adapted_model, planned_cells
from experiments.config import ExperimentConfig, load_config
from experiments.replicates import seed_config

RECIPE_KEYS = ("steps", "lr", "regulariser", "reg_weight", "invalid_negatives", "push_weight", "rehearsal_weight")
EXPLORATION_KEYS = ("exploration", "temperature", "epsilon", "top_k", "greedy_after", "feasible_only")
CELL_KEYS = ("table1", "table2", "budgets")  # which cells a config asks; any subset may be redone
REUSED_STAGES = ("assets", "collect", "train", "supporting-set")  # done in the source; a variant changes none


def comparable(config: ExperimentConfig) -> dict:
    """The config without what a variant may change."""
    adapt = {k: v for k, v in dataclasses.asdict(config.adapt).items() if k not in RECIPE_KEYS + EXPLORATION_KEYS}
    return json.loads(json.dumps({**config.to_json(), "name": None, **dict.fromkeys(CELL_KEYS), "adapt": adapt}))


def exploration(config: ExperimentConfig) -> dict:
    """The rule that chooses each loop's executed actions (a change runs the loops again)."""
    return {k: getattr(config.adapt, k) for k in EXPLORATION_KEYS}


def reusable(model: str, loops_reused: bool) -> bool:
    """Whether a cell's model is the same in the variant: not adapted, or sources only (0 steps)
    on the same loops."""
    adapted = adapted_model(model)
    return adapted is None or (loops_reused and adapted[1] == "sources")


def main(
    variant: Path = typer.Argument(
        ..., help="the variant's experiment config (seeds allowed: the source's seed is used)"
    ),
    source: Path = typer.Argument(..., help="a seed's run folder whose adaptation loops are finished"),
    out: Path = typer.Argument(..., help="the run folder to prepare (must not exist)"),
) -> None:
    """Writes OUT from SOURCE for VARIANT (another recipe, exploration rule or fewer cells), then prints
    the command that finishes it."""
    from models.rehearsal import add_rehearsal_sample

    if out.exists():
        raise typer.BadParameter(f"{out} exists; resume it with biadapt experiment, or remove it", param_hint="OUT")
    if not (source / "stages" / "adapt.done").exists():
        raise typer.BadParameter(f"{source}'s adaptation loops have not finished (no stages/adapt.done)")
    stored = load_config(source / "config.json")
    config = seed_config(load_config(variant), stored.seed)
    mine, theirs = comparable(config), comparable(stored)
    if mine != theirs:
        differ = sorted(k for k, v in mine.items() if theirs[k] != v)
        raise typer.BadParameter(
            f"{variant} differs from {source}'s config in more than the recipe, exploration and cells: {differ}"
        )
    loops_reused = exploration(config) == exploration(stored)

    out.mkdir(parents=True)
    (out / "config.json").write_text(json.dumps(config.to_json(), indent=2))
    shutil.copy2(source / "harness.json", out / "harness.json")
    (out / "stages").mkdir()
    for stage in REUSED_STAGES:
        shutil.copy2(source / "stages" / f"{stage}.done", out / "stages" / f"{stage}.done")
    for folder in ("models", "support"):
        shutil.copytree(source / folder, out / folder)
    loops = sorted((source / "adapt").glob("*/*/interactions.jsonl")) if loops_reused else []
    for loop in loops:
        target = out / loop.parent.relative_to(source)
        target.mkdir(parents=True)
        shutil.copy2(loop, target / loop.name)
        for part in ("points", "sources"):
            if (loop.parent / part).is_dir():
                shutil.copytree(loop.parent / part, target / part)
    (out / "episodes").mkdir()
    reused = [cell for cell in planned_cells(config) if reusable(cell.model, loops_reused)]
    for cell in reused:
        episodes = source / "episodes" / f"{cell.key}.jsonl"
        if episodes.exists():
            shutil.copy2(episodes, out / "episodes" / episodes.name)
    if config.adapt.rehearsal_weight > 0:
        for task in config.tasks:
            sample = add_rehearsal_sample(out / "models" / f"base-{task}", [source / "data" / task])
            typer.echo(
                f"base-{task}: rehearsal sample of {len(sample)} trials on {sample.clouds.shape[0]} observations"
            )
    to_run = len(planned_cells(config)) - len(reused)
    how = "recorded loops reused" if loops_reused else "loops to run again (another exploration rule)"
    typer.echo(f"{out}: {len(reused)} cells reused, {to_run} to evaluate, {how}; finish it with")
    typer.echo(f"  biadapt experiment --config {out / 'config.json'} --run-dir {out}")


if __name__ == "__main__":
    typer.run(main)
