"""One interface for every vision backbone: dense per-pixel features of an RGB-D image.

A backbone returns L2-normalised features at its *native* resolution (C, h, w); matching
samples source features at contact pixels and upsamples the (few) similarity maps to the
image, never the C x H x W feature maps (that would cost over a gigabyte for DINOv2).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.correspondence.matching import global_descriptor


class WeightsNotFoundError(FileNotFoundError):
    """A backbone's weights are not on this machine; the message names the setting to set."""


@dataclass
class Description:
    """Everything matching needs from one image: its feature maps, one per equally valid
    variant (e.g. the sign choices of a canonical frame; the first is the default), and
    one unit global descriptor per variant, for retrieval and for choosing the variant."""

    variants: list[np.ndarray]  # each (C, h, w)
    descriptors: np.ndarray  # (V, D)


class Backbone(ABC):
    """Dense features for matching; subclasses set ``name``, ``version`` and ``config``."""

    name: str
    version: str
    config: Any  # a dataclass
    uses_part_labels: bool = False
    """An oracle: the target's ground-truth part mask is its input (never a method row).
    Other backbones get a target's object mask; any part labels they are given (the
    supporting set's sources) must not change what they compute."""

    @abstractmethod
    def features(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(C, h, w) float32, unit norm per pixel (zero where the backbone has no feature)."""

    def describe(self, rgb, depth, intrinsics, mask) -> Description:
        """Features and global descriptor; by default one variant described by its mean
        feature over the object."""
        feats = self.features(rgb, depth, intrinsics, mask)
        return Description([feats], global_descriptor(feats, mask)[None])

    @property
    def label(self) -> str:
        return f"{self.name}@{self.version}"

    @property
    def cache_key(self) -> str:
        """Changes whenever the name, version or any config field changes."""
        blob = json.dumps(
            {"name": self.name, "version": self.version, "config": dataclasses.asdict(self.config)},
            sort_keys=True,
            default=str,
        )
        return f"{self.name}-{hashlib.sha1(blob.encode()).hexdigest()[:12]}"


# Imported lazily so that `geometric` never pulls in transformers or diffusers.
_REGISTRY = {
    "geometric": ("models.correspondence.geometric", "GeometricBackbone", "GeometricConfig"),
    "geometric-gtparts": ("models.correspondence.geometric", "GeometricGtPartsBackbone", "GeometricConfig"),
    "dinov2": ("models.correspondence.dinov2", "Dinov2Backbone", "Dinov2Config"),
    "dift": ("models.correspondence.dift", "DiftBackbone", "DiftConfig"),
}
BACKBONE_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def get_backbone(name: str, **config: Any) -> Backbone:
    """Build a backbone by name; ``config`` fields override its config dataclass."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown backbone {name!r}; expected one of {', '.join(BACKBONE_NAMES)}")
    module_name, cls_name, cfg_name = _REGISTRY[name]
    module = importlib.import_module(module_name)
    cfg_cls = getattr(module, cfg_name)
    known = {f.name for f in dataclasses.fields(cfg_cls)}
    unknown = set(config) - known
    if unknown:
        raise ValueError(f"backbone {name!r} has no config field(s) {sorted(unknown)}; known: {sorted(known)}")
    return getattr(module, cls_name)(cfg_cls(**config))


def normalize_channels(feats: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """Unit-normalise (C, ...) features along C; all-zero vectors stay zero."""
    norm = np.linalg.norm(feats, axis=0, keepdims=True)
    return (feats / np.maximum(norm, eps)).astype(np.float32)
