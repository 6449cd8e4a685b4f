"""The client's feasibility check judges, on the rendered cloud alone, what the simulator's
contact guard then finds; and a feasible-only policy executes the best-ranked pair it passes."""

import numpy as np
import pytest

from biadapt.hand import TCP_OFFSET
from client import ProposedAction
from client.feasibility import FeasibilityCheck, first_feasible

CHECK = FeasibilityCheck()
FORWARD_X = np.eye(3)  # forward +x, fingers along y, up z


def _reset_box(env, fraction: float):
    """box-0 for opening with its lid at ``fraction`` of the joint range; the robot's view."""
    env.reset(seed=1, options={"object": "box-0", "task": "opening"})
    joint = env.asset.joint
    options = {
        "object": "box-0",
        "task": "opening",
        "joint_value": joint.lower + fraction * (joint.upper - joint.lower),
    }
    return env.reset(seed=1, options=options)[0].robot_view()


def _hands(pair) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.asarray(a.point), np.asarray(a.rotation)) for a in pair]


@pytest.mark.scene
def test_the_cloud_shows_the_lid_in_the_base_hands_way_before_the_guard_finds_it(env):
    """Lid 45% open: the base hand's top-down approach to the front rim runs into the lid
    (``biadapt check solvable`` says so from the meshes); the cloud check sees it in the
    observed points, and the primitive ends the trial as an early contact."""
    from sim_harness.oracle import oracle_actions

    observation = _reset_box(env, 0.45)
    hands = _hands(oracle_actions(env))
    assert [CHECK.cloud_in_approach(observation.points, p, r) > 0 for p, r in hands] == [False, True]
    assert CHECK.verdict(hands, observation.points, "opening") == "cloud_in_approach"
    _reset_box(env, 0.45)
    assert env.step(oracle_actions(env))[4]["invalid_reason"] == "early_contact"


@pytest.mark.scene
def test_a_lid_opened_out_of_the_way_passes_both_checks_and_the_trial_is_valid(env):
    from sim_harness.oracle import oracle_actions

    observation = _reset_box(env, 0.75)
    assert CHECK.verdict(_hands(oracle_actions(env)), observation.points, "opening") is None
    _reset_box(env, 0.75)
    assert env.step(oracle_actions(env))[4]["valid"]


@pytest.mark.scene
def test_a_closed_lid_puts_the_hands_into_each_other(env):
    """Lid shut: the lid hand and the base hand reach for the same front edge."""
    from sim_harness.oracle import oracle_actions

    _reset_box(env, 0.0)
    assert CHECK.hands_overlap(_hands(oracle_actions(env)), "opening")


def test_a_wall_in_the_approach_is_seen_and_one_behind_the_contact_is_not():
    point = np.zeros(3)
    wall = np.stack(np.meshgrid([-0.05], np.linspace(-0.05, 0.05, 11), np.linspace(-0.02, 0.02, 5)), -1).reshape(-1, 3)
    assert CHECK.cloud_in_approach(wall, point, FORWARD_X) > 0  # 5 cm short of the contact, in the fingers' path
    # Past the contact (where the fingers end up) and beside the hand, it is out of the early approach.
    assert CHECK.cloud_in_approach(wall + [0.06, 0, 0], point, FORWARD_X) == 0
    assert CHECK.cloud_in_approach(wall + [0, 0.3, 0], point, FORWARD_X) == 0
    # The palm trails TCP_OFFSET behind the fingertips: a wall there is in its way too.
    assert CHECK.cloud_in_approach(wall - [TCP_OFFSET, 0, 0], point, FORWARD_X) > 0
    # A point on the axis passes between the open fingers.
    assert CHECK.cloud_in_approach(np.array([[-0.05, 0.0, 0.0]]), point, FORWARD_X) == 0


def test_hands_apart_do_not_overlap_and_hands_at_one_point_do():
    facing = np.diag([-1.0, -1.0, 1.0])  # the second hand comes from the other side
    assert not CHECK.hands_overlap([(np.zeros(3), FORWARD_X), (np.array([0.0, 0.6, 0.0]), FORWARD_X)], "opening")
    assert CHECK.hands_overlap([(np.zeros(3), FORWARD_X), (np.zeros(3), facing)], "opening")


def _proposed(point, rotation, other_point) -> ProposedAction:
    z = np.zeros(3)
    return ProposedAction(point, rotation, np.zeros(4), other_point, FORWARD_X, np.zeros(4), z, z, 0.0, 0.0, 0.0, None)


def test_first_feasible_is_the_best_ranked_pair_that_passes_else_none():
    blocked = _proposed(np.zeros(3), FORWARD_X, np.array([0.0, 0.6, 0.0]))
    tangled = _proposed(np.array([0.0, 0.6, 0.0]), FORWARD_X, np.array([0.0, 0.6, 0.0]))
    clear = _proposed(np.array([0.0, 0.0, 1.0]), FORWARD_X, np.array([0.0, 0.6, 1.0]))
    cloud = np.array([[-0.05, 0.046, 0.0]])  # in the way of the first pair's first hand's left finger only
    assert first_feasible([blocked, tangled, clear], cloud, "opening") == 2
    assert first_feasible([blocked, tangled], cloud, "opening") is None
