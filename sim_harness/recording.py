"""Episodes a person can watch: one MP4 per episode, from the episode's own camera and a fixed side view.

An episode is filmed from the state it was reset to: a frame every ``frame_every`` physics
steps (at 240 Hz) of the approach, close, pull and settle of the two-hand trial and then,
for the dual check, of each one-hand re-run.  A frame puts the two views side by side under
a caption (task, object, seed, method; the trial and its phase).  The contact point each
hand aims at is a cross in its colour (hand 1 pink, hand 2 blue), the points where a hand
touches the object now are yellow dots ringed in its colour; the end of every trial stays on
screen with its outcome (success, failure, or why it was invalid: an early contact, a palm
collision, ...).  Recording does not change the physics: cameras have no bodies.

The one place recording lives: ``biadapt eval/collect --record``, the experiment's
``eval.record_every``, ``biadapt replay`` and the Gymnasium environments' rgb_array modes
all use ``EpisodeRecorder``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from biadapt.observation import project
from sim_harness.assets.instances import file_safe
from sim_harness.camera import GL_TO_CV, CameraConfig, CameraPlacement
from sim_harness.primitive import GripperAction, TrialOutcome, steps_per_240hz_step, touching_points

HAND_COLOURS = ((230, 89, 140), (77, 178, 230))  # the hands' own colours (sim_harness/scene.py)
TOUCH_COLOUR = (255, 220, 0)
CAPTION_HEIGHT = 32  # px; with 256 px views a frame is 512 x 288 (a multiple of 16 for H.264)
SIDE_VIEW = {"azimuth": -0.25 * np.pi, "elevation": np.pi / 7}  # in front, to the right: across the episode camera's
SIDE_MARGIN = (
    0.18  # metres around the object the side view keeps in frame (the hands at their 10 cm standoff, the pull)
)


@dataclass(frozen=True)
class FilmSettings:
    frame_every: int = 6  # physics steps at 240 Hz between frames: 45 frames for a full 270-step trial
    view_size: int = 256  # px, each of the two square views
    fps: int = 10  # 240 / 6 = 40 frames per simulated second, played 4x slower than real time
    hold: int = 8  # frames the start and each trial's end stay on screen

    def __post_init__(self) -> None:
        if self.frame_every < 1 or self.view_size < 16 or self.view_size % 16 or self.fps < 1 or self.hold < 1:
            raise ValueError(f"bad film settings {self}: frame_every, fps and hold >= 1, view_size a multiple of 16")

    def frames_of_full_trial(self, total_steps: int) -> int:
        """Frames of a trial that ran all its ``total_steps`` (at 240 Hz), its end held."""
        return total_steps // self.frame_every + self.hold


@dataclass(frozen=True)
class RecordConfig:
    """Where recorded episodes go, and which: those whose index is a multiple of ``every``."""

    out_dir: str
    every: int = 1
    film: FilmSettings = field(default_factory=FilmSettings)

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ValueError(f"record every must be at least 1, got {self.every}")

    def wants(self, index: int) -> bool:
        return index % self.every == 0

    def video_path(self, task: str, instance_id: str, seed: int | str, method: str) -> Path:
        return Path(self.out_dir) / video_name(task, instance_id, seed, method)


def video_name(task: str, instance_id: str, seed: int | str, method: str) -> str:
    """``<task>_<object>_s<seed>_<method>.mp4``, e.g. ``opening_box-3_s10000019_heuristic.mp4``."""
    return f"{task}_{file_safe(instance_id)}_s{seed}_{method}.mp4"


def caption_of(task: str, instance_id: str, seed: int | str, method: str) -> str:
    return f"{task} | {instance_id} | seed {seed} | {method}"


class _View:
    """One camera of the recording, fixed for the episode, with the episode camera's field of view."""

    def __init__(self, scene, name: str, placement: CameraPlacement, size: int):
        self.camera = scene.add_camera(name, size, size, np.deg2rad(CameraConfig().fovy_deg), 0.01, 10.0)
        self.camera.entity.set_pose(placement.pose())

    def picture(self) -> np.ndarray:
        self.camera.take_picture()
        return (np.clip(self.camera.get_picture("Color")[..., :3], 0, 1) * 255).astype(np.uint8)

    def pixels(self, points: np.ndarray) -> np.ndarray:
        cam_to_world = self.camera.get_model_matrix() @ GL_TO_CV
        return project(points, self.camera.get_intrinsic_matrix(), cam_to_world)


def side_placement(bounds: np.ndarray) -> CameraPlacement:
    """The fixed side view: the object and the hands' reach around it fill the view."""
    size = float(np.max(bounds[1] - bounds[0])) + 2 * SIDE_MARGIN
    distance = size / (2 * np.tan(np.deg2rad(CameraConfig().fovy_deg) / 2))
    return CameraPlacement(distance=distance, target=tuple(bounds.mean(axis=0)), **SIDE_VIEW)


class EpisodeRecorder:
    """Frames of one episode of ``env`` (a ``BimanualEnv`` just reset: its scene is the episode's).

    ``hold("start")`` films the reset state; ``env.step(pair, recorder=...)`` calls
    ``start_trial`` and ``end_trial`` around each trial; ``save`` writes the MP4."""

    def __init__(self, env, caption: str, film: FilmSettings = FilmSettings()):
        self.env, self.caption, self.film = env, caption, film
        self.every = film.frame_every * steps_per_240hz_step(env.sim.physics.timestep)
        scene = env.sim.scene
        self.views = [
            _View(scene, "record-camera", env.placement, film.view_size),
            _View(scene, "record-side", side_placement(env.sim.object_bounds()), film.view_size),
        ]
        self.frames: list[np.ndarray] = []
        self._label, self._steps = "", 0
        self._actions: list[GripperAction | None] = []

    # -- the trials
    def start_trial(self, label: str, actions: Sequence[GripperAction | None]) -> Callable[[str], None]:
        """Begin filming a trial; returns the per-step callback for ``run_primitive``."""
        self._label, self._actions, self._steps = label, list(actions), 0
        return self._on_step

    def _on_step(self, phase: str) -> None:
        self._steps += 1
        if self._steps % self.every == 0:
            self.frames.append(self.frame(f"{self._label}: {phase}"))

    def end_trial(self, outcome: TrialOutcome, success: bool) -> None:
        verdict = (
            f"invalid ({outcome.invalid_reason})" if outcome.invalid_reason else ("success" if success else "failure")
        )
        unit = "m" if self.env.asset.joint.type == "prismatic" else "rad"
        self.hold(
            f"{self._label}: {verdict}, joint moved {outcome.joint_delta:+.3f} {unit}, "
            f"object {100 * outcome.object_shift:.1f} cm"
        )

    def hold(self, status: str) -> None:
        """The current state, on screen for ``film.hold`` frames."""
        self.frames += [self.frame(status)] * self.film.hold

    def grasp_still(self, actions: Sequence[GripperAction]) -> np.ndarray:
        """Both hands closed at their contacts (no pull), contacts marked: the gallery's stills."""
        self.env.approach_and_close(tuple(actions))
        self._label, self._actions = "both hands", list(actions)
        return self.frame("both hands closed at their contact points")

    # -- pictures
    def frame(self, status: str) -> np.ndarray:
        """(CAPTION_HEIGHT + size, 2 size, 3) uint8: both views of the scene now, marked, under the caption."""
        from PIL import Image, ImageDraw

        self.env.sim.scene.update_render()
        touching = touching_points(self.env.sim)
        size = self.film.view_size
        canvas = Image.new("RGB", (2 * size, CAPTION_HEIGHT + size), (30, 30, 30))
        draw = ImageDraw.Draw(canvas)
        for k, view in enumerate(self.views):
            canvas.paste(Image.fromarray(view.picture()), (k * size, CAPTION_HEIGHT))
            self._mark(draw, view, (k * size, CAPTION_HEIGHT), touching)
        draw.text((6, 3), self.caption, fill=(235, 235, 235))
        draw.text((6, 17), status, fill=(255, 230, 150))
        return np.asarray(canvas)

    def _mark(self, draw, view: _View, offset: tuple[int, int], touching: list[tuple[int, np.ndarray]]) -> None:
        size = self.film.view_size
        aims = [(hand, a.point) for hand, a in enumerate(self._actions) if a is not None]
        for kind, marks in (("aim", aims), ("touch", touching)):
            if not marks:
                continue
            for (hand, _), (u, v) in zip(marks, view.pixels(np.array([p for _, p in marks])), strict=True):
                if not (0 <= u < size and 0 <= v < size):
                    continue
                x, y = u + offset[0], v + offset[1]
                if kind == "aim":
                    draw.line([(x - 6, y - 6), (x + 6, y + 6)], fill=HAND_COLOURS[hand], width=2)
                    draw.line([(x - 6, y + 6), (x + 6, y - 6)], fill=HAND_COLOURS[hand], width=2)
                else:
                    draw.ellipse([(x - 3, y - 3), (x + 3, y + 3)], fill=TOUCH_COLOUR, outline=HAND_COLOURS[hand])

    def save(self, path: str | Path) -> Path:
        return write_video(path, self.frames, self.film.fps)


def write_video(path: str | Path, frames: list[np.ndarray], fps: int) -> Path:
    """H.264 MP4 (yuv420p: plays in browsers and common players) through imageio's ffmpeg."""
    import imageio.v2 as imageio

    if not frames:
        raise ValueError("no frames to write")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.stem + ".partial.mp4")
    with imageio.get_writer(
        partial, fps=fps, codec="libx264", pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="error"
    ) as writer:
        # Some imageio releases type the writer as the base class; the ffmpeg writer appends.
        for frame in frames:
            cast(Any, writer).append_data(frame)
    partial.replace(path)
    return path


def record_step(env, pair, caption: str, film: FilmSettings = FilmSettings()) -> tuple[dict, EpisodeRecorder]:
    """``env.step(pair)`` filmed from the reset state: its info and the recorder holding the frames."""
    recorder = EpisodeRecorder(env, caption, film)
    recorder.hold("start")
    info = env.step(pair, recorder=recorder)[4]
    return info, recorder
