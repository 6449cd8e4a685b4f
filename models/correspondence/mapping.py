"""Contact mapping: source contact pixels -> target pixels -> 3D points on the target cloud.

For each retrieved source (most globally similar first), each of its two contacts goes to
the target pixel of highest cosine similarity inside the target mask; the pixel is
back-projected with depth and intrinsics to the world and snapped to the nearest point of
the observed cloud, so the pair can be scored by the perception networks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biadapt.observation import Observation, backproject, nearest_point_index
from biadapt.tasks import get_task
from models.correspondence.backbone import Backbone, Description
from models.correspondence.matching import argmax_in_mask, similarity_maps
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

    def to_json(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


@dataclass
class MatchResult:
    """Everything one source contributes, including the maps (for the figure)."""

    source_index: int
    uv: np.ndarray  # (M, 2) best target pixel per query point
    scores: np.ndarray  # (M,)
    maps: np.ndarray  # (M, H, W) similarity
    global_similarity: float


def target_valid_mask(target: Observation) -> np.ndarray:
    return target.mask & (target.depth > 0)


def describe_target(backbone: Backbone, target: Observation) -> Description:
    """The target's description from its object mask; only an oracle backbone (one that
    ``uses_part_labels``) gets the ground-truth part mask, and needs it."""
    if backbone.uses_part_labels:
        if target.part_mask is None:
            raise ValueError(f"backbone {backbone.name!r} is an oracle that needs the target's ground-truth part mask; "
                             "a robot's observation has none (use the default backbone)")
        return backbone.describe(target.rgb, target.depth, target.intrinsics, target.part_mask)
    return backbone.describe(target.rgb, target.depth, target.intrinsics, target.mask.astype(np.uint8))


def pixel_to_point(target: Observation, uv: np.ndarray) -> tuple[np.ndarray, int]:
    """Back-project a target pixel and snap it to the nearest observed point."""
    world = backproject(np.asarray(uv).reshape(1, 2), target.depth, target.intrinsics, target.cam_to_world)[0]
    idx = nearest_point_index(target.points, world)
    return target.points[idx].astype(np.float64), idx


def match_sources(backbone: Backbone, target: Observation, feats: SourceFeatures, k: int, described: Description | None = None) -> list[MatchResult]:
    """Retrieve the ``k`` sources most similar to the target and match their query points
    (``feats.contacts`` (n, M, C): the two contacts, or any M points); ``described`` is the
    target's description if already computed. Each source uses the target variant that
    matches it best globally."""
    if feats.backbone != backbone.label:
        raise ValueError(f"source features come from {feats.backbone}, not {backbone.label}")
    described = described or describe_target(backbone, target)
    variants = described.variants
    g = feats.descriptors @ described.descriptors.T  # (n, V)
    best_variant, score = g.argmax(axis=1), g.max(axis=1)
    order = np.argsort(-score, kind="stable")[: max(1, k)]
    valid = target_valid_mask(target)
    results = []
    for i in order:
        maps = similarity_maps(feats.contacts[i], variants[best_variant[i]], target.depth.shape)
        uv, s = argmax_in_mask(maps, valid)
        results.append(MatchResult(int(i), uv, s, maps, float(score[i])))
    return results


def map_contacts(
    backbone: Backbone,
    target: Observation,
    sources: SupportingSet | list[Source],
    task: str | None = None,
    k: int = 8,
) -> list[CandidatePair]:
    """Candidate contact pairs on ``target``, one per retrieved source, best source first."""
    if isinstance(sources, SupportingSet):
        if task is not None and get_task(task).name != sources.task:
            raise ValueError(f"the supporting set is for {sources.task!r}, not {task!r}")
        src_list, feats = sources.sources, sources.features(backbone)
    else:
        if not sources:
            raise ValueError("no sources given")
        src_list, feats = sources, compute_source_features(backbone, sources)
    pairs = []
    for m in match_sources(backbone, target, feats, k):
        (p1, i1), (p2, i2) = pixel_to_point(target, m.uv[0]), pixel_to_point(target, m.uv[1])
        pairs.append(CandidatePair(m.uv[0], m.uv[1], p1, p2, i1, i2, float(m.scores[0]), float(m.scores[1]),
                                   src_list[m.source_index].source_id, m.global_similarity, backbone.label))
    return pairs
