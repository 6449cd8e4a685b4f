"""A small test model config, and a small offline dataset in the harness's exact format, from simple geometry.

Each object is two boxes side by side (base, moving part) at a random yaw.  A trial
succeeds when gripper 1 holds the base and gripper 2 the moving part, both approaching from
above with fingers closing across the object's long axis (a few degrees of noise); failures
break one of these.  The rule depends on the cloud's geometry, so the networks must read it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from biadapt.observation import Observation
from biadapt.rotations import gripper_rotation, random_rotation
from biadapt.tasks import pull_direction_world
from models import PerceptionConfig, PointNet2Config

SMALL_BACKBONE = PointNet2Config(
    npoints=(128, 32, 8, 4),
    sa_channels=((16, 16, 32), (32, 32, 64), (64, 64, 128), (128, 128, 128)),
    fp_channels=((128, 128), (128, 128), (128, 64), (64, 64, 64)),
    feat_dim=64,
)


def small_config(variant: str = "ours") -> PerceptionConfig:
    return PerceptionConfig(task="opening", variant=variant, n_points=256, backbone=SMALL_BACKBONE, hidden=64)


def _box_surface(rng, centre, size, n):
    """n points on the surface of an axis-aligned box (before yaw)."""
    face = rng.integers(0, 6, n)
    u = rng.uniform(-0.5, 0.5, (n, 3)) * size
    axis, sign = face // 2, np.where(face % 2 == 0, -0.5, 0.5)
    u[np.arange(n), axis] = sign * size[axis]
    return u + centre


def _rotz(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _good_rotation(rng, yaw, noise_deg=3.0):
    across = _rotz(yaw) @ np.array([0.0, 1.0, 0.0])
    forward = np.array([0.0, 0.0, -1.0]) + rng.normal(0, np.deg2rad(noise_deg), 3)
    return gripper_rotation(forward, across + rng.normal(0, np.deg2rad(noise_deg), 3))


def write_synthetic_dataset(
    root: Path, task: str = "opening", n_obs: int = 8, trials_per_obs: int = 16, n_points: int = 1024, seed: int = 0
) -> Path:
    rng = np.random.default_rng(seed)
    root = Path(root)
    (root / "observations").mkdir(parents=True, exist_ok=True)
    obs_lines, trial_lines = [], []
    for o in range(n_obs):
        yaw = rng.uniform(-np.pi, np.pi)
        size = np.array([rng.uniform(0.08, 0.14), rng.uniform(0.04, 0.07), rng.uniform(0.02, 0.04)])
        half = n_points // 2
        base = _box_surface(rng, np.array([-size[0] / 2, 0, size[2] / 2]), size, half)
        moving = _box_surface(rng, np.array([size[0] / 2 + 0.01, 0, size[2] / 2]), size, n_points - half)
        rot = _rotz(yaw)
        offset = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), 0.0])
        points = (np.vstack([base, moving]) @ rot.T + offset).astype(np.float32)
        parts = np.r_[np.ones(half), 2 * np.ones(n_points - half)].astype(np.uint8)
        obs_id = f"synth-{o:03d}"
        img = np.zeros((16, 16), np.float32)
        Observation(
            rgb=np.zeros((16, 16, 3), np.uint8),
            depth=img,
            intrinsics=np.eye(3, dtype=np.float32),
            cam_to_world=np.eye(4, dtype=np.float32),
            mask=img > 0,
            points=points,
            part_mask=img.astype(np.uint8),
            point_parts=parts,
            meta={"category": "synthetic", "instance_id": f"box-{o:03d}"},
        ).save(root / "observations" / f"{obs_id}.npz")
        obs_lines.append(
            {
                "obs_id": obs_id,
                "category": "synthetic",
                "instance_id": f"box-{o:03d}",
                "joint_q": 0.0,
                "camera": {"azimuth": 0.0, "elevation": 0.0, "distance": 1.0},
                "seed": seed,
                "keypoints_world": {},
                "keypoints_px": {},
            }
        )
        top = np.flatnonzero(points[:, 2] > points[:, 2].max() - 0.005)
        for t in range(trials_per_obs):
            success = t % 2 == 0
            i1 = rng.choice(top[parts[top] == 1])
            i2 = rng.choice(top[parts[top] == 2])
            r1, r2 = _good_rotation(rng, yaw), _good_rotation(rng, yaw)
            if not success:
                mode = t % 6
                if mode == 1:
                    i1, i2 = i2, i1
                elif mode == 3:
                    r1 = random_rotation(rng)
                else:
                    r2 = random_rotation(rng)
            trial_lines.append(
                {
                    "id": f"{obs_id}-{t:03d}",
                    "obs_id": obs_id,
                    "task": task,
                    "category": "synthetic",
                    "instance_id": f"box-{o:03d}",
                    "seed": int(seed),
                    "p1": points[i1].tolist(),
                    "R1": r1.tolist(),
                    "p2": points[i2].tolist(),
                    "R2": r2.tolist(),
                    "pull1": pull_direction_world(task, r1).tolist(),
                    "pull2": pull_direction_world(task, r2).tolist(),
                    "point_index1": int(i1),
                    "point_index2": int(i2),
                    "uv1": [0, 0],
                    "uv2": [0, 0],
                    "valid": True,
                    "invalid_reason": None,
                    "success": bool(success),
                    "raw_success": bool(success),
                    "solo1_success": None,
                    "solo2_success": None,
                    "joint_delta": 0.0,
                    "base_shift": 0.0,
                    "tilt_deg": 0.0,
                }
            )
    (root / "dataset.json").write_text(
        json.dumps(
            {
                "format": "biadapt-interactions",
                "version": 1,
                "task": task,
                "split": "train",
                "n_points": n_points,
                "created_by": "tests/models/synthetic.py",
            }
        )
    )
    (root / "observations.jsonl").write_text("".join(json.dumps(r) + "\n" for r in obs_lines))
    (root / "interactions.jsonl").write_text("".join(json.dumps(r) + "\n" for r in trial_lines))
    return root


def tiny_train_args(data: Path, out: Path, *extra: str, epochs: int = 2, threads: int = 1) -> list[str]:
    """``biadapt train``'s arguments for a seconds-long training on a synthetic dataset."""
    steps = ["--c1-steps", "3", "--affordance-steps", "2", "--eval-every", "2", "--n-points", "512"]
    return ["train", "--task", "opening", "--data", str(data), "--out", str(out), "--epochs", str(epochs), *steps,
            "--threads", str(threads), *extra]  # fmt: skip
