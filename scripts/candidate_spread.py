"""How many distinct candidates /map gives, on the observations an adaptation loop sees.

For the first --observations resets of the loop of each (task, novel category), it maps the
run's supporting set (or --support) onto the observation twice: with the retrieval rule of
old (one pair for each of the k most similar sources, which tie within an image) and with
the distinct rule of `map_contacts` (one pair per image, suppression, perturbations), and
reports for each the number of candidates, the distinct source images they come from, and
the median and smallest pairwise distance (the larger of the two contacts' distances).

    python scripts/candidate_spread.py --run-dir runs/demo --out results/candidates/demo.json
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from experiments.config import load_run_config


def main(
    run_dir: Path = typer.Option(..., help="A run folder of `biadapt experiment` with its supporting sets built."),
    out: Path = typer.Option(
        None, help="JSON file for the per-observation rows and the medians (default: print only)."
    ),
    tasks: str = typer.Option(None, help="Comma-separated tasks of the run (default: all of them)."),
    support: Path = typer.Option(None, help="Folder of per-task supporting sets (default: the run's support/)."),
    observations: int = typer.Option(6, min=1, help="Loop resets per (task, category)."),
    k: int = typer.Option(8, min=1, help="Candidates asked for (distinct mapped pairs for the new rule)."),
    perturbations: int = typer.Option(0, min=0, help="Local perturbations per mapped pair (new rule)."),
    nms_radius: float = typer.Option(0.03, min=0.0, help="Suppression radius in metres (new rule)."),
) -> None:
    from experiments.adaptation import plan_interactions
    from experiments.cells import novel_categories
    from models.correspondence import SupportingSet, candidate_spread, get_backbone, map_contacts
    from models.correspondence.mapping import CandidatePair, match_sources, pixel_to_point
    from sim_harness.env import BimanualEnv

    try:
        _, task_list = load_run_config(run_dir, tasks)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--run-dir / --tasks") from None
    backbone, env, rows = get_backbone("geometric"), BimanualEnv(), []
    for task in task_list:
        ss = SupportingSet.load((support or run_dir / "support") / task)
        feats = ss.features(backbone)
        for category in novel_categories(task):
            for episode in plan_interactions(task, observations, category=category):
                obs, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})
                old = []
                for m in match_sources(backbone, obs, feats, k):
                    (p1, i1), (p2, i2) = pixel_to_point(obs, m.uv[0]), pixel_to_point(obs, m.uv[1])
                    old.append(
                        CandidatePair(
                            m.uv[0],
                            m.uv[1],
                            p1,
                            p2,
                            i1,
                            i2,
                            *map(float, m.scores),
                            ss.sources[m.source_index].source_id,
                            m.global_similarity,
                            backbone.label,
                        )
                    )
                new = map_contacts(
                    backbone, obs, ss, task, k=k, nms_radius=nms_radius, perturbations=perturbations, seed=episode.seed
                )
                images = {s.source_id: s.obs_key for s in ss.sources}
                for rule, pairs in (("top-k sources", old), ("distinct", new)):
                    rows.append(
                        {
                            "task": task,
                            "category": category,
                            "instance_id": episode.instance_id,
                            "seed": episode.seed,
                            "rule": rule,
                            **candidate_spread(pairs),
                            "n_images": len({images[p.source_id] for p in pairs}),
                        }
                    )
    summary = {}
    for rule in ("top-k sources", "distinct"):
        values = {
            key: [r[key] for r in rows if r["rule"] == rule and r[key] is not None]
            for key in ("n_candidates", "n_images", "median_distance_m")
        }
        summary[rule] = {
            key: [min(v), float(np.median(v)), max(v)] if v else None  # None: never two candidates to measure
            for key, v in values.items()
        }
    result = {
        "run_dir": str(run_dir),
        "support": str(support or run_dir / "support"),
        "sources": {t: len(SupportingSet.load((support or run_dir / "support") / t)) for t in task_list},
        "observations": observations,
        "k": k,
        "perturbations": perturbations,
        "nms_radius": nms_radius,
        "summary (min, median, max over observations)": summary,
        "rows": rows,
    }
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    typer.run(main)
