"""The weights-free default backbone: descriptors from the object's own geometry.

Each object pixel is described, in a canonical object frame, by
- its normalised object coordinates: depth back-projected to 3D, PCA-aligned, the two
  principal in-surface axes scaled to [-1, 1] by the robust extent (so long scissors and
  stubby pliers line up), the third axis scaled like the first;
- its surface normal in that frame (from depth gradients);
- its part (base / moving, from the part mask) and its 3D distance to the other part,
  normalised (small near a pivot or a cap joint);
- optionally its colour.
These values are embedded with seeded random Fourier features (cos/sin pairs), so the
cosine similarity the mapper uses equals a Gaussian kernel on the descriptors, with one
length scale per cue.  The signs of the two principal axes are ambiguous; the backbone
offers all four sign choices as variants and the mapper keeps the one whose kernel mean
embedding matches the source best.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import BACKGROUND, BASE_PART, MOVING_PART, backproject
from models.correspondence.backbone import Backbone

FLIPS = ((1, 1), (-1, 1), (1, -1), (-1, -1))  # signs of the first two principal axes


@dataclass(frozen=True)
class GeometricConfig:
    stride: int = 4  # native resolution = image / stride
    n_frequencies: int = 128  # feature channels = 2 * n_frequencies
    coord_scale: float = 0.2  # kernel length scales (None turns a cue off)
    thickness_scale: float | None = 0.5
    normal_scale: float | None = 1.0
    part_scale: float | None = 0.3
    boundary_scale: float | None = 0.2
    color_scale: float | None = None  # colour differs across categories: off by default
    max_other_part_points: int = 1024  # subsample for the distance-to-other-part cue
    seed: int = 0


class GeometricBackbone(Backbone):
    name = "geometric"
    version = "1"

    def __init__(self, config: GeometricConfig | None = None):
        self.config = config or GeometricConfig()
        if self.config.stride < 1:
            raise ValueError(f"stride must be >= 1, got {self.config.stride}")
        self._n_cues = 3 + 3 + 2 + 1 + 3
        rng = np.random.default_rng(self.config.seed)
        self._frequencies = rng.normal(size=(self.config.n_frequencies, self._n_cues)).astype(np.float32)

    def features(self, rgb, depth, intrinsics, mask) -> np.ndarray:
        return self.feature_variants(rgb, depth, intrinsics, mask)[0]

    def feature_variants(self, rgb, depth, intrinsics, mask) -> list[np.ndarray]:
        cues, valid = self._cues(rgb, depth, intrinsics, mask)
        out = []
        for s1, s2 in FLIPS:
            flipped = cues.copy()
            flipped[:, [0, 3]] *= s1  # first axis: coordinate and normal component
            flipped[:, [1, 4]] *= s2
            out.append(self._embed(flipped, valid))
        return out

    def _embed(self, cues: np.ndarray, valid: np.ndarray) -> np.ndarray:
        phase = cues @ self._frequencies.T
        emb = np.concatenate([np.cos(phase), np.sin(phase)], axis=1) / np.sqrt(self.config.n_frequencies)
        feats = np.zeros((emb.shape[1],) + valid.shape, dtype=np.float32)
        feats[:, valid] = emb.T
        return feats

    def _cues(self, rgb, depth, intrinsics, mask) -> tuple[np.ndarray, np.ndarray]:
        """Scaled descriptor values (n_valid, n_cues) and the valid grid cells (h, w)."""
        cfg = self.config
        h_img, w_img = depth.shape
        s = cfg.stride
        rows = np.arange(h_img // s) * s + s // 2
        cols = np.arange(w_img // s) * s + s // 2
        grid_mask = mask[np.ix_(rows, cols)]
        valid = (grid_mask != BACKGROUND) & (depth[np.ix_(rows, cols)] > 0)
        if valid.sum() < 10:
            raise ValueError(f"the object covers {int(valid.sum())} valid depth cells at stride {s}; need at least 10")
        vv, uu = np.nonzero(valid)
        pts = backproject(np.stack([cols[uu], rows[vv]], 1), depth, intrinsics, np.eye(4))
        axes, centre = _principal_frame(pts)
        local = (pts - centre) @ axes
        lo, hi = np.percentile(local, [2, 98], axis=0)
        mid, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-6)
        coords = (local - mid) / np.array([half[0], half[1], half[0]])
        normals = _normals(pts, valid, vv, uu) @ axes
        parts = grid_mask[vv, uu]
        onehot = np.stack([parts == BASE_PART, parts == MOVING_PART], 1).astype(np.float64)
        boundary = _distance_to_other_part(pts, parts, cfg.max_other_part_points, cfg.seed) / half[0]
        color = rgb[rows[vv], cols[uu]].astype(np.float64) / 255.0
        blocks = [
            (coords[:, :2], cfg.coord_scale),
            (coords[:, 2:], cfg.thickness_scale),
            (normals, cfg.normal_scale),
            (onehot, cfg.part_scale),
            (np.minimum(boundary, 1.0)[:, None], cfg.boundary_scale),
            (color, cfg.color_scale),
        ]
        cues = np.concatenate([b / sc if sc else np.zeros_like(b) for b, sc in blocks], axis=1)
        return cues.astype(np.float32), valid


def _principal_frame(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PCA axes (columns, by decreasing variance) with signs fixed by the third moment;
    the third axis points towards the camera. Returns (axes (3, 3), centroid)."""
    centre = pts.mean(axis=0)
    d = pts - centre
    _, vecs = np.linalg.eigh(d.T @ d)
    axes = vecs[:, ::-1].copy()
    for i in range(2):
        if np.mean((d @ axes[:, i]) ** 3) < 0:
            axes[:, i] *= -1
    if axes[:, 2] @ -centre < 0:
        axes[:, 2] *= -1
    return axes, centre


def _normals(pts: np.ndarray, valid: np.ndarray, vv: np.ndarray, uu: np.ndarray) -> np.ndarray:
    """Camera-facing unit normals from central differences of the point map; zero where a
    neighbour is missing (object silhouettes)."""
    h, w = valid.shape
    pmap = np.zeros((h, w, 3))
    pmap[vv, uu] = pts
    pad_valid = np.pad(valid, 1)
    pad = np.pad(pmap, ((1, 1), (1, 1), (0, 0)))
    du = pad[vv + 1, uu + 2] - pad[vv + 1, uu]
    dv = pad[vv + 2, uu + 1] - pad[vv, uu + 1]
    ok = pad_valid[vv + 1, uu + 2] & pad_valid[vv + 1, uu] & pad_valid[vv + 2, uu + 1] & pad_valid[vv, uu + 1]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(ok[:, None] & (norm > 0), n / np.maximum(norm, 1e-12), 0.0)
    flip = np.sum(n * pts, axis=1) > 0  # must face the camera (at the origin)
    n[flip] *= -1
    return n


def _distance_to_other_part(pts: np.ndarray, parts: np.ndarray, max_points: int, seed: int) -> np.ndarray:
    """3D distance of each point to the nearest point of the other part (0 if it has none)."""
    out = np.zeros(len(pts))
    rng = np.random.default_rng(seed)
    for mine, other in ((BASE_PART, MOVING_PART), (MOVING_PART, BASE_PART)):
        sel, ref = parts == mine, np.flatnonzero(parts == other)
        if not sel.any() or len(ref) == 0:
            continue
        if len(ref) > max_points:
            ref = rng.choice(ref, max_points, replace=False)
        a, b = pts[sel], pts[ref]
        d2 = (a * a).sum(1)[:, None] - 2 * a @ b.T + (b * b).sum(1)[None]
        out[sel] = np.sqrt(np.maximum(d2.min(axis=1), 0))
    return out
