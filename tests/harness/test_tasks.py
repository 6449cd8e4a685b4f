"""Success detectors on real physics: joints moved by hand, toppled objects, small motions."""

import numpy as np
import pytest
import sapien

from sim_harness.primitive import StateProbe
from sim_harness.tasks import TASK_REGISTRY, get_sim_task

FAMILY_OBJECT = {"revolute": "scissors-0", "prismatic": "pen-0"}


def _past(joint, factor: float) -> float:
    """``factor`` times the paper's threshold, as literal numbers (not the code's own
    ``required_change``): 0.10 of a revolute range, 0.05 m of a prismatic one."""
    return factor * (0.10 * (joint.upper - joint.lower) if joint.type == "revolute" else 0.05)


def _start(env, task):
    joint_type = get_sim_task(task).spec.joint_type
    env.reset(seed=1, options={"object": FAMILY_OBJECT[joint_type], "task": task})
    return StateProbe(env.sim)


def _move_joint(env, delta):
    env.sim.set_joint_value(env.sim.joint_value() + delta)
    env.sim.step(5)


@pytest.mark.parametrize("task", sorted(TASK_REGISTRY))
def test_joint_moved_past_threshold_is_success(env, task):
    sim_task = get_sim_task(task)
    probe = _start(env, task)
    _move_joint(env, sim_task.spec.direction * _past(env.asset.joint, 1.5))
    assert sim_task.is_success(probe.measure(), env.asset.joint)


@pytest.mark.parametrize("task", sorted(TASK_REGISTRY))
def test_motion_below_threshold_or_wrong_way_fails(env, task):
    sim_task = get_sim_task(task)
    probe = _start(env, task)
    _move_joint(env, sim_task.spec.direction * _past(env.asset.joint, 0.5))
    assert not sim_task.is_success(probe.measure(), env.asset.joint)
    probe = _start(env, task)
    _move_joint(env, -sim_task.spec.direction * _past(env.asset.joint, 1.5))
    assert not sim_task.is_success(probe.measure(), env.asset.joint)


def _turn_object(env, axis_world: np.ndarray, angle: float) -> None:
    """Turns the whole object by ``angle`` about a world axis through its root, lifted clear."""
    root = env.sim.object.get_root_pose()
    half = angle / 2
    turn = sapien.Pose(q=[np.cos(half), *(np.sin(half) * axis_world / np.linalg.norm(axis_world))])
    env.sim.object.set_root_pose(sapien.Pose(np.asarray(root.p) + [0, 0, 0.1]) * turn * sapien.Pose(q=root.q))


def _joint_axis_world(env) -> np.ndarray:
    return env.sim.base_link.entity_pose.to_transformation_matrix()[:3, :3] @ np.asarray(env.asset.joint.axis)


@pytest.mark.parametrize("task", ["unfolding", "uncapping"])
def test_toppled_object_fails_even_when_joint_moved(env, task):
    """Scissors turned over, a pen stood on its end: the joint moved, but the object fell."""
    sim_task = get_sim_task(task)
    probe = _start(env, task)
    sideways = np.cross(_joint_axis_world(env), [0.0, 0.0, 1.0]) if task == "uncapping" else np.array([1.0, 0.0, 0.0])
    _turn_object(env, sideways, np.pi / 2)
    _move_joint(env, sim_task.spec.direction * _past(env.asset.joint, 1.5))
    outcome = probe.measure()
    assert outcome.tilt_deg > 45
    assert not sim_task.is_success(outcome, env.asset.joint)


def test_a_lying_stick_may_roll_about_its_length_but_a_hinged_part_may_not(env):
    """A pen rolled 60 deg about its own length has not fallen (harness 3); scissors rolled
    60 deg about a horizontal axis have."""
    probe = _start(env, "uncapping")
    assert probe.lying_axis is not None
    _turn_object(env, _joint_axis_world(env), np.radians(60))
    rolled = probe.measure()
    assert rolled.tilt_deg < 1.0 and np.degrees(np.arccos(np.clip(probe._up() @ probe.up0, -1, 1))) > 55
    probe = _start(env, "unfolding")
    assert probe.lying_axis is None  # a revolute joint: the base's up axis
    _turn_object(env, np.array([1.0, 0.0, 0.0]), np.radians(60))
    assert probe.measure().tilt_deg > 55


def test_invalid_outcome_is_never_success(env):
    sim_task = get_sim_task("uncapping")
    probe = _start(env, "uncapping")
    _move_joint(env, 0.08)
    outcome = probe.measure("palm_collision")
    assert not outcome.valid and not sim_task.is_success(outcome, env.asset.joint)
