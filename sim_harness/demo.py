"""A scripted policy (the heuristic, or the oracle) on every task, a table, and pictures
(the second half of ``make demo``).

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


def run_demo(out: Path, episodes: int = 20, workers: int = 2, seed: int = 0, policy: str = "heuristic") -> dict:
    from sim_harness.evaluate import PolicySpec, evaluate
    from sim_harness.methods import SCRIPTED_POLICIES

    if policy not in SCRIPTED_POLICIES:
        raise ValueError(f"policy must be one of {', '.join(SCRIPTED_POLICIES)}, got {policy!r}")
    out.mkdir(parents=True, exist_ok=True)
    config = {"policy": policy, "split": SPLIT, "episodes": episodes, "seed": seed, "tasks": list(TASK_NAMES)}
    (out / "config.json").write_text(json.dumps(config, indent=2))
    results = {}
    for task in TASK_NAMES:
        with progress_bar(f"{policy} {task}", total=episodes) as update:
            results[task] = evaluate(
                PolicySpec(policy), task, SPLIT, episodes, workers=workers, seed=seed, progress=lambda d, t: update(d)
            )
    (out / "results.json").write_text(json.dumps(results, indent=1))
    table = markdown_table(results, policy)
    (out / "table.md").write_text(table)
    plot_success(results, out / "success.png", policy)
    grasp_pictures(out / "grasps.png", seed, policy)
    stderr.print(table)
    stderr.print(f"wrote {out}/table.md, results.json, success.png, grasps.png")
    return results


def markdown_table(results: dict, policy: str = "heuristic") -> str:
    lines = [
        f"{policy.capitalize()} on held-out instances of training categories ({SPLIT})",
        "",
        "| task | success % | successes / trials | 95% CI | valid |",
        "|---|---|---|---|---|",
    ]
    for task, r in results.items():
        lo, hi = r["ci95"]
        lines.append(
            f"| {task} | {100 * r['success_rate']:.1f} | {r['successes']} / {r['episodes']} | "
            f"{100 * lo:.1f}-{100 * hi:.1f} | {r['valid']} |"
        )
    return "\n".join(lines) + "\n"


def plot_success(results: dict, path: Path, policy: str = "heuristic") -> None:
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
    ax.set_title(f"{policy.capitalize()}, {SPLIT}, n={results[tasks[0]]['episodes']} per task (95% CI)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def grasp_pictures(path: Path, seed: int = 0, policy: str = "heuristic") -> None:
    """One panel per task: the first episode's object with both hands closed on it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim_harness.env import BimanualEnv
    from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes

    env = BimanualEnv()
    actor = build_policy(PolicySpec(policy))
    fig, axes = plt.subplots(1, len(TASK_NAMES), figsize=(3.2 * len(TASK_NAMES), 3.8))
    for ax, task in zip(axes, TASK_NAMES, strict=True):
        episode = plan_episodes(task, SPLIT, 1, seed)[0]
        observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
        ax.imshow(env.grasp_picture(actor.act(env, observation, episode)))
        ax.set_title(f"{task}\n{episode.instance_id}", fontsize=9)
        ax.axis("off")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
