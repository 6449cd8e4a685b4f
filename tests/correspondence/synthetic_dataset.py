"""An offline-dataset folder (observations/*.npz + interactions.jsonl) of synthetic scissors."""

from __future__ import annotations

import json

import numpy as np

from models.correspondence.synthetic import synthetic_observation


def write_dataset(root, task="unfolding"):
    (root / "observations").mkdir(parents=True)
    lines = []
    for i, (angle, opening) in enumerate([(0.0, 0.1), (0.8, 0.5), (1.6, 1.0)]):
        obs = synthetic_observation("syn-scissors", angle=angle, opening=opening, seed=i)
        obs.save(root / "observations" / f"o{i}.npz")
        kp = obs.meta["keypoints_px"]
        for j, ok in enumerate([True, False, True]):
            lines.append(
                {
                    "id": f"o{i}-{j}",
                    "obs_id": f"o{i}",
                    "task": task,
                    "category": "syn-scissors",
                    "instance_id": f"s-{i}",
                    "uv1": np.round(kp["base_grip"]).astype(int).tolist(),
                    "uv2": np.round(kp["moving_grip"]).astype(int).tolist(),
                    "valid": True,
                    "success": ok,
                }
            )
    lines.append({**lines[0], "id": "other-task", "task": "opening"})
    (root / "interactions.jsonl").write_text("\n".join(json.dumps(x) for x in lines) + "\n")
