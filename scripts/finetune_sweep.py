"""Sweep the few-shot fine-tuning recipe on a finished run's base models, and score each
recipe on validation: the critics' AUC on held-out trials and success on held-out episodes.

Validation is held apart from the reported tables: it uses the novel-seen instances (those
the loop interacts with) with other seeds, never the novel-unseen test instances.  Per
(task, novel category), two loops are recorded once with the base model and the exploration
of --config (default: the run's own): ``train`` (the run's seed: what /adapt fine-tunes on)
and ``validation`` (--val-seed: its trials are the held-out AUC's).  Each recipe then
fine-tunes the base on the train loop through a local server and /adapt, which writes the
critics' AUC on both loops, before and after, into the version's meta; --episodes
validation episodes (novel-seen, episode seed --val-seed) give its success rate.

    python scripts/finetune_sweep.py --run-dir runs/demo --config configs/demo.json --out results/finetune_sweep/demo \\
        --recipe steps=100,lr=1e-4 --recipe steps=1000,lr=1e-3,regulariser=l2 --episodes 20
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import typer

from biadapt.stats import rate_summary
from experiments.config import load_config, load_run_config

RECIPE_KEYS = ("steps", "lr", "regulariser", "reg_weight", "invalid_negatives", "push_weight")


def parse_recipe(text: str, base) -> dict:
    """``key=value,...`` over RECIPE_KEYS, on top of the adapt config ``base``."""
    recipe = {k: getattr(base, k) for k in RECIPE_KEYS}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        if key not in RECIPE_KEYS:
            raise typer.BadParameter(
                f"unknown key {key!r} in {text!r}; known: {', '.join(RECIPE_KEYS)}", param_hint="--recipe"
            )
        kind = type(recipe[key])
        try:
            recipe[key] = value.lower() in ("1", "true", "yes") if kind is bool else kind(value)
        except ValueError:
            raise typer.BadParameter(f"{key}={value!r} is not a {kind.__name__}", param_hint="--recipe") from None
    return recipe


def recipe_label(recipe: dict) -> str:
    return ",".join(f"{k}={recipe[k]}" for k in RECIPE_KEYS)


def main(
    run_dir: Path = typer.Option(
        ..., help="A run folder of `biadapt experiment` with base models and supporting sets."
    ),
    out: Path = typer.Option(..., help="Folder for the loops, sweep.json and sweep.md."),
    recipe: list[str] = typer.Option(
        ...,
        help="A recipe as key=value,... over steps, lr, regulariser, reg_weight, "
        "invalid_negatives, push_weight (the rest from the config); repeat for more.",
    ),
    config: Path = typer.Option(
        None, help="Experiment config whose adapt section explores and fills the recipes (default: the run's)."
    ),
    tasks: str = typer.Option(None, help="Comma-separated tasks of the run (default: all of them)."),
    episodes: int = typer.Option(20, min=0, help="Validation episodes per (task, category, recipe); 0: AUC only."),
    val_seed: int = typer.Option(1, help="Seed of the validation loop and episodes (the tables use the run's seed)."),
) -> None:
    from client import BiAdaptClient
    from experiments.adaptation import (
        InteractionLog,
        adapted_on,
        category_episodes,
        evaluate_version,
        exploration_summary,
        explore,
    )
    from experiments.cells import novel_categories
    from sim_harness.env import BimanualEnv
    from sim_harness.methods import OURS
    from sim_harness.progress import progress_bar
    from sim_harness.serving import local_server

    try:
        run_config, task_list = load_run_config(run_dir, tasks)
        adapt = (load_config(config) if config else run_config).adapt
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--run-dir / --config / --tasks") from None
    recipes = [parse_recipe(r, adapt) for r in recipe]
    pairs = [(t, c) for t in task_list for c in novel_categories(t)]
    rows, loops = [], {}
    env = BimanualEnv()

    def write() -> None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.json").write_text(
            json.dumps(
                {
                    "run_dir": str(run_dir),
                    "config": str(config or run_dir / "config.json"),
                    "adapt": dataclasses.asdict(adapt),
                    "episodes": episodes,
                    "val_seed": val_seed,
                    "loops": loops,
                    "rows": rows,
                },
                indent=1,
            )
        )
        (out / "sweep.md").write_text(markdown(rows, loops, adapt, episodes, val_seed))

    with (
        local_server(
            [run_dir / "models" / f"base-{t}" for t in task_list],
            run_dir / "support",
            torch_threads=run_config.train.threads,
        ) as (url, token),
        BiAdaptClient(url, token=token, timeout=600.0) as client,
    ):
        base_names = client.checkpoints().active  # task -> its imported base version
        with progress_bar("sweep", total=len(pairs) * (len(recipes) + 3)) as update:
            for task, category in pairs:
                logs = {}
                for split, seed in (("train", adapt.seed), ("validation", val_seed)):
                    logs[split] = InteractionLog(out / "loops" / task / category / split)
                    loop_rows = explore(
                        client,
                        env,
                        task,
                        "mapped",
                        dataclasses.replace(adapt, seed=seed),
                        logs[split],
                        category,
                        version=base_names[task],
                    )
                    loops[f"{task}/{category}/{split}"] = exploration_summary(loop_rows)
                    update(len(rows) + 1, f"{task}/{category} {split} loop")
                records, held_out = logs["train"].records(adapt.budget), logs["validation"].records(adapt.budget)
                plan = category_episodes(task, "novel-seen", category, episodes, val_seed) if episodes else []
                for i, r in enumerate([None] + recipes):
                    version, meta = base_names[task], {}
                    if r is not None:
                        version = f"sweep-{task}-{adapted_on(task, category)}-{i}"
                        extra = {k: r[k] for k in ("regulariser", "reg_weight", "invalid_negatives", "push_weight")}
                        job = client.adapt(
                            adapted_on(task, category),
                            task,
                            records,
                            steps=r["steps"],
                            lr=r["lr"],
                            seed=adapt.seed,
                            name=version,
                            activate=False,
                            recipe=extra,
                            validation=held_out,
                            base=base_names[task],
                        )
                        client.wait_adapt(job.job_id, timeout=3600)
                        meta = client.checkpoint(version).checkpoint.meta
                    results = evaluate_version(url, env, version, OURS.name, plan) if plan else []
                    summary = rate_summary(sum(bool(x["success"]) for x in results), len(results))
                    rows.append(
                        {
                            "task": task,
                            "category": category,
                            "recipe": r,
                            "critics": meta.get("critics"),
                            "rate": 100 * summary["success_rate"],
                            "ci95": [100 * x for x in summary["ci95"]],
                            "n": len(results),
                            "successes": [bool(x["success"]) for x in results],
                        }
                    )
                    update(len(rows) + 2, f"{task}/{category} {'base' if r is None else recipe_label(r)}")
                    write()  # after every row, so an interrupted sweep keeps what it measured
    print((out / "sweep.md").read_text())


def _auc(critics: dict | None, key: str, metric: str) -> str:
    value = (critics or {}).get(key, {}).get(metric)
    return "-" if value is None else f"{value:.2f}"


def markdown(rows: list[dict], loops: dict, adapt, episodes: int, val_seed: int) -> str:
    lines = [
        f"# Fine-tuning sweep (budget {adapt.budget}; validation: novel-seen instances, seed {val_seed})",
        "",
        "Loops (base model, the config's exploration): " + "; ".join(f"{k}: {v}" for k, v in loops.items()),
        "",
        "AUC of C1 / C2 / C1*C2 on the train loop's own trials and on the validation loop's, before -> after "
        f"fine-tuning; success % on {episodes} validation episodes [Wilson 95%].",
        "",
        "| task | category | recipe | train loop AUC c1 / c2 / score | validation loop AUC c1 / c2 / score | success % (n) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        c = r["critics"]
        cells = []
        for split in ("interactions", "validation"):
            cells.append(
                " / ".join(
                    f"{_auc(c, f'{split}_before', m)} -> {_auc(c, f'{split}_after', m)}"
                    for m in ("c1_auc", "c2_auc", "score_auc")
                )
                if c
                else "-"
            )
        rate = f"{r['rate']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}] ({r['n']})" if r["n"] else "-"
        lines.append(
            f"| {r['task']} | {r['category']} | {'base' if r['recipe'] is None else recipe_label(r['recipe'])} | "
            f"{cells[0]} | {cells[1]} | {rate} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    typer.run(main)
