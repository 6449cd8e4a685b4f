"""A real RGB-D frame to an ``Observation``, through Open3D (the ``camera`` extra).

Robot controllers send what their camera gives: colour, depth (metres, or millimetres as
16-bit images usually are), intrinsics, camera-to-world extrinsics and an object mask from
a segmenter.  Open3D turns the masked depth into a world-frame cloud the way integrators
expect from a real sensor: RGB-D to cloud, voxel down-sampling (even density whatever the
distance), statistical outlier removal (flying pixels at depth edges), and normals by local
PCA oriented towards the camera.  Open3D is imported only when a frame is converted, so the
thin client never loads it otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import Observation, project

MM_PER_M = 1000.0


@dataclass(frozen=True)
class CloudSettings:
    """How the cloud is cleaned; the defaults suit tabletop objects seen from about 1-3 m."""

    n_points: int = 8192  # the cloud is resampled to this many points, as the simulator's
    voxel_size: float = 0.004  # m; 0 keeps every pixel
    outlier_neighbours: int = 20  # statistical outlier removal: neighbours per point
    outlier_std_ratio: float = 2.0  # ... and how many standard deviations count as outlying
    normal_radius: float = 0.02  # m, neighbourhood of the normal's PCA
    normal_max_nn: int = 30
    max_depth: float = 10.0  # m; farther readings are dropped


def depth_in_metres(depth: np.ndarray, unit: str = "auto") -> np.ndarray:
    """``unit``: "m", "mm", or "auto" (integer images are millimetres, floats metres)."""
    depth = np.asarray(depth)
    if unit == "auto":
        unit = "mm" if np.issubdtype(depth.dtype, np.integer) else "m"
    if unit not in ("m", "mm"):
        raise ValueError(f"depth unit must be 'm', 'mm' or 'auto', got {unit!r}")
    metres = depth.astype(np.float32) / (MM_PER_M if unit == "mm" else 1.0)
    return np.where(np.isfinite(metres) & (metres > 0), metres, 0.0).astype(np.float32)


def observation_from_rgbd(
    rgb: np.ndarray,
    depth: np.ndarray,
    intrinsics: np.ndarray,
    cam_to_world: np.ndarray,
    mask: np.ndarray,
    depth_unit: str = "auto",
    settings: CloudSettings = CloudSettings(),
    seed: int = 0,
) -> Observation:
    """An ``Observation`` (no ground truth) from one frame; ``cam_to_world`` is OpenCV-convention 4x4."""
    import open3d as o3d

    rgb, intrinsics, cam_to_world = (
        np.asarray(rgb),
        np.asarray(intrinsics, np.float64),
        np.asarray(cam_to_world, np.float64),
    )
    metres = depth_in_metres(depth, depth_unit)
    mask = np.asarray(mask).astype(bool)
    h, w = metres.shape
    _check_frame(rgb, metres, intrinsics, cam_to_world, mask)
    masked = np.where(mask, metres, 0.0).astype(np.float32)
    if not np.any(masked > 0):
        raise ValueError("mask: no object pixel has a depth reading")
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        o3d.geometry.Image(np.ascontiguousarray(rgb[..., :3].astype(np.uint8))),
        o3d.geometry.Image(masked),
        depth_scale=1.0,
        depth_trunc=settings.max_depth,
        convert_rgb_to_intensity=False,
    )
    # Our pixel centres sit at (u + 0.5, v + 0.5) (biadapt.observation.backproject); Open3D's at (u, v).
    camera = o3d.camera.PinholeCameraIntrinsic(
        w, h, intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2] - 0.5, intrinsics[1, 2] - 0.5
    )
    cloud = o3d.geometry.PointCloud.create_from_rgbd_image(rgbd, camera, np.linalg.inv(cam_to_world))
    if settings.voxel_size > 0:
        cloud = cloud.voxel_down_sample(settings.voxel_size)
    if len(cloud.points) > settings.outlier_neighbours:
        cloud, _ = cloud.remove_statistical_outlier(settings.outlier_neighbours, settings.outlier_std_ratio)
    cloud.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=settings.normal_radius, max_nn=settings.normal_max_nn)
    )
    cloud.orient_normals_towards_camera_location(cam_to_world[:3, 3])
    points, normals = np.asarray(cloud.points), np.asarray(cloud.normals)
    pick = np.random.default_rng(seed).choice(len(points), settings.n_points, replace=len(points) < settings.n_points)
    points, normals = points[pick].astype(np.float32), normals[pick].astype(np.float32)
    pixels = np.round(project(points, intrinsics, cam_to_world)).astype(np.int32)
    pixels = np.clip(pixels, 0, [w - 1, h - 1]).astype(np.int32)
    return Observation(
        rgb=rgb[..., :3].astype(np.uint8),
        depth=metres,
        intrinsics=intrinsics.astype(np.float32),
        cam_to_world=cam_to_world.astype(np.float32),
        mask=mask,
        points=points,
        point_normals=normals,
        point_pixels=pixels,
    )


def _check_frame(rgb, depth, intrinsics, cam_to_world, mask) -> None:
    h, w = depth.shape
    if rgb.ndim != 3 or rgb.shape[:2] != (h, w) or rgb.shape[2] < 3:
        raise ValueError(f"rgb: expected ({h}, {w}, 3) like the depth image, got {rgb.shape}")
    if mask.shape != (h, w):
        raise ValueError(f"mask: expected ({h}, {w}) like the depth image, got {mask.shape}")
    if intrinsics.shape != (3, 3) or intrinsics[0, 0] <= 0 or intrinsics[1, 1] <= 0:
        raise ValueError(
            f"intrinsics: expected a 3x3 pinhole matrix with positive focal lengths, got {intrinsics.tolist()}"
        )
    if cam_to_world.shape != (4, 4) or not np.allclose(cam_to_world[3], [0, 0, 0, 1]):
        raise ValueError("extrinsics: expected a 4x4 camera-to-world matrix with last row 0 0 0 1")
