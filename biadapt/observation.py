"""What the robot sees: one RGB-D frame of an object and its partial point cloud.

Produced by the simulation harness (or a real camera), sent by the client, consumed by the
correspondence mapper and the perception networks.  Stored as a plain ``.npz`` (no pickle).

Conventions:
- ``intrinsics`` is the 3x3 pinhole matrix K; pixel (u, v) = column, row.
- ``cam_to_world`` is 4x4 in the OpenCV camera convention (x right, y down, z forward), so
  a pixel with depth d back-projects to ``cam_to_world @ [d*K^-1 [u, v, 1], 1]``.
- ``depth`` is metres along the optical axis, 0 where nothing was hit.
- ``part_mask``: 0 background, 1 the part that stays (base), 2 the part that moves.
- ``points`` are world-frame, resampled to a fixed N; ``point_parts`` label them likewise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

BACKGROUND, BASE_PART, MOVING_PART = 0, 1, 2


@dataclass
class Observation:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres
    intrinsics: np.ndarray  # (3, 3) float32
    cam_to_world: np.ndarray  # (4, 4) float32, OpenCV convention
    part_mask: np.ndarray  # (H, W) uint8, 0 / 1 / 2
    points: np.ndarray  # (N, 3) float32, world frame
    point_parts: np.ndarray  # (N,) uint8
    point_normals: np.ndarray | None = None  # (N, 3) float32, world frame, outward
    point_pixels: np.ndarray | None = None  # (N, 2) int32 (u, v) each point came from
    meta: dict = field(default_factory=dict)  # JSON-able: category, instance, joint_q, ...

    @property
    def object_mask(self) -> np.ndarray:
        return self.part_mask > 0

    def save(self, path: str | Path) -> None:
        arrays = {k: v for k, v in dataclasses.asdict(self).items() if k != "meta" and v is not None}
        import json

        arrays["meta_json"] = np.array(json.dumps(self.meta))
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "Observation":
        import json

        with np.load(path, allow_pickle=False) as z:
            kwargs = {k: z[k] for k in z.files if k != "meta_json"}
            meta = json.loads(str(z["meta_json"])) if "meta_json" in z.files else {}
        return cls(meta=meta, **kwargs)


def backproject(pixels_uv: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, cam_to_world: np.ndarray) -> np.ndarray:
    """World-frame 3D points of integer pixels (M, 2) given a depth image (OpenCV camera)."""
    uv = np.asarray(pixels_uv, dtype=np.int64).reshape(-1, 2)
    d = depth[uv[:, 1], uv[:, 0]].astype(np.float64)
    k_inv = np.linalg.inv(np.asarray(intrinsics, dtype=np.float64))
    rays = (k_inv @ np.column_stack([uv[:, 0] + 0.5, uv[:, 1] + 0.5, np.ones(len(uv))]).T).T
    cam = rays * d[:, None]
    world = (np.asarray(cam_to_world, dtype=np.float64) @ np.column_stack([cam, np.ones(len(uv))]).T).T
    return world[:, :3]


def project(points_world: np.ndarray, intrinsics: np.ndarray, cam_to_world: np.ndarray) -> np.ndarray:
    """(M, 3) world points -> (M, 2) float pixel coordinates (u, v) (pixel centres at +0.5)."""
    world_to_cam = np.linalg.inv(np.asarray(cam_to_world, dtype=np.float64))
    p = np.column_stack([np.asarray(points_world, float), np.ones(len(points_world))]) @ world_to_cam.T
    uvw = p[:, :3] @ np.asarray(intrinsics, dtype=np.float64).T
    return uvw[:, :2] / uvw[:, 2:3] - 0.5
