"""Render one asset to an image with SAPIEN (ground, two lights, one look-at camera)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sapien

from .asset import ObjectAsset
from .sapien_io import load_articulation, physics_scene


def look_at(eye: np.ndarray, target: np.ndarray) -> sapien.Pose:
    """SAPIEN camera pose (x forward, y left, z up) at ``eye`` looking at ``target``."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    left = np.cross([0.0, 0.0, 1.0], forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    matrix = np.eye(4)
    matrix[:3, :3] = np.column_stack([forward, left, up])
    matrix[:3, 3] = eye
    return sapien.Pose(matrix)


def render(asset: ObjectAsset, q: float = 0.0, size: int = 448, azimuth_deg: float = 215.0, elevation_deg: float = 40.0) -> np.ndarray:
    """(size, size, 3) uint8 RGB of the object at joint value ``q``."""
    scene = physics_scene()
    scene.set_ambient_light([0.45, 0.45, 0.45])
    scene.add_directional_light([0.3, 0.4, -1.0], [0.9, 0.9, 0.9])
    articulation = load_articulation(scene, asset, q=q)
    extent = max(asset.extents["object"])
    target = np.array(articulation.get_root_pose().p) + np.array([0.0, 0.0, 0.01])
    links = articulation.get_links()
    target[:2] = np.mean([link.get_entity_pose().p[:2] for link in links], axis=0)
    az, el = np.deg2rad(azimuth_deg), np.deg2rad(elevation_deg)
    distance = 1.6 * extent / np.tan(np.deg2rad(35) / 2) / 2 + 0.05
    eye = target + distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    camera = scene.add_camera("preview", size, size, np.deg2rad(35), 0.01, 10.0)
    camera.entity.set_pose(look_at(eye, target))
    scene.step()
    scene.update_render()
    camera.take_picture()
    rgba = camera.get_picture("Color")
    return (np.clip(rgba[..., :3], 0, 1) * 255).astype(np.uint8)


def save_png(image: np.ndarray, path: str | Path) -> Path:
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path
