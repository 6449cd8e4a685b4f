"""Real physics: the objects load in SAPIEN 3, rest still, and need two hands."""

import numpy as np
import pytest

from sim_harness.assets import CATEGORIES, build_instance, get_category
from sim_harness.assets.checks import pull, rest_drift
from sim_harness.assets.sapien_io import load_articulation, physics_scene

pytestmark = pytest.mark.scene


@pytest.mark.parametrize("category", CATEGORIES)
def test_loads_with_declared_limits_and_rests(category, cache):
    for index in (0, 7):
        asset = build_instance(category, index, cache_dir=cache)
        scene = physics_scene()
        articulation = load_articulation(scene, asset)
        assert {link.get_name() for link in articulation.get_links()} == {asset.base_link, asset.moving_link}
        (joint,) = articulation.get_active_joints()
        assert joint.get_name() == asset.joint.name
        np.testing.assert_allclose(articulation.get_qlimit(), [[asset.joint.lower, asset.joint.upper]], atol=1e-5)
        total = sum(link.get_mass() for link in articulation.get_links())
        assert total == pytest.approx(asset.mass, rel=1e-3)
        drift, joint_drift, speed = rest_drift(asset, seconds=2.0)
        assert drift < 1e-3 and joint_drift < 1e-3 and speed < 1e-2, (asset.instance_id, drift, joint_drift, speed)


@pytest.mark.parametrize("category", ["laptop", "box"])
def test_partly_open_lids_stay_roughly_put(category, cache):
    asset = build_instance(category, 2, cache_dir=cache)
    drift, joint_drift, _ = rest_drift(asset, seconds=1.0, q=0.35 * asset.joint.upper)
    assert drift < 1e-3 and joint_drift < 0.1, joint_drift


@pytest.mark.parametrize("category", CATEGORIES)
def test_one_hand_drags_two_hands_open(category, cache):
    asset = build_instance(category, 1, cache_dir=cache)
    revolute = get_category(category).family == "revolute"
    q0 = 0.3 * asset.joint.upper if category in ("laptop", "box") else 0.0
    solo = pull(asset, ("moving",), q=q0)
    both = pull(asset, ("base", "moving"), q=q0)
    threshold = 0.1 * asset.joint.upper if revolute else 0.05  # the paper's success criteria
    assert both.joint_delta > threshold, both
    # Lids: since parts weigh their volume (procgen-v6) the base stays put under one hand, which
    # lifts a lid about half as far as two hands do (an open question for the lid tasks: the
    # dual check relabels such lifts when they pass the criterion).
    share = 0.7 if category in ("laptop", "box") else 0.5
    assert solo.joint_delta < share * both.joint_delta, (solo, both)
    if not revolute:
        assert solo.joint_delta < 0.05 and solo.base_shift > 0.05, solo
