"""Interaction data as tensors: from the harness's offline dataset or from online trials.

One ``InteractionSet`` holds the distinct observation clouds once and, per trial, an index
into them plus the two actions and the outcome, so a training batch runs the backbone once
per observation however many trials share it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from biadapt.tasks import get_task

DATASET_FORMAT = "biadapt-interactions"


@dataclass
class Interaction:
    """One executed action pair and its outcome (the fine-tuning API's input)."""

    points: np.ndarray  # (N, 3) world-frame cloud the actions were proposed on
    task: str
    p1: np.ndarray
    R1: np.ndarray
    p2: np.ndarray
    R2: np.ndarray
    success: bool
    valid: bool = True  # False: the trial hit something before the pull (a failure the offline data never holds)


@dataclass
class InteractionSet:
    task: str
    clouds: torch.Tensor  # (n_obs, N, 3) float32
    obs_index: torch.Tensor  # (M,) long, row of ``clouds`` per trial
    p1: torch.Tensor  # (M, 3)
    r1: torch.Tensor  # (M, 3, 3)
    p2: torch.Tensor
    r2: torch.Tensor
    success: torch.Tensor  # (M,) float32 in {0, 1}
    group: list[str]  # per trial: what the validation split keeps together (instance id)
    fingerprint: str

    def __len__(self) -> int:
        return int(self.obs_index.shape[0])

    def subset(self, idx: np.ndarray | torch.Tensor) -> InteractionSet:
        idx = torch.as_tensor(idx, dtype=torch.long)
        return InteractionSet(
            self.task,
            self.clouds,
            self.obs_index[idx],
            self.p1[idx],
            self.r1[idx],
            self.p2[idx],
            self.r2[idx],
            self.success[idx],
            [self.group[i] for i in idx.tolist()],
            self.fingerprint,
        )

    def compact(self) -> InteractionSet:
        """The same trials with only the clouds they use (a subset shares all of them)."""
        used, index = torch.unique(self.obs_index, return_inverse=True)
        return InteractionSet(
            self.task,
            self.clouds[used],
            index,
            self.p1,
            self.r1,
            self.p2,
            self.r2,
            self.success,
            self.group,
            self.fingerprint,
        )

    def split(self, val_fraction: float, seed: int) -> tuple[InteractionSet, InteractionSet]:
        """Train / validation split by group (unseen instances in validation); a fraction of 0
        holds nothing out (training then selects on its own data), any other at least one."""
        groups = sorted(set(self.group))
        rng = np.random.default_rng(seed)
        rng.shuffle(groups)
        n_val = max(1, round(val_fraction * len(groups))) if val_fraction > 0 and len(groups) > 1 else 0
        val_groups = set(groups[:n_val])
        is_val = np.array([g in val_groups for g in self.group])
        return self.subset(np.flatnonzero(~is_val)), self.subset(np.flatnonzero(is_val))


def check_cloud(points: np.ndarray, name: str = "points") -> np.ndarray:
    """A finite (N, 3) float32 cloud, or a ValueError that says what is wrong."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] < 16:
        raise ValueError(f"{name} has {arr.shape[0]} points; at least 16 are needed")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr.astype(np.float32, copy=False)


def _rows_to_set(
    task: str, clouds: list[np.ndarray], rows: list[dict], obs_index: list[int], fingerprint: str
) -> InteractionSet:
    sizes = {c.shape[0] for c in clouds}
    if len(sizes) != 1:
        raise ValueError(f"observations must share one point count, got {sorted(sizes)}")

    def stack(key: str, shape: tuple[int, ...]) -> torch.Tensor:
        arr = np.asarray([r[key] for r in rows], dtype=np.float32).reshape(-1, *shape)
        if not np.isfinite(arr).all():
            raise ValueError(f"non-finite values in {key}")
        return torch.from_numpy(arr)

    return InteractionSet(
        task=task,
        clouds=torch.from_numpy(np.stack(clouds)),
        obs_index=torch.tensor(obs_index, dtype=torch.long),
        p1=stack("p1", (3,)),
        r1=stack("R1", (3, 3)),
        p2=stack("p2", (3,)),
        r2=stack("R2", (3, 3)),
        success=torch.tensor([float(bool(r["success"])) for r in rows]),
        group=[str(r.get("instance_id", r.get("obs_id", i))) for i, r in enumerate(rows)],
        fingerprint=fingerprint,
    )


def load_dataset(dirs: Path | str | list[Path | str], task: str) -> InteractionSet:
    """Valid trials of ``task`` from one or more offline dataset folders (the harness's
    "Offline dataset" format); invalid trials (early contact, ...) carry no outcome."""
    task = get_task(task).name
    folders = [Path(d) for d in (dirs if isinstance(dirs, list) else [dirs])]
    digest = hashlib.sha256()
    clouds: list[np.ndarray] = []
    obs_rows: dict[tuple[int, str], int] = {}
    rows, obs_index = [], []
    for k, d in enumerate(folders):
        meta_path = d / "dataset.json"
        if not meta_path.is_file():
            raise FileNotFoundError(f"{meta_path} not found: not an offline dataset folder")
        meta = json.loads(meta_path.read_text())
        if meta.get("format") != DATASET_FORMAT:
            raise ValueError(f"{meta_path}: format {meta.get('format')!r}, expected {DATASET_FORMAT!r}")
        if meta.get("task") != task:
            raise ValueError(f"{meta_path}: dataset is for task {meta.get('task')!r}, not {task!r}")
        lines = (d / "interactions.jsonl").read_bytes()
        digest.update(meta_path.read_bytes())
        digest.update(lines)
        for line in lines.decode().splitlines():
            if not line.strip():
                continue
            row = json.loads(line)
            if row.get("task") != task or not row.get("valid", True):
                continue
            key = (k, row["obs_id"])
            if key not in obs_rows:
                with np.load(d / "observations" / f"{row['obs_id']}.npz", allow_pickle=False) as z:
                    clouds.append(check_cloud(z["points"], f"observation {row['obs_id']}"))
                obs_rows[key] = len(clouds) - 1
            rows.append(row)
            obs_index.append(obs_rows[key])
    if not rows:
        raise ValueError(f"no valid {task} trials in {', '.join(map(str, folders))}")
    return _rows_to_set(task, clouds, rows, obs_index, digest.hexdigest()[:16])


def interactions_to_set(interactions: list[Interaction], task: str) -> InteractionSet:
    """Online trials (each carrying its cloud) as an InteractionSet; shared clouds are
    stored once."""
    if not interactions:
        raise ValueError("no interactions given")
    digest = hashlib.sha256()
    clouds: list[np.ndarray] = []
    seen: dict[bytes, int] = {}
    n_min = min(np.asarray(it.points).shape[0] for it in interactions)
    rows, obs_index = [], []
    for i, it in enumerate(interactions):
        if get_task(it.task).name != task:
            raise ValueError(f"interaction {i} is for task {it.task!r}, the model for {task!r}")
        cloud = check_cloud(it.points, f"interaction {i} points")
        key = hashlib.sha256(np.ascontiguousarray(cloud).tobytes()).digest()
        if key not in seen:
            seen[key] = len(clouds)
            # Clouds of different sizes are cut to the smallest (a seeded random subset).
            keep = np.sort(np.random.default_rng(0).permutation(len(cloud))[:n_min])
            clouds.append(cloud[keep])
        row = {"p1": it.p1, "R1": it.R1, "p2": it.p2, "R2": it.R2, "success": it.success, "instance_id": key.hex()}
        digest.update(
            key
            + np.asarray(
                [*np.ravel(it.p1), *np.ravel(it.R1), *np.ravel(it.p2), *np.ravel(it.R2), float(it.success)], np.float64
            ).tobytes()
        )
        rows.append(row)
        obs_index.append(seen[key])
    return _rows_to_set(task, clouds, rows, obs_index, digest.hexdigest()[:16])
