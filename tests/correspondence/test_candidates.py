"""Distinct candidates: one per source image (or instance), suppression of pairs mapped onto
the same points, seeded local perturbations on the same surface region, and their spread."""

from __future__ import annotations

import numpy as np
import pytest

from models.correspondence import Source, candidate_spread, get_backbone, map_contacts
from models.correspondence.mapping import match_sources, pair_distance
from models.correspondence.supporting_set import _spread_over_images, compute_source_features
from models.correspondence.synthetic import synthetic_observation

KEYPOINT_PAIRS = (
    ("base_tip", "moving_tip"),
    ("base_grip", "moving_grip"),
    ("base_tip", "moving_grip"),
    ("base_grip", "moving_tip"),
)


def _sources(obs, key: str, instance: str = "") -> list[Source]:
    """One source per keypoint pair, all on the one image ``obs`` (as the interactions of
    one collected state are)."""
    kp = obs.meta["keypoints_px"]
    out = []
    for i, (a, b) in enumerate(KEYPOINT_PAIRS):
        src = Source.from_observation(obs, np.round(kp[a]), np.round(kp[b]), f"{key}-{i}", obs_key=key)
        src.instance_id = instance
        out.append(src)
    return out


@pytest.fixture(scope="module")
def scene():
    image_a = synthetic_observation("syn-scissors", angle=0.3)
    image_b = synthetic_observation("syn-scissors", angle=-0.6, opening=0.7)
    target = synthetic_observation("syn-pliers", angle=0.1, seed=3)
    return target, _sources(image_a, "a", "scissors-0") + _sources(image_b, "b", "scissors-0")


def test_sources_of_one_image_give_one_candidate(scene):
    target, sources = scene
    bb = get_backbone("geometric")
    # the defect: the k most similar sources all come from the best image
    old = match_sources(bb, target, compute_source_features(bb, sources), k=4)
    assert {sources[m.source_index].obs_key for m in old} == {"a"} or {
        sources[m.source_index].obs_key for m in old
    } == {"b"}
    pairs = map_contacts(bb, target, sources, k=4, nms_radius=0.0)
    assert len(pairs) == 2 and {p.source_id.split("-")[0] for p in pairs} == {"a", "b"}
    per_instance = map_contacts(bb, target, sources, k=4, nms_radius=0.0, distinct_by="instance")
    assert len(per_instance) == 1
    with pytest.raises(ValueError, match="distinct_by"):
        map_contacts(bb, target, sources, distinct_by="category")


def test_pairs_mapped_onto_the_same_points_are_suppressed(scene):
    target, sources = scene
    twin = [
        Source(s.source_id.replace("a", "c"), s.rgb, s.depth, s.intrinsics, s.mask, s.uv1, s.uv2, obs_key="c")
        for s in sources[:4]
    ]
    bb = get_backbone("geometric")
    kept = map_contacts(bb, target, sources[:4] + twin, k=8, nms_radius=0.0)
    assert (
        len(kept) == 2 and pair_distance(np.stack([kept[0].p1, kept[0].p2]), np.stack([kept[1].p1, kept[1].p2])) < 1e-9
    )
    assert len(map_contacts(bb, target, sources[:4] + twin, k=8, nms_radius=0.03)) == 1


def test_perturbations_stay_on_the_pairs_surface_region_and_are_seeded(scene):
    target, sources = scene
    bb = get_backbone("geometric")
    pairs = map_contacts(bb, target, sources, k=2, nms_radius=0.0, perturbations=3, perturb_radius=0.03, seed=1)
    assert [p.perturbation for p in pairs] == [0, 1, 2, 3, 0, 1, 2, 3]
    for mapped, variants in ((pairs[0], pairs[1:4]), (pairs[4], pairs[5:8])):
        for v in variants:
            assert v.source_id == mapped.source_id
            np.testing.assert_array_equal(v.p1, target.points[v.point_index1])
            for moved, centre, uv, mapped_uv in (
                (v.p1, mapped.p1, v.uv1, mapped.uv1),
                (v.p2, mapped.p2, v.uv2, mapped.uv2),
            ):
                assert np.linalg.norm(moved - centre) < 0.03 + 0.01  # the radius, plus snapping to the sparser cloud
                assert target.part_mask[uv[1], uv[0]] == target.part_mask[mapped_uv[1], mapped_uv[0]], "left its part"
        assert max(pair_distance(np.stack([v.p1, v.p2]), np.stack([mapped.p1, mapped.p2])) for v in variants) > 0.002
    again = map_contacts(bb, target, sources, k=2, nms_radius=0.0, perturbations=3, perturb_radius=0.03, seed=1)
    other = map_contacts(bb, target, sources, k=2, nms_radius=0.0, perturbations=3, perturb_radius=0.03, seed=2)
    assert [p.point_index1 for p in again] == [p.point_index1 for p in pairs]
    assert [(p.point_index1, p.point_index2) for p in other] != [(p.point_index1, p.point_index2) for p in pairs]


def test_spread_counts_sources_and_distances(scene):
    target, sources = scene
    pairs = map_contacts(get_backbone("geometric"), target, sources, k=2, nms_radius=0.0, perturbations=1, seed=0)
    spread = candidate_spread(pairs)
    xyz = np.array([[p.p1, p.p2] for p in pairs])
    d = [pair_distance(xyz[i], xyz[j]) for i in range(4) for j in range(i + 1, 4)]
    assert spread == {
        "n_candidates": 4,
        "n_sources": 2,
        "median_distance_m": pytest.approx(float(np.median(d))),
        "min_distance_m": pytest.approx(min(d)),
    }
    assert candidate_spread(pairs[:1])["median_distance_m"] is None


def test_supporting_set_subsample_spans_the_images():
    keys = ["a"] * 10 + ["b"] * 10 + ["c"]
    picked = _spread_over_images(keys, 3, seed=0)
    assert sorted(keys[i] for i in picked) == ["a", "b", "c"]
    assert len(set(_spread_over_images(keys, 12, seed=1))) == 12
    assert _spread_over_images(keys, 5, seed=2) == _spread_over_images(keys, 5, seed=2)
