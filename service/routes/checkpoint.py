"""/checkpoint: list, show, activate (= roll back), save, export, import, delete.
Everything that changes state, and export (it hands out the weights), needs the token."""

from __future__ import annotations

from typing import cast

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from starlette.concurrency import run_in_threadpool

from contract import schemas
from service.auth import require_export_token, require_token
from service.engine import Engine, check_imported_dir
from service.routes.responses import AUTH_ERRORS, BODY_ERRORS, errors
from service.store import VersionInfo
from service.validation import task_name

router = APIRouter(prefix="/checkpoint", tags=["checkpoints"])
AUTH = [Depends(require_token)]
BUNDLE_TYPE = "application/x-tar"
BUNDLE_BODY = {
    "requestBody": {
        "required": True,
        "description": "the bundle: an uncompressed tar of model.safetensors and meta.json (and, for a version that added supporting-set sources, support/supporting_set.json and support/images.npz; for one that keeps offline trials to rehearse, rehearsal.safetensors)",
        "content": {
            BUNDLE_TYPE: {"schema": {"type": "string", "format": "binary"}},
            "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
        },
    }
}
Name = Path(pattern=schemas.VERSION_NAME_PATTERN, max_length=schemas.VERSION_NAME_MAX, description="a version name")


def _info(engine: Engine, v: VersionInfo) -> schemas.CheckpointInfo:
    # the version's validated task (a TaskName), or None for one without
    return schemas.CheckpointInfo(
        name=v.name,
        task=cast(schemas.TaskName | None, v.task),
        is_active=engine.active().get(v.task or "") == v.name,
        created=v.created,
        rehearsal=v.has_rehearsal,
        meta=v.meta,
    )


def _listing(engine: Engine) -> schemas.CheckpointList:
    versions = [_info(engine, v) for v in engine.store.list()]
    return schemas.CheckpointList(versions=versions, active=engine.active(), backbone=engine.backbone_label)


def _one(engine: Engine, v: VersionInfo) -> schemas.CheckpointOut:
    return schemas.CheckpointOut(
        checkpoint=_info(engine, v),
        version=engine.active().get(v.task or ""),
        active=engine.active(),
        backbone=engine.backbone_label,
    )


@router.get("", response_model=schemas.CheckpointList, summary="All versions with their metadata, and the active ones")
def list_versions(request: Request) -> schemas.CheckpointList:
    return _listing(request.app.state.engine)


@router.post(
    "/save",
    response_model=schemas.CheckpointOut,
    status_code=201,
    responses=errors(*BODY_ERRORS, *AUTH_ERRORS, 409, 503),
    dependencies=AUTH,
    summary="Store the active model of a task again under a new name, with the sources it added and its rehearsal sample",
)
def save(body: schemas.SaveRequest, request: Request) -> schemas.CheckpointOut:
    engine: Engine = request.app.state.engine
    return _one(engine, engine.save_active(body.name, task_name(body.task), body.note))


@router.post(
    "/import",
    response_model=schemas.CheckpointOut,
    status_code=201,
    responses=errors(*BODY_ERRORS, *AUTH_ERRORS, 409),
    dependencies=AUTH,
    openapi_extra=BUNDLE_BODY,
    summary="Add a version from a bundle (tar of model.safetensors + meta.json, and support/ if it added sources)",
)
async def import_bundle(
    request: Request,
    name: str = Query(
        pattern=schemas.VERSION_NAME_PATTERN, max_length=schemas.VERSION_NAME_MAX, description="name of the new version"
    ),
) -> schemas.CheckpointOut:
    """The bundle is checked whole (members, sizes, meta.json, loadable weights) before the
    version is committed; a refused import leaves the store as it was."""
    engine: Engine = request.app.state.engine
    files = engine.store.read_bundle(await request.body())

    info = await run_in_threadpool(
        engine.store.create,
        name,
        lambda d: engine.store.write_bundle_files(d, files),
        lambda d: check_imported_dir(d, "the bundle", "body"),
    )
    return _one(engine, info)


@router.get(
    "/{name}", response_model=schemas.CheckpointOut, responses=errors(404, 422), summary="One version's metadata"
)
def show(request: Request, name: str = Name) -> schemas.CheckpointOut:
    engine: Engine = request.app.state.engine
    return _one(engine, engine.store.get(name))


@router.post(
    "/{name}/activate",
    response_model=schemas.CheckpointList,
    responses=errors(*AUTH_ERRORS, 404, 422, 413),
    dependencies=AUTH,
    summary="Make a version active for its task (also how to roll back)",
)
def activate(request: Request, name: str = Name) -> schemas.CheckpointList:
    engine: Engine = request.app.state.engine
    engine.activate(name)
    return _listing(engine)


@router.get(
    "/{name}/export",
    responses={
        200: {"content": {BUNDLE_TYPE: {"schema": {"type": "string", "format": "binary"}}}},
        **errors(*AUTH_ERRORS, 404, 422),
    },
    response_class=Response,
    dependencies=[Depends(require_export_token)],
    summary="Download a version as a bundle (needs the token unless BIADAPT_OPEN_EXPORT)",
)
def export(request: Request, name: str = Name) -> Response:
    engine: Engine = request.app.state.engine
    data = engine.store.export_bundle(name)
    return Response(data, media_type=BUNDLE_TYPE, headers={"Content-Disposition": f'attachment; filename="{name}.tar"'})


@router.delete(
    "/{name}",
    response_model=schemas.CheckpointList,
    responses=errors(*AUTH_ERRORS, 404, 409, 422),
    dependencies=AUTH,
    summary="Delete a version that is not active",
)
def delete(request: Request, name: str = Name) -> schemas.CheckpointList:
    engine: Engine = request.app.state.engine
    engine.store.delete(name)
    return _listing(engine)
