"""Physical checks of an asset in SAPIEN: rest stability and the bimanual pull test.

The pull test stands in for the flying grippers: each "hand" is a linear D6 drive from a
world anchor to the grasp point (rotation left free), whose target moves along the
grasp's opening direction at a fixed speed, with a bounded force. One hand on the moving
part alone should drag the object without moving the joint much; two hands pulling apart
should move it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from .asset import ObjectAsset
from .sapien_io import load_articulation, physics_scene


@dataclass(frozen=True)
class PullConfig:
    distance: float = 0.10  # m each hand travels (biadapt.tasks pull_distance)
    speed: float = 0.10  # m/s
    force_limit: float = 15.0  # N per hand (gripper drives give ~10-20 N)
    stiffness: float = 2000.0  # N/m
    damping: float = 50.0  # N*s/m
    settle_s: float = 0.25
    hold_s: float = 0.5  # after the hands stop


@dataclass(frozen=True)
class PullResult:
    joint_delta: float  # q_end - q_start (rad or m)
    base_shift: float  # horizontal displacement of the root link (m)


def opening_direction(asset: ObjectAsset, role: str) -> np.ndarray:
    """Link-frame direction that opens the joint when the part moves along it (see Grasp)."""
    grasp = asset.grasps[role]
    if asset.joint.type == "prismatic":
        return np.cross(grasp.approach, grasp.finger_axis)
    return np.asarray(grasp.finger_axis, dtype=float)


def _links(articulation) -> dict[str, sapien.physx.PhysxArticulationLinkComponent]:
    return {link.get_name(): link for link in articulation.get_links()}


def rest_drift(asset: ObjectAsset, seconds: float = 2.0, q: float = 0.0) -> tuple[float, float, float]:
    """Leave the object untouched: (root drift m, joint drift, max |velocity| m/s at the end)."""
    scene = physics_scene()
    articulation = load_articulation(scene, asset, q=q)
    p0, q0 = articulation.get_root_pose().p.copy(), float(articulation.get_qpos()[0])
    for _ in range(int(seconds / scene.get_timestep())):
        scene.step()
    speed = max(float(np.linalg.norm(link.get_linear_velocity())) for link in articulation.get_links())
    drift = float(np.linalg.norm(articulation.get_root_pose().p - p0))
    return drift, abs(float(articulation.get_qpos()[0]) - q0), speed


def pull(asset: ObjectAsset, roles: tuple[str, ...], q: float = 0.0, config: PullConfig = PullConfig()) -> PullResult:
    """Pull the given parts (``"base"``/``"moving"``) along their opening directions."""
    scene = physics_scene()
    articulation = load_articulation(scene, asset, q=q)
    dt = scene.get_timestep()
    for _ in range(int(config.settle_s / dt)):
        scene.step()
    links = _links(articulation)
    hands = []
    for role in roles:
        link = links[asset.link_of(role)]
        grasp_local = sapien.Pose(asset.grasps[role].point)
        anchor = link.get_entity_pose() * grasp_local
        world_dir = link.get_entity_pose().to_transformation_matrix()[:3, :3] @ opening_direction(asset, role)
        drive = scene.create_drive(None, sapien.Pose(anchor.p), link, grasp_local)
        for axis in ("x", "y", "z"):
            getattr(drive, f"set_drive_property_{axis}")(config.stiffness, config.damping, config.force_limit)
        drive.set_drive_target(sapien.Pose())
        hands.append((drive, world_dir))
    p0, q0 = articulation.get_root_pose().p.copy(), float(articulation.get_qpos()[0])
    steps = int(config.distance / config.speed / dt)
    for step in range(steps + int(config.hold_s / dt)):
        travel = min(step + 1, steps) * dt * config.speed
        for drive, direction in hands:
            drive.set_drive_target(sapien.Pose(travel * direction))
        scene.step()
    shift = articulation.get_root_pose().p - p0
    return PullResult(float(articulation.get_qpos()[0]) - q0, float(np.linalg.norm(shift[:2])))
