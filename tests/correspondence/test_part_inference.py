"""The default backbone finds parts from what a robot sees; only the named oracle reads labels."""

from __future__ import annotations

import numpy as np
import pytest

from models.correspondence import Source, get_backbone, map_contacts
from models.correspondence.synthetic import synthetic_observation

STRIDE = 4


def _grid_labels(obs, geometry) -> np.ndarray:
    rows = np.arange(obs.depth.shape[0] // STRIDE) * STRIDE + STRIDE // 2
    return obs.part_mask[np.ix_(rows, rows)][geometry.valid]


def test_default_backbone_ignores_part_labels_of_its_input():
    """A source's part mask (training data) and its object mask give the same description,
    so sources and robot-view targets are described alike."""
    obs = synthetic_observation("syn-scissors", angle=0.5, seed=2)
    bb = get_backbone("geometric")
    labelled = bb.describe(obs.rgb, obs.depth, obs.intrinsics, obs.part_mask)
    plain = bb.describe(obs.rgb, obs.depth, obs.intrinsics, obs.mask.astype(np.uint8))
    for a, b in zip(labelled.variants, plain.variants, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(labelled.descriptors, plain.descriptors)
    oracle = get_backbone("geometric-gtparts", part_scale=0.3)  # the one-hot part cue of the old default
    assert not np.array_equal(
        oracle.describe(obs.rgb, obs.depth, obs.intrinsics, obs.part_mask).variants[0], plain.variants[0]
    )


def test_colour_segments_recover_two_differently_coloured_parts():
    obs = synthetic_observation("syn-pliers", angle=1.1, seed=4)
    bb = get_backbone("geometric")
    geometry = bb._geometry(obs.rgb, obs.depth, obs.intrinsics, obs.mask.astype(np.uint8))
    truth = _grid_labels(obs, geometry)
    agreement = max(np.mean(geometry.parts == truth), np.mean(geometry.parts == 3 - truth))
    assert agreement > 0.95
    assert set(
        np.unique(
            get_backbone("geometric", part_inference="none")
            ._geometry(obs.rgb, obs.depth, obs.intrinsics, obs.mask.astype(np.uint8))
            .parts
        )
    ) == {1}


def test_the_oracle_refuses_a_robot_view_target():
    src = synthetic_observation("syn-scissors", angle=0.3)
    tgt = synthetic_observation("syn-scissors", angle=0.3, opening=0.6, seed=3)
    kp = src.meta["keypoints_px"]
    sources = [Source.from_observation(src, np.round(kp["base_tip"]), np.round(kp["moving_tip"]), "s")]
    oracle = get_backbone("geometric-gtparts")
    assert map_contacts(oracle, tgt, sources, k=1)  # ground truth present: the PCK evaluation's oracle row
    with pytest.raises(ValueError, match="oracle that needs the target's ground-truth part mask"):
        map_contacts(oracle, tgt.robot_view(), sources, k=1)


def test_unknown_part_inference_is_a_clear_error():
    with pytest.raises(ValueError, match="part_inference must be one of none, color"):
        get_backbone("geometric", part_inference="sam")
