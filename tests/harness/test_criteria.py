"""The success criteria and the primitive's margins, pinned as numbers and tested at their
boundaries on hand-built outcomes (no SAPIEN scene: the fast tier).

Sources: the joint thresholds are the paper's (``../shared/paper/bi-adapt.tex``, "Task
Formulation": a revolute joint turns by more than 0.10 of its range, a prismatic joint's parts
separate or approach by more than 0.05 m). "Does not fall or flip" is the paper's too, but it
gives no number: the 30 deg tilt, the 5 cm drag limit and the early-contact window (the last
2.5 cm of the approach) are this harness's own (README "The simulation" and "Departures from
the paper"; ``sim_harness/tasks/base.py``, ``sim_harness/primitive.py``). Changing any of them
is a new harness (``tests/harness/test_harness_version.py``).
"""

from __future__ import annotations

import pytest

from sim_harness.assets.asset import JointInfo
from sim_harness.primitive import TOUCH_DISTANCE, PrimitiveConfig, TrialOutcome, approach_gap, contact_is_early
from sim_harness.tasks import TASK_REGISTRY, SuccessCriteria, get_sim_task

REVOLUTE = ("unfolding", "opening", "closing")
PRISMATIC = ("uncapping", "capping")
HINGE = JointInfo("hinge", "revolute", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], lower=-0.5, upper=1.5, friction=0.6, damping=2.4)  # range 2 rad
SLIDER = JointInfo("slider", "prismatic", [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], lower=0.0, upper=0.2, friction=0.6, damping=60.0)


def test_the_criteria_are_the_papers_and_ours():
    criteria = SuccessCriteria()
    assert criteria.revolute_fraction == 0.10  # paper, Task Formulation: "exceed 0.10 times the joint's range"
    assert criteria.prismatic_distance == 0.05  # paper, Task Formulation: "separated or drawn ... by over 0.05 m"
    assert criteria.max_tilt_deg == 30.0  # ours: the number for the paper's "does not fall or flip"
    assert criteria.max_object_shift == 0.05  # ours: half of each hand's 0.10 m pull (README, Departures)
    assert {name: task.criteria for name, task in TASK_REGISTRY.items()} == dict.fromkeys(REVOLUTE + PRISMATIC, criteria)


def test_the_primitives_margins_are_pinned():
    """Ours (README "The simulation", Action primitive): the numbers an invalid trial is judged by."""
    config = PrimitiveConfig()
    assert (config.standoff, config.contact_margin, config.insertion) == (0.10, 0.025, 0.012)
    assert config.penetration_tolerance == 0.006 and TOUCH_DISTANCE == 0.0005
    assert (config.approach_steps, config.close_steps, config.pull_steps, config.settle_steps) == (80, 40, 120, 30)
    assert config.contact_check_every == 2


def _outcome(joint_delta: float, shift: float = 0.0, tilt: float = 0.0, reason: str | None = None) -> TrialOutcome:
    return TrialOutcome(valid=reason is None, invalid_reason=reason, joint_delta=joint_delta, object_shift=shift, tilt_deg=tilt,
                        n_contacts=2)


def _success(task: str, moved: float, **kwargs) -> bool:
    """``moved``: how far the joint went the task's way (radians or metres)."""
    sim_task = get_sim_task(task)
    joint = HINGE if sim_task.spec.joint_type == "revolute" else SLIDER
    return sim_task.is_success(_outcome(sim_task.spec.direction * moved, **kwargs), joint)


@pytest.mark.parametrize("task", REVOLUTE)
def test_a_revolute_joint_must_turn_more_than_a_tenth_of_its_range(task):
    span = HINGE.upper - HINGE.lower
    assert not _success(task, 0.09 * span)
    assert _success(task, 0.11 * span)
    assert not _success(task, -0.5 * span)  # the wrong way


@pytest.mark.parametrize("task", PRISMATIC)
def test_prismatic_parts_must_move_more_than_5_cm(task):
    assert not _success(task, 0.049)
    assert _success(task, 0.051)
    assert not _success(task, -0.1)  # the wrong way


@pytest.mark.parametrize("task", REVOLUTE + PRISMATIC)
def test_the_object_must_not_be_dragged_5_cm_nor_tip_30_deg(task):
    moved = 0.15 * (HINGE.upper - HINGE.lower) if task in REVOLUTE else 0.08  # well past the joint threshold
    assert _success(task, moved, shift=0.049) and not _success(task, moved, shift=0.051)
    assert _success(task, moved, tilt=29.0) and not _success(task, moved, tilt=31.0)
    assert not _success(task, moved, reason="palm_collision")  # an invalid trial is never a success


def test_a_touch_4_cm_short_of_the_contact_point_is_early_and_1_5_cm_is_not():
    config = PrimitiveConfig()
    assert contact_is_early(0.04, config) and contact_is_early(0.026, config)
    assert not contact_is_early(0.015, config) and not contact_is_early(0.024, config) and not contact_is_early(-0.005, config)


def test_the_approach_runs_from_the_standoff_to_past_the_point():
    """The gap the early-contact rule is applied to, step by step (80 steps over 0.112 m)."""
    config = PrimitiveConfig()
    assert approach_gap(0, config) == pytest.approx(0.1 - 0.112 / 80)
    assert approach_gap(79, config) == pytest.approx(-0.012)
    early = [contact_is_early(approach_gap(i, config), config) for i in range(config.approach_steps)]
    assert early == [True] * 53 + [False] * 27  # 53 steps cover 0.0742 m: 2.58 cm are left; 54 leave 2.44 cm
    fine = config.for_timestep(1 / 480)  # the same path in twice the steps
    assert approach_gap(105, fine) == pytest.approx(approach_gap(52, config))
    assert approach_gap(104, fine) == pytest.approx(approach_gap(52, config) + 0.112 / 160)
