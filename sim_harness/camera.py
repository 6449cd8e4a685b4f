"""The RGB-D camera, placed as in DualAfford, and the Observation it produces.

DualAfford: 448x448, fovy 35 deg, azimuth in [0.5 pi, 1.5 pi] (the camera on the object's
-x side), elevation in [pi/6, pi/3].  DualAfford's objects are about 1 m across at distance
5; ours are tabletop-sized, so the distance scales with the object so that it fills about
half the view (``fill``), jittered by +-10%.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from biadapt.observation import (
    BASE_PART,
    MOVING_PART,
    Observation,
    normals_at_pixels,
    plane_fit_normals_at_pixels,
    project,
)
from sim_harness.depth_noise import DepthNoise

GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class CameraConfig:
    width: int = 448
    height: int = 448
    fovy_deg: float = 35.0
    azimuth_range: tuple[float, float] = (0.5 * np.pi, 1.5 * np.pi)
    elevation_range: tuple[float, float] = (np.pi / 6, np.pi / 3)
    fill: float = 0.7  # fraction of the view height the object's size takes
    distance_jitter: float = 0.1
    n_points: int = 8192


@dataclass(frozen=True)
class CameraPlacement:
    azimuth: float
    elevation: float
    distance: float
    target: tuple[float, float, float]

    def __post_init__(self):
        object.__setattr__(self, "target", tuple(float(x) for x in self.target))

    @classmethod
    def sample(
        cls, rng: np.random.Generator, config: CameraConfig, target: np.ndarray, object_size: float
    ) -> CameraPlacement:
        base = object_size / (2 * np.tan(np.deg2rad(config.fovy_deg) / 2) * config.fill)
        distance = base * rng.uniform(1 - config.distance_jitter, 1 + config.distance_jitter)
        return cls(
            azimuth=float(rng.uniform(*config.azimuth_range)),
            elevation=float(rng.uniform(*config.elevation_range)),
            distance=float(distance),
            target=(float(target[0]), float(target[1]), float(target[2])),
        )

    def pose(self) -> sapien.Pose:
        """SAPIEN camera pose: its local x looks at the target, z is up."""
        direction = np.array(
            [
                np.cos(self.azimuth) * np.cos(self.elevation),
                np.sin(self.azimuth) * np.cos(self.elevation),
                np.sin(self.elevation),
            ]
        )
        eye = np.asarray(self.target) + self.distance * direction
        forward = -direction
        left = np.cross([0.0, 0.0, 1.0], forward)
        left /= np.linalg.norm(left)
        up = np.cross(forward, left)
        matrix = np.eye(4)
        matrix[:3, :3] = np.column_stack([forward, left, up])
        matrix[:3, 3] = eye
        return sapien.Pose(matrix)

    def to_dict(self) -> dict:
        return {
            "azimuth": self.azimuth,
            "elevation": self.elevation,
            "distance": self.distance,
            "target": list(self.target),
        }


class RGBDCamera:
    """One mounted camera; render as rarely as possible (lavapipe frames cost 20-60 ms)."""

    def __init__(self, scene: sapien.Scene, config: CameraConfig = CameraConfig()):
        self.config = config
        self.scene = scene
        self.camera = scene.add_camera("rgbd", config.width, config.height, np.deg2rad(config.fovy_deg), 0.01, 10.0)

    def render_rgb(self, placement: CameraPlacement) -> np.ndarray:
        self.camera.entity.set_pose(placement.pose())
        self.scene.update_render()
        self.camera.take_picture()
        return (np.clip(self.camera.get_picture("Color")[..., :3], 0, 1) * 255).astype(np.uint8)

    def capture(
        self,
        placement: CameraPlacement,
        part_ids: dict[int, int],
        rng: np.random.Generator,
        depth_noise: DepthNoise | None = None,
    ) -> Observation:
        """Render RGB, depth and segmentation; back-project the object's pixels to a cloud.

        ``part_ids`` maps SAPIEN per-scene entity ids to part labels (1 base, 2 moving).
        With ``depth_noise`` the depth is a structured-light sensor's (drawn from ``rng``) and
        the cloud and normals (plane fits: differences of noisy neighbours are mostly noise)
        come from it; pixels without a reading give no points.
        """
        rgb = self.render_rgb(placement)
        position = self.camera.get_picture("Position")  # OpenGL camera frame; w < 1 on hits
        entity_ids = self.camera.get_picture("Segmentation")[..., 1]

        part_mask = np.zeros(entity_ids.shape, dtype=np.uint8)
        for entity_id, label in part_ids.items():
            part_mask[entity_ids == entity_id] = label
        hit = position[..., 3] < 1
        part_mask[~hit] = 0
        depth = np.where(hit, -position[..., 2], 0.0).astype(np.float32)
        if depth_noise is not None:  # every reading moves along its pixel's ray
            noisy = depth_noise.apply(depth, rng)
            position = position[..., :3] * np.divide(noisy, depth, out=np.zeros_like(depth), where=depth > 0)[..., None]
            depth = noisy

        model = self.camera.get_model_matrix()
        cam_to_world = (model @ GL_TO_CV).astype(np.float32)
        v, u = np.nonzero((part_mask > 0) & (depth > 0))
        if len(u) == 0:
            raise RuntimeError("the object is not visible from this camera placement")
        pick = rng.choice(len(u), size=self.config.n_points, replace=len(u) < self.config.n_points)
        u, v = u[pick], v[pick]
        points_gl = position[v, u, :3]
        points = points_gl @ model[:3, :3].T + model[:3, 3]
        if depth_noise is None:
            normals = normals_at_pixels(position[..., :3], u, v)
        else:
            normals = plane_fit_normals_at_pixels(position[..., :3], depth > 0, u, v)
        normals = normals @ model[:3, :3].T
        return Observation(
            rgb=rgb,
            depth=depth,
            intrinsics=self.camera.get_intrinsic_matrix().astype(np.float32),
            cam_to_world=cam_to_world,
            mask=part_mask > 0,
            points=points.astype(np.float32),
            point_normals=normals.astype(np.float32),
            point_pixels=np.column_stack([u, v]).astype(np.int32),
            part_mask=part_mask,
            point_parts=part_mask[v, u],
            meta={"camera": placement.to_dict()},
        )


def keypoint_pixels(keypoints_world: dict[str, np.ndarray], observation: Observation) -> dict[str, list[float]]:
    names = list(keypoints_world)
    if not names:
        return {}
    uv = project(np.array([keypoints_world[n] for n in names]), observation.intrinsics, observation.cam_to_world)
    return {n: [float(a), float(b)] for n, (a, b) in zip(names, uv, strict=True)}


PART_LABELS = {"base": BASE_PART, "moving": MOVING_PART}
