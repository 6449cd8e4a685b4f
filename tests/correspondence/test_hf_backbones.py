"""The dinov2 and dift code paths end to end on tiny random weights, with no network."""

from __future__ import annotations

import numpy as np
import pytest

from models.correspondence import Source, WeightsNotFoundError, get_backbone, map_contacts
from models.correspondence.synthetic import synthetic_observation


def _map_end_to_end(backbone):
    src = synthetic_observation("syn-scissors", size=112, scale=0.25, angle=0.2)
    tgt = synthetic_observation("syn-pliers", size=112, scale=0.25, angle=1.0)
    kp = src.meta["keypoints_px"]
    source = Source.from_observation(src, np.round(kp["base_tip"]), np.round(kp["moving_grip"]), "s0")
    pairs = map_contacts(backbone, tgt, [source], k=1)
    assert len(pairs) == 1 and pairs[0].backbone == backbone.label
    for uv, idx in ((pairs[0].uv1, pairs[0].point_index1), (pairs[0].uv2, pairs[0].point_index2)):
        assert tgt.part_mask[uv[1], uv[0]] > 0
        assert 0 <= idx < len(tgt.points)
    return pairs[0]


def test_dinov2_from_saved_folder(tiny_dinov2_dir, monkeypatch):
    monkeypatch.setenv("BIADAPT_DINOV2_PATH", str(tiny_dinov2_dir))
    bb = get_backbone("dinov2", image_size=112, device="cpu")
    rgb = np.random.default_rng(0).integers(0, 255, (112, 112, 3), dtype=np.uint8)
    feats = bb.features(rgb, None, None, None)
    assert feats.shape == (32, 8, 8) and feats.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(feats, axis=0), 1.0, rtol=1e-5)
    assert bb.version.startswith("dinov2-")
    _map_end_to_end(bb)


def test_dift_from_saved_folder(tiny_sd_dir):
    bb = get_backbone("dift", path=str(tiny_sd_dir), image_size=32, ensemble=2, device="cpu")
    rgb = np.random.default_rng(0).integers(0, 255, (112, 112, 3), dtype=np.uint8)
    feats = bb.features(rgb, None, None, None)
    # 32 px -> VAE latent 16 -> U-Net down to 8; up-block 1 (the last here) is back at 16
    assert feats.ndim == 3 and feats.shape[0] == 16 and feats.shape[1] == feats.shape[2]
    again = bb.features(rgb, None, None, None)
    np.testing.assert_array_equal(feats, again)  # the noise ensemble is seeded
    _map_end_to_end(bb)


def test_missing_weights_name_the_setting(tmp_path, monkeypatch):
    monkeypatch.delenv("BIADAPT_DIFT_PATH", raising=False)
    with pytest.raises(WeightsNotFoundError, match="BIADAPT_DIFT_PATH"):
        get_backbone("dift")
    monkeypatch.setenv("HF_HOME", str(tmp_path))  # an empty HF cache
    monkeypatch.delenv("BIADAPT_DINOV2_PATH", raising=False)
    with pytest.raises(WeightsNotFoundError, match="BIADAPT_DINOV2_PATH"):
        get_backbone("dinov2")
    with pytest.raises(WeightsNotFoundError, match="BIADAPT_DINOV2_PATH"):
        get_backbone("dinov2", path=str(tmp_path / "nope"))
