"""The tasks as registered Gymnasium environments: ``gymnasium.make("BiAdapt/Uncapping-v0")``.

As in ManiSkill3, every task is one module with its own class (``sim_harness/tasks/``) and a
registry maps names to them; importing this module registers one Gymnasium id per entry of
that registry (``BiAdapt/<Task>-v0``), so a new task module gets an id with no edit here.
``gymnasium.make("sim_harness.gym_envs:BiAdapt/Uncapping-v0")`` imports it on the way.

An episode is one reset (an object of the chosen split, its joint start and a camera, all
from the seed) and one two-gripper interaction: ``step`` scores it and ends the episode.
The observation holds what a robot has (RGB, depth, intrinsics, extrinsics, the object mask
and the object's cloud with normals), never the simulator's part labels.  The action is both
grippers' contact point and 6D orientation (``biadapt.rotations``).

Rendering films the interaction (``sim_harness.recording``: the episode's camera and a side
view, contacts marked): ``render_mode="rgb_array_list"`` returns every frame since the last
render (after a step: its approach, close, pull and settle, then the dual check's one-hand
re-runs), so ``gymnasium.wrappers.RecordVideo`` writes the whole motion; ``"rgb_array"``
returns the latest frame alone (the start, or the end of the step: one picture), as
Gymnasium's API has it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from biadapt.rotations import rot6d_to_matrix
from biadapt.tasks import TASK_NAMES
from sim_harness.camera import CameraConfig
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.primitive import GripperAction
from sim_harness.recording import EpisodeRecorder, FilmSettings, caption_of
from sim_harness.tasks import TASK_REGISTRY

# Contact points are world coordinates over the ground around the object (objects stand at
# the origin and are under 0.7 m across); the 6D orientation is two unnormalised axes.
POINT_LOW, POINT_HIGH = (-1.0, -1.0, 0.0), (1.0, 1.0, 1.0)
MAX_DEPTH = 10.0  # the camera's far plane (m); no coordinate the camera sees lies farther out
MAX_FOCAL_PX = 1e4


def env_id(task: str) -> str:
    return f"BiAdapt/{task.capitalize()}-v0"


class BiAdaptTaskEnv(gym.Env):
    """One task of Bi-Adapt.  ``split`` chooses which instances a reset draws from; reset
    ``options`` may name the ``object`` ("pen-3") and a ``joint_value`` instead."""

    metadata = {"render_modes": ["rgb_array", "rgb_array_list"], "render_fps": FilmSettings().fps}

    def __init__(
        self,
        task: str,
        split: str = "train",
        config: EnvConfig = EnvConfig(),
        render_mode: str | None = None,
        film: FilmSettings = FilmSettings(),
    ):
        from sim_harness.assets.splits import instances_for

        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task, self.split, self.render_mode, self.film = task, split, render_mode, film
        self.instances = [f"{c}-{i}" for c, i in instances_for(task, split)]
        if not self.instances:
            raise ValueError(f"no instances for task {task!r} split {split!r}")
        self.env = BimanualEnv(config)
        self.observation_space = _observation_space(config.camera)
        gripper = np.array([*POINT_LOW, *[-1.0] * 6], np.float32), np.array([*POINT_HIGH, *[1.0] * 6], np.float32)
        self.action_space = spaces.Box(np.stack([gripper[0]] * 2), np.stack([gripper[1]] * 2), dtype=np.float32)
        self._recorder: EpisodeRecorder | None = None
        self._frames: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        instance = options.pop("object", None) or self.instances[int(self.np_random.integers(len(self.instances)))]
        inner_seed = int(self.np_random.integers(2**31))
        observation, info = self.env.reset(seed=inner_seed, options={"object": instance, "task": self.task, **options})
        if self.render_mode is not None:
            self._recorder = EpisodeRecorder(
                self.env, caption_of(self.task, info["instance_id"], inner_seed, "gym"), self.film
            )
            self._frames = [self._recorder.frame("start")]
        return _robot_observation(observation), info

    def step(self, action):
        """``action`` (2, 9): per gripper the contact point (3,) then the 6D orientation."""
        action = np.asarray(action, dtype=np.float64).reshape(2, 9)
        first, second = (GripperAction(point=a[:3].copy(), rotation=_rotation(a[3:])) for a in action)
        filming = self.render_mode == "rgb_array_list"  # rgb_array needs the end alone: one picture, not a film
        recorder = self._recorder
        if filming and recorder is not None:
            recorder.frames = []
        observation, reward, terminated, truncated, info = self.env.step(
            (first, second), recorder=recorder if filming else None
        )
        if recorder is not None:
            if filming:
                self._frames += recorder.frames
            else:
                self._frames = [recorder.frame("end of the step")]
        return _robot_observation(observation), reward, terminated, truncated, info

    def render(self):
        """(H, W, 3) uint8 frames, ``sim_harness.recording``'s: see the module docstring."""
        if self.render_mode is None or not self._frames:
            return None if self.render_mode != "rgb_array_list" else []
        if self.render_mode == "rgb_array":
            return self._frames[-1].copy()
        frames, self._frames = self._frames, []
        return frames

    def close(self) -> None:
        self.env.close()


def _rotation(d6: np.ndarray) -> np.ndarray:
    """A degenerate sample (parallel or zero axes) falls back to the identity's axes."""
    a, b = d6[:3], d6[3:]
    if np.linalg.norm(a) < 1e-6 or np.linalg.norm(np.cross(a, b)) < 1e-6 * max(float(np.linalg.norm(b)), 1e-6):
        return np.eye(3)
    return rot6d_to_matrix(d6)


def _observation_space(camera: CameraConfig) -> spaces.Dict:
    h, w, n = camera.height, camera.width, camera.n_points
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": spaces.Box(0.0, MAX_DEPTH, (h, w), np.float32),
            "mask": spaces.MultiBinary((h, w)),
            "intrinsics": spaces.Box(0.0, MAX_FOCAL_PX, (3, 3), np.float32),
            "cam_to_world": spaces.Box(-MAX_DEPTH, MAX_DEPTH, (4, 4), np.float32),
            "points": spaces.Box(-MAX_DEPTH, MAX_DEPTH, (n, 3), np.float32),
            "point_normals": spaces.Box(-1.0, 1.0, (n, 3), np.float32),
        }
    )


def _robot_observation(observation) -> dict:
    return {
        "rgb": observation.rgb.copy(),
        "depth": observation.depth.astype(np.float32),
        "mask": observation.mask.astype(np.int8),
        "intrinsics": observation.intrinsics.astype(np.float32),
        "cam_to_world": observation.cam_to_world.astype(np.float32),
        "points": observation.points.astype(np.float32),
        "point_normals": np.clip(observation.point_normals, -1.0, 1.0).astype(np.float32),
    }


def register_envs() -> list[str]:
    """One Gymnasium id per registered task (idempotent)."""
    ids = []
    for name in sorted(TASK_REGISTRY, key=lambda t: TASK_NAMES.index(t) if t in TASK_NAMES else len(TASK_NAMES)):
        ids.append(env_id(name))
        if ids[-1] not in gym.registry:
            # gymnasium types an entry point as a creator of **kwargs only; the class takes them all by name
            gym.register(ids[-1], entry_point=BiAdaptTaskEnv, kwargs={"task": name})  # type: ignore[arg-type]
    return ids


ENV_IDS = register_envs()
