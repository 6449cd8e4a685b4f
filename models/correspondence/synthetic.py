"""Synthetic RGB-D observations with known keypoints, drawn with numpy (no renderer).

Two-part "revolute" objects (two crossing arms: scissors-, shears- and pliers-like) lie
on an exactly planar depth surface, so tests and the default benchmark have ground truth
on any machine.  They are test data, not a stand-in for rendered objects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import BACKGROUND, BASE_PART, MOVING_PART, Observation, backproject

IMAGE_SIZE = 448
# OpenCV camera 1 m above the ground, looking straight down (x right, y down, z forward).
CAM_TO_WORLD = np.array([[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 1.0], [0, 0, 0, 1]], dtype=np.float32)


@dataclass(frozen=True)
class ArmShape:
    """One synthetic category: arm lengths (pixels at scale 1) either side of the pivot."""

    tip_length: float
    grip_length: float
    width: float
    ring_radius: float  # 0: no finger ring at the grip end
    base_color: tuple[int, int, int]
    moving_color: tuple[int, int, int]


CATEGORIES: dict[str, ArmShape] = {
    "syn-scissors": ArmShape(120, 70, 12, 22, (200, 200, 210), (40, 90, 200)),
    "syn-shears": ArmShape(100, 80, 16, 18, (150, 150, 160), (60, 160, 60)),
    # the hard case: tip and grip lengths reversed, so shape alone suggests the wrong end
    "syn-pliers": ArmShape(55, 115, 20, 0, (90, 90, 90), (200, 60, 40)),
}


def intrinsics(size: int = IMAGE_SIZE, focal: float = 500.0) -> np.ndarray:
    return np.array([[focal, 0, size / 2], [0, focal, size / 2], [0, 0, 1]], dtype=np.float32)


def plane_depth(k: np.ndarray, normal: np.ndarray, offset: float, size: int = IMAGE_SIZE) -> np.ndarray:
    """Exact depth image of the camera-frame plane ``normal . X = offset``."""
    v, u = np.mgrid[0:size, 0:size]
    rays = np.stack([u + 0.5, v + 0.5, np.ones_like(u, dtype=float)], -1) @ np.linalg.inv(k).T
    return (offset / (rays @ np.asarray(normal, float))).astype(np.float32)


def synthetic_observation(
    category: str = "syn-scissors",
    angle: float = 0.0,
    opening: float = 0.4,
    scale: float = 1.0,
    center: tuple[float, float] | None = None,
    tilt: tuple[float, float] = (0.0, 0.0),
    size: int = IMAGE_SIZE,
    n_points: int = 2048,
    seed: int = 0,
) -> Observation:
    """One two-arm object: in-image rotation ``angle``, arms ``opening`` rad apart,
    on a plane tilted by ``tilt`` (radians about the camera x and y axes)."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown synthetic category {category!r}; expected one of {sorted(CATEGORIES)}")
    shape = CATEGORIES[category]
    center = (size / 2, size / 2) if center is None else center
    k = intrinsics(size, focal=500.0 * size / IMAGE_SIZE)
    v, u = np.mgrid[0:size, 0:size].astype(float)
    part = np.zeros((size, size), np.uint8)
    keypoints = {"pivot": np.array(center, float)}
    for label, side, sign in ((BASE_PART, "base", -1), (MOVING_PART, "moving", 1)):
        theta = angle + sign * opening / 2
        axis = np.array([np.cos(theta), np.sin(theta)])
        s = (u - center[0]) * axis[0] + (v - center[1]) * axis[1]
        t = -(u - center[0]) * axis[1] + (v - center[1]) * axis[0]
        arm = (s > -shape.grip_length * scale) & (s < shape.tip_length * scale) & (np.abs(t) < shape.width * scale / 2)
        if shape.ring_radius:
            ring_c = -(shape.grip_length - shape.ring_radius) * scale
            arm |= (s - ring_c) ** 2 + (t - sign * shape.ring_radius * scale * 0.6) ** 2 < (
                shape.ring_radius * scale
            ) ** 2
        part[arm] = label
        keypoints[f"{side}_tip"] = keypoints["pivot"] + axis * shape.tip_length * scale * 0.95
        keypoints[f"{side}_grip"] = keypoints["pivot"] - axis * shape.grip_length * scale * 0.6
    rx, ry = tilt
    normal = np.array([np.sin(ry), -np.sin(rx) * np.cos(ry), np.cos(rx) * np.cos(ry)])
    depth = np.where(part != BACKGROUND, plane_depth(k, normal, 0.95, size), 0).astype(np.float32)
    rgb = np.full((size, size, 3), 235, np.uint8)
    rgb[part == BASE_PART] = shape.base_color
    rgb[part == MOVING_PART] = shape.moving_color
    return observation_from_images(rgb, depth, k, CAM_TO_WORLD, part, keypoints, category, n_points, seed)


def observation_from_images(
    rgb, depth, k, cam_to_world, part, keypoints_px, category, n_points: int | None = 2048, seed=0
) -> Observation:
    """Assemble an Observation from images: ``n_points`` sampled from the masked depth,
    or every object pixel once if ``n_points`` is None."""
    vv, uu = np.nonzero((part != BACKGROUND) & (depth > 0))
    rng = np.random.default_rng(seed)
    pick = np.arange(len(vv)) if n_points is None else rng.choice(len(vv), n_points, replace=len(vv) < n_points)
    pixels = np.stack([uu[pick], vv[pick]], 1).astype(np.int32)
    points = backproject(pixels, depth, k, cam_to_world).astype(np.float32)
    return Observation(
        rgb=rgb,
        depth=depth,
        intrinsics=k,
        cam_to_world=cam_to_world,
        mask=part != BACKGROUND,
        points=points,
        point_pixels=pixels,
        part_mask=part,
        point_parts=part[pixels[:, 1], pixels[:, 0]],
        meta={"category": category, "keypoints_px": {n: [float(x) for x in p] for n, p in keypoints_px.items()}},
    )
