"""What the robot sees: one RGB-D frame of an object and its partial point cloud, plus, when
it comes from the simulator, the ground truth that training may use.

Produced by the simulation harness (or a real camera), sent by the client, consumed by the
correspondence mapper and the perception networks.  Stored as a plain ``.npz`` (no pickle).

What a robot has (always present):
- ``rgb`` (H, W, 3) uint8; ``depth`` (H, W) float32, metres along the optical axis, 0 where
  nothing was hit;
- ``intrinsics``: the 3x3 pinhole matrix K; pixel (u, v) = column, row;
- ``cam_to_world``: 4x4 in the OpenCV camera convention (x right, y down, z forward), so a
  pixel with depth d back-projects to ``cam_to_world @ [d*K^-1 [u, v, 1], 1]``;
- ``mask`` (H, W) bool: the object's pixels, what a class-agnostic segmenter (e.g. SAM)
  gives; no part structure;
- ``points`` (N, 3) world frame, resampled to a fixed N; optional ``point_normals`` (N, 3)
  (from the depth) and ``point_pixels`` (N, 2) (the (u, v) each point came from).

Ground truth (simulator only; ``None`` in a robot's view and at test time):
- ``part_mask`` (H, W) uint8: 0 background, 1 the part that stays (base), 2 the part that
  moves; ``point_parts`` (N,) the same labels per point;
- ``meta``: JSON-able privileged facts (category, instance_id, task, joint_q, seed,
  keypoints, camera placement).

:meth:`Observation.robot_view` is what may be handed to a policy, the mapper or a network
during evaluation or adaptation; collection, supporting-set sources, supervision and the
PCK evaluation may read the ground truth.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

BACKGROUND, BASE_PART, MOVING_PART = 0, 1, 2
GROUND_TRUTH_FIELDS = ("part_mask", "point_parts", "meta")
"""The fields a robot does not have; :meth:`Observation.robot_view` drops them."""


def object_mask_of(part_mask: np.ndarray) -> np.ndarray:
    """The object mask a segmenter would give for a part-labelled mask."""
    return np.asarray(part_mask) != BACKGROUND


@dataclass
class Observation:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres
    intrinsics: np.ndarray  # (3, 3) float32
    cam_to_world: np.ndarray  # (4, 4) float32, OpenCV convention
    mask: np.ndarray  # (H, W) bool, the object's pixels
    points: np.ndarray  # (N, 3) float32, world frame
    point_normals: np.ndarray | None = None  # (N, 3) float32, world frame, outward
    point_pixels: np.ndarray | None = None  # (N, 2) int32 (u, v) each point came from
    part_mask: np.ndarray | None = None  # ground truth: (H, W) uint8, 0 / 1 / 2
    point_parts: np.ndarray | None = None  # ground truth: (N,) uint8
    meta: dict | None = None  # ground truth: category, instance_id, joint_q, keypoints, ...

    def __post_init__(self) -> None:
        self.mask = np.asarray(self.mask).astype(bool, copy=False)
        if self.mask.shape != np.shape(self.depth):
            raise ValueError(f"mask has shape {self.mask.shape}; the depth image is {np.shape(self.depth)}")

    @property
    def has_ground_truth(self) -> bool:
        return any(getattr(self, name) is not None for name in GROUND_TRUTH_FIELDS)

    def robot_view(self) -> Observation:
        """The same frame without any ground truth: what a policy may see at test time."""
        no_ground_truth: dict[str, Any] = dict.fromkeys(GROUND_TRUTH_FIELDS)
        return dataclasses.replace(self, **no_ground_truth)

    def save(self, path: str | Path) -> None:
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "meta"}
        arrays = {k: v for k, v in arrays.items() if v is not None}
        if self.meta is not None:
            arrays["meta_json"] = np.array(json.dumps(self.meta))
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Observation:
        """Files with or without ground truth; files written before ``mask`` existed get
        theirs from the part mask."""
        with np.load(path, allow_pickle=False) as z:
            kwargs = {k: z[k] for k in z.files if k != "meta_json"}
            meta = json.loads(str(z["meta_json"])) if "meta_json" in z.files else None
        if "mask" not in kwargs:
            if "part_mask" not in kwargs:
                raise ValueError(f"{path}: an observation needs 'mask' (or, in older files, 'part_mask')")
            kwargs["mask"] = object_mask_of(kwargs["part_mask"])
        return cls(meta=meta, **kwargs)


def backproject(
    pixels_uv: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, cam_to_world: np.ndarray
) -> np.ndarray:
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


def normals_at_pixels(position: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Normals at pixels (u, v) of a camera-frame position map (H, W, 3) by central
    differences (clamped at the border), turned to face the camera at the origin."""
    h, w = position.shape[:2]
    du = position[v, np.minimum(u + 1, w - 1)] - position[v, np.maximum(u - 1, 0)]
    dv = position[np.minimum(v + 1, h - 1), u] - position[np.maximum(v - 1, 0), u]
    normals = np.cross(du, dv)
    norm = np.linalg.norm(normals, axis=-1, keepdims=True)
    normals = np.divide(normals, norm, out=np.zeros_like(normals), where=norm > 1e-12)
    # A visible surface's normal points towards the eye (the origin of the camera frame).
    view = -position[v, u]
    flip = np.sum(normals * view, axis=-1, keepdims=True) < 0
    return np.where(flip, -normals, normals)


def plane_fit_normals_at_pixels(
    position: np.ndarray, valid: np.ndarray, u: np.ndarray, v: np.ndarray, half_window: int = 3, max_gap: float = 0.02
) -> np.ndarray:
    """Normals at pixels (u, v) of a camera-frame position map by a least-squares plane (PCA)
    through the readable pixels of the (2k+1)^2 window within ``max_gap`` m of the centre,
    facing the camera: for noisy depth, where the difference of two neighbours is mostly
    noise (central differences, :func:`normals_at_pixels`, suit exact depth)."""
    h, w = valid.shape
    offsets = np.arange(-half_window, half_window + 1)
    dv, du = (grid.ravel() for grid in np.meshgrid(offsets, offsets, indexing="ij"))
    vv, uu = np.clip(v[:, None] + dv, 0, h - 1), np.clip(u[:, None] + du, 0, w - 1)
    centre = position[v, u]
    window = position[vv, uu]  # (M, K, 3)
    weight = (valid[vv, uu] & (np.linalg.norm(window - centre[:, None], axis=-1) < max_gap)).astype(np.float64)[
        ..., None
    ]
    mean = (weight * window).sum(1) / weight.sum(1)
    spread = (window - mean[:, None]) * np.sqrt(weight)
    normals = np.linalg.eigh(np.einsum("mki,mkj->mij", spread, spread))[1][..., 0]  # smallest eigenvalue's axis
    flip = np.sum(normals * -centre, axis=-1, keepdims=True) < 0
    return np.where(flip, -normals, normals)


def nearest_point_index(points: np.ndarray, query: np.ndarray) -> int:
    """Index of the point of ``points`` (N, 3) nearest to ``query`` (3,): the snapping of a
    mapped contact onto the observed cloud (brute force beats building a k-d tree for the
    few queries of one observation; ``biadapt bench cloud`` measures both)."""
    if len(points) == 0:
        raise ValueError("the target observation has no points to snap to")
    return int(np.argmin(np.sum((np.asarray(points) - np.asarray(query)) ** 2, axis=1)))
