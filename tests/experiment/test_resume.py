"""A killed `biadapt experiment` loses no finished episode and repeats none on the rerun."""

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest

from sim_harness.assets.instances import category_of

pytestmark = [pytest.mark.scene, pytest.mark.subprocess]

RUN = """
import sys, typer
from experiments.cli import register
app = typer.Typer(); bench = typer.Typer(); app.add_typer(bench, name="bench"); register(app, bench)
app(sys.argv[1:])
"""
EPISODES = 8


def _experiment(config, run_dir):
    return [sys.executable, "-c", RUN, "experiment", "--config", str(config), "--run-dir", str(run_dir), "--json"]


def test_killed_run_resumes_without_losing_or_repeating_episodes(tmp_path):
    config = tmp_path / "heuristic.json"
    config.write_text(
        json.dumps(
            {
                "name": "resume",
                "tasks": ["uncapping"],
                "table1": ["heuristic"],
                "table2": [],
                "budgets": [],
                "eval": {"episodes": EPISODES, "efficiency_episodes": 1},
            }
        )
    )
    run_dir = tmp_path / "run"
    log = run_dir / "episodes" / "heuristic.none-b0.uncapping.novel-unseen.jsonl"
    process = subprocess.Popen(_experiment(config, run_dir), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 180
        while not (log.exists() and len(log.read_text().splitlines()) >= 2):
            assert process.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no episode finished within 180 s"
            time.sleep(0.05)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    killed_at = [json.loads(line)["index"] for line in log.read_text().splitlines()]
    assert 2 <= len(killed_at) < EPISODES

    done = subprocess.run(_experiment(config, run_dir), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    indices = [r["index"] for r in rows]
    assert sorted(indices) == list(range(EPISODES))  # complete, none twice
    assert indices[: len(killed_at)] == killed_at  # the finished ones were kept, not rerun
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["n"] == {"heuristic": {"uncapping": EPISODES}}
    table1 = json.loads((run_dir / "results" / "table1.json").read_text())
    assert set(table1) == {"table1", "n", "boot95", "labels", "categories"}
    per_category = Counter(category_of(r["instance_id"]) for r in rows)
    categories = table1["categories"]["heuristic"].get("uncapping", {})  # only where there are several
    assert {k: v["n"] for k, v in categories.items()} == (dict(per_category) if len(per_category) > 1 else {})
    rate = table1["table1"]["heuristic"]["uncapping"]
    assert rate == 100 * sum(r["success"] for r in rows) / EPISODES
    lo, hi = table1["boot95"]["heuristic"]["uncapping"]
    assert lo <= rate <= hi  # the bootstrap interval holds the rate it resamples
    assert (run_dir / "results" / "tables.md").read_text().count("n=8") == 1


def test_stop_after_runs_the_stages_up_to_it_and_writes_no_report(tmp_path):
    config = tmp_path / "heuristic.json"
    config.write_text(
        json.dumps(
            {
                "name": "partial",
                "tasks": ["uncapping"],
                "table1": ["heuristic"],
                "table2": [],
                "budgets": [],
                "eval": {"episodes": 2, "efficiency_episodes": 1},
            }
        )
    )
    run_dir = tmp_path / "run"
    wrong = subprocess.run(
        [*_experiment(config, run_dir), "--stop-after", "training"], capture_output=True, text=True, timeout=120
    )
    assert wrong.returncode == 2 and "supporting-set" in wrong.stderr and not run_dir.exists()
    done = subprocess.run(
        [*_experiment(config, run_dir), "--stop-after", "assets"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert sorted(p.name for p in (run_dir / "stages").iterdir()) == ["assets.done"]
    assert not (run_dir / "episodes").exists() and not (run_dir / "results").exists()
