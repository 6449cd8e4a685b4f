"""A flying Franka Panda hand: a free palm moved by a 6-DoF drive, two prismatic fingers.

Dimensions follow franka_description's hand: fingers start 0.0584 m in front of the flange,
the fingertip centre (TCP) sits 0.1034 m in front of it, each finger travels 0.04 m
(0.08 m maximum opening), and the hand is about 0.204 m wide along the finger axis
(``biadapt.hand``, which the client's feasibility check plans with too).

Frames: the palm link's frame is the gripper frame of ``biadapt.tasks`` with its origin at
the flange: x forward, y the finger axis, z up.  Gravity is off on every link, and the
palm follows a drive target (a spring-damper with a force limit, tracking the target's
velocity as well as its pose), so it pushes on the world with bounded force instead of
teleporting through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from biadapt.hand import FINGER_BASE, FINGER_HALF, FINGER_STROKE, PAD_PAST_TCP, PALM_HALF, TCP_OFFSET
from biadapt.rotations import matrix_to_quat


@dataclass(frozen=True)
class GripperDrive:
    """Drive gains; force limits keep grasps compliant and the physics stable."""

    linear_stiffness: float = 3000.0
    linear_damping: float = 150.0
    linear_force_limit: float = 60.0
    angular_stiffness: float = 300.0
    angular_damping: float = 15.0
    angular_force_limit: float = 8.0
    finger_stiffness: float = 1500.0
    finger_damping: float = 60.0
    # Per finger: a 30 N squeeze in all (the Franka hand's continuous force is 70 N), which
    # with the pads' friction holds ~35 N of pull, above what the joints resist (about 12-25 N;
    # assets.physics); 60 N squeezed the light objects into the ground.
    finger_force_limit: float = 15.0


class FlyingGripper:
    """One hand in a scene.  ``place`` puts it at a pose (open, at rest) before a trial;
    ``set_target`` moves the drive target each step; ``open``/``close`` drive the fingers."""

    def __init__(self, scene: sapien.Scene, name: str, color=(0.85, 0.85, 0.9), drive: GripperDrive = GripperDrive()):
        self.name = name
        self.drive_config = drive
        material = scene.create_physical_material(1.5, 1.5, 0.0)
        builder = scene.create_articulation_builder()

        palm = builder.create_link_builder()
        palm.set_name(f"{name}_palm")
        palm.add_box_collision(sapien.Pose([PALM_HALF[0], 0, 0]), PALM_HALF, material=material, density=600)
        palm.add_box_visual(sapien.Pose([PALM_HALF[0], 0, 0]), PALM_HALF, material=list(color))

        self._finger_builders = []
        for side, sign in (("left", 1.0), ("right", -1.0)):
            finger = builder.create_link_builder(palm)
            finger.set_name(f"{name}_finger_{side}")
            finger.set_joint_name(f"{name}_finger_joint_{side}")
            # Joint axis is the joint frame's x: rotate it onto +-y of the palm.
            axis_quat = [np.cos(np.pi / 4), 0, 0, sign * np.sin(np.pi / 4)]
            finger.set_joint_properties(
                "prismatic",
                limits=[[0.0, FINGER_STROKE]],
                pose_in_parent=sapien.Pose([FINGER_BASE, 0, 0], axis_quat),
                pose_in_child=sapien.Pose([0, 0, 0], axis_quat),
            )
            # Finger box: inner face at y = 0 of the finger frame, pad ends at the TCP + 5 mm.
            centre = [TCP_OFFSET + PAD_PAST_TCP - FINGER_HALF[0] - FINGER_BASE, sign * FINGER_HALF[1], 0]
            finger.add_box_collision(sapien.Pose(centre), FINGER_HALF, material=material, density=600)
            finger.add_box_visual(sapien.Pose(centre), FINGER_HALF, material=[0.2, 0.2, 0.22])
            self._finger_builders.append(finger)

        self.articulation = builder.build(fix_root_link=False)
        self.articulation.name = name
        self.links = list(self.articulation.get_links())
        self.palm = self.links[0]
        for link in self.links:
            link.disable_gravity = True
        self.finger_joints = list(self.articulation.get_active_joints())
        for joint in self.finger_joints:
            joint.set_drive_property(drive.finger_stiffness, drive.finger_damping, drive.finger_force_limit)

        self.drive = scene.create_drive(None, sapien.Pose(), self.palm, sapien.Pose())
        for axis in ("x", "y", "z"):
            getattr(self.drive, f"set_drive_property_{axis}")(
                drive.linear_stiffness, drive.linear_damping, drive.linear_force_limit
            )
        self.drive.set_drive_property_slerp(drive.angular_stiffness, drive.angular_damping, drive.angular_force_limit)

    # -- poses -------------------------------------------------------------------------------
    @staticmethod
    def flange_pose(tcp: np.ndarray, rotation: np.ndarray) -> sapien.Pose:
        """Palm pose that puts the fingertip centre at ``tcp`` with orientation ``rotation``."""
        rotation = np.asarray(rotation, dtype=np.float64)
        flange = np.asarray(tcp, dtype=np.float64) - rotation[:, 0] * TCP_OFFSET
        return sapien.Pose(flange, matrix_to_quat(rotation))

    def place(self, tcp: np.ndarray, rotation: np.ndarray, opening: float = FINGER_STROKE) -> None:
        """Put the hand at rest at a pose with fingers at ``opening``, target there too."""
        pose = self.flange_pose(tcp, rotation)
        self.place_flange(pose.p, pose.q, opening)

    def place_flange(self, flange: np.ndarray, quat: np.ndarray, opening: float = FINGER_STROKE) -> None:
        pose = sapien.Pose(flange, quat)
        self.articulation.set_root_pose(pose)
        self.articulation.set_root_linear_velocity(np.zeros(3))
        self.articulation.set_root_angular_velocity(np.zeros(3))
        self.articulation.set_qpos(np.full(2, opening))
        self.articulation.set_qvel(np.zeros(2))
        self.drive.set_drive_target(pose)
        self.drive.set_drive_velocity_target(np.zeros(3), np.zeros(3))
        self.set_fingers(opening)

    def set_flange_target(self, flange: np.ndarray, quat: np.ndarray, velocity: np.ndarray) -> None:
        """Drive target as a palm pose (the hot path: no rotation conversion per step), and the
        target's own linear velocity: a position-controlled arm tracks its trajectory's velocity
        too, so the drive's damping resists lagging behind the motion, not the motion itself."""
        self.drive.set_drive_target(sapien.Pose(flange, quat))
        self.drive.set_drive_velocity_target(velocity, np.zeros(3))

    def set_fingers(self, opening: float) -> None:
        for joint in self.finger_joints:
            joint.set_drive_target(float(opening))

    def tcp_position(self) -> np.ndarray:
        pose = self.palm.entity_pose
        return np.asarray(pose.p) + pose.to_transformation_matrix()[:3, 0] * TCP_OFFSET

    def finger_opening(self) -> float:
        return float(np.mean(self.articulation.get_qpos()))
