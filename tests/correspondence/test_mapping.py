"""Mapping on synthetic RGB-D images: identity, known shifts, exact back-projection."""

from __future__ import annotations

import numpy as np
import pytest

from biadapt.observation import Observation
from models.correspondence import Source, describe_target, get_backbone, map_contacts
from models.correspondence.mapping import match_sources, pixel_to_point
from models.correspondence.supporting_set import compute_source_features
from models.correspondence.synthetic import (
    CAM_TO_WORLD,
    intrinsics,
    observation_from_images,
    plane_depth,
    synthetic_observation,
)


def _pixel_sources(obs: Observation, pixels: np.ndarray) -> list[Source]:
    return [Source.from_observation(obs, p, p, f"px{i}", obs_key="same") for i, p in enumerate(pixels)]


def _mapped(backbone, target, sources) -> np.ndarray:
    feats = compute_source_features(backbone, sources)
    results = match_sources(backbone, target, feats, k=len(sources))
    out = np.zeros((len(sources), 2), int)
    for m in results:
        out[m.source_index] = m.uv[0]
    return out


def test_same_image_maps_every_pixel_onto_itself():
    obs = synthetic_observation("syn-scissors", size=64, scale=0.14, angle=0.4, tilt=(0.2, 0.1))
    vv, uu = np.nonzero(obs.part_mask)
    pixels = np.stack([uu, vv], 1)
    bb = get_backbone("geometric", stride=1)
    mapped = _mapped(bb, obs, _pixel_sources(obs, pixels))
    assert len(pixels) > 100
    np.testing.assert_array_equal(mapped, pixels)


def test_default_stride_maps_within_a_cell():
    obs = synthetic_observation("syn-pliers", angle=-0.7, tilt=(0.3, -0.2))
    vv, uu = np.nonzero(obs.part_mask)
    pick = np.random.default_rng(0).choice(len(vv), 40, replace=False)
    pixels = np.stack([uu[pick], vv[pick]], 1)
    bb = get_backbone("geometric")
    err = np.linalg.norm(_mapped(bb, obs, _pixel_sources(obs, pixels)) - pixels, axis=1)
    assert err.max() <= bb.config.stride * 1.5, err.max()


@pytest.mark.parametrize("shift", [(15, -9), (-30, 22)])
def test_known_shift_is_recovered(shift):
    size, centre = 128, np.array([64.0, 64.0])
    src = synthetic_observation("syn-scissors", size=size, scale=0.3, angle=0.9, center=tuple(centre))
    tgt = synthetic_observation("syn-scissors", size=size, scale=0.3, angle=0.9, center=tuple(centre + shift))
    vv, uu = np.nonzero(src.part_mask)
    pick = np.random.default_rng(1).choice(len(vv), 60, replace=False)
    pixels = np.stack([uu[pick], vv[pick]], 1)
    mapped = _mapped(get_backbone("geometric", stride=1), tgt, _pixel_sources(src, pixels))
    err = np.linalg.norm(mapped - (pixels + shift), axis=1)
    assert np.median(err) <= 1.0 and err.max() <= 3.0, (np.median(err), err.max())


def test_backprojection_is_exact_on_a_depth_plane():
    size = 96
    k = intrinsics(size, focal=120.0)
    normal = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    depth = plane_depth(k, normal, 0.8, size)
    part = np.ones((size, size), np.uint8)
    obs = observation_from_images(
        np.zeros((size, size, 3), np.uint8), depth, k, CAM_TO_WORLD, part, {}, "plane", n_points=None
    )
    rng = np.random.default_rng(0)
    for uv in rng.integers(0, size, (20, 2)):
        p, idx = pixel_to_point(obs, uv)
        # independent ray-plane intersection in the camera frame, then to the world
        ray = np.linalg.inv(k.astype(float)) @ np.array([uv[0] + 0.5, uv[1] + 0.5, 1.0])
        cam = ray * 0.8 / (normal @ ray)
        world = CAM_TO_WORLD[:3, :3] @ cam + CAM_TO_WORLD[:3, 3]
        np.testing.assert_allclose(p, world, atol=1e-5)
        assert tuple(obs.point_pixels[idx]) == tuple(uv)


def test_candidate_pairs_snap_to_the_cloud_and_name_the_backbone():
    src = synthetic_observation("syn-scissors", angle=0.3)
    tgt = synthetic_observation("syn-scissors", angle=0.3, opening=0.6, seed=3)
    kp = src.meta["keypoints_px"]
    sources = [
        Source.from_observation(src, np.round(kp["base_tip"]), np.round(kp["moving_tip"]), f"s{i}") for i in range(3)
    ]
    bb = get_backbone("geometric")
    pairs = map_contacts(
        bb, tgt, sources, k=2, nms_radius=0.0
    )  # identical sources: kept apart only without suppression
    assert len(pairs) == 2 and all(p.backbone == "geometric@5" for p in pairs)
    assert len(map_contacts(bb, tgt, sources, k=2)) == 1
    for p in pairs:
        np.testing.assert_array_equal(p.p1, tgt.points[p.point_index1])
        assert -1.0 <= p.similarity2 <= 1.0 + 1e-6
        tk = tgt.meta["keypoints_px"]
        assert np.linalg.norm(p.uv1 - tk["base_tip"]) < 15 and np.linalg.norm(p.uv2 - tk["moving_tip"]) < 15


def test_a_given_description_maps_as_the_computed_one():
    src = synthetic_observation("syn-scissors", angle=0.3)
    tgt = synthetic_observation("syn-pliers", angle=0.1, opening=0.5, seed=4)
    pixels = np.array([[200, 210], [230, 240], [260, 220]])
    sources = _pixel_sources(src, pixels)
    bb = get_backbone("geometric")
    computed = map_contacts(bb, tgt, sources, k=3, nms_radius=0.0, perturbations=1, seed=2)
    given = map_contacts(
        bb, tgt, sources, k=3, nms_radius=0.0, perturbations=1, seed=2, described=describe_target(bb, tgt)
    )
    assert [(tuple(p.uv1), tuple(p.uv2), p.similarity1, p.source_id) for p in given] == [
        (tuple(p.uv1), tuple(p.uv2), p.similarity1, p.source_id) for p in computed
    ]
    other = describe_target(bb, synthetic_observation("syn-scissors", angle=1.2, seed=9))
    moved = map_contacts(bb, tgt, sources, k=3, nms_radius=0.0, perturbations=1, seed=2, described=other)
    assert [tuple(p.uv1) for p in moved] != [tuple(p.uv1) for p in computed], "the description is what is matched"


def test_empty_target_mask_is_a_clear_error():
    tgt = synthetic_observation("syn-scissors")
    tgt.mask[:] = False
    src = synthetic_observation("syn-scissors")
    with pytest.raises(ValueError, match="covers 0 valid"):
        map_contacts(get_backbone("geometric"), tgt, [Source.from_observation(src, (224, 224), (224, 224), "s")])


def _whole_image_maps(queries: np.ndarray, feats: np.ndarray, image_hw: tuple[int, int]) -> np.ndarray:
    """The maps as computed before the window: every pixel, upsampled from the whole grid."""
    import torch
    import torch.nn.functional as F

    c, h, w = feats.shape
    sims = (torch.from_numpy(queries) @ torch.from_numpy(feats).reshape(c, -1)).reshape(1, -1, h, w)
    return F.interpolate(sims, size=image_hw, mode="bilinear", align_corners=False)[0].numpy()


@pytest.mark.parametrize(("grid", "image"), [((112, 112), (448, 448)), ((60, 80), (480, 640)), ((32, 32), (448, 448))])
def test_the_window_maps_its_box_as_the_whole_image_does(grid, image):
    """To float rounding (the crop's shorter rows take other vectorised kernels) at stride 4
    and 8, and cut from the whole map at patch 14, for boxes at the image's edges and
    corners as well as inside."""
    from models.correspondence.matching import PixelBox, feature_window, similarity_maps

    rng = np.random.default_rng(0)
    feats = rng.normal(size=(64, *grid)).astype(np.float32)
    queries = rng.normal(size=(2, 64)).astype(np.float32)
    whole = _whole_image_maps(queries, feats, image)
    h, w = image
    for box in (PixelBox(0, h, 0, w), PixelBox(0, 37, w - 51, w), PixelBox(101, 230, 7, 300), PixelBox(h - 1, h, 5, 6)):
        got = similarity_maps(queries, feature_window(feats, image, box))
        np.testing.assert_allclose(got, whole[:, box.top : box.bottom, box.left : box.right], rtol=0, atol=1e-5)
