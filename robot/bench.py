"""``biadapt bench cloud``: the hand-written numpy geometry against Open3D, on one frame.

Three steps a frame goes through (medians over repeats, both in the same run):
- back-projection of the object's pixels to a world cloud (``biadapt.observation.backproject``
  vs ``open3d PointCloud.create_from_depth_image``);
- normals at 8192 points (central differences on the depth's position map,
  ``normals_at_pixels``, vs Open3D's k-d tree PCA ``estimate_normals`` + orientation);
- snapping 10 mapped contacts to the nearest cloud point (``nearest_point_index``, brute
  force, vs building an Open3D ``KDTreeFlann`` and querying it).
And the whole conversion of a real frame (``observation_from_rgbd``: cloud, voxel grid,
outlier removal, normals), which has no numpy counterpart here.
"""

from __future__ import annotations

import time

import numpy as np

from biadapt.observation import Observation, backproject, nearest_point_index, normals_at_pixels

N_POINTS, N_SNAPS = 8192, 10


def synthetic_frame(size: int = 448) -> Observation:
    """A 448x448 frame of a 0.3 m sphere before a wall, 1.5 m from a camera at the origin."""
    f = size / (2 * np.tan(np.deg2rad(35) / 2))
    k = np.array([[f, 0, size / 2], [0, f, size / 2], [0, 0, 1]], np.float32)
    v, u = np.mgrid[:size, :size]
    rays = np.stack([(u + 0.5 - size / 2) / f, (v + 0.5 - size / 2) / f, np.ones_like(u, float)], -1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    centre, radius = np.array([0.0, 0.0, 1.5]), 0.3
    b = rays @ centre
    disc = b**2 - (centre @ centre - radius**2)
    hit = disc > 0
    distance = np.where(hit, b - np.sqrt(np.clip(disc, 0, None)), 2.5 / rays[..., 2])
    depth = (distance * rays[..., 2]).astype(np.float32)
    rgb = np.where(hit[..., None], [200, 60, 40], [180, 180, 180]).astype(np.uint8)
    return Observation(
        rgb=rgb,
        depth=depth,
        intrinsics=k,
        cam_to_world=np.eye(4, dtype=np.float32),
        mask=hit,
        points=np.zeros((0, 3), np.float32),
    )


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return round(1000 * float(np.median(times)), 3)


def bench_cloud(frame: Observation | None = None, repeats: int = 20, seed: int = 0) -> dict:
    import open3d as o3d

    from robot.camera import observation_from_rgbd

    frame = frame or synthetic_frame()
    k, pose, depth = frame.intrinsics.astype(np.float64), frame.cam_to_world.astype(np.float64), frame.depth
    h, w = depth.shape
    v, u = np.nonzero(frame.mask & (depth > 0))
    rng = np.random.default_rng(seed)
    camera = o3d.camera.PinholeCameraIntrinsic(w, h, k[0, 0], k[1, 1], k[0, 2] - 0.5, k[1, 2] - 0.5)
    masked = o3d.geometry.Image(np.where(frame.mask, depth, 0).astype(np.float32))
    world_to_cam = np.linalg.inv(pose)

    def numpy_cloud():
        return backproject(np.column_stack([u, v]), depth, k, pose)

    def open3d_cloud():
        return o3d.geometry.PointCloud.create_from_depth_image(
            masked, camera, world_to_cam, depth_scale=1.0, depth_trunc=10.0
        )

    pick = rng.choice(len(u), N_POINTS, replace=len(u) < N_POINTS)
    all_v, all_u = np.mgrid[:h, :w]
    position = backproject(np.column_stack([all_u.ravel(), all_v.ravel()]), depth, k, np.eye(4)).reshape(h, w, 3)
    points = numpy_cloud()[pick]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))

    def numpy_normals():
        return normals_at_pixels(position, u[pick], v[pick]) @ pose[:3, :3].T

    def open3d_normals():
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.02, max_nn=30))
        cloud.orient_normals_towards_camera_location(pose[:3, 3])

    queries = points[rng.choice(len(points), N_SNAPS)] + rng.normal(0, 0.005, (N_SNAPS, 3))

    def numpy_snap():
        return [nearest_point_index(points, q) for q in queries]

    def open3d_snap():
        tree = o3d.geometry.KDTreeFlann(cloud)
        return [tree.search_knn_vector_3d(q, 1)[1][0] for q in queries]

    assert numpy_snap() == open3d_snap()  # the same answers, or the timing means nothing
    return {
        "frame": f"{h}x{w}, {len(u)} object pixels",
        "repeats": repeats,
        "backproject_numpy_ms": _median_ms(numpy_cloud, repeats),
        "backproject_open3d_ms": _median_ms(open3d_cloud, repeats),
        "normals_numpy_ms": _median_ms(numpy_normals, repeats),
        "normals_open3d_ms": _median_ms(open3d_normals, repeats),
        "snap_numpy_ms": _median_ms(numpy_snap, repeats),
        "snap_open3d_ms": _median_ms(open3d_snap, repeats),
        "observation_from_rgbd_ms": _median_ms(
            lambda: observation_from_rgbd(frame.rgb, depth, k, pose, frame.mask, "m", seed=seed), max(3, repeats // 4)
        ),
    }
