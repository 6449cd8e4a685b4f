"""PCK of semantic keypoints mapped from training-category to novel-category instances.

A keypoint counts as correct when it lands within 0.1 x max(width, height) of the target
object's bounding box (PCK@0.1).  Every method sees the same seeded (source, target) pairs
and the same visible keypoints: the backbones, a random pixel on the target mask, and
plain normalised-coordinate matching (the keypoint's relative position in the source
object's bounding box, placed in the target's box and snapped to its mask).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from biadapt.observation import Observation
from biadapt.tasks import TASK_NAMES, get_task
from models.correspondence.backbone import Backbone, Description
from models.correspondence.mapping import match_sources, target_valid_mask
from models.correspondence.matching import sample_features
from models.correspondence.supporting_set import SourceFeatures

# Training -> novel categories per task (the project's split; see sim_harness/assets/splits.json).
TRANSFER: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "unfolding": (("scissors",), ("pliers",)),
    "opening": (("laptop",), ("box",)),
    "closing": (("laptop", "scissors"), ("box", "pliers")),
    "uncapping": (("pen", "usb"), ("marker",)),
    "capping": (("pen", "usb"), ("marker",)),
}
BASELINES = ("random", "normalized-coords")


@dataclass(frozen=True)
class EvalConfig:
    pairs_per_category_pair: int = 12
    threshold: float = 0.1
    seed: int = 0
    transfer: dict = field(default_factory=lambda: TRANSFER)


def load_keypoint_observations(dirs: list[str | Path]) -> dict[str, list[Observation]]:
    """Observations (``*.npz`` under ``dirs``) with keypoints, by category. Keypoints come
    from ``meta`` or else the dataset's ``observations.jsonl`` beside the npz folder."""
    by_cat: dict[str, list[Observation]] = {}
    for d in map(Path, dirs):
        if not d.exists():
            raise FileNotFoundError(f"{d} does not exist")
        index: dict[str, dict] = {}
        for jl in d.rglob("observations.jsonl"):
            for line in jl.read_text().splitlines():
                if line.strip():
                    rec = json.loads(line)
                    index[rec["obs_id"]] = rec
        for path in sorted(d.rglob("*.npz")):
            obs = Observation.load(path)
            rec = index.get(path.stem, {})
            obs.meta.setdefault("keypoints_px", rec.get("keypoints_px"))
            obs.meta.setdefault("category", rec.get("category"))
            if obs.meta.get("keypoints_px") and obs.meta.get("category"):
                obs.meta["path"] = str(path)
                by_cat.setdefault(obs.meta["category"], []).append(obs)
    return by_cat


def _visible(obs: Observation, uv, radius: int = 2) -> bool:
    u, v = int(round(uv[0])), int(round(uv[1]))
    h, w = obs.part_mask.shape
    if not (0 <= u < w and 0 <= v < h):
        return False
    return bool(obs.part_mask[max(0, v - radius) : v + radius + 1, max(0, u - radius) : u + radius + 1].any())


def _snap_to_mask(valid: np.ndarray, uv: np.ndarray) -> np.ndarray:
    vv, uu = np.nonzero(valid)
    cand = np.stack([uu, vv], 1)
    return cand[np.argmin(((cand[None] - np.asarray(uv, float)[:, None]) ** 2).sum(-1), axis=1)]


def _bbox(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    vv, uu = np.nonzero(mask)
    return np.array([uu.min(), vv.min()], float), np.array([uu.max(), vv.max()], float)


class _BackboneMatcher:
    """Per-observation feature cache, so each image is described once per backbone."""

    def __init__(self, backbone: Backbone):
        self.backbone = backbone
        self._described: dict[int, Description] = {}

    def describe(self, obs: Observation) -> Description:
        key = id(obs)
        if key not in self._described:
            self._described[key] = self.backbone.describe(obs.rgb, obs.depth, obs.intrinsics, obs.part_mask)
        return self._described[key]

    def __call__(self, src: Observation, src_uv: np.ndarray, tgt: Observation, rng) -> np.ndarray:
        d = self.describe(src)
        sf = SourceFeatures(self.backbone.label, sample_features(d.variants[0], src_uv, src.depth.shape)[None], d.descriptors[:1])
        return match_sources(self.backbone, tgt, sf, k=1, described=self.describe(tgt))[0].uv


def _random(src, src_uv, tgt, rng) -> np.ndarray:
    vv, uu = np.nonzero(target_valid_mask(tgt))
    pick = rng.integers(0, len(vv), len(src_uv))
    return np.stack([uu[pick], vv[pick]], 1)


def _normalized_coords(src, src_uv, tgt, rng) -> np.ndarray:
    (s0, s1), (t0, t1) = _bbox(src.part_mask > 0), _bbox(target_valid_mask(tgt))
    rel = (np.asarray(src_uv, float) - s0) / np.maximum(s1 - s0, 1)
    return _snap_to_mask(target_valid_mask(tgt), t0 + rel * (t1 - t0))


def evaluate_pck(by_cat: dict[str, list[Observation]], backbones: list[Backbone], config: EvalConfig = EvalConfig(), progress=None) -> dict:
    """PCK per task family, per category pair and per keypoint, for every method."""
    methods = {b.name: _BackboneMatcher(b) for b in backbones} | {"random": _random, "normalized-coords": _normalized_coords}
    pairs_by_family: dict[str, set[tuple[str, str]]] = {}
    for task in TASK_NAMES:
        train, novel = config.transfer.get(task, ((), ()))
        fam = get_task(task).joint_type
        pairs_by_family.setdefault(fam, set()).update((s, t) for s in train for t in novel if s in by_cat and t in by_cat)
    hits: dict[tuple[str, str, str, str], list[bool]] = {}  # (family, pair, method, keypoint)
    rng = np.random.default_rng(config.seed)
    for fam, cat_pairs in sorted(pairs_by_family.items()):
        for s_cat, t_cat in sorted(cat_pairs):
            for _ in range(config.pairs_per_category_pair):
                src = by_cat[s_cat][rng.integers(len(by_cat[s_cat]))]
                tgt = by_cat[t_cat][rng.integers(len(by_cat[t_cat]))]
                names = [n for n in src.meta["keypoints_px"] if n in tgt.meta["keypoints_px"]
                         and _visible(src, src.meta["keypoints_px"][n]) and _visible(tgt, tgt.meta["keypoints_px"][n])]
                if not names:
                    continue
                src_uv = _snap_to_mask(src.part_mask > 0, np.array([src.meta["keypoints_px"][n] for n in names]))
                gt = np.array([tgt.meta["keypoints_px"][n] for n in names], float)
                lo, hi = _bbox(tgt.part_mask > 0)
                tol = config.threshold * max(hi - lo)
                for mname, fn in methods.items():
                    pred = fn(src, src_uv, tgt, np.random.default_rng(rng.integers(1 << 31)))
                    for n, ok in zip(names, np.linalg.norm(pred - gt, axis=1) <= tol):
                        hits.setdefault((fam, f"{s_cat}->{t_cat}", mname, n), []).append(bool(ok))
                if progress:
                    progress()
    return _summarise(hits, backbones, list(methods))


def _summarise(hits, backbones, methods) -> dict:
    def pck(pred) -> dict:
        out = {}
        for m in methods:
            vals = [v for key, vs in hits.items() if pred(key) and key[2] == m for v in vs]
            out[m] = round(float(np.mean(vals)), 4) if vals else None
        return out

    fams = sorted({k[0] for k in hits})
    return {
        "metric": "pck@0.1",
        "backbones": {b.name: b.label for b in backbones},
        "families": {f: pck(lambda k, f=f: k[0] == f) for f in fams},
        "category_pairs": {p: pck(lambda k, p=p: k[1] == p) for p in sorted({k[1] for k in hits})},
        "keypoints": {f: {n: pck(lambda k, f=f, n=n: k[0] == f and k[3] == n) for n in sorted({k[3] for k in hits if k[0] == f})} for f in fams},
        "n_keypoints": {f: sum(len(v) for k, v in hits.items() if k[0] == f and k[2] == methods[0]) for f in fams},
    }
