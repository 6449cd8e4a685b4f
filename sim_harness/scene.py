"""A SAPIEN 3 scene with the ground, lights, one articulated object and two flying hands.

The object stands on the ground with a free root, so it can slide, fall or flip.  One scene
is built per object and reused across interactions: ``snapshot``/``restore`` pack and unpack
the whole PhysX state, which is far cheaper than rebuilding (see ``biadapt bench collect``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sapien

from sim_harness import render
from sim_harness.assets.sapien_io import load_articulation
from sim_harness.gripper import FlyingGripper

if TYPE_CHECKING:
    from sim_harness.assets import ObjectAsset

TIMESTEP = 1.0 / 240.0
PARKED = (np.array([0.0, 3.0, 1.5]), np.array([0.0, -3.0, 1.5]))  # hands out of the way
OBJECT_LINK_DAMPING = 0.5  # linear and angular, on every link of the object


@dataclass(frozen=True)
class PhysicsConfig:
    timestep: float = TIMESTEP
    ground_friction: float = 0.6
    # Applied to every articulation (SimScene._apply_solver).  PhysX's default 10 / 1 does not
    # converge here: a pushed cap slid its body away instead of closing the joint; at 50 / 10
    # a scissors' closing still differed from 100 / 20 and above (joint turn, drag, tilt).
    # Chosen by `biadapt check physics`: outcomes at 4x these iterations agree on >= 0.95 of
    # the episodes of every task (results/heuristic/harness-2/check-physics/).
    solver_position_iterations: int = 100
    solver_velocity_iterations: int = 20


class SimScene:
    def __init__(self, physics: PhysicsConfig = PhysicsConfig(), with_hands: bool = True):
        self.physics = physics
        self.scene = render.create_scene()
        self.scene.set_timestep(physics.timestep)
        ground = self.scene.create_physical_material(physics.ground_friction, physics.ground_friction, 0.0)
        self.scene.add_ground(0.0, render_half_size=[3, 3], material=ground)
        self.scene.set_ambient_light([0.45, 0.45, 0.45])
        self.scene.add_directional_light([0.3, 0.6, -1.0], [0.8, 0.8, 0.8], shadow=False)
        self.scene.add_point_light([-1.0, 0.5, 1.5], [0.6, 0.6, 0.6])
        self.object: sapien.physx.PhysxArticulation | None = None
        self.asset: ObjectAsset | None = None
        self.hands: list[FlyingGripper] = []
        if with_hands:
            self.hands = [
                FlyingGripper(self.scene, "hand1", color=(0.9, 0.35, 0.55)),
                FlyingGripper(self.scene, "hand2", color=(0.3, 0.7, 0.9)),
            ]
            for hand in self.hands:
                self._apply_solver(hand.articulation)
            self.park_hands()

    # -- the object -----------------------------------------------------------------------
    def load_object(self, asset: ObjectAsset) -> sapien.physx.PhysxArticulation:
        """Load an ``ObjectAsset`` with its materials and joint friction, resting on the ground."""
        if self.object is not None:
            raise RuntimeError("SimScene holds one object; build a new scene for another")
        articulation = load_articulation(self.scene, asset)
        self._apply_solver(articulation)
        for link in articulation.get_links():
            link.set_linear_damping(OBJECT_LINK_DAMPING)
            link.set_angular_damping(OBJECT_LINK_DAMPING)
        (self.joint,) = articulation.get_active_joints()  # load_articulation allows exactly one
        if self.joint.name != asset.joint.name:
            raise ValueError(
                f"{asset.instance_id}: meta names joint {asset.joint.name!r}, the URDF {self.joint.name!r}"
            )
        self.object, self.asset = articulation, asset
        self.object_links = list(articulation.get_links())
        self.base_link = next(link for link in self.object_links if link.name == asset.base_link)
        self.moving_link = next(link for link in self.object_links if link.name == asset.moving_link)
        return articulation

    def _apply_solver(self, articulation) -> None:
        """PhysX solves each contact island with the most iterations among its bodies; every
        dynamic body here belongs to an articulation (hands, object), so setting them on each
        articulation covers the whole scene (the scene-wide default would be PhysX's 10 / 1)."""
        articulation.set_solver_position_iterations(self.physics.solver_position_iterations)
        articulation.set_solver_velocity_iterations(self.physics.solver_velocity_iterations)

    def loaded_object(self) -> sapien.physx.PhysxArticulation:
        """The object's articulation (after :meth:`load_object`)."""
        if self.object is None:
            raise RuntimeError("no object loaded: call load_object() first")
        return self.object

    def joint_value(self) -> float:
        return float(self.loaded_object().get_qpos()[0])

    def set_joint_value(self, value: float) -> None:
        self.loaded_object().set_qpos(np.array([value], dtype=np.float32))
        self.loaded_object().set_qvel(np.zeros(1, dtype=np.float32))

    def place_object_on_ground(self, joint_value: float, settle_steps: int = 240) -> None:
        """Set the joint, drop the object so its lowest point touches the ground, let it settle."""
        self.set_joint_value(joint_value)
        pose = self.loaded_object().get_root_pose()
        lowest = self.lowest_point()
        self.loaded_object().set_root_pose(sapien.Pose(np.asarray(pose.p) - [0, 0, lowest - 0.0005], pose.q))
        self.loaded_object().set_root_linear_velocity(np.zeros(3))
        self.loaded_object().set_root_angular_velocity(np.zeros(3))
        self.step(settle_steps)

    def lowest_point(self) -> float:
        return min(float(link.compute_global_aabb_tight()[0, 2]) for link in self.loaded_object().get_links())

    def object_bounds(self) -> np.ndarray:
        """(2, 3) world axis-aligned bounds of the object."""
        boxes = np.array([link.compute_global_aabb_tight() for link in self.loaded_object().get_links()])
        return np.stack([boxes[:, 0].min(0), boxes[:, 1].max(0)])

    # -- hands and stepping -----------------------------------------------------------------
    def park_hands(self) -> None:
        for hand, where in zip(self.hands, PARKED, strict=True):
            hand.place(where, np.eye(3))

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.scene.step()

    def snapshot(self) -> bytes:
        return self.scene.physx_system.pack()

    def restore(self, state: bytes) -> None:
        self.scene.physx_system.unpack(state)

    def contacts(self):
        return self.scene.get_contacts()
