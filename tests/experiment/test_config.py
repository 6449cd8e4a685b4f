"""Configs, cell planning and the exploration rule: cheap checks, no simulation."""

import json
from pathlib import Path

import numpy as np
import pytest

from experiments.adaptation import AdaptConfig, choose_action, exploration_summary, plan_interactions
from experiments.cells import Cell, adaptations_needed, planned_cells, version_for
from experiments.config import ExperimentConfig, load_config
from sim_harness.assets.splits import instances_for
from sim_harness.evaluate import Episode

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.mark.parametrize(
    "name", ["smoke.json", "paper.json", "paper-cpu.json", "paper-cpu-rehearsal.json", "demo.json"]
)
def test_shipped_configs_load(name):
    config = load_config(CONFIGS / name)
    assert config.adapt.budget >= max(config.budgets, default=0)


@pytest.mark.parametrize("name", ["paper.json", "paper-cpu.json"])
def test_paper_configs_have_at_least_100_episodes_per_cell(name):
    config = load_config(CONFIGS / name)
    assert config.eval.episodes >= 100 and config.eval.efficiency_episodes >= 100
    assert config.budgets == (0, 1, 3, 5, 10, 20, 50) and config.adapt.budget == 50


def test_unknown_keys_and_bad_values_are_refused(tmp_path):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"name": "x", "adapt": {"budgett": 3}}))
    with pytest.raises(ValueError, match="budgett"):
        load_config(path)
    path.write_text(json.dumps({"name": "x", "adapt": {"budget": 5}, "budgets": [0, 10]}))
    with pytest.raises(ValueError, match="budgets"):
        load_config(path)
    path.write_text(json.dumps({"name": "x", "table1": ["where2act"]}))
    with pytest.raises(ValueError, match="where2act"):
        load_config(path)
    for seeds in ([], [0, 0], [0, 1.5]):
        path.write_text(json.dumps({"name": "x", "seeds": seeds}))
        with pytest.raises(ValueError, match="seeds"):
            load_config(path)


def test_table_cells_of_every_task_are_evaluated_before_the_curves():
    config = ExperimentConfig(name="t", tasks=("closing", "capping"))
    cells = list(planned_cells(config))
    curve_only = [c.budget in (1, 3, 5, 10, 20) for c in cells]  # b=0 and b=50 are table cells too
    first = curve_only.index(True)
    assert all(curve_only[first:])
    assert {c.task for c in cells[:first]} == {"closing", "capping"}  # a cut-short run leaves whole tables


def planned_keys(config) -> str:
    return " ".join(c.key for c in planned_cells(config))


def test_cells_are_shared_and_sized_by_their_largest_use():
    config = ExperimentConfig(name="t", tasks=("closing",))
    cells = planned_cells(config)
    # Ours on novel-unseen serves Table I, Table II and the b=50 point of the curve.
    assert cells[Cell("ours", "mapped", 50, "closing", "novel-unseen")] == 100
    # DualAfford at b=0 is Table I's DualAfford; w/o AT is DualAfford fine-tuned on 50.
    assert Cell("dualafford", "base", 0, "closing", "novel-unseen") in cells
    curve = {(b, "all") for b in (1, 3, 5, 10, 20, 50)}
    # the ablation rows adapt only the weights, or only the sources, at the table's budget
    assert adaptations_needed(config) == {
        ("mapped", "closing"): curve | {(50, "weights"), (50, "sources")},
        ("affordance", "closing"): curve,
    }
    assert (
        version_for(Cell("ours", "mapped-sources", 50, "closing", "novel-unseen"), Episode(0, "box-0", "closing", 0))
        == "mapped-closing-b50-sources"
    )
    with pytest.raises(ValueError, match="add_sources"):
        ExperimentConfig(name="t", adapt=AdaptConfig(add_sources=False))
    assert "ours-wo-ft" not in planned_keys(
        ExperimentConfig(name="t", table2=("ours", "ours-wo-fa"), adapt=AdaptConfig(add_sources=False))
    )


def test_interaction_plan_cycles_over_seen_instances_only():
    plan = plan_interactions("uncapping", 12, seed=3)
    seen = {f"{c}-{i}" for c, i in instances_for("uncapping", "novel-seen")}  # marker and jar
    assert {e.instance_id for e in plan} == seen
    assert [e.seed for e in plan] == [e.seed for e in plan_interactions("uncapping", 12, seed=3)]
    assert len({e.seed for e in plan}) == 12
    with pytest.raises(ValueError, match="novel-seen"):
        plan_interactions("uncapping", 3, category="pen")


def test_the_budget_is_the_tasks_total_shared_by_its_novel_categories():
    """Closing has two novel categories: 50 interactions in all, as the paper's budget, not 50 each."""
    plan = plan_interactions("closing", 50, seed=0)
    seen = {f"{c}-{i}" for c, i in instances_for("closing", "novel-seen")}
    categories = [e.instance_id.rpartition("-")[0] for e in plan]
    assert len(plan) == 50 and {e.instance_id for e in plan} == seen
    assert abs(categories.count("box") - categories.count("pliers")) <= 2  # 3 seen instances each, cycled
    assert {e.instance_id.rpartition("-")[0] for e in plan_interactions("closing", 6, category="box")} == {"box"}


def test_exploration_rule():
    scores = [0.5, 0.4, 0.3, 0.2, 0.1]

    def picks(n: int, **rule) -> np.ndarray:
        config = AdaptConfig(**rule)
        return np.array([choose_action(scores, config, np.random.default_rng(i)) for i in range(n)])

    assert set(picks(50, exploration="epsilon", epsilon=0.0)) == {0}
    assert set(picks(200, exploration="epsilon", epsilon=1.0)) == set(range(5))
    assert 0.75 < np.mean(picks(2000, exploration="epsilon", epsilon=0.2) == 0) < 0.9  # 0.8 + 0.2/5 = 0.84
    matched = np.bincount(picks(3000, exploration="softmax", temperature=1.0), minlength=5) / 3000
    np.testing.assert_allclose(matched, np.array(scores) / sum(scores), atol=0.03)  # probability matching
    assert set(picks(100, exploration="softmax", temperature=0.01)) == {0}  # cold: greedy
    assert np.array_equal(picks(20, exploration="softmax"), picks(20, exploration="softmax")), "seeded"
    with pytest.raises(ValueError, match="adapt.exploration"):
        AdaptConfig(exploration="greedy")
    with pytest.raises(ValueError, match="adapt.temperature"):
        AdaptConfig(temperature=0.0)


def test_greedy_after_explores_early_exploits_late_and_keeps_the_prefix():
    """Interactions before greedy_after draw as the rule does without it; from it on, the
    best-ranked action.  The choice depends on the index and the seed only, so a loop of any
    budget records the same first interactions (one loop serves every budget)."""
    scores = [0.5, 0.4, 0.3, 0.2, 0.1]

    def loop(budget: int, **rule) -> list[int]:
        config = AdaptConfig(budget=budget, **rule)
        return [choose_action(scores, config, np.random.default_rng([7, i, 1]), i) for i in range(budget)]

    explore = loop(40)
    scheduled = loop(40, greedy_after=10)
    assert scheduled[:10] == explore[:10] and set(scheduled[10:]) == {0} and set(explore[10:]) != {0}
    assert loop(12, greedy_after=10) == scheduled[:12]  # a shorter budget: the same prefix
    assert set(loop(5, greedy_after=0)) == {0}
    config = ExperimentConfig(name="t", adapt=AdaptConfig(greedy_after=10))
    assert json.loads(json.dumps(config.to_json()))["adapt"]["greedy_after"] == 10
    assert load_config(CONFIGS / "paper-cpu.json").adapt.greedy_after is None  # a config without it: as before
    for bad in (-1, 2.5):
        with pytest.raises(ValueError, match="adapt.greedy_after"):
            AdaptConfig(greedy_after=bad)


def test_exploration_summary_counts_top_ranked_and_explored():
    rows = [{"rank": r, "success": r == 0, "valid": r != 3} for r in (0, 2, 0, 3, 1)]
    summary = exploration_summary(rows)
    assert summary["top_ranked"] == 2 and summary["explored"] == 3 and summary["n"] == 5
    assert summary["successes"] == 2 and summary["invalid"] == 1


def test_a_finished_loop_resumes_at_its_end_without_a_client_or_scene(tmp_path):
    """Resuming reports the interactions already done (the bar starts where the loop stopped)
    and redoes none: with every interaction on disk, neither the server nor the scene is used."""
    from experiments.adaptation import InteractionLog, explore, plan_interactions

    config = AdaptConfig(budget=3)
    log = InteractionLog(tmp_path)
    for episode in plan_interactions("uncapping", config.budget, config.seed):
        row = {"index": episode.index, "instance_id": episode.instance_id, "rank": 1, "success": False, "valid": True}
        log.append(row, np.zeros((4, 3)))
    reported = []
    rows = explore(None, None, "uncapping", "affordance", config, log, progress=lambda d, t: reported.append((d, t)))  # type: ignore[arg-type]
    assert reported == [(3, 3)] and [r["index"] for r in rows] == [0, 1, 2]
    assert json.loads((tmp_path / "summary.json").read_text())["explored"] == 3


@pytest.mark.subprocess
def test_harness_side_never_imports_torch():
    import subprocess
    import sys

    code = (
        "import sys, experiments.cli, experiments.pipeline, experiments.replicates, experiments.report, "
        "experiments.adaptation, sim_harness.cli, sim_harness.env; sys.exit('torch' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_a_run_folders_config_and_tasks_are_read_back_and_strangers_refused(tmp_path):
    from experiments.config import load_run_config

    config = ExperimentConfig(name="t", tasks=("closing", "capping"))
    (tmp_path / "config.json").write_text(json.dumps(config.to_json()))
    assert load_run_config(tmp_path) == (config, ("closing", "capping"))
    assert load_run_config(tmp_path, "capping")[1] == ("capping",)
    with pytest.raises(ValueError, match="no task \\['opening'\\]"):
        load_run_config(tmp_path, "capping,opening")
    with pytest.raises(ValueError, match="not found"):
        load_run_config(tmp_path / "missing")


def test_a_run_folder_is_not_resumed_on_another_harness(tmp_path):
    """Outcomes change with the harness's physics, so a folder started on an earlier harness
    (one without harness.json ran on harness 1) is refused, and one started here resumes."""
    from experiments.config import claim_run_dir
    from sim_harness import HARNESS_VERSION

    config = ExperimentConfig(name="t", tasks=("capping",))
    claim_run_dir(tmp_path / "new", config)
    claim_run_dir(tmp_path / "new", config)  # resumes
    assert json.loads((tmp_path / "new" / "harness.json").read_text()) == {"version": HARNESS_VERSION}
    (tmp_path / "new" / "harness.json").write_text(json.dumps({"version": HARNESS_VERSION - 1}))
    with pytest.raises(
        ValueError, match=f"started on harness {HARNESS_VERSION - 1}, this code is harness {HARNESS_VERSION}"
    ):
        claim_run_dir(tmp_path / "new", config)
    (tmp_path / "new" / "harness.json").unlink()
    with pytest.raises(ValueError, match=f"started on harness 1, this code is harness {HARNESS_VERSION}"):
        claim_run_dir(tmp_path / "new", config)
    assert not (tmp_path / "new" / "harness.json").exists()  # a refusal does not rewrite the folder's harness


@pytest.mark.subprocess  # git
def test_every_start_records_its_commit_and_a_resume_on_other_code_warns(tmp_path):
    """provenance.jsonl gets one line per start; a folder that ran on another commit warns."""
    from experiments.provenance import current, record_start
    from sim_harness import HARNESS_VERSION
    from sim_harness.jsonl import read_json_lines

    assert record_start(tmp_path) is None  # a first start
    now = current()
    assert record_start(tmp_path) is None or now["dirty"]  # a resume on the same clean commit is quiet
    rows = read_json_lines(tmp_path / "provenance.jsonl")
    assert len(rows) == 2 and rows[0]["commit"] == now["commit"] and rows[0]["harness"] == HARNESS_VERSION
    assert set(rows[0]["packages"]) == {"sapien", "torch", "numpy"} and rows[0]["packages"]["numpy"] == np.__version__
    (tmp_path / "provenance.jsonl").write_text(json.dumps({**now, "commit": "0" * 40, "dirty": False}) + "\n")
    warning = record_start(tmp_path)
    assert warning is not None and "0000000000" in warning


def test_a_feasible_only_loop_chooses_among_the_actions_the_check_passes():
    """``feasible_ranks`` (the loop's filter) keeps the ranks that pass ``client.feasibility`` on the cloud, in order."""
    from client import ProposedAction
    from client.feasibility import feasible_ranks

    def action(p1, p2) -> ProposedAction:
        z, eye = np.zeros(3), np.eye(3)
        return ProposedAction(np.array(p1), eye, np.zeros(4), np.array(p2), eye, np.zeros(4), z, z, 0.0, 0.0, 0.0, None)

    apart = [0.0, 0.6, 0.0]
    blocked = action([0.0, 0.0, 0.0], apart)  # a point in its first hand's left finger's way
    tangled = action(apart, apart)  # both hands at one point
    clear = action([0.0, 0.0, 1.0], [0.0, 0.6, 1.0])
    cloud = np.array([[-0.05, 0.046, 0.0]])
    assert feasible_ranks([blocked, clear, tangled, clear], cloud, "opening") == [1, 3]
    assert feasible_ranks([blocked, tangled], cloud, "opening") == []
    assert AdaptConfig().feasible_only is False
