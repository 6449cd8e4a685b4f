"""The supporting set: successful interactions on training categories, per task.

On disk (``DIR/``):
- ``supporting_set.json``: format, version, task, and one record per source (id, the
  observation it uses, the two contact pixels, category, instance);
- ``images.npz`` (compressed, no pickle): per distinct observation its RGB, depth (zeroed
  off the object, which is all the mapper reads), intrinsics and part mask;
- ``features/<backbone>-<hash>.safetensors``: per-backbone cache of the contact-point
  features and global descriptors, keyed by the backbone's name, version and config.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biadapt.checkpoint_layout import SUPPORT_IMAGES_FILE, SUPPORTING_SET_FILE
from biadapt.observation import Observation
from biadapt.tasks import get_task
from models.correspondence.backbone import Backbone
from models.correspondence.matching import sample_features

FORMAT = "biadapt-supporting-set"
VERSION = 1


@dataclass
class Source:
    """One source image with its two contact pixels (u, v)."""

    source_id: str
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: np.ndarray
    mask: np.ndarray  # part mask (0 background, 1 base, 2 moving; training-side ground truth) or object mask
    uv1: np.ndarray
    uv2: np.ndarray
    category: str = ""
    instance_id: str = ""
    obs_key: str = ""  # sources that share an image share a key (stored once)

    @classmethod
    def from_observation(cls, obs: Observation, uv1, uv2, source_id: str, obs_key: str = "") -> Source:
        """A source keeps the observation's part mask where it has one (sources are training
        data); a backbone reads the labels only if it can compute the same cue on a target."""
        mask = obs.part_mask if obs.part_mask is not None else obs.mask.astype(np.uint8)
        meta = obs.meta or {}
        return cls(
            source_id,
            obs.rgb,
            obs.depth,
            obs.intrinsics,
            mask,
            np.asarray(uv1, int),
            np.asarray(uv2, int),
            str(meta.get("category", "")),
            str(meta.get("instance_id", "")),
            obs_key or source_id,
        )


@dataclass
class SourceFeatures:
    """What the mapper needs from the sources: features at both contacts and a global
    descriptor, for one backbone."""

    backbone: str  # label: name@version
    contacts: np.ndarray  # (n, 2, C)
    descriptors: np.ndarray  # (n, D)


def compute_source_features(backbone: Backbone, sources: list[Source], progress=None) -> SourceFeatures:
    """Features of each distinct source image, computed once per image."""
    per_image: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    contacts, descs = [], []
    for src in sources:
        if src.obs_key not in per_image:
            desc = backbone.describe(src.rgb, src.depth, src.intrinsics, src.mask)
            per_image[src.obs_key] = (desc.variants[0], desc.descriptors[0])
            if progress:
                progress()
        feats, image_desc = per_image[src.obs_key]
        contacts.append(sample_features(feats, np.stack([src.uv1, src.uv2]), src.depth.shape))
        descs.append(image_desc)
    return SourceFeatures(backbone.label, np.stack(contacts), np.stack(descs))


class SupportingSet:
    def __init__(self, task: str, sources: list[Source], root: Path | None = None):
        self.task = get_task(task).name
        self.sources = sources
        self.root = Path(root) if root else None
        self._features: dict[str, SourceFeatures] = {}

    def __len__(self) -> int:
        return len(self.sources)

    @property
    def fingerprint(self) -> str:
        blob = json.dumps([[s.source_id, s.obs_key, s.uv1.tolist(), s.uv2.tolist()] for s in self.sources])
        return hashlib.sha1(blob.encode()).hexdigest()[:16]

    @classmethod
    def build(
        cls, dataset_dirs: Sequence[str | Path], task: str, max_sources: int | None = None, seed: int = 0
    ) -> SupportingSet:
        """Sources from the successful, valid interactions of ``task`` in offline datasets
        (``interactions.jsonl`` + ``observations/<obs_id>.npz``); a seeded subsample over
        as many distinct images as possible if ``max_sources`` is given."""
        task = get_task(task).name
        rows = []
        for d in map(Path, dataset_dirs):
            path = d / "interactions.jsonl"
            if not path.exists():
                raise FileNotFoundError(f"{path} not found: pass dataset folders written by `biadapt collect`")
            for line in path.read_text().splitlines():
                if line.strip():
                    rec = json.loads(line)
                    if rec.get("task") == task and rec.get("success") and rec.get("valid", True):
                        rows.append((d, rec))
        if not rows:
            raise ValueError(f"no successful {task} interactions in {[str(d) for d in dataset_dirs]}")
        if max_sources is not None and len(rows) > max_sources:
            rows = [
                rows[i]
                for i in _spread_over_images([f"{d.resolve()}::{r['obs_id']}" for d, r in rows], max_sources, seed)
            ]
        cache: dict[str, Observation] = {}
        sources = []
        for d, rec in rows:
            key = f"{d.resolve()}::{rec['obs_id']}"
            if key not in cache:
                cache[key] = Observation.load(d / "observations" / f"{rec['obs_id']}.npz")
            obs = cache[key]
            src = Source.from_observation(obs, rec["uv1"], rec["uv2"], str(rec["id"]), key)
            src.category = rec.get("category", src.category)
            src.instance_id = rec.get("instance_id", src.instance_id)
            sources.append(src)
        return cls(task, sources)

    def save(self, root: str | Path) -> Path:
        root = Path(root)
        root.mkdir(parents=True, exist_ok=True)
        keys = list(dict.fromkeys(s.obs_key for s in self.sources))
        first = {k: next(s for s in self.sources if s.obs_key == k) for k in keys}
        size = tuple(max(first[k].rgb.shape[i] for k in keys) for i in (0, 1))  # crops differ: pad to one size
        np.savez_compressed(
            root / SUPPORT_IMAGES_FILE,
            rgb=np.stack([_pad(first[k].rgb, size) for k in keys]),
            depth=np.stack(
                [_pad(np.where(first[k].mask > 0, first[k].depth, 0).astype(np.float32), size) for k in keys]
            ),
            intrinsics=np.stack([first[k].intrinsics for k in keys]).astype(np.float32),
            mask=np.stack([_pad(first[k].mask, size) for k in keys]).astype(np.uint8),
        )
        records = [
            {
                "source_id": s.source_id,
                "image": keys.index(s.obs_key),
                "obs_key": s.obs_key,
                "uv1": s.uv1.tolist(),
                "uv2": s.uv2.tolist(),
                "category": s.category,
                "instance_id": s.instance_id,
            }
            for s in self.sources
        ]
        meta = {
            "format": FORMAT,
            "version": VERSION,
            "task": self.task,
            "fingerprint": self.fingerprint,
            "sources": records,
        }
        (root / SUPPORTING_SET_FILE).write_text(json.dumps(meta, indent=1))
        self.root = root
        return root

    @classmethod
    def load(cls, root: str | Path) -> SupportingSet:
        root = Path(root)
        meta_path = root / SUPPORTING_SET_FILE
        if not meta_path.exists():
            raise FileNotFoundError(f"{meta_path} not found: build one with `biadapt supporting-set build`")
        meta = json.loads(meta_path.read_text())
        if meta.get("format") != FORMAT or meta.get("version") != VERSION:
            raise ValueError(f"{meta_path}: not a {FORMAT} v{VERSION} file")
        with np.load(root / SUPPORT_IMAGES_FILE, allow_pickle=False) as z:
            imgs = {k: z[k] for k in z.files}
        sources = [
            Source(
                r["source_id"],
                imgs["rgb"][r["image"]],
                imgs["depth"][r["image"]],
                imgs["intrinsics"][r["image"]],
                imgs["mask"][r["image"]],
                np.asarray(r["uv1"]),
                np.asarray(r["uv2"]),
                r["category"],
                r["instance_id"],
                r["obs_key"],
            )
            for r in meta["sources"]
        ]
        return cls(meta["task"], sources, root)

    def extended(self, added: SupportingSet) -> SupportingSet:
        """This set followed by ``added``'s sources (an adapted version's): each part's
        features come from its own cache, so the base set's are never recomputed."""
        if added.task != self.task:
            raise ValueError(f"cannot extend the {self.task!r} supporting set with {added.task!r} sources")
        return _ExtendedSet(self, added)

    def features(self, backbone: Backbone, progress=None) -> SourceFeatures:
        """Source features for ``backbone``: from memory, else the on-disk cache (valid only
        for the same backbone config and the same sources), else computed and cached."""
        key = backbone.cache_key
        if key in self._features:
            return self._features[key]
        path = self.root / "features" / f"{key}.safetensors" if self.root else None
        feats = _read_cache(path, backbone, self.fingerprint) if path and path.exists() else None
        if feats is None:
            feats = compute_source_features(backbone, self.sources, progress)
            if path:
                _write_cache(path, feats, backbone, self.fingerprint)
        self._features[key] = feats
        return feats


class _ExtendedSet(SupportingSet):
    def __init__(self, base: SupportingSet, added: SupportingSet):
        super().__init__(base.task, base.sources + added.sources)
        self._parts = (base, added)

    def features(self, backbone: Backbone, progress=None) -> SourceFeatures:
        key = backbone.cache_key
        if key not in self._features:
            a, b = (part.features(backbone, progress) for part in self._parts)
            self._features[key] = SourceFeatures(
                a.backbone, np.concatenate([a.contacts, b.contacts]), np.concatenate([a.descriptors, b.descriptors])
            )
        return self._features[key]


def _pad(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Zeros (no depth, off the object) below and right of ``image``: pixel coordinates and
    intrinsics stay as they were."""
    pad = [(0, size[0] - image.shape[0]), (0, size[1] - image.shape[1])] + [(0, 0)] * (image.ndim - 2)
    return np.pad(image, pad)


def _spread_over_images(image_keys: list[str], n: int, seed: int) -> list[int]:
    """A seeded subsample of ``n`` rows spanning as many images as possible (one row per
    image in a random order, then a second, ...): sources of one image map to nearly the
    same pair, so distinct images are what give the mapper distinct candidates."""
    rng = np.random.default_rng(seed)
    by_image: dict[str, list[int]] = {}
    for i, key in enumerate(image_keys):
        by_image.setdefault(key, []).append(i)
    queues = [list(rng.permutation(rows)) for rows in by_image.values()]
    queues = [queues[j] for j in rng.permutation(len(queues))]
    picked: list[int] = []
    while len(picked) < n:
        picked += [q.pop(0) for q in queues if q][: n - len(picked)]
    return sorted(int(i) for i in picked)


def _write_cache(path: Path, feats: SourceFeatures, backbone: Backbone, fingerprint: str) -> None:
    from safetensors.numpy import save_file

    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"backbone": backbone.label, "cache_key": backbone.cache_key, "fingerprint": fingerprint}
    arrays = {"contacts": feats.contacts, "descriptors": feats.descriptors}
    save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, str(path), metadata=meta)


def _read_cache(path: Path, backbone: Backbone, fingerprint: str) -> SourceFeatures | None:
    from safetensors import safe_open

    with safe_open(str(path), framework="numpy") as f:
        meta = f.metadata() or {}
        if meta.get("cache_key") != backbone.cache_key or meta.get("fingerprint") != fingerprint:
            return None
        return SourceFeatures(meta["backbone"], f.get_tensor("contacts"), f.get_tensor("descriptors"))
