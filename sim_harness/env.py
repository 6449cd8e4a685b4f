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
from typing import TYPE_CHECKING

import numpy as np

from biadapt.digest import digest
from biadapt.observation import BASE_PART, MOVING_PART, Observation
from biadapt.tasks import get_task
from sim_harness import HARNESS_VERSION
from sim_harness.assets import ObjectAsset, load_instance
from sim_harness.camera import CameraConfig, CameraPlacement, RGBDCamera, keypoint_pixels
from sim_harness.depth_noise import DepthNoise
from sim_harness.observation_cache import ObservationCache
from sim_harness.primitive import GripperAction, PrimitiveConfig, TrialOutcome, run_primitive, steps_per_240hz_step
from sim_harness.scene import PhysicsConfig, SimScene
from sim_harness.tasks import get_sim_task

if TYPE_CHECKING:
    from sim_harness.recording import EpisodeRecorder


@dataclass(frozen=True)
class EnvConfig:
    camera: CameraConfig = field(default_factory=CameraConfig)
    primitive: PrimitiveConfig = field(default_factory=PrimitiveConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    dual_check: bool = True  # on the tasks that have one (SimTask.dual_check), a success one hand alone achieves is relabelled a failure
    settle_steps: int = 240  # at 240 Hz, like the primitive's budgets (scaled for a finer time step)
    depth_noise: DepthNoise | None = None  # a structured-light sensor's depth instead of the exact one
    render: bool = True  # False: no camera, reset returns no observation (scripted policies, physics checks)


def robot_env_config(depth_noise: bool = False, dual_check: bool = True) -> EnvConfig:
    """The environment the robot observes in, from the switches of the command line and the
    experiment config (the one place they become an ``EnvConfig``)."""
    return EnvConfig(dual_check=dual_check, depth_noise=DepthNoise() if depth_noise else None)


def env_switches(config: EnvConfig) -> dict[str, bool]:
    """The switches an environment is recorded by (dataset.json, evaluation results):
    ``robot_env_config``'s arguments, read back."""
    return {"dual_check": config.dual_check, "depth_noise": config.depth_noise is not None}


class BimanualEnv:
    """``observation_cache``: reuse the rendered observation of a start state seen before
    (same task, asset, seed, config and settled state; ``sim_harness.observation_cache``)."""

    def __init__(self, config: EnvConfig = EnvConfig(), observation_cache: ObservationCache | None = None):
        self.config = config
        self.observation_cache = observation_cache
        self._primitive = config.primitive.for_timestep(config.physics.timestep)  # the same motion at any time step
        self.sim: SimScene | None = None
        self.camera: RGBDCamera | None = None
        self.asset: ObjectAsset | None = None
        self.task: str | None = None
        self._start_state: bytes | None = None
        self.observation: Observation | None = None
        self.placement: CameraPlacement | None = None  # the episode's camera (rendered or not)

    # -- gym interface ----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[Observation | None, dict]:
        """``options``: ``object`` (instance id like "scissors-3" or "partnet:Box/100141", or an
        ObjectAsset) and ``task``;
        optional ``joint_value`` to override the task's sampled start."""
        options = dict(options or {})
        if "object" not in options or "task" not in options:
            raise ValueError("reset needs options={'object': ..., 'task': ...}")
        rng = np.random.default_rng(seed)
        self.task = get_task(options["task"]).name
        self._load(options["object"])
        sim, asset, _ = self._loaded()
        sim_task = get_sim_task(self.task)
        joint_value = options.get("joint_value")
        if joint_value is None:
            joint_value = sim_task.initial_joint_value(asset.joint, rng)
        sim.place_object_on_ground(
            float(joint_value), self.config.settle_steps * steps_per_240hz_step(self.config.physics.timestep)
        )
        self._start_state = sim.snapshot()
        bounds = sim.object_bounds()
        self.placement = CameraPlacement.sample(
            rng, self.config.camera, bounds.mean(axis=0), float(np.max(bounds[1] - bounds[0]))
        )
        self.observation = self._observation(rng, seed) if self.config.render else None
        return self.observation, {"joint_value": sim.joint_value(), "instance_id": asset.instance_id}

    def step(
        self, action_pair: tuple[GripperAction, GripperAction], recorder: EpisodeRecorder | None = None
    ) -> tuple[Observation | None, float, bool, bool, dict]:
        """One interaction (and the dual check's one-hand re-runs); ``recorder`` films them."""
        if self._start_state is None:
            raise RuntimeError("call reset() before step()")
        first, second = action_pair
        outcome, raw_success = self._trial([first, second], recorder, "both hands")
        solo: list[bool | None] = [None, None]
        if raw_success and self.config.dual_check and get_sim_task(self._loaded()[2]).dual_check:
            solo = [
                self._trial([first, None], recorder, "hand 1 alone")[1],
                self._trial([None, second], recorder, "hand 2 alone")[1],
            ]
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

    def grasp_picture(self, action_pair: tuple[GripperAction, GripperAction]) -> np.ndarray:
        """RGB (H, W, 3) of both hands closed at their contact points, from the reset camera."""
        if self.camera is None or self.placement is None:
            raise RuntimeError("grasp_picture needs a rendering environment (EnvConfig.render) after reset()")
        self.approach_and_close(action_pair)
        return self.camera.render_rgb(self.placement)

    def approach_and_close(self, action_pair: tuple[GripperAction, GripperAction]) -> None:
        """Back to the reset state, then both hands approach and close (no pull): for pictures."""
        sim, _, task = self._loaded()
        if self._start_state is None:
            raise RuntimeError("call reset() first")
        sim.restore(self._start_state)
        run_primitive(sim, task, list(action_pair), self._primitive, stop_after_grasp=True)

    def left_alone(self) -> TrialOutcome:
        """A trial's steps from the reset state with both hands parked: how far the object
        moves by itself (``sim_harness.solvable.rest_motion``). The scene is back at the reset
        state after, so what reads it next sees the start the trials see."""
        outcome = self._trial([None, None], None, "left alone")[0]
        assert self.sim is not None and self._start_state is not None  # set by the trial's reset
        self.sim.restore(self._start_state)
        return outcome

    def close(self) -> None:
        self.sim = self.camera = None

    # -- helpers ------------------------------------------------------------------------------
    def _loaded(self) -> tuple[SimScene, ObjectAsset, str]:
        """The scene, object and task of the last reset."""
        if self.sim is None or self.asset is None or self.task is None:
            raise RuntimeError("call reset() first")
        return self.sim, self.asset, self.task

    def _trial(
        self, actions: list[GripperAction | None], recorder: EpisodeRecorder | None, label: str
    ) -> tuple[TrialOutcome, bool]:
        """One trial from the reset state and whether the task calls it a success."""
        sim, asset, task = self._loaded()
        if self._start_state is None:
            raise RuntimeError("call reset() first")
        sim.restore(self._start_state)
        on_step = recorder.start_trial(label, actions) if recorder else None
        outcome = run_primitive(sim, task, actions, self._primitive, on_step=on_step)
        success = get_sim_task(task).is_success(outcome, asset.joint)
        if recorder:
            recorder.end_trial(outcome, success)
        return outcome, success

    def _load(self, obj) -> None:
        """A fresh scene on every reset: PhysX keeps contact caches that a state snapshot does
        not restore, so reusing a scene would make an episode depend on the ones before it."""
        asset = obj if isinstance(obj, ObjectAsset) else load_instance(obj)
        self.sim = SimScene(self.config.physics)
        self.sim.load_object(asset)
        self.camera = RGBDCamera(self.sim.scene, self.config.camera) if self.config.render else None
        self.asset = asset

    def part_ids(self) -> dict[int, int]:
        sim = self._loaded()[0]
        return {sim.base_link.entity.per_scene_id: BASE_PART, sim.moving_link.entity.per_scene_id: MOVING_PART}

    def keypoints_world(self) -> dict[str, np.ndarray]:
        sim, asset, _ = self._loaded()
        links = {link.name: link for link in sim.loaded_object().get_links()}
        out = {}
        for name, keypoint in asset.keypoints.items():
            pose = links[keypoint.link].entity_pose.to_transformation_matrix()
            out[name] = pose[:3, :3] @ np.asarray(keypoint.xyz) + pose[:3, 3]
        return out

    def _observation(self, rng: np.random.Generator, seed: int | None) -> Observation:
        """The reset's observation: rendered, or the cache's render of the same start state.
        On a hit ``rng`` draws nothing, which changes nothing: the reset draws from it last."""
        if self.observation_cache is None or seed is None:  # no seed: a random camera, nothing to share
            return self._observe(rng, seed)
        _, asset, task = self._loaded()
        assert self._start_state is not None and self.placement is not None  # set by reset before this
        key = digest(
            str(HARNESS_VERSION),
            task,
            asset.to_json(),
            str(seed),
            repr(self.config),  # camera, depth noise, physics, settle steps
            self._start_state,  # the settled state, bytes of the whole PhysX system
            repr(self.placement.to_dict()),
        )
        return self.observation_cache.get(key, lambda: self._observe(rng, seed))

    def _observe(self, rng: np.random.Generator, seed: int | None) -> Observation:
        sim, asset, task = self._loaded()
        if self.camera is None or self.placement is None:
            raise RuntimeError("this environment does not render (EnvConfig.render)")
        observation = self.camera.capture(self.placement, self.part_ids(), rng, self.config.depth_noise)
        keypoints = self.keypoints_world()
        assert observation.meta is not None  # the camera records the placement there
        observation.meta.update(
            {
                "category": asset.category,
                "instance_id": asset.instance_id,
                "task": task,
                "joint_q": sim.joint_value(),
                "seed": seed,
                "keypoints_world": {k: [float(x) for x in v] for k, v in keypoints.items()},
                "keypoints_px": keypoint_pixels(keypoints, observation),
            }
        )
        return observation
