"""Speed and memory of mapping one target with 16 cached sources, per backbone.

Without data paths it uses synthetic observations (scissors-like sources, a pliers-like
target; PCK is then measured on that target's known keypoints).
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass

import numpy as np

from biadapt.observation import Observation
from models.correspondence.backbone import Backbone
from models.correspondence.mapping import map_contacts
from models.correspondence.supporting_set import Source, SupportingSet
from models.correspondence.synthetic import synthetic_observation


@dataclass(frozen=True)
class BenchConfig:
    n_sources: int = 16
    repeats: int = 10
    seed: int = 0


SYNTHETIC_CONTACTS = ("pivot", "moving_grip")


def synthetic_case(config: BenchConfig) -> tuple[Observation, SupportingSet]:
    """A target and a supporting set whose contacts are the SYNTHETIC_CONTACTS keypoints."""
    rng = np.random.default_rng(config.seed)
    sources = []
    for i in range(config.n_sources):
        obs = synthetic_observation(
            "syn-scissors",
            angle=rng.uniform(0, 2 * np.pi),
            opening=rng.uniform(0.2, 0.8),
            tilt=tuple(rng.uniform(-0.3, 0.3, 2)),
            seed=i,
        )
        assert obs.meta is not None  # a synthetic frame has its ground truth
        uv1, uv2 = (np.round(obs.meta["keypoints_px"][n]) for n in SYNTHETIC_CONTACTS)
        sources.append(Source.from_observation(obs, uv1, uv2, f"syn-{i}"))
    target = synthetic_observation(
        "syn-pliers", angle=rng.uniform(0, 2 * np.pi), opening=0.5, tilt=(0.2, -0.1), seed=99
    )
    return target, SupportingSet("unfolding", sources)


def bench_map(
    backbone: Backbone,
    target: Observation,
    supporting_set: SupportingSet,
    config: BenchConfig,
    contact_names: tuple[str, str] | None = None,
) -> dict:
    """p50/p90 of map_contacts over ``repeats`` runs once the source features are cached."""
    supporting_set.features(backbone)  # cache first: the benchmark times the target side
    times, pairs = [], []
    for _ in range(config.repeats):
        t0 = time.perf_counter()
        pairs = map_contacts(backbone, target, supporting_set, k=config.n_sources)
        times.append((time.perf_counter() - t0) * 1e3)
    out = {
        "backend": backbone.name,
        "version": backbone.version,
        "p50_ms": round(float(np.percentile(times, 50)), 1),
        "p90_ms": round(float(np.percentile(times, 90)), 1),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "n_sources": len(supporting_set),
        "n_candidates": len(pairs),
    }
    out["pck@0.1"] = _pck(target, pairs, contact_names)
    return out


def _pck(target: Observation, pairs, contact_names: tuple[str, str] | None) -> float | None:
    """Share of mapped contacts within 0.1 x the target's bounding box of the keypoint
    that the source contacts were (only known for the synthetic case)."""
    kp = (target.meta or {}).get("keypoints_px")
    if not kp or not contact_names or not pairs:
        return None
    vv, uu = np.nonzero(target.mask)
    tol = 0.1 * max(uu.max() - uu.min(), vv.max() - vv.min())
    hits = [
        np.linalg.norm(np.asarray(kp[n]) - uv) <= tol
        for p in pairs
        for n, uv in zip(contact_names, (p.uv1, p.uv2), strict=True)
    ]
    return round(float(np.mean(hits)), 4)
