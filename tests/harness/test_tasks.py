"""Success detectors on real physics: joints moved by hand, toppled objects, small motions."""

import numpy as np
import pytest
import sapien

from sim_harness.primitive import StateProbe
from sim_harness.tasks import TASK_REGISTRY, get_sim_task

FAMILY_OBJECT = {"revolute": "scissors-0", "prismatic": "pen-0"}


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
    needed = sim_task.required_change(env.asset.joint)
    _move_joint(env, sim_task.spec.direction * needed * 1.5)
    assert sim_task.is_success(probe.measure(), env.asset.joint)


@pytest.mark.parametrize("task", sorted(TASK_REGISTRY))
def test_motion_below_threshold_or_wrong_way_fails(env, task):
    sim_task = get_sim_task(task)
    probe = _start(env, task)
    needed = sim_task.required_change(env.asset.joint)
    _move_joint(env, sim_task.spec.direction * needed * 0.5)
    assert not sim_task.is_success(probe.measure(), env.asset.joint)
    probe = _start(env, task)
    _move_joint(env, -sim_task.spec.direction * needed * 1.5)
    assert not sim_task.is_success(probe.measure(), env.asset.joint)


@pytest.mark.parametrize("task", ["unfolding", "uncapping"])
def test_toppled_object_fails_even_when_joint_moved(env, task):
    sim_task = get_sim_task(task)
    probe = _start(env, task)
    root = env.sim.object.get_root_pose()
    flipped = sapien.Pose(np.asarray(root.p) + [0, 0, 0.1], [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]) * sapien.Pose(q=root.q)
    env.sim.object.set_root_pose(flipped)
    _move_joint(env, sim_task.spec.direction * sim_task.required_change(env.asset.joint) * 1.5)
    outcome = probe.measure()
    assert outcome.tilt_deg > 45
    assert not sim_task.is_success(outcome, env.asset.joint)


def test_invalid_outcome_is_never_success(env):
    sim_task = get_sim_task("uncapping")
    probe = _start(env, "uncapping")
    _move_joint(env, 0.08)
    outcome = probe.measure("palm_collision")
    assert not outcome.valid and not sim_task.is_success(outcome, env.asset.joint)
