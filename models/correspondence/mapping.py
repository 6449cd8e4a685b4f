"""Contact mapping: source contact pixels -> target pixels -> 3D points on the target cloud.

For a source, each of its two contacts goes to the target pixel of highest cosine
similarity inside the target mask; the pixel is back-projected with depth and intrinsics
to the world and snapped to the nearest point of the observed cloud, so the pair can be
scored by the perception networks.

The candidates are kept distinct, so that a critic has something to choose between:
sources of one image (or instance) tie on retrieval and map to nearly the same pair, so
at most one pair is kept per image (its best-matched source), sources are walked down the
retrieval order until ``k`` pairs are kept, and a pair whose two contacts both lie within
``nms_radius`` of a kept pair's is suppressed.  Each kept pair can add ``perturbations``
local variants: both contacts moved to another pixel within ``perturb_radius`` (in 3D, so
across no depth edge) among the more similar half of that neighbourhood (the same surface
region, as the features see it).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import islice

import numpy as np

from biadapt.observation import Observation, backproject, nearest_point_index
from biadapt.tasks import get_task
from models.correspondence.backbone import Backbone, Description
from models.correspondence.matching import (
    FeatureWindow,
    PixelBox,
    argmax_in_mask,
    feature_window,
    mask_box,
    similarity_maps,
)
from models.correspondence.supporting_set import Source, SourceFeatures, SupportingSet, compute_source_features


@dataclass
class CandidatePair:
    uv1: np.ndarray  # (2,) target pixel (u, v)
    uv2: np.ndarray
    p1: np.ndarray  # (3,) world, snapped to target.points
    p2: np.ndarray
    point_index1: int
    point_index2: int
    similarity1: float  # cosine similarity of the matched pixel
    similarity2: float
    source_id: str
    global_similarity: float  # the retrieval score of the source
    backbone: str  # name@version
    perturbation: int = 0  # 0: the mapped pair; j >= 1: its j-th local perturbation

    def to_json(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


@dataclass
class MatchResult:
    """Everything one source contributes, including the maps (for the figure)."""

    source_index: int
    uv: np.ndarray  # (M, 2) best target pixel per query point
    scores: np.ndarray  # (M,)
    maps: np.ndarray  # (M, box rows, box cols) similarity over ``box``, the box around the target's object
    box: PixelBox
    global_similarity: float

    def similarity(self, j: int, u, v):
        """Map ``j``'s similarity at target pixel(s) (u, v) inside the box."""
        return self.maps[j][np.asarray(v) - self.box.top, np.asarray(u) - self.box.left]

    def full_maps(self, image_hw: tuple[int, int]) -> np.ndarray:
        """The maps (M, H, W) on the whole image, NaN outside the box (for figures)."""
        out = np.full((len(self.maps), *image_hw), np.nan, dtype=np.float32)
        out[:, self.box.top : self.box.bottom, self.box.left : self.box.right] = self.maps
        return out


def target_valid_mask(target: Observation) -> np.ndarray:
    return target.mask & (target.depth > 0)


def describe_target(backbone: Backbone, target: Observation) -> Description:
    """The target's description from its object mask; only an oracle backbone (one that
    ``uses_part_labels``) gets the ground-truth part mask, and needs it."""
    if backbone.uses_part_labels:
        if target.part_mask is None:
            raise ValueError(
                f"backbone {backbone.name!r} is an oracle that needs the target's ground-truth part mask; "
                "a robot's observation has none (use the default backbone)"
            )
        return backbone.describe(target.rgb, target.depth, target.intrinsics, target.part_mask)
    return backbone.describe(target.rgb, target.depth, target.intrinsics, target.mask.astype(np.uint8))


def pixel_to_point(target: Observation, uv: np.ndarray) -> tuple[np.ndarray, int]:
    """Back-project a target pixel and snap it to the nearest observed point."""
    world = backproject(np.asarray(uv).reshape(1, 2), target.depth, target.intrinsics, target.cam_to_world)[0]
    idx = nearest_point_index(target.points, world)
    return target.points[idx].astype(np.float64), idx


def match_sources(
    backbone: Backbone, target: Observation, feats: SourceFeatures, k: int, described: Description | None = None
) -> list[MatchResult]:
    """The matches of the ``k`` sources most similar to the target (see ``iter_matches``)."""
    return list(islice(iter_matches(backbone, target, feats, described), max(1, k)))


def iter_matches(
    backbone: Backbone, target: Observation, feats: SourceFeatures, described: Description | None = None
) -> Iterator[MatchResult]:
    """Match the sources' query points (``feats.contacts`` (n, M, C): the two contacts, or
    any M points) onto the target, most globally similar source first, lazily (a caller
    that stops early pays for no more maps); ``described`` is the target's description if
    already computed. Each source uses the target variant that matches it best globally."""
    if feats.backbone != backbone.label:
        raise ValueError(f"source features come from {feats.backbone}, not {backbone.label}")
    described = described or describe_target(backbone, target)
    variants = described.variants
    g = feats.descriptors @ described.descriptors.T  # (n, V)
    best_variant, score = g.argmax(axis=1), g.max(axis=1)
    box = mask_box(target.mask)  # the maps cover the object's box only
    valid = target_valid_mask(target)[box.top : box.bottom, box.left : box.right]
    windows: dict[int, FeatureWindow] = {}  # per variant, cut when first needed
    for i in np.argsort(-score, kind="stable"):
        v = int(best_variant[i])
        if v not in windows:
            windows[v] = feature_window(variants[v], target.depth.shape, box)
        maps = similarity_maps(feats.contacts[i], windows[v])
        uv, s = argmax_in_mask(maps, valid)
        yield MatchResult(int(i), uv + (box.left, box.top), s, maps, box, float(score[i]))


DISTINCT_BY = ("image", "instance")


def pair_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between contact pairs (..., 2, 3): the larger of the two contacts' distances
    (two pairs differ as soon as either hand goes elsewhere)."""
    return np.linalg.norm(np.asarray(a, float) - np.asarray(b, float), axis=-1).max(axis=-1)


def candidate_spread(pairs: list[CandidatePair]) -> dict:
    """How many and how different the candidates are: their number, the distinct sources
    they come from (one per image or instance, perturbations share their pair's), and the median and smallest pairwise ``pair_distance`` (m)."""
    xyz = np.array([[p.p1, p.p2] for p in pairs], float).reshape(-1, 2, 3)
    d = pair_distance(xyz[:, None], xyz[None])[np.triu_indices(len(xyz), 1)]
    return {
        "n_candidates": len(pairs),
        "n_sources": len({p.source_id for p in pairs}),
        "median_distance_m": float(np.median(d)) if len(d) else None,
        "min_distance_m": float(d.min()) if len(d) else None,
    }


def map_contacts(
    backbone: Backbone,
    target: Observation,
    sources: SupportingSet | list[Source],
    task: str | None = None,
    k: int = 8,
    distinct_by: str = "image",
    nms_radius: float = 0.03,
    perturbations: int = 0,
    perturb_radius: float = 0.03,
    seed: int = 0,
    described: Description | None = None,
) -> list[CandidatePair]:
    """Up to ``k`` distinct mapped pairs on ``target``, best retrieved source first, each
    followed by its ``perturbations`` local variants (seeded by ``seed``); see the module
    docstring for what distinct means.  ``described``: the target's ``describe_target``, if
    the caller already has it (the server keeps those of recent targets)."""
    if distinct_by not in DISTINCT_BY:
        raise ValueError(f"distinct_by must be one of {', '.join(DISTINCT_BY)}, got {distinct_by!r}")
    if k < 1 or perturbations < 0 or nms_radius < 0 or perturb_radius <= 0:
        raise ValueError("k must be >= 1, perturbations and nms_radius >= 0, perturb_radius > 0")
    if isinstance(sources, SupportingSet):
        if task is not None and get_task(task).name != sources.task:
            raise ValueError(f"the supporting set is for {sources.task!r}, not {task!r}")
        src_list, feats = sources.sources, sources.features(backbone)
    else:
        if not sources:
            raise ValueError("no sources given")
        src_list, feats = sources, compute_source_features(backbone, sources)
    group = [
        (s.instance_id or s.obs_key) if distinct_by == "instance" else (s.obs_key or s.source_id) for s in src_list
    ]
    rng = np.random.default_rng(seed)
    kept: list[tuple[MatchResult, CandidatePair]] = []
    for members in _groups_in_retrieval_order(backbone, target, feats, group, described):
        best = max(members, key=lambda m: float(m.scores.mean()))
        pair = _pair(target, best, src_list[best.source_index].source_id, backbone.label)
        xyz = np.stack([pair.p1, pair.p2])
        if any(pair_distance(xyz, np.stack([q.p1, q.p2])) < nms_radius for _, q in kept):
            continue
        kept.append((best, pair))
        if len(kept) == k:
            break
    out = []
    for match, pair in kept:
        out.append(pair)
        out += _perturbed(target, match, pair, perturbations, perturb_radius, rng)
    return out


def _groups_in_retrieval_order(
    backbone: Backbone, target: Observation, feats: SourceFeatures, group: list[str], described: Description | None
):
    """The matches of each group's sources, one list per group, as each group completes
    while walking down the retrieval order (sources of one image tie on retrieval, so image
    groups come out in retrieval order); later sources are not matched until needed."""
    pending: dict[str, list[MatchResult]] = {}
    size = Counter(group)
    for m in iter_matches(backbone, target, feats, described):  # a group is complete once all its sources are
        key = group[m.source_index]
        pending.setdefault(key, []).append(m)
        if len(pending[key]) == size[key]:
            yield pending.pop(key)


def _pair(
    target: Observation,
    m: MatchResult,
    source_id: str,
    backbone: str,
    uv: np.ndarray | None = None,
    perturbation: int = 0,
) -> CandidatePair:
    uv = m.uv if uv is None else uv
    (p1, i1), (p2, i2) = pixel_to_point(target, uv[0]), pixel_to_point(target, uv[1])
    s1, s2 = (float(m.similarity(j, *uv[j])) for j in range(2))
    return CandidatePair(uv[0], uv[1], p1, p2, i1, i2, s1, s2, source_id, m.global_similarity, backbone, perturbation)


def _perturbed(
    target: Observation, m: MatchResult, pair: CandidatePair, n: int, radius: float, rng: np.random.Generator
) -> list[CandidatePair]:
    """``n`` local variants of ``pair``: each contact moved to a random pixel of its surface
    region: between a quarter of ``radius`` (so that the variant is another pair) and
    ``radius`` away in 3D, and among the more similar half of those pixels to the source
    contact (so it does not cross onto a part the features tell apart)."""
    if n == 0:
        return []
    vv, uu = np.nonzero(target_valid_mask(target))
    pixels = np.stack([uu, vv], 1)
    world = backproject(pixels, target.depth, target.intrinsics, target.cam_to_world)
    choices = []
    for j, centre in enumerate((pair.p1, pair.p2)):
        dist = np.linalg.norm(world - centre, axis=1)
        sim = m.similarity(j, uu, vv)
        ring = (dist <= radius) & (dist >= radius / 4)
        region = pixels[ring & (sim >= np.median(sim[ring]))] if ring.any() else m.uv[j][None]  # no room: it stays
        choices.append(region)
    out = []
    for i in range(n):
        uv = np.stack([c[rng.integers(len(c))] for c in choices])
        out.append(_pair(target, m, pair.source_id, pair.backbone, uv, perturbation=i + 1))
    return out
