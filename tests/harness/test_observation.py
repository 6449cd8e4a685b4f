"""The camera's depth, back-projection and point cloud against the simulated geometry."""

import numpy as np
import pytest
import trimesh

from biadapt.observation import BASE_PART, GROUND_TRUTH_FIELDS, MOVING_PART, Observation, backproject
from models.correspondence.synthetic import synthetic_observation


def _distance_to_object_surface(sim, points: np.ndarray) -> np.ndarray:
    """Distance to the nearest convex collision piece's boundary, from its face planes
    (exact for points on or inside a piece, a lower bound just outside one)."""
    best = np.full(len(points), np.inf)
    for link in sim.object.get_links():
        for shape in link.get_collision_shapes():
            pose = (link.entity_pose * shape.get_local_pose()).to_transformation_matrix()
            mesh = trimesh.Trimesh(shape.get_vertices() * shape.get_scale(), shape.get_triangles()).apply_transform(
                pose
            )
            offsets = np.einsum("fk,fk->f", mesh.face_normals, mesh.triangles[:, 0])
            signed = (points @ mesh.face_normals.T - offsets).max(axis=1)
            best = np.minimum(best, np.abs(signed))
    return best


def test_backprojected_depth_lands_on_the_surface(env):
    observation, _ = env.reset(seed=2, options={"object": "scissors-1", "task": "unfolding"})
    rng = np.random.default_rng(0)
    pick = rng.choice(len(observation.points), 400, replace=False)
    world = backproject(
        observation.point_pixels[pick], observation.depth, observation.intrinsics, observation.cam_to_world
    )
    assert np.allclose(world, observation.points[pick], atol=1e-5)
    distance = _distance_to_object_surface(env.sim, world)
    assert np.percentile(distance, 99) < 0.002, (
        f"99th percentile {np.percentile(distance, 99) * 1000:.2f} mm off the mesh"
    )


def test_observation_shapes_labels_and_keypoints(env):
    observation, _ = env.reset(seed=4, options={"object": "pen-2", "task": "uncapping"})
    assert observation.rgb.shape == (448, 448, 3) and observation.rgb.dtype == np.uint8
    assert observation.depth.shape == (448, 448) and observation.points.shape == (8192, 3)
    assert set(np.unique(observation.point_parts)) == {1, 2}
    assert np.all(observation.depth[observation.part_mask > 0] > 0)
    assert observation.mask.dtype == np.bool_ and np.array_equal(observation.mask, observation.part_mask > 0)
    # Normals point towards the camera.
    eye = observation.cam_to_world[:3, 3]
    facing = np.sum(observation.point_normals * (eye - observation.points), axis=1)
    assert np.mean(facing > 0) > 0.99
    # Each keypoint's pixel lies on its own part in the renderer's segmentation (the pen's axis
    # points project inside its silhouette; the joint, where cap meets body, on the object).
    part_of = {env.asset.base_link: BASE_PART, env.asset.moving_link: MOVING_PART}
    for name, (u, v) in observation.meta["keypoints_px"].items():
        label = observation.part_mask[int(round(v)), int(round(u))]
        assert label == part_of[env.asset.keypoints[name].link] if name != "joint" else label > 0, (name, label)
    assert set(observation.meta["keypoints_px"]) == {"body_end", "body_grip", "cap_end", "cap_grip", "joint"}


@pytest.mark.subprocess
def test_a_missing_renderer_says_how_to_fix_it(monkeypatch):
    import subprocess
    import sys

    code = "import sim_harness.render as r; r.create_scene()"
    env = {"VK_ICD_FILENAMES": "/nonexistent/icd.json", "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0
    assert "RenderDeviceError" in out.stderr and "setup_vulkan.sh" in out.stderr


def test_robot_view_drops_ground_truth_and_npz_keeps_what_there_is(tmp_path):
    full = synthetic_observation("syn-scissors", seed=1)
    view = full.robot_view()
    assert full.has_ground_truth and not view.has_ground_truth
    assert all(getattr(view, name) is None for name in GROUND_TRUTH_FIELDS)
    assert np.array_equal(view.mask, full.mask) and np.array_equal(view.points, full.points)
    for name, obs in (("full", full), ("view", view)):
        obs.save(tmp_path / f"{name}.npz")
        back = Observation.load(tmp_path / f"{name}.npz")
        assert back.has_ground_truth == obs.has_ground_truth and back.meta == obs.meta
        assert np.array_equal(back.mask, obs.mask) and back.mask.dtype == np.bool_
    # A file written before the object mask existed: its mask comes from the part mask.
    np.savez_compressed(
        tmp_path / "old.npz",
        **{
            k: getattr(full, k)
            for k in ("rgb", "depth", "intrinsics", "cam_to_world", "part_mask", "points", "point_parts")
        },
    )
    old = Observation.load(tmp_path / "old.npz")
    assert np.array_equal(old.mask, full.part_mask > 0) and old.meta is None


def test_a_mask_that_does_not_fit_the_image_is_refused():
    full = synthetic_observation("syn-scissors", seed=1)
    with pytest.raises(ValueError, match="mask has shape"):
        Observation(full.rgb, full.depth, full.intrinsics, full.cam_to_world, full.mask[:10], full.points)
