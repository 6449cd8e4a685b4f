"""The report's gallery: per task, stills of Ours' best and worst Table I objects with both hands
closed at their contacts, and links to the run's recorded episodes.

Best and worst are by Ours' successes per object (``report.per_instance``).  A still re-runs
one logged episode of that object (a success for the best, a failure for the worst, when it
has one) from its seed and actions up to the grasp, on this harness (``sim_harness.recording``:
the episode's camera and a side view, the aimed contact points crossed, the touching ones
dotted).  It needs the row's actions, which evaluation logs hold since episodes were made
replayable, and a renderer; without either the gallery says why.  Stills are kept under
``results/gallery/`` and not rendered again; videos are those of ``eval.record_every``
(``<run>/videos/<cell>/``).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from experiments.cells import table1_cell
from experiments.rows import OURS_ROW

MAX_LINKS = 8  # per cell; the rest are counted


def gallery_markdown(exp, out_dir: Path, instances: dict) -> str:
    """The gallery section of ``tables.md`` (empty when there is nothing to show)."""
    c = exp.config
    lines = []
    env = functools.cache(_harness_env)  # one for every still: a fresh one costs the renderer's start-up again
    for task in c.tasks:
        per_object = instances.get(task, {}).get(OURS_ROW.key)
        block = _strip(exp, task, per_object, out_dir, env) if per_object else []
        block += _video_links(exp, task, out_dir)
        if block:
            lines += [f"### {task}", ""] + block + [""]
    if not lines:
        return ""
    return "\n".join(
        [
            "",
            "## Gallery",
            "",
            "Ours' best and worst Table I objects with both hands closed at their contact points (a logged "
            "episode re-run to the grasp: the episode's camera, left; a side view, right; the aimed points "
            "crossed in each hand's colour, the touching ones dotted), and the recorded episodes.",
            "",
        ]
        + lines
    )


def _harness_env():
    from sim_harness.env import BimanualEnv, EnvConfig

    return BimanualEnv(EnvConfig(render=False))


def _strip(exp, task: str, per_object: dict[str, list[int]], out_dir: Path, env: Callable) -> list[str]:
    rate = {i: s / n for i, (s, n) in per_object.items()}
    best = max(per_object, key=lambda i: (rate[i], per_object[i][1]))
    worst = min(per_object, key=lambda i: (rate[i], -per_object[i][1]))
    rows = exp.cell_results(table1_cell(OURS_ROW.key, task, exp.config.adapt.budget), exp.config.eval.episodes)
    chosen = [("best", best, True)] + ([("worst", worst, False)] if worst != best else [])
    stills, labels = [], []
    for kind, instance, want in chosen:
        mine = [r for r in rows if r["instance_id"] == instance]
        row = next((r for r in mine if bool(r["success"]) == want), mine[0])
        if "p1" not in row:
            return [
                f"No stills: Ours' {task} episodes were logged without their actions (rerun the evaluation to log them)."
            ]
        successes, n = per_object[instance]
        try:
            stills.append(
                _still(
                    env,
                    out_dir,
                    task,
                    kind,
                    instance,
                    row,
                    f"{task} | {kind}: {instance}, {successes}/{n} | seed {row['seed']}",
                )
            )
        except Exception as err:  # noqa: BLE001  (no renderer, an object no longer loadable: the report is still written)
            return [f"No stills: {type(err).__name__}: {err}"]
        labels.append(f"{kind} {instance} ({successes}/{n} successes)")
    strip = out_dir / "gallery" / f"{task}.png"
    _save_png(np.concatenate(stills, axis=1), strip)
    return [f"![{task}: {', '.join(labels)}]({strip.relative_to(out_dir).as_posix()})"]


def _still(env: Callable, out_dir: Path, task: str, kind: str, instance: str, row: dict, caption: str) -> np.ndarray:
    """A still of ``row``'s grasp, rendered once (on ``env()``'s harness: reset per still) and kept."""
    from PIL import Image

    from sim_harness.assets.instances import file_safe

    path = out_dir / "gallery" / f"{task}-{kind}-{file_safe(instance)}-s{row['seed']}.png"
    if not path.exists():
        from sim_harness.primitive import actions_from_fields
        from sim_harness.recording import EpisodeRecorder

        harness = env()
        harness.reset(seed=row["seed"], options={"object": instance, "task": task})
        _save_png(EpisodeRecorder(harness, caption).grasp_still(actions_from_fields(row)), path)
    return np.asarray(Image.open(path).convert("RGB"))


def _save_png(image: np.ndarray, path: Path) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path, optimize=True)


def _video_links(exp, task: str, out_dir: Path) -> list[str]:
    """Links to the recorded episodes of the task's cells, in every run folder of ``exp``."""
    lines = []
    for run_dir in [exp.dir] + [run.dir for run in getattr(exp, "runs", [])]:
        for cell_dir in sorted((run_dir / "videos").glob(f"*.*.{task}.*")):
            videos = sorted(cell_dir.glob("*.mp4"))
            if not videos:
                continue
            links = [
                f"[{v.stem.removeprefix(task + '_')}]({Path(os.path.relpath(v, out_dir)).as_posix()})"
                for v in videos[:MAX_LINKS]
            ]
            more = f" and {len(videos) - MAX_LINKS} more" if len(videos) > MAX_LINKS else ""
            where = os.path.relpath(cell_dir, exp.dir)
            lines.append(f"- `{where}`: " + ", ".join(links) + more)
    return lines
