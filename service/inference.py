"""/propose and /map: checked arrays in, the models' contract functions, wire models out."""

from __future__ import annotations

import numpy as np

from biadapt.digest import digest
from biadapt.observation import Observation, backproject
from biadapt.rotations import matrix_to_quat
from contract import schemas
from contract.wire import encode_array
from service import modelapi, validation
from service.engine import Engine
from service.errors import ApiError, bad_input


def _call_model(fn, *args, **kwargs):
    """Models raise ValueError for inputs they cannot use; that is the caller's 422."""
    try:
        return fn(*args, **kwargs)
    except ValueError as err:
        raise ApiError(422, str(err)) from None


def propose(engine: Engine, req: schemas.ProposeRequest) -> schemas.ProposeResponse:
    task = validation.task_name(req.task)
    points = validation.cloud(req.points, "points")
    candidates = None
    if req.candidates is not None:
        candidates = validation.float_array(req.candidates, "candidates", shape=(None, 2, 3), min_rows=1)
    loaded = engine.model_for(task, req.version)
    fn = modelapi.resolve("propose")
    actions = _call_model(
        fn,
        loaded.model,
        points,
        task,
        candidates=candidates,
        n_samples=req.n_samples,
        top_k=req.top_k,
        seed=req.seed,
        orientations=req.orientations,
        point_features=engine.point_features_for(loaded.model),
    )
    return schemas.ProposeResponse(
        version=loaded.name,
        active=engine.active(),
        backbone=engine.backbone_label,
        actions=[_action_out(a) for a in actions],
    )


def _vec(x) -> list[float]:
    return np.asarray(x, dtype=np.float64).ravel().tolist()


def _action_out(a) -> schemas.ActionOut:
    r1, r2 = np.asarray(a.R1, np.float64), np.asarray(a.R2, np.float64)
    return schemas.ActionOut(
        p1=_vec(a.p1),
        R1=r1.tolist(),
        q1=_vec(matrix_to_quat(r1)),
        p2=_vec(a.p2),
        R2=r2.tolist(),
        q2=_vec(matrix_to_quat(r2)),
        pull1=_vec(a.pull1),
        pull2=_vec(a.pull2),
        score1=float(a.score1),
        score2=float(a.score2),
        score=float(a.score),
        candidate_index=None if a.candidate_index is None else int(a.candidate_index),
    )


def target_observation(req: schemas.MapRequest) -> tuple[Observation, bool]:
    """The target as an Observation; its cloud is the caller's, or back-projected from the
    depth inside the mask (the bool says which: True = built here)."""
    images = validation.image_set(req.rgb, req.depth, req.intrinsics, req.mask, prefix="")
    cam_to_world = validation.extrinsics(req.extrinsics)
    depth = images["depth"]
    mask = validation.object_mask(images["mask"], "mask") if req.mask is not None else depth > 0
    vv, uu = np.nonzero(mask & (depth > 0))
    if len(vv) == 0:
        raise bad_input("mask" if req.mask is not None else "depth", "no pixel has both the object mask and a depth")
    if req.points is not None:
        points = validation.cloud(req.points, "points")
        pixels, built = None, False
    else:
        pick = np.random.default_rng(req.seed).choice(len(vv), req.n_points, replace=len(vv) < req.n_points)
        pixels = np.stack([uu[pick], vv[pick]], 1).astype(np.int32)
        points = backproject(pixels, depth, images["intrinsics"], cam_to_world).astype(np.float32)
        built = True
    target = Observation(
        rgb=images["rgb"],
        depth=depth,
        intrinsics=images["intrinsics"],
        cam_to_world=cam_to_world,
        mask=mask,
        points=points,
        point_pixels=pixels,
    )
    return target, built


def explicit_sources(sources: list[schemas.ExplicitSource], field: str, object_masks_only: bool = False) -> list:
    """Checked ``models.correspondence.Source`` objects from a request's sources
    (``object_masks_only``: refuse part labels, as for what a robot observed)."""
    source_cls = modelapi.resolve("Source")
    out = []
    for i, s in enumerate(sources):
        prefix = f"{field}.{i}."
        images = validation.image_set(s.rgb, s.depth, s.intrinsics, s.mask, prefix=prefix)
        hw = images["rgb"].shape[:2]
        uv1, uv2 = validation.pixel(s.uv1, hw, prefix + "uv1"), validation.pixel(s.uv2, hw, prefix + "uv2")
        if object_masks_only:
            validation.object_mask(images["mask"], prefix + "mask")
        out.append(
            source_cls(
                s.source_id,
                images["rgb"],
                images["depth"],
                images["intrinsics"],
                images["mask"],
                uv1.astype(int),
                uv2.astype(int),
                obs_key=f"{field}.{i}",
            )
        )  # each its own image (features are computed once per key)
    return out


def _map_key(req: schemas.MapRequest, sources) -> tuple:
    """What a /map answer is a function of: the request (its target, settings and any explicit
    sources) and, without explicit sources, the very supporting-set object mapped from (the
    key holds it, so no later object can take its identity).  The version named is not part
    of it: versions that add no sources map from the same supporting set, and get one answer."""
    return digest(req.model_dump_json(exclude={"version"})), sources if req.sources is None else None


def _described(engine: Engine, target: Observation):
    """The target's correspondence description, kept for the next request on the same image
    (versions that add sources map the same target from different supporting sets)."""
    key = digest(target.rgb, target.depth, target.intrinsics, target.mask, engine.backbone_label)
    describe = modelapi.resolve("describe_target")
    return engine.descriptions.get_or_compute(key, lambda: _call_model(describe, engine.backbone, target))


def map_contacts(engine: Engine, req: schemas.MapRequest) -> schemas.MapResponse:
    task = validation.task_name(req.task)
    target, built = target_observation(req)
    if req.k * (1 + req.perturbations) > 64:
        raise bad_input(
            "perturbations", f"k * (1 + perturbations) is at most 64; got {req.k} * {1 + req.perturbations}"
        )
    answering = engine.answering(task, req.version)
    # the request's sources, else the supporting set with what the answering version added
    sources = (
        explicit_sources(req.sources, "sources") if req.sources is not None else engine.sources_for(task, answering)
    )
    fn, spread = modelapi.resolve("map_contacts"), modelapi.resolve("candidate_spread")
    pairs = engine.map_answers.get_or_compute(
        _map_key(req, sources),
        lambda: _call_model(
            fn,
            engine.backbone,
            target,
            sources,
            task=task,
            k=req.k,
            distinct_by=req.distinct_by,
            nms_radius=req.nms_radius,
            perturbations=req.perturbations,
            seed=req.seed,
            described=_described(engine, target),
        ),
    )
    return schemas.MapResponse(
        version=None if answering is None else answering.name,
        active=engine.active(),
        backbone=engine.backbone_label,
        pairs=[
            schemas.CandidatePairOut(
                uv1=_vec(p.uv1),
                uv2=_vec(p.uv2),
                p1=_vec(p.p1),
                p2=_vec(p.p2),
                point_index1=int(p.point_index1),
                point_index2=int(p.point_index2),
                similarity1=float(p.similarity1),
                similarity2=float(p.similarity2),
                source_id=str(p.source_id),
                perturbation=int(p.perturbation),
            )
            for p in pairs
        ],
        spread=schemas.CandidateSpread(**spread(pairs)),
        points=encode_array(target.points) if built else None,
    )
