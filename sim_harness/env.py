"""A Gymnasium-style environment: one reset = one object state seen by the camera; each
``step`` is one independent two-gripper interaction from that state.

``step`` restores the physics snapshot taken at reset before it runs, so a collector can
call it many times on one rendered observation (the observation depends only on the
object, its joint state and the camera).  The returned observation is the reset one: the
episode is a single interaction, and re-rendering the end state is not needed to score it.

Info of a step: ``success`` (after the dual check), ``raw_success``, ``solo1_success``,
``solo2_success`` (None when not checked), ``valid``, ``invalid_reason``, ``joint_delta``,
``object_shift``, ``tilt_deg``, ``n_contacts``, ``grasped``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biadapt.observation import BASE_PART, MOVING_PART, Observation
from biadapt.tasks import get_task
from sim_harness.assets import ObjectAsset, load_instance
from sim_harness.camera import CameraConfig, CameraPlacement, RGBDCamera, keypoint_pixels
from sim_harness.depth_noise import DepthNoise
from sim_harness.primitive import GripperAction, PrimitiveConfig, TrialOutcome, run_primitive, steps_per_240hz_step
from sim_harness.scene import PhysicsConfig, SimScene
from sim_harness.tasks import get_sim_task


@dataclass(frozen=True)
class EnvConfig:
    camera: CameraConfig = field(default_factory=CameraConfig)
    primitive: PrimitiveConfig = field(default_factory=PrimitiveConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    dual_check: bool = True  # a success one hand alone achieves is relabelled a failure
    settle_steps: int = 240  # at 240 Hz, like the primitive's budgets (scaled for a finer time step)
    depth_noise: DepthNoise | None = None  # a structured-light sensor's depth instead of the exact one
    render: bool = True  # False: no camera, reset returns no observation (scripted policies, physics checks)


def robot_env_config(depth_noise: bool = False, dual_check: bool = True) -> EnvConfig:
    """The environment the robot observes in, from the switches of the command line and the
    experiment config (the one place they become an ``EnvConfig``)."""
    return EnvConfig(dual_check=dual_check, depth_noise=DepthNoise() if depth_noise else None)


class BimanualEnv:
    def __init__(self, config: EnvConfig = EnvConfig()):
        self.config = config
        self._primitive = config.primitive.for_timestep(config.physics.timestep)  # the same motion at any time step
        self.sim: SimScene | None = None
        self.camera: RGBDCamera | None = None
        self.asset: ObjectAsset | None = None
        self.task: str | None = None
        self._start_state: bytes | None = None
        self.observation: Observation | None = None

    # -- gym interface ----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[Observation, dict]:
        """``options``: ``object`` (instance id like "scissors-3" or "partnet:Box/100141", or an
        ObjectAsset) and ``task``;
        optional ``joint_value`` to override the task's sampled start."""
        options = dict(options or {})
        if "object" not in options or "task" not in options:
            raise ValueError("reset needs options={'object': ..., 'task': ...}")
        rng = np.random.default_rng(seed)
        self.task = get_task(options["task"]).name
        self._load(options["object"])
        sim_task = get_sim_task(self.task)
        joint_value = options.get("joint_value")
        if joint_value is None:
            joint_value = sim_task.initial_joint_value(self.asset.joint, rng)
        self.sim.place_object_on_ground(float(joint_value), self.config.settle_steps * steps_per_240hz_step(self.config.physics.timestep))
        self._start_state = self.sim.snapshot()
        self.observation = self._observe(rng, seed) if self.config.render else None
        return self.observation, {"joint_value": self.sim.joint_value(), "instance_id": self.asset.instance_id}

    def step(self, action_pair: tuple[GripperAction, GripperAction]) -> tuple[Observation, float, bool, bool, dict]:
        if self._start_state is None:
            raise RuntimeError("call reset() before step()")
        first, second = action_pair
        outcome = self._trial([first, second])
        sim_task = get_sim_task(self.task)
        raw_success = sim_task.is_success(outcome, self.asset.joint)
        solo = [None, None]
        if raw_success and self.config.dual_check:
            solo = [sim_task.is_success(self._trial([first, None]), self.asset.joint),
                    sim_task.is_success(self._trial([None, second]), self.asset.joint)]
        success = raw_success and not any(s for s in solo if s is not None)
        info = {
            "success": bool(success),
            "raw_success": bool(raw_success),
            "solo1_success": solo[0],
            "solo2_success": solo[1],
            "valid": outcome.valid,
            "invalid_reason": outcome.invalid_reason,
            "joint_delta": float(outcome.joint_delta),
            "object_shift": float(outcome.object_shift),
            "tilt_deg": float(outcome.tilt_deg),
            "n_contacts": int(outcome.n_contacts),
            "grasped": list(outcome.grasped),
        }
        return self.observation, float(success), True, False, info

    def grasp_picture(self, action_pair: tuple[GripperAction, GripperAction]) -> "np.ndarray":
        """RGB (H, W, 3) of both hands closed at their contact points, from the reset camera."""
        self.sim.restore(self._start_state)
        run_primitive(self.sim, self.task, list(action_pair), self._primitive, stop_after_grasp=True)
        placement = CameraPlacement(**self.observation.meta["camera"])
        return self.camera.render_rgb(placement)

    def close(self) -> None:
        self.sim = self.camera = None

    # -- helpers ------------------------------------------------------------------------------
    def _trial(self, actions: list[GripperAction | None]) -> TrialOutcome:
        self.sim.restore(self._start_state)
        return run_primitive(self.sim, self.task, actions, self._primitive)

    def _load(self, obj) -> None:
        """A fresh scene on every reset: PhysX keeps contact caches that a state snapshot does
        not restore, so reusing a scene would make an episode depend on the ones before it."""
        asset = obj if isinstance(obj, ObjectAsset) else load_instance(obj)
        self.sim = SimScene(self.config.physics)
        self.sim.load_object(asset)
        self.camera = RGBDCamera(self.sim.scene, self.config.camera) if self.config.render else None
        self.asset = asset

    def part_ids(self) -> dict[int, int]:
        return {self.sim.base_link.entity.per_scene_id: BASE_PART, self.sim.moving_link.entity.per_scene_id: MOVING_PART}

    def keypoints_world(self) -> dict[str, np.ndarray]:
        links = {link.name: link for link in self.sim.object.get_links()}
        out = {}
        for name, keypoint in self.asset.keypoints.items():
            pose = links[keypoint.link].entity_pose.to_transformation_matrix()
            out[name] = pose[:3, :3] @ np.asarray(keypoint.xyz) + pose[:3, 3]
        return out

    def _observe(self, rng: np.random.Generator, seed: int | None) -> Observation:
        bounds = self.sim.object_bounds()
        size = float(np.max(bounds[1] - bounds[0]))
        placement = CameraPlacement.sample(rng, self.config.camera, bounds.mean(axis=0), size)
        observation = self.camera.capture(placement, self.part_ids(), rng, self.config.depth_noise)
        keypoints = self.keypoints_world()
        observation.meta.update(
            {
                "category": self.asset.category,
                "instance_id": self.asset.instance_id,
                "task": self.task,
                "joint_q": self.sim.joint_value(),
                "seed": seed,
                "keypoints_world": {k: [float(x) for x in v] for k, v in keypoints.items()},
                "keypoints_px": keypoint_pixels(keypoints, observation),
            }
        )
        return observation
