"""Copies what a finished experiment seed measured into a folder that can be committed:
its report (``results/``), every episode, each adaptation loop's interactions (both as
``*.jsonl.gz``, which their readers open as they open a live run's ``*.jsonl``:
``sim_harness.jsonl``), the stage times (``timings.json``: seconds over all attempts;
``stages.json``: each stage's done-marker, cut attempts included), and ``checkpoints.json`` (each base checkpoint's
held-out AUCs and each adapted version's critics on its loop's interactions, before and
after).  The weights, images and bundles stay in the run folder (hundreds of MB):

    python scripts/export_run.py runs/paper-cpu/seed-0 results/paper-cpu-yardstick/seed-0
"""

from __future__ import annotations

import json
import shutil
import tarfile
from pathlib import Path

import typer

from biadapt.checkpoint_layout import META_FILE
from sim_harness.jsonl import compress_json_lines


def checkpoint_records(run: Path) -> dict[str, dict]:
    """``meta.json`` of every trained model and adapted bundle, trimmed to what says how it ranks."""
    records = {}
    for meta in sorted((run / "models").glob(f"*/{META_FILE}")):
        m = json.loads(meta.read_text())
        records[meta.parent.name] = {
            "metrics": {k: v for k, v in m.get("metrics", {}).items() if "/" not in k},
            **{k: m[k] for k in ("validation", "code_version") if k in m},
        }
    for bundle in sorted((run / "adapt").glob("*/*/bundles/*.tar")):
        with tarfile.open(bundle) as tar:
            m = json.loads(tar.extractfile(META_FILE).read())
        records[bundle.stem] = {k: v for k, v in m.items() if k != "config"}  # the config is the run's
    return records


def main(
    run: Path = typer.Argument(..., help="a finished seed's run folder (runs/<config>/seed-<s>)"),
    out: Path = typer.Argument(..., help="the folder to write (replaced if it exists)"),
) -> None:
    """Writes OUT from RUN; refuses a seed whose evaluation has not finished."""
    if not (run / "stages" / "evaluate.done").exists():
        raise typer.BadParameter(f"{run} has not finished evaluating ({run / 'stages' / 'evaluate.done'} is missing)")
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(run / "results", out)
    (out / "episodes").mkdir()
    for log in sorted((run / "episodes").glob("*.jsonl")):
        compress_json_lines(log, out / "episodes" / f"{log.name}.gz")
    for loop in sorted((run / "adapt").glob("*/*/interactions.jsonl")):
        target = out / "adapt" / loop.parent.relative_to(run / "adapt")
        target.mkdir(parents=True, exist_ok=True)
        compress_json_lines(loop, target / "interactions.jsonl.gz")
        if (loop.parent / "summary.json").exists():
            shutil.copy2(loop.parent / "summary.json", target / "summary.json")
    # each stage's own marker: a run resumed in another process rewrites timings.json with its stages only
    markers = {m.stem: json.loads(m.read_text()) for m in sorted((run / "stages").glob("*.done"))}
    # over all attempts where the marker counts cut ones (experiments.stage_clock), else the last attempt's
    timings = {stage: m.get("seconds_all_attempts", m["seconds"]) for stage, m in markers.items()}
    (out / "timings.json").write_text(json.dumps(timings, indent=1))
    (out / "stages.json").write_text(json.dumps(markers, indent=1))  # each attempt, cut ones included
    (out / "checkpoints.json").write_text(json.dumps(checkpoint_records(run), indent=1))
    typer.echo(f"{run} -> {out}")


if __name__ == "__main__":
    typer.run(main)
