"""Paired comparisons of two methods on the same seeded episodes."""

import pytest

from experiments.report import paired_test


def _rows(successes):
    return [{"index": i, "success": s} for i, s in enumerate(successes)]


def test_paired_test_counts_discordant_episodes_and_gives_the_exact_mcnemar_p():
    a = _rows([1] * 8 + [0] * 2 + [1] * 10)
    b = _rows([0] * 8 + [0] * 2 + [1] * 10)
    result = paired_test(a, b)
    assert (result["wins"], result["losses"], result["n"]) == (8, 0, 20)
    assert result["difference"] == pytest.approx(40.0)
    assert result["p"] == pytest.approx(2 * 0.5**8)  # two-sided binomial on 8 discordant episodes
    swapped = paired_test(b, a)
    assert (swapped["wins"], swapped["losses"], swapped["difference"]) == (0, 8, -40.0)
    assert paired_test(a, a)["p"] == 1.0  # no discordant episode, no evidence


def test_paired_test_refuses_rows_of_different_episodes():
    with pytest.raises(ValueError, match="same episodes"):
        paired_test(_rows([1, 0]), _rows([1, 0, 1]))


def _curve_run(tmp_path, successes_per_budget: dict[int, list[int]], relabelled_at: int | None = None):
    """A run folder holding only Ours' efficiency episodes of unfolding, one list per budget."""
    from experiments.cells import efficiency_cell
    from experiments.config import EvalSettings, ExperimentConfig
    from experiments.pipeline import EpisodeLog, Experiment

    budgets = tuple(successes_per_budget)
    n = len(successes_per_budget[budgets[0]])
    config = ExperimentConfig(
        name="curve", tasks=("unfolding",), budgets=budgets, eval=EvalSettings(efficiency_episodes=n)
    )
    exp = Experiment(config, tmp_path)
    for budget, successes in successes_per_budget.items():
        log = EpisodeLog(exp.episode_path(efficiency_cell("ours", "unfolding", budget)))
        for i, s in enumerate(successes):
            log.append(
                {"index": i, "success": bool(s), "raw_success": bool(s) or budget == relabelled_at, "valid": True}
            )
    return exp


def test_efficiency_steps_pair_each_budget_with_the_one_before_and_the_last_with_b0(tmp_path):
    from experiments.cells import efficiency_cell
    from experiments.report import cell_summary, efficiency_steps, goals

    rising = _curve_run(tmp_path / "rising", {0: [0] * 20, 1: [1] * 6 + [0] * 14, 3: [1] * 12 + [0] * 8})
    steps = efficiency_steps(rising)["unfolding"]
    assert [(k["from"], k["to"], k["wins"], k["losses"]) for k in steps["steps"]] == [(0, 1, 6, 0), (1, 3, 6, 0)]
    assert (steps["overall"]["wins"], steps["overall"]["p"]) == (12, pytest.approx(2 * 0.5**12))
    summaries = {"table1": {}, "table2": {}}
    assert goals(summaries, ("unfolding",), [], efficiency_steps(rising)) == {"efficiency_rises": {"unfolding": True}}

    dipping = _curve_run(
        tmp_path / "dipping", {0: [1] * 8 + [0] * 12, 1: [0] * 20, 3: [1] * 12 + [0] * 8}, relabelled_at=1
    )
    assert efficiency_steps(dipping)["unfolding"]["steps"][0]["losses"] == 8  # a significant dip (p = 0.008)
    dip = cell_summary(dipping.cell_results(efficiency_cell("ours", "unfolding", 1), 20))
    assert (dip["successes"], dip["relabelled"]) == (0, 20)  # every failure there was two hands one hand could replace
    assert goals(summaries, ("unfolding",), [], efficiency_steps(dipping)) == {"efficiency_rises": {"unfolding": False}}


def test_adaptation_goals_need_the_gain_and_a_bootstrap_interval_above_zero():
    from experiments.report import goals

    def row(a, b, task, difference, boot95, p=0.001):
        return {
            "a": a,
            "b": b,
            "split": "novel-unseen",
            "task": task,
            "difference": difference,
            "p": p,
            "boot95": boot95,
        }

    paired = [
        row("ours-wo-as", "ours-wo-fa", "unfolding", 12.0, [2.0, 20.0]),
        row("ours-wo-as", "ours-wo-fa", "capping", 12.0, [-1.0, 25.0]),  # p = 0.001 over episodes, yet not apart
        row("ours-wo-fa", "ours-wo-at", "unfolding", -5.0, [-9.0, -1.0]),
        row("ours-wo-fa", "ours-wo-at", "capping", 3.0, [0.5, 6.0], p=0.2),
        row("ours-wo-as", "ours-wo-fa", "unfolding", 30.0, [20.0, 40.0]) | {"split": "novel-seen"},
    ]
    checks = goals({"table1": {}, "table2": {}}, ("unfolding", "capping"), paired, {})
    assert checks == {
        "adaptation_gain_10_points_unseen": {"unfolding": True, "capping": False},
        "wo_fa_above_wo_at_unseen": {"unfolding": False, "capping": True},
        "ablation_order_unseen": {"unfolding": False, "capping": False},
    }


def test_against_paper_tests_our_successes_against_the_papers_rate():
    from scipy.stats import binomtest

    from experiments.report import against_paper, cell_summary

    rows = [
        {"success": i < 67, "raw_success": i < 67, "valid": True} for i in range(100)
    ]  # Ours opening: the paper's 67
    low = [
        {"success": i < 10, "raw_success": i < 10, "valid": True} for i in range(100)
    ]  # DualAfford opening: 10 vs 21.9
    summaries = {
        "table1": {"ours-wo-as": {"opening": cell_summary(rows)}, "dualafford": {"opening": cell_summary(low)}}
    }
    ours, dualafford = against_paper(summaries, ("opening",))
    assert (ours["method"], ours["paper"], ours["difference"]) == ("ours-wo-as", 67.0, 0.0) and ours["p"] > 0.9
    assert not ours["outside_boot95"] and dualafford["outside_boot95"]  # 21.9 lies above 10's interval
    assert dualafford["difference"] == pytest.approx(10 - 21.9)
    assert dualafford["p"] == pytest.approx(binomtest(10, 100, 0.219).pvalue) and dualafford["p"] < 0.01
    assert against_paper({"table1": {"heuristic": {"opening": cell_summary(rows)}}}, ("opening",)) == []  # no paper row
    assert against_paper({"table1": {"ours": {"opening": cell_summary(rows)}}}, ("opening",)) == []  # our extension


def test_interval_error_bars_are_never_negative_where_a_wilson_bound_rounds_past_the_rate():
    from experiments.report import cell_summary, interval_error

    s = cell_summary([{"success": True, "raw_success": True, "valid": True}] * 100)
    below, above = interval_error(s)
    assert s["rate"] == 100.0 and 3 < below < 4 and above >= 0.0
    assert interval_error({"rate": 100.0, "ci95": [96.3, 99.99999999999999]})[1] == 0.0
    assert interval_error({"rate": 0.0, "ci95": [1e-15, 3.7]}) == [0.0, 3.7]


def test_outcome_counts_say_what_each_episode_ended_in():
    from experiments.report import outcome_counts

    base = {
        "success": False,
        "raw_success": False,
        "valid": True,
        "invalid_reason": None,
        "object_shift": 0.0,
        "tilt_deg": 0.0,
    }
    rows = [
        base | {"success": True, "raw_success": True},
        base | {"raw_success": True},
        base | {"object_shift": 0.06},
        base | {"tilt_deg": 40.0},
        base,
        base | {"valid": False, "invalid_reason": "hands_collide"},
        base | {"object_shift": 0.049},
    ]
    assert outcome_counts(rows) == {
        "success": 1,
        "relabelled": 1,
        "dragged": 1,
        "tilted": 1,
        "short": 2,
        "hands_collide": 1,
    }


def test_each_efficiency_point_counts_its_outcomes_and_the_report_tabulates_ours(tmp_path):
    """A dip made of drags shows as drags in the report, not as a bare lower rate."""
    from experiments.cells import efficiency_cell
    from experiments.config import EvalSettings, ExperimentConfig
    from experiments.pipeline import EpisodeLog, Experiment
    from experiments.report import collect_summaries, efficiency_steps, markdown

    config = ExperimentConfig(
        name="curve",
        tasks=("unfolding",),
        table1=(),
        table2=(),
        budgets=(0, 1),
        eval=EvalSettings(efficiency_episodes=4),
    )
    exp = Experiment(config, tmp_path)
    row = {
        "success": False,
        "raw_success": False,
        "valid": True,
        "invalid_reason": None,
        "object_shift": 0.0,
        "tilt_deg": 0.0,
    }
    won = {"success": True, "raw_success": True}
    ends = {0: [won] * 3 + [{}], 1: [won] + [{"object_shift": 0.08}] * 3}  # b = 1 dips by dragging
    for method in ("ours", "dualafford"):
        for budget, changes in ends.items():
            log = EpisodeLog(exp.episode_path(efficiency_cell(method, "unfolding", budget)))
            for i, change in enumerate(changes):
                log.append({"index": i} | row | change)
    s = collect_summaries(exp)
    outcomes = [p["outcomes"] for p in s["efficiency"]["ours"]["unfolding"]]
    assert outcomes == [{"success": 3, "short": 1}, {"success": 1, "dragged": 3}]
    text = markdown(s, exp, {}, [], efficiency_steps(exp))
    for line in ("| unfolding | success | 3 | 1 |", "| unfolding | dragged | 0 | 3 |", "| unfolding | short | 1 | 0 |"):
        assert line in text


def test_every_row_a_config_can_name_has_one_label():
    """Rows are named through ``experiments.rows``: each key a config, a cell plan or an
    efficiency curve can use has its label there, and no two rows read alike."""
    from experiments.cells import EFFICIENCY_METHODS, TABLE1_METHODS, TABLE1_ORACLES, TABLE2_VARIANTS
    from experiments.rows import LABELS, ROWS

    assert {*TABLE1_METHODS, *TABLE1_ORACLES, *TABLE2_VARIANTS, *EFFICIENCY_METHODS} == set(ROWS)
    assert len(set(LABELS.values())) == len(LABELS)
