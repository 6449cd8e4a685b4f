"""The heuristic on every task, a table, and pictures (the second half of ``make demo``).

Writes ``table.md`` (success rate, trials, 95% interval per task), ``results.json`` (every
episode), ``config.json``, ``success.png`` (bar chart with intervals) and ``grasps.png``
(both hands closed at their contact points, one panel per task).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from biadapt.tasks import TASK_NAMES
from sim_harness.progress import progress_bar, stderr

SPLIT = "train-test"


def run_demo(out: Path, episodes: int = 20, workers: int = 2, seed: int = 0) -> dict:
    from sim_harness.evaluate import PolicySpec, evaluate

    out.mkdir(parents=True, exist_ok=True)
    config = {"policy": "heuristic", "split": SPLIT, "episodes": episodes, "seed": seed, "tasks": list(TASK_NAMES)}
    (out / "config.json").write_text(json.dumps(config, indent=2))
    results = {}
    for task in TASK_NAMES:
        with progress_bar(f"heuristic {task}", total=episodes) as update:
            results[task] = evaluate(PolicySpec("heuristic"), task, SPLIT, episodes, workers=workers, seed=seed,
                                     progress=lambda d, t: update(d))
    (out / "results.json").write_text(json.dumps(results, indent=1))
    table = markdown_table(results)
    (out / "table.md").write_text(table)
    plot_success(results, out / "success.png")
    grasp_pictures(out / "grasps.png", seed)
    stderr.print(table)
    stderr.print(f"wrote {out}/table.md, results.json, success.png, grasps.png")
    return results


def markdown_table(results: dict) -> str:
    lines = [f"Heuristic on held-out instances of training categories ({SPLIT})", "",
             "| task | success % | successes / trials | 95% CI | valid |", "|---|---|---|---|---|"]
    for task, r in results.items():
        lo, hi = r["ci95"]
        lines.append(f"| {task} | {100 * r['success_rate']:.1f} | {r['successes']} / {r['episodes']} | "
                     f"{100 * lo:.1f}-{100 * hi:.1f} | {r['valid']} |")
    return "\n".join(lines) + "\n"


def plot_success(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(results)
    rates = np.array([100 * results[t]["success_rate"] for t in tasks])
    lo = np.array([100 * results[t]["ci95"][0] for t in tasks])
    hi = np.array([100 * results[t]["ci95"][1] for t in tasks])
    fig, ax = plt.subplots(figsize=(6, 3.2))
    errors = np.clip([rates - lo, hi - rates], 0, None)  # float round-off at 0% and 100%
    ax.bar(tasks, rates, yerr=errors, capsize=4, color="#4c72b0")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"Heuristic, {SPLIT}, n={results[tasks[0]]['episodes']} per task (95% CI)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def grasp_pictures(path: Path, seed: int = 0) -> None:
    """One panel per task: the first episode's object with both hands closed on it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim_harness.env import BimanualEnv
    from sim_harness.evaluate import plan_episodes
    from sim_harness.oracle import oracle_actions

    env = BimanualEnv()
    fig, axes = plt.subplots(1, len(TASK_NAMES), figsize=(3.2 * len(TASK_NAMES), 3.8))
    for ax, task in zip(axes, TASK_NAMES):
        episode = plan_episodes(task, SPLIT, 1, seed)[0]
        env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
        ax.imshow(env.grasp_picture(oracle_actions(env)))
        ax.set_title(f"{task}\n{episode.instance_id}", fontsize=9)
        ax.axis("off")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
