"""Sweep the fine-tuning recipe (steps x lr) of the few-shot adaptation on a finished
experiment's interaction logs, and score each recipe on validation episodes.

Validation is held apart from the reported tables: episodes of the novel-seen instances
(those the loop interacted with) drawn with another episode seed (--val-seed, default 1),
never the novel-unseen test instances.  Each recipe fine-tunes the run's base checkpoint
on the same first --budget records of the run's loop, through a local server and /adapt.

    python scripts/finetune_sweep.py --run-dir runs/paper-cpu --contacts mapped \\
        --steps 100,300,1000 --lr 1e-4,1e-3 --episodes 40 --out results/finetune_sweep
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from biadapt.stats import rate_summary
from sim_harness.experiment import load_run_config


def main(
    run_dir: Path = typer.Option(..., help="A run folder of `biadapt experiment` whose adapt stage is done."),
    out: Path = typer.Option(..., help="Folder for sweep.json and sweep.md."),
    tasks: str = typer.Option(None, help="Comma-separated tasks of the run (default: all of them)."),
    contacts: str = typer.Option("mapped", help="mapped (Ours) | affordance (Ours w/o AT)."),
    steps: str = typer.Option("100,300,1000", help="Comma-separated fine-tuning step counts."),
    lr: str = typer.Option("1e-4,1e-3", help="Comma-separated learning rates."),
    budget: int = typer.Option(50, min=1, help="Records of the loop to fine-tune on."),
    episodes: int = typer.Option(40, min=1, help="Validation episodes per (task, category, recipe)."),
    val_seed: int = typer.Option(1, help="Episode seed of validation (the tables use the run's seed, 0)."),
) -> None:
    from client import BiAdaptClient
    from sim_harness.adaptation import CONTACT_SOURCES, InteractionLog, adapted_on, category_episodes, evaluate_version
    from sim_harness.env import BimanualEnv
    from sim_harness.progress import progress_bar
    from sim_harness.serving import local_server

    try:
        config, task_list = load_run_config(run_dir, tasks)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--run-dir / --tasks") from None
    if contacts not in CONTACT_SOURCES:
        raise typer.BadParameter(f"expected one of {', '.join(CONTACT_SOURCES)}", param_hint="--contacts")
    policy = "ours" if contacts == "mapped" else "dualafford"
    try:
        recipes = [(int(s), float(r)) for s in steps.split(",") for r in lr.split(",")]
    except ValueError as err:
        raise typer.BadParameter(f"comma-separated numbers expected ({err})", param_hint="--steps / --lr") from None
    rows = []
    env = BimanualEnv()
    with local_server([run_dir / "models" / f"base-{t}" for t in task_list], run_dir / "support",
                      torch_threads=config.train.threads) as (url, token), BiAdaptClient(url, token=token, timeout=300.0) as client:
        base_names = client.checkpoints().active  # task -> its imported base version
        with progress_bar("sweep", total=len(task_list) * (len(recipes) + 1)) as update:
            for task in task_list:
                category = adapted_on(task)
                records = InteractionLog(run_dir / "adapt" / contacts / task).records(budget)
                plan = category_episodes(task, "novel-seen", None, episodes, val_seed)
                candidates = [("base", None, None)] + [(f"sweep-{task}-s{s}-lr{r:g}", s, r) for s, r in recipes]
                for name, n_steps, rate in candidates:
                    version = base_names[task]
                    if n_steps is not None:
                        client.activate(base_names[task])
                        job = client.adapt(category, task, records, steps=n_steps, lr=rate, seed=config.adapt.seed, name=name,
                                           activate=False)
                        client.wait_adapt(job.job_id, timeout=1800)
                        version = name
                    results = evaluate_version(url, client, env, version, policy, plan)
                    summary = rate_summary(sum(r["success"] for r in results), len(results))
                    rows.append({"task": task, "category": category, "steps": n_steps, "lr": rate,
                                 "rate": 100 * summary["success_rate"], "ci95": [100 * x for x in summary["ci95"]], "n": len(results),
                                 "successes": [bool(r["success"]) for r in results]})
                    update(len(rows), f"{task}/{category} {name}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps({"run_dir": str(run_dir), "contacts": contacts, "budget": budget,
                                                "episodes": episodes, "val_seed": val_seed, "rows": rows}, indent=1))
    lines = [f"# Fine-tuning sweep ({contacts} contacts, budget {budget}, validation: novel-seen, episode seed {val_seed})", "",
             "| task | novel categories | steps | lr | success % [95% CI] (n) |", "|---|---|---|---|---|"]
    lines += [f"| {r['task']} | {r['category']} | {r['steps'] or 'base'} | {r['lr'] or '-'} | "
              f"{r['rate']:.1f} [{r['ci95'][0]:.1f}, {r['ci95'][1]:.1f}] ({r['n']}) |" for r in rows]
    (out / "sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    typer.run(main)
