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

import dataclasses

import numpy as np
import pytest

from biadapt.hand import TCP_OFFSET
from biadapt.rotations import gripper_rotation
from sim_harness.assets.asset import JointInfo
from sim_harness.primitive import (
    TOUCH_DISTANCE,
    GripperAction,
    PrimitiveConfig,
    TrialOutcome,
    _HandPlan,
    approach_gap,
    contact_is_early,
    steps_per_240hz_step,
)
from sim_harness.tasks import TASK_REGISTRY, SuccessCriteria, get_sim_task

REVOLUTE = ("unfolding", "opening", "closing")
PRISMATIC = ("uncapping", "capping")
HINGE = JointInfo(
    "hinge", "revolute", [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], lower=-0.5, upper=1.5, friction=0.6, damping=2.4
)  # range 2 rad
SLIDER = JointInfo(
    "slider", "prismatic", [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], lower=0.0, upper=0.2, friction=0.6, damping=60.0
)


def test_the_criteria_are_the_papers_and_ours():
    criteria = SuccessCriteria()
    assert criteria.revolute_fraction == 0.10  # paper, Task Formulation: "exceed 0.10 times the joint's range"
    assert criteria.prismatic_distance == 0.05  # paper, Task Formulation: "separated or drawn ... by over 0.05 m"
    assert criteria.max_tilt_deg == 30.0  # ours: the number for the paper's "does not fall or flip"
    assert criteria.max_object_shift == 0.05  # ours: less than each hand's 0.08-0.10 m pull (docs/decisions.md)
    assert {name: task.criteria for name, task in TASK_REGISTRY.items()} == dict.fromkeys(
        REVOLUTE + PRISMATIC, criteria
    )


def test_the_primitives_margins_are_pinned():
    """Ours (README "The simulation", Action primitive): the numbers an invalid trial is judged by."""
    config = PrimitiveConfig()
    assert (config.standoff, config.contact_margin, config.insertion) == (0.10, 0.025, 0.012)
    assert config.penetration_tolerance == 0.006 and TOUCH_DISTANCE == 0.0005
    assert (config.approach_steps, config.close_steps, config.pull_steps, config.settle_steps) == (80, 40, 120, 30)
    assert config.total_steps == 270 and config.contact_check_every == 2


def test_the_settings_cannot_change_under_a_running_trial():
    """Shared by every task and trial, so frozen: a loosened copy is a new object, never an edit."""
    for settings in (PrimitiveConfig(), SuccessCriteria(), GripperAction(np.zeros(3), np.eye(3))):
        field = dataclasses.fields(settings)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(settings, field, getattr(settings, field))


def _outcome(joint_delta: float, shift: float = 0.0, tilt: float = 0.0, reason: str | None = None) -> TrialOutcome:
    return TrialOutcome(
        valid=reason is None,
        invalid_reason=reason,
        joint_delta=joint_delta,
        object_shift=shift,
        tilt_deg=tilt,
        n_contacts=2,
    )


def _success(task: str, moved: float, **kwargs) -> bool:
    """``moved``: how far the joint went the task's way (radians or metres)."""
    sim_task = get_sim_task(task)
    joint = HINGE if sim_task.spec.joint_type == "revolute" else SLIDER
    return sim_task.is_success(_outcome(sim_task.spec.direction * moved, **kwargs), joint)


@pytest.mark.parametrize("task", REVOLUTE)
def test_a_revolute_joint_must_turn_more_than_a_tenth_of_its_range(task):
    span = HINGE.upper - HINGE.lower
    assert not _success(task, 0.09 * span) and not _success(task, 0.10 * span)  # "exceed": exactly 0.10 is not enough
    assert _success(task, 0.11 * span)
    assert not _success(task, -0.5 * span)  # the wrong way


@pytest.mark.parametrize("task", PRISMATIC)
def test_prismatic_parts_must_move_more_than_5_cm(task):
    assert not _success(task, 0.049) and not _success(task, 0.05)  # "by over 0.05 m"
    assert _success(task, 0.051)
    assert not _success(task, -0.1)  # the wrong way


@pytest.mark.parametrize("task", REVOLUTE + PRISMATIC)
def test_the_object_must_not_be_dragged_5_cm_nor_tip_30_deg(task):
    moved = 0.15 * (HINGE.upper - HINGE.lower) if task in REVOLUTE else 0.08  # well past the joint threshold
    assert _success(task, moved, shift=0.049) and not _success(task, moved, shift=0.051)
    assert _success(task, moved, tilt=29.0) and not _success(task, moved, tilt=31.0)
    assert not _success(task, moved, shift=0.05) and not _success(task, moved, tilt=30.0)  # "less than"
    assert not _success(task, moved, reason="palm_collision")  # an invalid trial is never a success


def test_a_touch_4_cm_short_of_the_contact_point_is_early_and_1_5_cm_is_not():
    config = PrimitiveConfig()
    assert contact_is_early(0.04, config) and contact_is_early(0.026, config)
    assert not contact_is_early(config.contact_margin, config)  # the last 2.5 cm begin at 2.5 cm
    assert (
        not contact_is_early(0.015, config)
        and not contact_is_early(0.024, config)
        and not contact_is_early(-0.005, config)
    )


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


@pytest.mark.parametrize("task", REVOLUTE + PRISMATIC)
def test_the_joint_starts_inside_the_tasks_window(task):
    """Opening 35-55% open, closing 60-90%, unfolding 0-8%, capping 60-80%, uncapping closed."""
    sim_task = get_sim_task(task)
    joint = HINGE if sim_task.spec.joint_type == "revolute" else SLIDER
    span = joint.upper - joint.lower
    lo, hi = (joint.lower + f * span for f in sim_task.start_fraction)
    starts = [sim_task.initial_joint_value(joint, np.random.default_rng(seed)) for seed in range(20)]
    assert all(lo <= q <= hi for q in starts) and (lo == hi or len(set(starts)) == 20), (lo, hi, starts)


def test_a_hand_moves_from_the_standoff_through_the_point_then_pulls_10_cm():
    """The waypoints of one hand (flange positions): 0.10 m behind the fingertip target, 1.2 cm
    past the contact point, then the task's pull; no scene is needed to plan them."""
    rotation = gripper_rotation([0.0, 0.0, -1.0], [0.0, 1.0, 0.0])  # from above, fingers along y
    point = np.array([0.1, 0.2, 0.3])
    plan = _HandPlan.make(None, GripperAction(point, rotation), "uncapping", PrimitiveConfig())
    down = np.array([0.0, 0.0, -1.0])
    assert np.allclose(plan.start, point - down * (TCP_OFFSET + 0.10))
    assert np.allclose(plan.grasp, point - down * (TCP_OFFSET - 0.012))
    assert np.allclose(plan.pull - plan.grasp, rotation @ [0.0, 0.0, 1.0] * 0.10)  # uncapping pulls along the hand's z


def test_a_finer_time_step_is_any_whole_divisor_of_240_hz():
    assert [steps_per_240hz_step(1 / (240 * k)) for k in (1, 2, 3, 121)] == [1, 2, 3, 121]
    for rate in (100, 300, 250):
        with pytest.raises(ValueError, match="whole number"):
            steps_per_240hz_step(1 / rate)
