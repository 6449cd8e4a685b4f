"""Replicates over seeds: each seed its own run folder, pooled cells with per-seed rates."""

import json

import pytest

from experiments.config import load_config
from experiments.replicates import Replicates, seed_config
from sim_harness import HARNESS_VERSION

pytestmark = pytest.mark.scene

EPISODES = 3


def test_seed_config_drives_every_stage_and_the_loop():
    config = load_config("configs/paper-cpu.json")
    replicate = seed_config(config, 2)
    assert (replicate.seed, replicate.adapt.seed, replicate.seeds) == (2, 2, None)
    assert replicate.collect == config.collect and replicate.train == config.train


@pytest.mark.subprocess  # git, for the run folder's provenance.jsonl
def test_two_seeds_pool_their_episodes_and_keep_each_seeds_rate(tmp_path):
    path = tmp_path / "replicated.json"
    path.write_text(
        json.dumps(
            {
                "name": "replicated",
                "tasks": ["uncapping"],
                "seeds": [0, 1],
                "table1": ["heuristic"],
                "table2": [],
                "budgets": [],
                "eval": {"episodes": EPISODES, "efficiency_episodes": 1},
            }
        )
    )
    run_dir = tmp_path / "run"
    summary = Replicates(load_config(path), run_dir).run()

    per_seed = [json.loads((run_dir / f"seed-{s}" / "results" / "table1.json").read_text()) for s in (0, 1)]
    assert [p["n"]["heuristic"]["uncapping"] for p in per_seed] == [EPISODES, EPISODES]
    logs = [next((run_dir / f"seed-{s}" / "episodes").glob("*.jsonl")) for s in (0, 1)]
    seeds_of_episodes = [{json.loads(line)["seed"] for line in log.read_text().splitlines()} for log in logs]
    assert not seeds_of_episodes[0] & seeds_of_episodes[1]  # each seed draws its own episodes

    assert summary["n"] == {"heuristic": {"uncapping": 2 * EPISODES}}
    rates = [p["table1"]["heuristic"]["uncapping"] for p in per_seed]
    assert summary["table1"]["heuristic"]["uncapping"] == sum(rates) / 2  # equal n per seed
    cells = json.loads((run_dir / "results" / "cells.json").read_text())
    (cell,) = cells.values()
    assert cell["n"] == 2 * EPISODES and cell["seed_rates"] == rates
    assert "Pooled over seeds 0, 1" in (run_dir / "results" / "tables.md").read_text()
    # every report says which harness measured it
    assert json.loads((run_dir / "results" / "harness.json").read_text()) == {"version": HARNESS_VERSION}
    assert f"Simulation harness {HARNESS_VERSION} " in (run_dir / "results" / "tables.md").read_text()

    # a subset of the seeds (one per working session) runs and pools only those
    subset = Replicates(load_config(path), run_dir, seeds=(1,)).report()
    assert subset["n"] == {"heuristic": {"uncapping": EPISODES}}
    assert subset["table1"]["heuristic"]["uncapping"] == rates[1]
    assert "Pooled over seeds 1 " in (run_dir / "results" / "tables.md").read_text()
    with pytest.raises(ValueError, match=r"seeds \[5\] are not among"):
        Replicates(load_config(path), run_dir, seeds=(5,))


def test_seeds_outside_the_config_are_refused_before_anything_is_written(tmp_path):
    from typer.testing import CliRunner

    from biadapt.cli import build_app

    run_dir = tmp_path / "run"
    for seeds, why in (("9", "not among the config's seeds"), ("1,1", "distinct"), ("x", "comma-separated int")):
        bad = CliRunner().invoke(
            build_app(),
            ["experiment", "--config", "configs/paper-cpu.json", "--run-dir", str(run_dir), "--seeds", seeds],
        )
        assert bad.exit_code == 2 and why in " ".join(bad.output.split()), bad.output
    assert not run_dir.exists()  # nothing started, nothing to clean up
    single = CliRunner().invoke(
        build_app(), ["experiment", "--config", "configs/smoke.json", "--run-dir", str(run_dir), "--seeds", "0"]
    )
    assert single.exit_code == 2 and "names no seeds" in " ".join(single.output.split()), single.output
