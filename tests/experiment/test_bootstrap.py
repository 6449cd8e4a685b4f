"""The hierarchical bootstrap (seeds, then objects, then episodes) on cases whose answer is
known, and what the report builds on it: per-category cells, Table I's rows, the goals."""

import json

import pytest

from experiments.report import BOOTSTRAP, BootstrapSettings, cell_summary, hierarchical_bootstrap, paired_test


def _objects(per_object: list[list[int]], seed: int = 0) -> tuple[list[int], list[int], list[str]]:
    """values, seeds and objects of episodes given per object (``per_object[k]``: object k's outcomes)."""
    values = [v for outcomes in per_object for v in outcomes]
    objects = [f"box-{k}" for k, outcomes in enumerate(per_object) for _ in outcomes]
    return values, [seed] * len(values), objects


def _width(interval: list[float]) -> float:
    return interval[1] - interval[0]


def test_the_settings_are_at_least_2000_seeded_resamples_at_95_percent():
    assert BOOTSTRAP.resamples >= 2000 and BOOTSTRAP.level == 95.0 and isinstance(BOOTSTRAP.seed, int)


def test_identical_objects_leave_the_episode_spread_which_shrinks_as_one_over_root_n():
    """Ten objects with the same outcomes: resampling objects changes nothing, so the interval
    is the episodes' binomial spread (Wilson's width), and 4x the episodes halves it."""
    from biadapt.stats import wilson_interval

    few = hierarchical_bootstrap(*_objects([[1] * 10 + [0] * 10] * 10))
    many = hierarchical_bootstrap(*_objects([[1] * 40 + [0] * 40] * 10))
    wilson = 100 * (wilson_interval(100, 200)[1] - wilson_interval(100, 200)[0])
    assert few[0] < 50 < few[1]
    assert 0.7 < _width(few) / wilson < 1.3
    assert 0.4 < _width(many) / _width(few) < 0.6


def test_one_object_deciding_everything_spans_nearly_0_to_100_where_the_wilson_interval_is_narrow():
    """Object 0 always succeeds, the two others never: a draw of three objects has none of it
    with probability (2/3)^3 = 0.30 and only it with 1/27 = 0.037, both above 2.5%."""
    values, seeds, objects = _objects([[1] * 100, [0] * 100, [0] * 100])
    assert hierarchical_bootstrap(values, seeds, objects) == [0.0, 100.0]
    s = cell_summary(
        [
            {"success": v, "raw_success": v, "valid": True, "instance_id": o}
            for v, o in zip(values, objects, strict=True)
        ]
    )
    assert s["rate"] == pytest.approx(100 / 3) and _width(s["ci95"]) < 12 and s["boot95"] == [0.0, 100.0]
    # with 30 objects, 10 of them always succeeding, the objects pin the rate much closer
    values, seeds, objects = _objects([[1] * 10] * 10 + [[0] * 10] * 20)
    assert 15 < _width(hierarchical_bootstrap(values, seeds, objects)) < 45


def test_seeds_that_disagree_span_the_seeds_and_a_single_seed_degenerates_to_objects():
    ones, _, objects = _objects([[1] * 20] * 9)
    zeros = [0] * len(ones)
    # seed 0 succeeds everywhere, seed 1 nowhere: half of all two-seed draws are one seed twice
    assert hierarchical_bootstrap(ones + zeros, [0] * len(ones) + [1] * len(zeros), objects * 2) == [0.0, 100.0]
    # one seed: the seed level draws it every time, so naming it or not gives the same interval
    values, seeds, objects = _objects([[1] * 15 + [0] * 5, [1] * 5 + [0] * 15, [1] * 10 + [0] * 10])
    alone = hierarchical_bootstrap(values, seeds, objects)
    assert alone == hierarchical_bootstrap(values, ["7"] * len(values), objects)
    assert alone[0] < 50 < alone[1] and _width(alone) > 25  # the objects' spread (75, 25, 50) shows
    # a row without a seed or an object is one seed, one object: the plain episode bootstrap
    rows = [{"success": v, "raw_success": v, "valid": True} for v in values]
    assert 0.7 < _width(cell_summary(rows)["boot95"]) / _width(cell_summary(rows)["ci95"]) < 1.3


def test_the_interval_is_determined_by_its_seed():
    values, seeds, objects = _objects([[1] * 7 + [0] * 13, [1] * 12 + [0] * 8, [1, 0] * 10])
    first = hierarchical_bootstrap(values, seeds, objects)
    assert hierarchical_bootstrap(values, seeds, objects) == first
    other = hierarchical_bootstrap(values, seeds, objects, BootstrapSettings(seed=BOOTSTRAP.seed + 1))
    assert other != first and abs(other[0] - first[0]) < 5 and abs(other[1] - first[1]) < 5


def test_a_paired_difference_is_resampled_as_pairs_by_object():
    def rows(successes, objects):
        return [
            {"index": i, "success": s, "instance_id": o}
            for i, (s, o) in enumerate(zip(successes, objects, strict=True))
        ]

    objects = ["pliers-0"] * 50 + ["pliers-1"] * 50
    a = rows([1] * 50 + [0] * 50, objects)
    assert paired_test(a, a)["boot95"] == [0.0, 0.0]  # no discordant pair in any resample
    b = rows([0] * 100, objects)
    # A wins all 50 episodes of one object of two: McNemar p = 2 * 0.5**50, yet a draw of the
    # objects has it twice or not at all with probability 1/2: A - B spans 0 to 100 points
    result = paired_test(a, b)
    assert result["p"] < 1e-10 and result["boot95"] == [0.0, 100.0]


def test_a_cell_of_two_categories_is_also_summarised_per_category():
    from experiments.report.statistics import with_categories

    rows = [{"success": k < 3, "raw_success": False, "valid": True, "instance_id": f"box-{k}"} for k in range(6)]
    rows += [{"success": True, "raw_success": False, "valid": True, "instance_id": f"pliers-{k}"} for k in range(4)]
    s = with_categories(rows)
    assert s["rate"] == 70.0 and set(s["categories"]) == {"box", "pliers"}
    assert (s["categories"]["box"]["rate"], s["categories"]["pliers"]["n"]) == (50.0, 4)
    assert "categories" not in with_categories(rows[:6])  # one category: the pooled cell says it all


def test_table1_shows_the_papers_ours_our_extension_and_dualafford_fine_tuned_on_the_same_budget():
    from experiments.cells import PAPER_METHOD, PAPER_TABLE1, Cell, planned_cells, table1_cell, table1_rows
    from experiments.config import ExperimentConfig
    from experiments.report import LABELS

    rows = table1_rows(("heuristic", "dualafford", "ours", "oracle-grasps"))
    assert rows == ("heuristic", "dualafford", "ours-wo-at", "ours-wo-as", "ours", "oracle-grasps")
    assert table1_cell("ours-wo-as", "closing", 50) == Cell("ours", "mapped-weights", 50, "closing", "novel-unseen")
    assert table1_cell("ours", "closing", 50) == Cell("ours", "mapped", 50, "closing", "novel-unseen")
    assert table1_cell("ours-wo-at", "closing", 50) == Cell("dualafford", "affordance", 50, "closing", "novel-unseen")
    assert LABELS[PAPER_METHOD] == "Ours" and "added sources" in LABELS["ours"] and "fine-tuned" in LABELS["ours-wo-at"]
    assert set(PAPER_TABLE1) == {PAPER_METHOD, "dualafford"}
    # a config without those Table II rows still evaluates them, for Table I
    cells = planned_cells(ExperimentConfig(name="t", tasks=("closing",), table1=("ours",), table2=(), budgets=()))
    assert Cell("ours", "mapped-weights", 50, "closing", "novel-unseen") in cells


def test_goals_call_ours_above_dualafford_only_where_the_bootstrap_interval_excludes_zero():
    from experiments.report import goals

    def row(b, task, boot95):
        return {"a": "ours-wo-as", "b": b, "split": "novel-unseen", "task": task, "difference": 10.0, "p": 1e-6} | {
            "boot95": boot95
        }

    paired = [
        row("dualafford", "closing", [2.0, 17.0]),
        row("dualafford", "uncapping", [-0.3, 7.4]),  # the object-level interval: McNemar p 0.12
        row("ours-wo-at", "closing", [-5.0, 12.0]),
        row("ours-wo-at", "uncapping", [1.0, 9.0]),
    ]
    checks = goals({"table1": {}, "table2": {}}, ("closing", "uncapping"), paired, {})
    assert checks["ours_above_dualafford"] == {"closing": True, "uncapping": False}
    assert checks["ours_above_dualafford_finetuned_same_budget"] == {"closing": False, "uncapping": True}


def test_network_metrics_of_a_committed_run_come_from_its_checkpoints_json(tmp_path):
    from experiments.config import ExperimentConfig
    from experiments.pipeline import Experiment
    from experiments.report import network_metrics

    exp = Experiment(ExperimentConfig(name="t", tasks=("closing",), table1=("dualafford",), table2=()), tmp_path)
    aucs = {"c1_auc": 0.8, "c2_auc": 0.9, "affordance1_auc": 0.6, "affordance2_auc": 0.7}
    (tmp_path / "checkpoints.json").write_text(json.dumps({"base-closing": {"metrics": aucs | {"n_trials": 5}}}))
    assert network_metrics([exp]) == [{"seed": 0, "model": "base", "task": "closing", **aucs}]
