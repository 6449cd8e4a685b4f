"""Dense matching primitives shared by every backbone: sample, compare, upsample, argmax.

Similarity maps are computed at the feature resolution and bilinearly upsampled to the
image (cosine is linear in the features, so this equals comparing against upsampled
features, at a fraction of the memory).  Only the box around the target's mask is
compared and upsampled: the object covers a few percent of the image, and a /map walks
down a hundred or more sources.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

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


class PixelBox(NamedTuple):
    """Rows ``top:bottom`` and columns ``left:right`` of an image."""

    top: int
    bottom: int
    left: int
    right: int


def mask_box(mask: np.ndarray) -> PixelBox:
    """The smallest box holding every pixel of a non-empty ``mask``."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not len(rows):
        raise ValueError("the target mask is empty: nothing to map onto")
    return PixelBox(int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)


def _cells_for(first: int, last: int, ratio: int, cells: int) -> tuple[int, int]:
    """Feature cells ``[c0, c1)`` whose bilinear upsampling by ``ratio`` (align_corners=False)
    gives pixels ``first..last`` as the whole map's does: each pixel's two source cells lie
    inside, one cell of margin guards the rounding, and a crop edge is the map's own edge or
    no pixel's neighbour."""
    c0 = max(0, math.floor((first + 0.5) / ratio - 0.5) - 1)
    c1 = min(cells, math.floor((last + 0.5) / ratio - 0.5) + 3)
    return c0, c1


def _power_of_two_ratio(pixels: int, cells: int) -> bool:
    ratio = pixels // cells
    return pixels == ratio * cells and ratio & (ratio - 1) == 0


@dataclass(frozen=True)
class FeatureWindow:
    """A target's features, cut once per target to what the maps of its ``box`` need.

    Where the image is a power-of-two multiple of the feature grid (the default backbone's
    stride 4), only the cells under the box are compared and upsampled: the pixels' source
    coordinates are exact there, and the values are the whole image's to float rounding (a
    shorter row takes other vectorised kernels), so a mapped pixel changes only at a tie to
    about 1e-6.  At other ratios (patch 14) the whole map is computed and cut."""

    box: PixelBox  # the pixels the maps cover
    cells: torch.Tensor  # (C, n) feature cells, flattened
    grid: tuple[int, int]  # their (rows, cols)
    size: tuple[int, int]  # the upsampled grid's (rows, cols); upsampling is skipped if equal to grid
    offset: tuple[int, int]  # the box's first pixel in the upsampled grid


def feature_window(feats: np.ndarray, image_hw: tuple[int, int], box: PixelBox | None = None) -> FeatureWindow:
    """The window of ``feats`` (C, h, w) for the pixels of ``box`` (default: the whole image)."""
    f = torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float32))
    c, h, w = f.shape
    big_h, big_w = image_hw
    box = box or PixelBox(0, big_h, 0, big_w)
    ry, rx = big_h // h, big_w // w
    if not (_power_of_two_ratio(big_h, h) and _power_of_two_ratio(big_w, w)):
        return FeatureWindow(box, f.reshape(c, -1), (h, w), (big_h, big_w), (box.top, box.left))
    y0, y1 = _cells_for(box.top, box.bottom - 1, ry, h)
    x0, x1 = _cells_for(box.left, box.right - 1, rx, w)
    cells = f[:, y0:y1, x0:x1].reshape(c, -1).contiguous()
    size = ((y1 - y0) * ry, (x1 - x0) * rx)
    return FeatureWindow(box, cells, (y1 - y0, x1 - x0), size, (box.top - y0 * ry, box.left - x0 * rx))


def similarity_maps(queries: np.ndarray, window: FeatureWindow) -> np.ndarray:
    """Cosine similarity (M, box rows, box cols) of unit queries (M, C) with every pixel of
    the window's box."""
    q = torch.from_numpy(np.ascontiguousarray(queries, dtype=np.float32))
    sims = (q @ window.cells).reshape(1, -1, *window.grid)
    if window.size != window.grid:
        sims = F.interpolate(sims, size=window.size, mode="bilinear", align_corners=False)
    (top, left), box = window.offset, window.box
    return sims[0, :, top : top + box.bottom - box.top, left : left + box.right - box.left].numpy()


def argmax_in_mask(sims: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best pixel (M, 2) as (u, v) of each map (M, H, W) and its score (M,), restricted to
    ``valid`` (H, W); a tie goes to the first pixel in row-major order."""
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
