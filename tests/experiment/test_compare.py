"""Two runs of the same episodes compared cell by cell, and reports rewritten without running."""

import json

import pytest
from typer.testing import CliRunner

from biadapt.cli import build_app
from experiments.cells import table1_cell
from experiments.compare import compare_runs
from experiments.config import claim_run_dir, load_config
from experiments.pipeline import EpisodeLog, Experiment
from experiments.replicates import seed_config

CONFIG = {
    "name": "tiny",
    "tasks": ["uncapping"],
    "seeds": [0, 1],
    "table1": ["heuristic"],
    "table2": [],
    "budgets": [],
    "eval": {"episodes": 10, "efficiency_episodes": 1},
}


def _run(tmp_path, name: str, successes: dict[int, list[int]], harness: int, instance: str = "marker-0"):
    """A finished two-seed run folder of the heuristic's uncapping cell, on ``harness``."""
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(CONFIG))
    config = load_config(path)
    run_dir = tmp_path / name
    claim_run_dir(run_dir, config)
    for seed, outcomes in successes.items():
        exp = Experiment(seed_config(config, seed), run_dir / f"seed-{seed}")
        claim_run_dir(exp.dir, exp.config)
        log = EpisodeLog(exp.episode_path(table1_cell("heuristic", "uncapping", 50)))
        for i, s in enumerate(outcomes):
            log.append(
                {
                    "index": i,
                    "instance_id": instance,
                    "seed": 1000 * seed + i,
                    "success": bool(s),
                    "raw_success": bool(s),
                    "valid": True,
                    "object_shift": 0.01 if s or i % 2 else 0.07,
                    "tilt_deg": 0.0,
                }
            )
    for folder in (run_dir, *run_dir.glob("seed-*")):
        (folder / "harness.json").write_text(json.dumps({"version": harness}))
    return path, run_dir


def test_runs_of_the_same_episodes_pair_episode_by_episode_over_seeds(tmp_path):
    _, before = _run(tmp_path, "before", {0: [1] * 10, 1: [1] * 5 + [0] * 5}, harness=1)
    _, after = _run(tmp_path, "after", {0: [0] * 4 + [1] * 6, 1: [1] * 5 + [0] * 5}, harness=2)
    comparison = compare_runs(before, after)
    (cell,) = comparison["cells"].values()
    assert (comparison["before"]["harness"], comparison["after"]["harness"], comparison["seeds"]) == (1, 2, [0, 1])
    assert (cell["before"]["rate"], cell["after"]["rate"], cell["after"]["n"]) == (75.0, pytest.approx(55.0), 20)
    assert cell["before"]["seed_rates"] == [100.0, 50.0] and cell["after"]["seed_rates"] == [60.0, 50.0]
    assert (cell["paired"]["wins"], cell["paired"]["losses"], cell["paired"]["difference"]) == (0, 4, -20.0)
    assert cell["paired"]["p"] == pytest.approx(2 * 0.5**4)
    assert cell["after"]["outcomes"] == {"success": 11, "dragged": 4, "short": 5}  # failures at even / odd indices
    only_seed_1 = compare_runs(before, after, seeds=[1])["cells"]
    assert (
        next(iter(only_seed_1.values()))["paired"]["wins"] == 0 and next(iter(only_seed_1.values()))["after"]["n"] == 10
    )
    with pytest.raises(ValueError, match="not in both runs"):
        compare_runs(before, after, seeds=[2])


def test_runs_of_other_episodes_are_refused(tmp_path):
    _, before = _run(tmp_path, "before", {0: [1] * 10, 1: [1] * 10}, harness=1)
    _, other = _run(tmp_path, "other", {0: [1] * 10, 1: [1] * 10}, harness=2, instance="marker-1")
    with pytest.raises(ValueError, match="only runs of the same episodes pair"):
        compare_runs(before, other)


def test_compare_command_writes_the_table_the_json_and_the_figure(tmp_path):
    _, before = _run(tmp_path, "before", {0: [1] * 10, 1: [1] * 10}, harness=1)
    _, after = _run(tmp_path, "after", {0: [0] * 10, 1: [1] * 10}, harness=2)
    result = CliRunner().invoke(build_app(), ["compare", str(before), str(after), "--json"])
    assert result.exit_code == 0, result.output
    out = after / "compare"
    assert {p.name for p in out.iterdir()} == {"compare.md", "compare.json", "compare.png"}
    table = (out / "compare.md").read_text()
    assert "(harness 2) against" in table and "100 -> 50 (**-50**" in table
    assert json.loads((out / "compare.json").read_text())["table1"] == {
        "heuristic": {"uncapping": "heuristic.none-b0.uncapping.novel-unseen"}
    }
    bad = CliRunner().invoke(build_app(), ["compare", str(before), str(after), "--seeds", "7"])
    assert bad.exit_code == 2 and "not in both runs" in bad.output


def test_report_only_rewrites_a_folder_of_an_earlier_harness_that_a_run_refuses(tmp_path):
    config_path, run_dir = _run(tmp_path, "old", {0: [1] * 10, 1: [0] * 10}, harness=1)
    for folder in (run_dir, *run_dir.glob("seed-*")):
        (folder / "harness.json").unlink()  # folders from before the file existed ran on harness 1
    model_dir = run_dir / "seed-1" / "models" / "base-uncapping"
    model_dir.mkdir(parents=True)
    (model_dir / "meta.json").write_text(
        json.dumps({"metrics": {"c1_auc": 0.81, "c2_auc": 0.9, "affordance1_auc": 0.47}})
    )
    app = build_app()
    refused = CliRunner().invoke(app, ["experiment", "--config", str(config_path), "--run-dir", str(run_dir)])
    assert refused.exit_code != 0 and "started on harness 1" in str(refused.exception)
    rewritten = CliRunner().invoke(
        app, ["experiment", "--config", str(config_path), "--run-dir", str(run_dir), "--report-only"]
    )
    assert rewritten.exit_code == 0, rewritten.output
    assert json.loads((run_dir / "results" / "table1.json").read_text())["table1"] == {"heuristic": {"uncapping": 50.0}}
    assert "Simulation harness 1 " in (run_dir / "seed-0" / "results" / "tables.md").read_text()
    # each seed's trained networks, with their held-out ranking, beside the pooled table
    assert json.loads((run_dir / "results" / "networks.json").read_text()) == [
        {
            "seed": 1,
            "model": "base",
            "task": "uncapping",
            "c1_auc": 0.81,
            "c2_auc": 0.9,
            "affordance1_auc": 0.47,
            "affordance2_auc": None,
        }
    ]
    assert "| base | uncapping | 1 | 0.810 | 0.900 | 0.470 | - |" in (run_dir / "results" / "tables.md").read_text()
    # and Table I per object, pooled over the seeds
    assert json.loads((run_dir / "results" / "instances.json").read_text()) == {
        "uncapping": {"heuristic": {"marker-0": [10, 20]}}
    }
    assert "| Heuristic (ground-truth part poses) | 10/20 |" in (run_dir / "results" / "tables.md").read_text()
    other = tmp_path / "other.json"
    other.write_text(json.dumps(CONFIG | {"eval": {"episodes": 5, "efficiency_episodes": 1}}))
    mismatch = CliRunner().invoke(
        app, ["experiment", "--config", str(other), "--run-dir", str(run_dir), "--report-only"]
    )
    assert mismatch.exit_code == 2 and "different config" in mismatch.output
    both = CliRunner().invoke(
        app,
        [
            "experiment",
            "--config",
            str(config_path),
            "--run-dir",
            str(run_dir),
            "--report-only",
            "--stop-after",
            "train",
        ],
    )
    assert both.exit_code == 2 and "runs no stage" in both.output
