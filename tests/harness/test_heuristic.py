"""The paper's Heuristic on the training categories: above 40% for every task."""

import json
import subprocess
import sys

import pytest

from biadapt.tasks import TASK_NAMES
from sim_harness.evaluate import PolicySpec, evaluate

EPISODES = 16


@pytest.mark.parametrize("task", TASK_NAMES)
def test_heuristic_above_40_percent_on_training_categories(task):
    result = evaluate(PolicySpec("heuristic"), task, "train-test", EPISODES, workers=1, seed=7)
    assert result["episodes"] == EPISODES
    assert result["success_rate"] > 0.40, f"{task}: {result['successes']}/{EPISODES}, invalid {result['invalid_reasons']}"


def test_eval_cli_prints_json_last():
    out = subprocess.run([sys.executable, "-m", "biadapt.cli", "eval", "--policy", "heuristic", "--task", "capping",
                          "--split", "novel-unseen", "--episodes", "3", "--json"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["episodes"] == 3 and result["valid"] <= 3 and 0 <= result["success_rate"] <= 1
    lo, hi = result["ci95"]
    assert 0 <= lo <= result["success_rate"] <= hi <= 1


@pytest.mark.parametrize("args, field", [
    (["--policy", "foo", "--task", "unfolding"], "--policy"),
    (["--policy", "ours", "--task", "unfolding"], "--policy"),  # neither --server nor --checkpoint
    (["--policy", "ours", "--task", "unfolding", "--checkpoint", "/nonexistent"], "--checkpoint"),
    (["--policy", "heuristic", "--task", "bogus"], "--task"),
])
def test_eval_cli_refuses_bad_input_naming_the_option(args, field):
    out = subprocess.run([sys.executable, "-m", "biadapt.cli", "eval", *args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and field in out.stderr and "Traceback" not in out.stderr


def test_collect_refuses_to_append_another_tasks_dataset(tmp_path):
    from sim_harness.collect import CollectConfig, collect

    collect(CollectConfig(task="uncapping", n_interactions=2, interactions_per_state=2, seed=1), tmp_path)
    before = (tmp_path / "interactions.jsonl").read_text()
    out = subprocess.run([sys.executable, "-m", "biadapt.cli", "collect", "--task", "opening", "--out", str(tmp_path), "--n", "2"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "--out" in out.stderr and "task='uncapping'" in out.stderr
    assert (tmp_path / "interactions.jsonl").read_text() == before  # nothing lost or added


def test_resumed_collection_starts_its_progress_where_it_stopped(tmp_path):
    from sim_harness.collect import CollectConfig, collect

    config = CollectConfig(task="uncapping", n_interactions=2, interactions_per_state=2, seed=1)
    collect(config, tmp_path)
    before = (tmp_path / "interactions.jsonl").read_text()
    calls = []
    counts = collect(config, tmp_path, progress=lambda *args: calls.append(args))
    assert calls == [(1, 1, 0, 0)] and counts["interactions"] == 0
    assert (tmp_path / "interactions.jsonl").read_text() == before
