"""Dense matching primitives shared by every backbone: sample, compare, upsample, argmax.

Similarity maps are computed at the feature resolution and bilinearly upsampled to the
image (cosine is linear in the features, so this equals comparing against upsampled
features, at a fraction of the memory).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F


def _grid(uv: np.ndarray, image_hw: tuple[int, int]) -> torch.Tensor:
    """Pixel (u, v) centres -> grid_sample coordinates in [-1, 1] (align_corners=False)."""
    h, w = image_hw
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    gx = (uv[:, 0] + 0.5) / w * 2 - 1
    gy = (uv[:, 1] + 0.5) / h * 2 - 1
    return torch.from_numpy(np.stack([gx, gy], -1).astype(np.float32)).view(1, 1, -1, 2)


def sample_features(feats: np.ndarray, uv: np.ndarray, image_hw: tuple[int, int]) -> np.ndarray:
    """Bilinearly sampled, unit-normalised features (M, C) at image pixels ``uv`` (M, 2)."""
    t = torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float32))[None]
    out = F.grid_sample(t, _grid(uv, image_hw), mode="bilinear", align_corners=False)[0, :, 0].T
    return np.ascontiguousarray(F.normalize(out, dim=1).numpy())


def similarity_maps(queries: np.ndarray, feats: np.ndarray, image_hw: tuple[int, int]) -> np.ndarray:
    """Cosine similarity (M, H, W) of unit queries (M, C) with every pixel of ``feats``."""
    q = torch.from_numpy(np.ascontiguousarray(queries, dtype=np.float32))
    f = torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float32))
    c, h, w = f.shape
    sims = (q @ f.reshape(c, h * w)).reshape(1, -1, h, w)
    if (h, w) != tuple(image_hw):
        sims = F.interpolate(sims, size=tuple(image_hw), mode="bilinear", align_corners=False)
    return sims[0].numpy()


def argmax_in_mask(sims: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best pixel (M, 2) as (u, v) and its score (M,) of each map, restricted to ``valid``."""
    if not valid.any():
        raise ValueError("the target mask is empty: nothing to map onto")
    flat = np.where(valid.reshape(-1)[None], sims.reshape(len(sims), -1), -np.inf)
    idx = flat.argmax(axis=1)
    w = sims.shape[2]
    return np.stack([idx % w, idx // w], axis=1).astype(np.int64), flat[np.arange(len(idx)), idx]


def mask_coverage(mask: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """Fraction (h, w) of each feature cell that the object covers (area pooling), so
    thin objects still count at coarse (patch) resolutions."""
    m = torch.from_numpy((np.asarray(mask) > 0).astype(np.float32))[None, None]
    return F.interpolate(m, size=tuple(hw), mode="area")[0, 0].numpy()


def global_descriptor(feats: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Unit coverage-weighted mean feature over the object (for unit features, a kernel
    mean embedding: the dot product of two compares their whole feature distributions)."""
    w = mask_coverage(mask, feats.shape[1:])
    if w.sum() <= 0:
        raise ValueError("the mask is empty: no object to describe")
    mean = (feats * w).sum(axis=(1, 2)) / w.sum()
    return (mean / max(np.linalg.norm(mean), 1e-8)).astype(np.float32)
