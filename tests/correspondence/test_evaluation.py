"""PCK evaluation from observation files on disk and a splits file."""

from __future__ import annotations

import json

import numpy as np

from models.correspondence import get_backbone
from models.correspondence.evaluation import EvalConfig, evaluate_pck, load_keypoint_observations, load_splits
from models.correspondence.synthetic import synthetic_observation


def _write_observations(root):
    rng = np.random.default_rng(0)
    for cat in ("syn-scissors", "syn-shears"):
        (root / cat).mkdir(parents=True)
        for i in range(6):  # similar viewpoints, as the harness's camera gives
            obs = synthetic_observation(
                cat,
                angle=rng.uniform(-0.4, 0.4),
                opening=rng.uniform(0.3, 0.7),
                tilt=tuple(rng.uniform(-0.2, 0.2, 2)),
                seed=i,
            )
            obs.meta["instance_id"] = f"{cat}-{i:03d}"
            obs.save(root / cat / f"{cat}-{i}.npz")
    splits = {
        "tasks": {"unfolding": {"train": ["syn-scissors"], "novel": ["syn-shears"]}},
        "instances": {
            "syn-scissors": {"train": [0, 1, 2, 3], "train-test": [4, 5]},
            "syn-shears": {"novel-seen": [0], "novel-unseen": [1, 2, 3, 4, 5]},
        },
    }
    (root / "splits.json").write_text(json.dumps(splits))


def test_geometric_beats_the_random_baseline_on_files(tmp_path):
    _write_observations(tmp_path)
    by_cat = load_keypoint_observations([tmp_path])
    assert {c: len(v) for c, v in by_cat.items()} == {"syn-scissors": 6, "syn-shears": 6}
    transfer, instances = load_splits(tmp_path / "splits.json")
    result = evaluate_pck(
        by_cat, [get_backbone("geometric")], EvalConfig(transfer, instances, targets_per_task=5, candidates=4)
    )
    fam = result["families"]["revolute"]
    assert set(fam) == {"geometric", "random", "normalized-coords"}
    assert fam["geometric"] >= fam["random"] + 0.3, fam
    assert result["n_keypoints"]["geometric"]["revolute"] == 25  # 5 targets x 5 visible keypoints
    # only training instances are sources and only novel-unseen ones are targets
    assert result["retrieved_pairs"]["geometric"] == {"syn-scissors->syn-shears": 25}
    assert set(result["keypoints"]) == {"pivot", "base_tip", "moving_tip", "base_grip", "moving_grip"}


def test_validation_targets_are_the_novel_seen_instances(tmp_path):
    """Defaults are tuned on novel-seen targets: none of the test's novel-unseen ones."""
    _write_observations(tmp_path)
    by_cat = load_keypoint_observations([tmp_path])
    transfer, instances = load_splits(tmp_path / "splits.json")
    result = evaluate_pck(
        by_cat,
        [get_backbone("geometric")],
        EvalConfig(transfer, instances, targets_per_task=5, candidates=4, target_split="novel-seen"),
    )
    assert result["target_split"] == "novel-seen"
    assert result["n_keypoints"]["geometric"]["revolute"] == 5  # the one novel-seen instance, 5 keypoints
