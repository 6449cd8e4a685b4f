"""The PartNet-Mobility loader on a tiny folder in that layout, loaded in SAPIEN too."""

import numpy as np
import pytest
import trimesh

from sim_harness.assets.partnet import load_partnet
from sim_harness.assets.sapien_io import load_articulation, physics_scene

MOBILITY = """<?xml version="1.0"?>
<robot name="partnet_mini">
  <link name="base"/>
  <link name="link_1">
    <visual name="body"><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/original-1.obj"/></geometry></visual>
    <collision><origin xyz="0 0 0"/><geometry><mesh filename="textured_objs/original-1.obj"/></geometry></collision>
  </link>
  <link name="link_0">
    <visual name="lid"><origin xyz="0.1 0 0.01"/><geometry><mesh filename="textured_objs/original-2.obj"/></geometry></visual>
    <collision><origin xyz="0.1 0 0.01"/><geometry><mesh filename="textured_objs/original-2.obj"/></geometry></collision>
  </link>
  <joint name="joint_1" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><child link="link_1"/><parent link="base"/></joint>
  <joint name="joint_0" type="revolute">
    <origin xyz="-0.1 0 0.02" rpy="0 0 0"/><axis xyz="0 -1 0"/><child link="link_0"/><parent link="link_1"/>
    <limit lower="0" upper="1.8"/>
  </joint>
</robot>
"""


@pytest.fixture
def partnet_folder(tmp_path):
    folder = tmp_path / "10101"
    (folder / "textured_objs").mkdir(parents=True)
    trimesh.creation.box([0.2, 0.25, 0.04]).export(folder / "textured_objs" / "original-1.obj")
    trimesh.creation.box([0.2, 0.25, 0.02]).export(folder / "textured_objs" / "original-2.obj")
    (folder / "mobility.urdf").write_text(MOBILITY)
    (folder / "semantics.txt").write_text("link_0 hinge lid\nlink_1 static base_body\n")
    return folder


def test_partnet_folder_becomes_an_object_asset(partnet_folder):
    asset = load_partnet(partnet_folder, "laptop", joint_type="revolute", part_label="lid")
    assert (asset.base_link, asset.moving_link) == ("link_1", "link_0")
    assert asset.joint.type == "revolute" and asset.joint.axis == [0.0, -1.0, 0.0]
    assert asset.joint.origin == [-0.1, 0.0, 0.02] and (asset.joint.lower, asset.joint.upper) == (0.0, 1.8)
    assert asset.keypoints.keys() == {"pivot", "base_tip", "moving_tip", "base_grip", "moving_grip"}
    # The lid's tip is its far edge, 0.2 m from the hinge, in the lid's own frame.
    tip = np.asarray(asset.keypoints["moving_tip"].xyz)
    assert asset.keypoints["moving_tip"].link == "link_0" and tip[0] == pytest.approx(0.2)
    assert asset.spawn_height == pytest.approx(0.02)
    assert asset.extents["object"] == pytest.approx([0.2, 0.25, 0.06])  # base z -0.02..0.02, lid 0.02..0.04
    assert 0 < asset.grasps["moving"].width <= 0.08


def test_partnet_asset_loads_in_sapien(partnet_folder):
    asset = load_partnet(partnet_folder, "laptop")
    scene = physics_scene()
    articulation = load_articulation(scene, asset, q=0.5)
    assert articulation.get_qpos()[0] == pytest.approx(0.5)
    np.testing.assert_allclose(articulation.get_qlimit(), [[0.0, 1.8]])


def test_partnet_errors_are_clear(partnet_folder, tmp_path):
    with pytest.raises(ValueError, match="no movable joint of type prismatic"):
        load_partnet(partnet_folder, "pen", joint_type="prismatic")
    with pytest.raises(FileNotFoundError, match="mobility.urdf"):
        load_partnet(tmp_path, "pen")
