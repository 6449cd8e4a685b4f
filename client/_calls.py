"""Each API call as data (method, path, body, how to parse), so that the sync and the async
client share every request builder and differ only in how they send."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar, cast

import httpx
import numpy as np

from client.results import CandidatePair, InteractionRecord, MapResult, ProposeResult
from contract import schemas
from contract.wire import encode_array

T = TypeVar("T")


@dataclass(frozen=True)
class Call(Generic[T]):
    method: str
    path: str
    parse: Callable[[httpx.Response], T]
    json: dict[str, Any] | None = None
    content: bytes | None = None
    params: dict[str, str] | None = None
    idempotent: bool = False  # safe to resend after a timeout or a 502/503/504


def _model(cls: type[T]) -> Callable[[httpx.Response], T]:
    return lambda r: cls.model_validate_json(r.content)  # type: ignore[attr-defined]


def _task(task: str) -> schemas.TaskName:
    """A task name typed as the schemas' literal; the request model validates it on construction."""
    return cast(schemas.TaskName, task)


def _f32(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.float32)


def healthz() -> Call[dict]:
    return Call("GET", "/healthz", lambda r: r.json(), idempotent=True)


def readyz() -> Call[dict]:
    return Call("GET", "/readyz", lambda r: r.json(), idempotent=True)


def metrics() -> Call[str]:
    return Call("GET", "/metrics", lambda r: r.text, idempotent=True)


def map_contacts(
    task: str,
    rgb: np.ndarray,
    depth: np.ndarray,
    intrinsics: np.ndarray,
    cam_to_world: np.ndarray,
    mask: np.ndarray | None,
    points: np.ndarray | None,
    k: int,
    sources: Sequence[schemas.ExplicitSource] | None,
    seed: int,
    perturbations: int = 0,
    version: str | None = None,
) -> Call[MapResult]:
    body = schemas.MapRequest(
        rgb=encode_array(np.asarray(rgb, dtype=np.uint8)),
        depth=encode_array(_f32(depth)),
        intrinsics=encode_array(_f32(intrinsics)),
        extrinsics=encode_array(_f32(cam_to_world)),
        mask=None if mask is None else encode_array(np.asarray(mask)),
        points=None if points is None else encode_array(_f32(points)),
        task=_task(task),
        k=k,
        perturbations=perturbations,
        seed=seed,
        sources=None if sources is None else list(sources),
        version=version,
    )

    def parse(r: httpx.Response) -> MapResult:
        return MapResult.from_wire(schemas.MapResponse.model_validate_json(r.content))

    return Call("POST", "/map", parse, json=body.model_dump(exclude_none=True), idempotent=True)


def explicit_source(
    rgb: np.ndarray,
    depth: np.ndarray,
    intrinsics: np.ndarray,
    mask: np.ndarray,
    uv1: Sequence[float],
    uv2: Sequence[float],
    source_id: str = "explicit",
) -> schemas.ExplicitSource:
    """A source image (with depth, intrinsics and part mask) and its two contact pixels,
    for ``map(..., sources=[...])`` instead of the server's supporting set."""
    return schemas.ExplicitSource(
        rgb=encode_array(np.asarray(rgb, dtype=np.uint8)),
        depth=encode_array(_f32(depth)),
        intrinsics=encode_array(_f32(intrinsics)),
        mask=encode_array(np.asarray(mask)),
        uv1=[float(x) for x in uv1],
        uv2=[float(x) for x in uv2],
        source_id=source_id,
    )


def observed_source(
    observation: Any,
    p1: Sequence[float] | np.ndarray,
    p2: Sequence[float] | np.ndarray,
    margin: int = 16,
    align: int = 16,
) -> dict[str, np.ndarray]:
    """A source from what the robot saw at a successful trial (an ``Observation``: rgb, depth,
    intrinsics, cam_to_world, object mask) and its two contact points (world frame): the
    points projected into the image (each snapped to the nearest object pixel) and the image
    cropped to the object (plus ``margin`` pixels, the corner on a multiple of ``align`` so
    grid-based backbones see the same cells) with the intrinsics shifted to the crop, so
    that 50 of them fit one /adapt request.  Arrays for ``explicit_source(**it)``."""
    from biadapt.observation import project

    mask = np.asarray(observation.mask).astype(bool)
    vv, uu = np.nonzero(mask)
    if len(vv) == 0:
        raise ValueError("the observation's object mask is empty")
    uv = project(
        np.stack([np.asarray(p1, float), np.asarray(p2, float)]), observation.intrinsics, observation.cam_to_world
    )
    on_object = np.stack([uu, vv], 1)
    uv = on_object[[int(np.argmin(((on_object - q) ** 2).sum(1))) for q in uv]]  # (2, 2) int
    h, w = mask.shape
    top, left = max(0, (vv.min() - margin) // align * align), max(0, (uu.min() - margin) // align * align)
    bottom, right = min(h, vv.max() + margin + 1), min(w, uu.max() + margin + 1)
    intrinsics = np.asarray(observation.intrinsics, np.float32).copy()
    intrinsics[0, 2] -= left
    intrinsics[1, 2] -= top
    crop = (slice(top, bottom), slice(left, right))
    return {
        "rgb": np.asarray(observation.rgb)[crop],
        "depth": np.where(mask, observation.depth, 0)[crop].astype(np.float32),
        "intrinsics": intrinsics,
        "mask": mask[crop].astype(np.uint8),
        "uv1": (uv[0] - [left, top]).astype(np.int64),
        "uv2": (uv[1] - [left, top]).astype(np.int64),
    }


def propose(
    points: np.ndarray,
    task: str,
    candidates: np.ndarray | Sequence[CandidatePair] | None,
    n_samples: int,
    top_k: int,
    seed: int,
    orientations: int = 1,
    version: str | None = None,
) -> Call[ProposeResult]:
    if candidates is not None and not isinstance(candidates, np.ndarray):
        candidates = np.array([[c.p1, c.p2] for c in candidates], dtype=np.float32).reshape(-1, 2, 3)
    body = schemas.ProposeRequest(
        points=encode_array(_f32(points)),
        task=_task(task),
        candidates=None if candidates is None else encode_array(_f32(candidates)),
        n_samples=n_samples,
        top_k=top_k,
        seed=seed,
        orientations=orientations,
        version=version,
    )

    def parse(r: httpx.Response) -> ProposeResult:
        return ProposeResult.from_wire(schemas.ProposeResponse.model_validate_json(r.content))

    return Call("POST", "/propose", parse, json=body.model_dump(exclude_none=True), idempotent=True)


def adapt(
    category: str,
    task: str,
    interactions: Sequence[InteractionRecord],
    steps: int,
    lr: float,
    seed: int,
    name: str | None,
    activate: bool,
    recipe: dict | None = None,
    validation: Sequence[InteractionRecord] | None = None,
    sources: Sequence[schemas.ExplicitSource] | None = None,
    base: str | None = None,
) -> Call[schemas.AdaptJobOut]:
    def wire(records: Sequence[InteractionRecord]) -> list[schemas.InteractionIn]:
        return [
            schemas.InteractionIn(
                points=encode_array(_f32(i.points)),
                p1=np.asarray(i.p1, float).tolist(),
                R1=np.asarray(i.R1, float).tolist(),
                p2=np.asarray(i.p2, float).tolist(),
                R2=np.asarray(i.R2, float).tolist(),
                success=bool(i.success),
                valid=bool(i.valid),
            )
            for i in records
        ]

    body = schemas.AdaptRequest(
        category=category,
        task=_task(task),
        interactions=wire(interactions),
        steps=steps,
        lr=lr,
        seed=seed,
        name=name,
        activate=activate,
        validation=None if validation is None else wire(validation),
        sources=None if not sources else list(sources),
        base=base,
        **(recipe or {}),
    )
    return Call("POST", "/adapt", _model(schemas.AdaptJobOut), json=body.model_dump(exclude_none=True))


def adapt_status(job_id: str) -> Call[schemas.AdaptJobOut]:
    return Call("GET", f"/adapt/{job_id}", _model(schemas.AdaptJobOut), idempotent=True)


def checkpoints() -> Call[schemas.CheckpointList]:
    return Call("GET", "/checkpoint", _model(schemas.CheckpointList), idempotent=True)


def checkpoint(name: str) -> Call[schemas.CheckpointOut]:
    return Call("GET", f"/checkpoint/{name}", _model(schemas.CheckpointOut), idempotent=True)


def activate(name: str) -> Call[schemas.CheckpointList]:
    # Activating the same version twice leaves the same state: safe to resend.
    return Call("POST", f"/checkpoint/{name}/activate", _model(schemas.CheckpointList), idempotent=True)


def save(name: str, task: str, note: str | None) -> Call[schemas.CheckpointOut]:
    body = schemas.SaveRequest(name=name, task=_task(task), note=note).model_dump(exclude_none=True)
    return Call("POST", "/checkpoint/save", _model(schemas.CheckpointOut), json=body)


def export_bundle(name: str) -> Call[bytes]:
    return Call("GET", f"/checkpoint/{name}/export", lambda r: r.content, idempotent=True)


def import_bundle(bundle: bytes, name: str) -> Call[schemas.CheckpointOut]:
    return Call("POST", "/checkpoint/import", _model(schemas.CheckpointOut), content=bundle, params={"name": name})


def delete(name: str) -> Call[schemas.CheckpointList]:
    return Call("DELETE", f"/checkpoint/{name}", _model(schemas.CheckpointList))
