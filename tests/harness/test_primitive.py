"""The action primitive on real physics: validity checks, the dual check, determinism."""

import dataclasses

import numpy as np
import pytest

from biadapt.rotations import gripper_rotation
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.oracle import oracle_actions
from sim_harness.primitive import GripperAction

pytestmark = pytest.mark.scene


def _reset(env, obj="pen-0", task="uncapping", seed=3):
    return env.reset(seed=seed, options={"object": obj, "task": task})


def test_oracle_uncapping_needs_both_hands(env):
    _reset(env)
    _, reward, terminated, truncated, info = env.step(oracle_actions(env))
    assert info["valid"] and info["raw_success"] and info["success"] and reward == 1.0
    assert info["solo1_success"] is False and info["solo2_success"] is False
    assert terminated and not truncated


def test_dual_check_relabels_a_one_hand_success():
    """With a frictionless cap joint, pulling the cap alone already uncaps: relabelled."""
    from sim_harness.assets import build_instance

    asset = build_instance("pen", 0)
    loose = dataclasses.replace(asset, joint=dataclasses.replace(asset.joint, friction=0.0, damping=0.0))
    env = BimanualEnv()
    env.reset(seed=3, options={"object": loose, "task": "uncapping"})
    _, _, _, _, info = env.step(oracle_actions(env))
    assert info["raw_success"] and info["solo1_success"] and not info["success"]
    unchecked = BimanualEnv(EnvConfig(dual_check=False))
    unchecked.reset(seed=3, options={"object": loose, "task": "uncapping"})
    assert unchecked.step(oracle_actions(unchecked))[4]["success"]


def test_start_overlapping_the_object_is_early_contact(env):
    observation, _ = _reset(env)
    first, _ = oracle_actions(env)
    # A horizontal approach whose standoff pose already has the open fingers in the body.
    centre = observation.points[observation.point_parts == 1].mean(axis=0)
    rotation = gripper_rotation([0, 1, 0], [1, 0, 0])
    overlapping = GripperAction(point=centre + rotation[:, 0] * 0.10, rotation=rotation)
    info = env.step((first, overlapping))[4]
    assert not info["valid"] and info["invalid_reason"] == "early_contact" and not info["success"]


def _pushed_in(action: GripperAction, depth: float) -> GripperAction:
    return GripperAction(point=action.point + action.rotation[:, 0] * depth, rotation=action.rotation)


def test_palm_driven_into_the_object_is_invalid():
    env = BimanualEnv(EnvConfig(dual_check=False))
    env.reset(seed=0, options={"object": "marker-2", "task": "uncapping"})
    for index, action in enumerate(oracle_actions(env)):
        pair = [None, None]
        pair[index] = action
        assert env.step(tuple(pair))[4]["valid"]
        pair[index] = _pushed_in(action, 0.07)  # past the fingers: the palm meets the marker
        assert env.step(tuple(pair))[4]["invalid_reason"] == "palm_collision"


def test_fingers_driven_through_the_object_is_penetration():
    """The guard against solver failure: at PhysX's default 10 / 1 iterations fingers driven
    7 cm into the object sink into it (at the harness's converged 100 / 20 the contact holds)."""
    from sim_harness.scene import PhysicsConfig

    env = BimanualEnv(
        EnvConfig(dual_check=False, physics=PhysicsConfig(solver_position_iterations=10, solver_velocity_iterations=1))
    )
    env.reset(seed=0, options={"object": "scissors-1", "task": "closing"})
    first, _ = oracle_actions(env)
    assert env.step((first, None))[4]["valid"]
    assert env.step((_pushed_in(first, 0.07), None))[4]["invalid_reason"] == "penetration"


def test_hands_colliding_is_invalid(env):
    _reset(env)
    first, _ = oracle_actions(env)
    same_place = GripperAction(point=first.point + [0, 0, 0.001], rotation=first.rotation)
    info = env.step((first, same_place))[4]
    assert info["invalid_reason"] == "hands_collide"


def test_same_seed_same_everything(env):
    obs_a, _ = _reset(env, seed=11)
    actions = oracle_actions(env)
    info_a = env.step(actions)[4]
    other = BimanualEnv()
    obs_b, _ = other.reset(seed=11, options={"object": "pen-0", "task": "uncapping"})
    info_b = other.step(oracle_actions(other))[4]
    assert np.array_equal(obs_a.points, obs_b.points) and np.array_equal(obs_a.rgb, obs_b.rgb)
    assert info_a == info_b
    # A repeated step from the same reset restores the snapshot, but PhysX's contact caches
    # are not part of it: the same trial then agrees in outcome, not to the last bit.
    again = env.step(actions)[4]
    assert (again["valid"], again["success"]) == (info_a["valid"], info_a["success"])
    assert abs(again["joint_delta"] - info_a["joint_delta"]) < 0.01


def test_pull_keeps_orientation():
    env = BimanualEnv(EnvConfig(dual_check=False))  # the last trial run is then the pair's
    _reset(env)
    actions = oracle_actions(env)
    env.step(actions)
    for hand, action in zip(env.sim.hands, actions, strict=True):
        rotation = hand.palm.entity_pose.to_transformation_matrix()[:3, :3]
        angle = np.degrees(np.arccos(np.clip((np.trace(rotation.T @ action.rotation) - 1) / 2, -1, 1)))
        assert angle < 10, f"{hand.name} turned {angle:.1f} deg while pulling"


def test_gripper_rotation_axes():
    rotation = gripper_rotation([0, 0, -1], [0, 1, 0])
    assert np.allclose(rotation[:, 0], [0, 0, -1]) and np.allclose(rotation[:, 1], [0, 1, 0])
