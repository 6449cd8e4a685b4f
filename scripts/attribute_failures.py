"""Where do Ours' failures on a novel category come from: the mapped contacts or the
orientations the networks give them?  Four action pairs run on the same seeded episodes:

- ours: mapped contacts (/map), oriented and ranked by /propose (the base model: Ours w/o FA);
- oracle grasps: ground-truth grasp points and orientations (the simulator's, not observable);
- mapped contacts + ground-truth orientations: the chosen pair of `ours`, turned like the oracle's;
- ground-truth contacts + network orientations: /propose on the oracle's two points.

If swapping in ground-truth contacts recovers the oracle's rate, correspondence is the
bottleneck; if swapping in ground-truth orientations does, the networks are.

    python scripts/attribute_failures.py --run-dir runs/paper-cpu/seed-0 --episodes 20 --out results/paper-cpu-yardstick/seed-0/attribution
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import typer

from biadapt.stats import rate_summary
from experiments.config import load_run_config

PAIRS = ("ours", "oracle grasps", "mapped contacts + GT orientations", "GT contacts + network orientations")


def main(
    run_dir: Path = typer.Option(
        ..., help="A run folder of `biadapt experiment` (its base models and supporting sets)."
    ),
    out: Path = typer.Option(..., help="Folder for attribution.json and attribution.md."),
    tasks: str = typer.Option(None, help="Comma-separated tasks of the run (default: all of them)."),
    split: str = typer.Option("novel-unseen", help="novel-seen | novel-unseen"),
    episodes: int = typer.Option(30, min=1, help="Episodes per (task, novel category)."),
    seed: int = typer.Option(0, help="Episode seed (0: the first episodes of the experiment's own list)."),
) -> None:
    from client import BiAdaptClient
    from experiments.adaptation import category_episodes
    from experiments.cells import novel_categories
    from sim_harness.env import BimanualEnv
    from sim_harness.oracle import oracle_actions
    from sim_harness.primitive import GripperAction
    from sim_harness.progress import progress_bar
    from sim_harness.serving import local_server

    try:
        config, task_list = load_run_config(run_dir, tasks)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--run-dir / --tasks") from None
    if split not in ("novel-seen", "novel-unseen"):
        raise typer.BadParameter("expected novel-seen or novel-unseen", param_hint="--split")
    work = [(t, c) for t in task_list for c in novel_categories(t)]
    env = BimanualEnv()
    rows = []
    with progress_bar("attribution", total=len(work) * episodes) as update:
        for task in task_list:  # one server per task: its base model is the active version
            with (
                local_server(
                    [run_dir / "models" / f"base-{task}"], run_dir / "support", torch_threads=config.train.threads
                ) as (url, token),
                BiAdaptClient(url, token=token, timeout=300.0) as client,
            ):
                for category, episode in (
                    (c, e) for c in novel_categories(task) for e in category_episodes(task, split, c, episodes, seed)
                ):
                    options = {"object": episode.instance_id, "task": task}
                    observation = env.reset(seed=episode.seed, options=options)[0].robot_view()
                    gt1, gt2 = oracle_actions(env)
                    mapped = client.map_observation(
                        observation, task, k=config.adapt.k_candidates, seed=episode.seed
                    ).candidates()
                    best = client.propose(
                        observation.points, task, mapped, n_samples=config.adapt.n_samples, top_k=1, seed=episode.seed
                    ).actions[0]
                    on_gt = client.propose(
                        observation.points,
                        task,
                        np.array([[gt1.point, gt2.point]]),
                        n_samples=config.adapt.n_samples,
                        top_k=1,
                        seed=episode.seed,
                    ).actions[0]
                    actions = {
                        PAIRS[0]: (GripperAction(best.p1, best.R1), GripperAction(best.p2, best.R2)),
                        PAIRS[1]: (gt1, gt2),
                        PAIRS[2]: (GripperAction(best.p1, gt1.rotation), GripperAction(best.p2, gt2.rotation)),
                        PAIRS[3]: (GripperAction(on_gt.p1, on_gt.R1), GripperAction(on_gt.p2, on_gt.R2)),
                    }
                    row = {
                        "task": task,
                        "category": category,
                        "index": episode.index,
                        "instance_id": episode.instance_id,
                        "contact_error_m": [
                            float(np.linalg.norm(best.p1 - gt1.point)),
                            float(np.linalg.norm(best.p2 - gt2.point)),
                        ],
                    }
                    for name, pair in actions.items():
                        env.reset(seed=episode.seed, options=options)
                        _, _, _, _, info = env.step(pair)
                        row[name] = {"success": bool(info["success"]), "invalid_reason": info["invalid_reason"]}
                    rows.append(row)
                    update(len(rows), f"{task}/{category}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "attribution.json").write_text(
        json.dumps({"run_dir": str(run_dir), "split": split, "seed": seed, "rows": rows}, indent=1)
    )
    lines = [
        f"# Failure attribution on {split} instances ({episodes} episodes per category, same episodes in every column)",
        "",
        "Success % [Wilson 95% CI]; median distance of Ours' chosen contacts to the ground-truth grasp points (hand 1 / hand 2); "
        "most frequent invalid reasons.",
        "",
        "| task | category | contact error (m) | " + " | ".join(PAIRS) + " |",
        "|---|---|---|" + "---|" * len(PAIRS),
    ]
    for task, category in work:
        mine = [r for r in rows if r["task"] == task and r["category"] == category]
        errors = np.median(np.array([r["contact_error_m"] for r in mine]), axis=0)
        cells = []
        for name in PAIRS:
            s = rate_summary(sum(r[name]["success"] for r in mine), len(mine))
            reasons = Counter(r[name]["invalid_reason"] for r in mine if r[name]["invalid_reason"]).most_common(2)
            why = ", ".join(f"{k} {v}" for k, v in reasons)
            cells.append(
                f"{100 * s['success_rate']:.0f} [{100 * s['ci95'][0]:.0f}, {100 * s['ci95'][1]:.0f}]"
                + (f" ({why})" if why else "")
            )
        lines.append(f"| {task} | {category} | {errors[0]:.3f} / {errors[1]:.3f} | " + " | ".join(cells) + " |")
    (out / "attribution.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    typer.run(main)
