"""PCK of semantic keypoints mapped from training-category to novel-category instances.

Per task (categories and instances from the project's splits file), each novel-category
target (``novel-unseen``: the test; ``novel-seen``, rendered from other seeds: the validation
set every default is chosen on) gets a seeded pool of training-category candidates;
each method retrieves one source from the pool and maps the source's visible keypoints.
A keypoint is correct within 0.1 x max(width, height) of the target object's bounding box
(PCK@0.1).  Methods: every backbone (retrieval by its global descriptor), a random pixel
on the target mask, and plain normalised-coordinate matching (the keypoint's relative
position in the source's bounding box, placed in the target's box and snapped to its
mask; retrieval by the IoU of bounding-box-normalised silhouettes).  Results are per task
family (pooled over its tasks), per task, per retrieved category pair and per keypoint.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biadapt.observation import Observation
from biadapt.tasks import TASK_NAMES, get_task
from models.correspondence.backbone import Backbone, Description
from models.correspondence.mapping import describe_target, match_sources, target_valid_mask
from models.correspondence.matching import sample_features
from models.correspondence.supporting_set import SourceFeatures


@dataclass(frozen=True)
class EvalConfig:
    transfer: dict  # task -> {"train": [categories], "novel": [categories]}
    instances: dict | None = None  # category -> {split: [indices]}: sources "train", targets ``target_split``
    target_split: str = (
        "novel-unseen"  # the test targets; "novel-seen" (other views) is the validation set that tunes defaults
    )
    targets_per_task: int = 12
    candidates: int = 8  # training-category sources offered to each method's retrieval
    threshold: float = 0.1
    seed: int = 0


def load_splits(path: str | Path) -> tuple[dict, dict]:
    """(transfer, instances) from a splits file: {"tasks": {task: {"train", "novel"}},
    "instances": {category: {split: [index, ...]}}} (sim_harness/assets/splits.json)."""
    data = json.loads(Path(path).read_text())
    try:
        transfer = {t: {"train": list(v["train"]), "novel": list(v["novel"])} for t, v in data["tasks"].items()}
    except (KeyError, TypeError):
        raise ValueError(f"{path}: expected {{'tasks': {{task: {{'train': [...], 'novel': [...]}}}}}}") from None
    return transfer, data.get("instances", {})


def _in_split(obs: Observation, instances: dict | None, split: str) -> bool:
    """Whether the observation's instance is in ``split`` (always true without splits)."""
    if not instances:
        return True
    assert obs.meta is not None  # keypoint observations carry their ground truth
    cat, inst = obs.meta["category"], str(obs.meta.get("instance_id", ""))
    members = instances.get(cat, {}).get(split, [])
    index = inst.rsplit("-", 1)[-1]
    return inst in members or (index.isdigit() and int(index) in members)  # imported ids, or procedural indices


def load_keypoint_observations(dirs: Sequence[str | Path]) -> dict[str, list[Observation]]:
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
            obs.meta = obs.meta or {}
            rec = index.get(path.stem, {})
            obs.meta.setdefault("keypoints_px", rec.get("keypoints_px"))
            obs.meta.setdefault("category", rec.get("category"))
            if obs.meta.get("keypoints_px") and obs.meta.get("category"):
                obs.meta["path"] = str(path)
                by_cat.setdefault(obs.meta["category"], []).append(obs)
    return by_cat


def _visible(obs: Observation, uv, radius: int = 2) -> bool:
    u, v = int(round(uv[0])), int(round(uv[1]))
    h, w = obs.mask.shape
    if not (0 <= u < w and 0 <= v < h):
        return False
    return bool(obs.mask[max(0, v - radius) : v + radius + 1, max(0, u - radius) : u + radius + 1].any())


def _snap_to_mask(valid: np.ndarray, uv: np.ndarray) -> np.ndarray:
    vv, uu = np.nonzero(valid)
    cand = np.stack([uu, vv], 1)
    return cand[np.argmin(((cand[None] - np.asarray(uv, float)[:, None]) ** 2).sum(-1), axis=1)]


def _bbox(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    vv, uu = np.nonzero(mask)
    return np.array([uu.min(), vv.min()], float), np.array([uu.max(), vv.max()], float)


class _BackboneMethod:
    """Retrieval and matching with one backbone; each image is described once.  Sources are
    described as the supporting set's are (from their part masks); targets as the mapper
    describes them (object mask only, unless the backbone is a part-label oracle)."""

    def __init__(self, backbone: Backbone):
        self.backbone = backbone
        self._described: dict[tuple[int, bool], Description] = {}

    def describe(self, obs: Observation, as_target: bool) -> Description:
        key = (id(obs), as_target)
        if key not in self._described:
            self._described[key] = (
                describe_target(self.backbone, obs)
                if as_target
                else self.backbone.describe(obs.rgb, obs.depth, obs.intrinsics, obs.part_mask)
            )
        return self._described[key]

    def retrieve(self, pool: list[Observation], tgt: Observation) -> Observation:
        t = self.describe(tgt, True).descriptors
        return pool[int(np.argmax([(self.describe(o, False).descriptors[0] @ t.T).max() for o in pool]))]

    def match(self, src: Observation, src_uv: np.ndarray, tgt: Observation, rng) -> np.ndarray:
        d = self.describe(src, False)
        sf = SourceFeatures(
            self.backbone.label, sample_features(d.variants[0], src_uv, src.depth.shape)[None], d.descriptors[:1]
        )
        return match_sources(self.backbone, tgt, sf, k=1, described=self.describe(tgt, True))[0].uv


def _silhouette(obs: Observation, n: int = 32) -> np.ndarray:
    """The object mask cropped to its bounding box, resampled to n x n."""
    m = obs.mask
    (u0, v0), (u1, v1) = _bbox(m)
    rows = np.linspace(v0, v1, n).round().astype(int)
    cols = np.linspace(u0, u1, n).round().astype(int)
    return m[np.ix_(rows, cols)]


class _Baseline:
    """Silhouette-IoU retrieval, then a pixel rule."""

    def __init__(self, rule):
        self.match = rule

    def retrieve(self, pool: list[Observation], tgt: Observation) -> Observation:
        t = _silhouette(tgt)
        return pool[int(np.argmax([(_silhouette(o) & t).sum() / max((_silhouette(o) | t).sum(), 1) for o in pool]))]


def _random(src, src_uv, tgt, rng) -> np.ndarray:
    vv, uu = np.nonzero(target_valid_mask(tgt))
    pick = rng.integers(0, len(vv), len(src_uv))
    return np.stack([uu[pick], vv[pick]], 1)


def _normalized_coords(src, src_uv, tgt, rng) -> np.ndarray:
    (s0, s1), (t0, t1) = _bbox(src.mask), _bbox(target_valid_mask(tgt))
    rel = (np.asarray(src_uv, float) - s0) / np.maximum(s1 - s0, 1)
    return _snap_to_mask(target_valid_mask(tgt), t0 + rel * (t1 - t0))


def evaluate_pck(
    by_cat: dict[str, list[Observation]], backbones: list[Backbone], config: EvalConfig, progress=None
) -> dict:
    """PCK of every method, side by side (see the module docstring)."""
    methods = {b.name: _BackboneMethod(b) for b in backbones} | {
        "random": _Baseline(_random),
        "normalized-coords": _Baseline(_normalized_coords),
    }
    hits: dict[tuple[str, str, str, str, str], list[bool]] = {}  # (family, task, category pair, method, keypoint)
    rng = np.random.default_rng(config.seed)
    for task in TASK_NAMES:
        split = config.transfer.get(task, {})
        pool = [o for c in split.get("train", []) for o in by_cat.get(c, []) if _in_split(o, config.instances, "train")]
        targets = [
            o
            for c in split.get("novel", [])
            for o in by_cat.get(c, [])
            if _in_split(o, config.instances, config.target_split)
        ]
        if not pool or not targets:
            continue
        fam = get_task(task).joint_type
        for ti in rng.choice(len(targets), min(config.targets_per_task, len(targets)), replace=False):
            tgt = targets[ti]
            cands = [pool[i] for i in rng.choice(len(pool), min(config.candidates, len(pool)), replace=False)]
            seed = int(rng.integers(1 << 31))
            for mname, method in methods.items():
                src = method.retrieve(cands, tgt)
                assert src.meta is not None and tgt.meta is not None  # keypoint observations carry their ground truth
                kp_s, kp_t = src.meta["keypoints_px"], tgt.meta["keypoints_px"]
                names = [n for n in kp_s if n in kp_t and _visible(src, kp_s[n]) and _visible(tgt, kp_t[n])]
                if not names:
                    continue
                src_uv = _snap_to_mask(src.mask, np.array([kp_s[n] for n in names]))
                lo, hi = _bbox(tgt.mask)
                err = np.linalg.norm(
                    method.match(src, src_uv, tgt, np.random.default_rng(seed)) - np.array([kp_t[n] for n in names]),
                    axis=1,
                )
                pair = f"{src.meta['category']}->{tgt.meta['category']}"
                for n, ok in zip(names, err <= config.threshold * max(hi - lo), strict=True):
                    hits.setdefault((fam, task, pair, mname, n), []).append(bool(ok))
            if progress:
                progress()
    return _summarise(hits, backbones, list(methods), config.target_split)


def _summarise(hits, backbones, methods, target_split: str) -> dict:
    def pck(field_index: int, value: str) -> dict:
        out = {}
        for m in methods:
            vals = [v for key, vs in hits.items() if key[field_index] == value and key[3] == m for v in vs]
            out[m] = round(float(np.mean(vals)), 4) if vals else None
        return out

    def keys(i: int) -> list[str]:
        return sorted({k[i] for k in hits})

    def count(i: int, value: str, method: str) -> int:
        return sum(len(v) for k, v in hits.items() if k[i] == value and k[3] == method)

    return {
        "metric": "pck@0.1",
        "target_split": target_split,
        "backbones": {b.name: b.label for b in backbones},
        "families": {f: pck(0, f) for f in keys(0)},
        "tasks": {t: pck(1, t) for t in keys(1)},
        "keypoints": {n: pck(4, n) for n in keys(4)},
        # how often each method's retrieval picked each (source -> target) category pair
        "retrieved_pairs": {m: {p: count(2, p, m) for p in keys(2) if count(2, p, m)} for m in methods},
        "n_keypoints": {m: {f: count(0, f, m) for f in keys(0)} for m in methods},
    }
