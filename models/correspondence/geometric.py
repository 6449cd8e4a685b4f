"""The weights-free default backbone: descriptors from the object's own geometry.

Each object pixel is described, in a canonical object frame, by
- its normalised object coordinates: depth back-projected to 3D, PCA-aligned, the two
  principal in-surface axes scaled to [-1, 1] by the robust extent (so long scissors and
  stubby pliers line up), the third axis scaled like the first;
- its surface normal in that frame (from depth gradients);
- its part (base / moving) and its 3D distance to the other part, normalised (small near
  a pivot or a cap joint): a robot's target has no part labels, so ``geometric`` takes the
  parts from what every image has (``_parts``), and only the oracle ``geometric-gtparts``
  reads the ground-truth labels (of sources and targets alike);
- optionally its colour.
These values are embedded with seeded random Fourier features (cos/sin pairs), so the
cosine similarity the mapper uses equals a Gaussian kernel on the descriptors, with one
length scale per cue.  The signs of the two principal axes are ambiguous; the backbone
offers all four sign choices as variants and the mapper keeps the one whose global
shape descriptor (per-part occupancy in the canonical frame, and aspect ratios) matches
the source best; the same descriptor retrieves the most similar sources.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import BACKGROUND, BASE_PART, MOVING_PART, backproject
from models.correspondence.backbone import Backbone, Description

FLIPS = ((1, 1), (-1, 1), (1, -1), (-1, -1))  # signs of the first two principal axes
PART_INFERENCE = ("none", "color")


@dataclass(frozen=True)
class GeometricConfig:
    stride: int = 4  # native resolution = image / stride
    n_frequencies: int = 128  # feature channels = 2 * n_frequencies
    coord_scale: float = 0.2  # kernel length scales (None turns a cue off)
    thickness_scale: float | None = 0.5
    normal_scale: float | None = 1.0
    # part_scale, boundary_scale, part_inference: chosen on the validation PCK (novel-seen targets,
    # scripts/correspondence_sweep.py, results/correspondence/validation_sweep.json); the others are
    # the values the backbone was written with (not re-chosen)
    part_scale: float | None = None  # the colour segments' one-hot cue hurt revolute transfer (0.49 vs 0.58)
    boundary_scale: float | None = 0.5  # 0.2 and 1.0 were worse or equal
    color_scale: float | None = None  # colour differs across categories: off by default
    part_inference: str = "color"  # how the parts are found without labels: "none" | "color" (see _parts)
    part_position_weight: float = (
        0.1  # weight of canonical position against colour there (segmentation accuracy on training categories)
    )
    max_other_part_points: int = 1024  # subsample for the distance-to-other-part cue
    descriptor_bins: int = 8  # global shape descriptor: bins per axis
    pose_weight: float = 1.0  # weight of the viewpoint prior in the global descriptor
    seed: int = 0


@dataclass
class _Geometry:
    """Per valid grid cell, in the canonical frame (before any axis flip)."""

    valid: np.ndarray  # (h, w) bool
    coords: np.ndarray  # (n, 3) normalised object coordinates
    normals: np.ndarray  # (n, 3)
    parts: np.ndarray  # (n,) part label
    boundary: np.ndarray  # (n,) distance to the other part / first half-extent
    color: np.ndarray  # (n, 3) in [0, 1]
    aspect: np.ndarray  # (2,) second and third half-extent over the first
    axes: np.ndarray  # (3, 3) the canonical axes (columns) in the camera frame

    def flipped(self, s1: int, s2: int) -> _Geometry:
        sign = np.array([s1, s2, 1.0])
        return _Geometry(
            self.valid,
            self.coords * sign,
            self.normals * sign,
            self.parts,
            self.boundary,
            self.color,
            self.aspect,
            self.axes * sign,
        )


class GeometricBackbone(Backbone):
    name = "geometric"
    version = "5"

    def __init__(self, config: GeometricConfig | None = None):
        self.config = config or GeometricConfig()
        if self.config.stride < 1:
            raise ValueError(f"stride must be >= 1, got {self.config.stride}")
        if self.config.part_inference not in PART_INFERENCE:
            raise ValueError(
                f"part_inference must be one of {', '.join(PART_INFERENCE)}, got {self.config.part_inference!r}"
            )
        rng = np.random.default_rng(self.config.seed)
        self._frequencies = rng.normal(size=(self.config.n_frequencies, 12)).astype(np.float32)

    def features(self, rgb, depth, intrinsics, mask) -> np.ndarray:
        return self.describe(rgb, depth, intrinsics, mask).variants[0]

    def describe(self, rgb, depth, intrinsics, mask) -> Description:
        geom = self._geometry(rgb, depth, intrinsics, mask)
        flips = [geom.flipped(s1, s2) for s1, s2 in FLIPS]
        return Description([self._embed(g) for g in flips], np.stack([self._shape_descriptor(g) for g in flips]))

    def _embed(self, g: _Geometry) -> np.ndarray:
        """Random Fourier features of the scaled cues: cosine = Gaussian kernel."""
        cfg = self.config
        blocks = [
            (g.coords[:, :2], cfg.coord_scale),
            (g.coords[:, 2:], cfg.thickness_scale),
            (g.normals, cfg.normal_scale),
            (np.stack([g.parts == BASE_PART, g.parts == MOVING_PART], 1).astype(np.float64), cfg.part_scale),
            (np.minimum(g.boundary, 1.0)[:, None], cfg.boundary_scale),
            (g.color, cfg.color_scale),
        ]
        cues = np.concatenate([b / sc if sc else np.zeros_like(b) for b, sc in blocks], axis=1).astype(np.float32)
        phase = cues @ self._frequencies.T
        emb = np.concatenate([np.cos(phase), np.sin(phase)], axis=1) / np.sqrt(cfg.n_frequencies)
        feats = np.zeros((emb.shape[1],) + g.valid.shape, dtype=np.float32)
        feats[:, g.valid] = emb.T
        return feats

    def _shape_descriptor(self, g: _Geometry) -> np.ndarray:
        """Where each part lies in the canonical frame (a per-part occupancy histogram of
        the first two coordinates, square-rooted), how elongated and flat the object is
        (soft bins of its aspect ratios) and, weighted by ``pose_weight``, how the frame's
        two in-surface axes point in the camera frame (a prior that sources and targets
        are seen from similar viewpoints)."""
        n = self.config.descriptor_bins
        hists = [
            np.histogram2d(g.coords[g.parts == p, 0], g.coords[g.parts == p, 1], bins=n, range=[[-1, 1], [-1, 1]])[
                0
            ].ravel()
            for p in (BASE_PART, MOVING_PART)
        ]
        occupancy = np.sqrt(np.concatenate(hists) / max(len(g.parts), 1))
        centres = np.linspace(0, 1, n)
        aspect = np.exp(-((g.aspect[:, None] - centres[None]) ** 2) / (2 * (1.0 / n) ** 2)).ravel()
        pose = g.axes[:, :2].T.ravel()
        blocks = [(occupancy, 1.0), (aspect, 1.0), (pose, self.config.pose_weight)]
        out = np.concatenate([w * v / max(float(np.linalg.norm(v)), 1e-12) for v, w in blocks])
        return (out / np.linalg.norm(out)).astype(np.float32)

    def _geometry(self, rgb, depth, intrinsics, mask) -> _Geometry:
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
        color = rgb[rows[vv], cols[uu]].astype(np.float64) / 255.0
        parts = self._parts(grid_mask[vv, uu], color, coords)
        return _Geometry(
            valid=valid,
            coords=coords,
            normals=_normals(pts, valid, vv, uu) @ axes,
            parts=parts,
            boundary=_distance_to_other_part(pts, parts, cfg.max_other_part_points, cfg.seed) / half[0],
            color=color,
            aspect=half[1:] / half[0],
            axes=axes,
        )

    def _parts(self, labels: np.ndarray, color: np.ndarray, coords: np.ndarray) -> np.ndarray:
        """Part label per valid cell, from what every image has (a robot's target has no part
        labels, so sources are treated the same way): ``part_inference`` "none" gives one
        part (the part cues are then constant, i.e. off); "color" splits the object in two
        by seeded 2-means on colour and canonical position (``part_position_weight``), the
        larger segment labelled base.  Which real part is which is unknown, so the cues are
        "in the larger / smaller segment" and "distance to the other segment"."""
        if self.config.part_inference == "none":
            return np.full(len(labels), BASE_PART, dtype=np.uint8)
        return _two_segments(
            np.concatenate([color, self.config.part_position_weight * coords[:, :2]], axis=1), self.config.seed
        )


class GeometricGtPartsBackbone(GeometricBackbone):
    """Oracle: the geometric backbone on the simulator's ground-truth part labels (of the
    target too).  For the PCK evaluation's oracle row only; a robot has no such labels."""

    name = "geometric-gtparts"
    uses_part_labels = True

    def _parts(self, labels: np.ndarray, color: np.ndarray, coords: np.ndarray) -> np.ndarray:
        return labels


def _two_segments(x: np.ndarray, seed: int, iterations: int = 20) -> np.ndarray:
    """BASE_PART / MOVING_PART per row of ``x`` by 2-means (farthest-point start from a
    seeded row); the larger cluster is BASE_PART."""
    rng = np.random.default_rng(seed)
    first = x[rng.integers(len(x))]
    centres = np.stack([x[np.argmax(((x - first) ** 2).sum(1))], first])
    centres[1] = x[np.argmax(((x - centres[0]) ** 2).sum(1))]
    for _ in range(iterations):
        assign = ((x[:, None] - centres[None]) ** 2).sum(-1).argmin(1)
        if assign.min() == assign.max():
            break
        centres = np.stack([x[assign == k].mean(0) for k in (0, 1)])
    larger = int(np.bincount(assign, minlength=2).argmax())
    return np.where(assign == larger, BASE_PART, MOVING_PART).astype(np.uint8)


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
