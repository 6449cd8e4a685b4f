"""/checkpoint: list, show, activate (= roll back), save, export, import, delete.
Everything that changes state needs the token."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Query, Request, Response
from starlette.concurrency import run_in_threadpool

from client import schemas
from service import modelapi
from service.auth import require_token
from service.engine import Engine
from service.errors import ApiError
from service.store import META_FILE, MODEL_FILE, VersionInfo, validate_name
from service.validation import task_name

router = APIRouter(prefix="/checkpoint", tags=["checkpoints"])
ERRORS = {401: {"model": schemas.ErrorBody}, 403: {"model": schemas.ErrorBody}, 404: {"model": schemas.ErrorBody},
          409: {"model": schemas.ErrorBody}, 422: {"model": schemas.ErrorBody}}
AUTH = [Depends(require_token)]
BUNDLE_TYPE = "application/x-tar"


def _info(engine: Engine, v: VersionInfo) -> schemas.CheckpointInfo:
    return schemas.CheckpointInfo(name=v.name, task=v.task, is_active=engine.active().get(v.task or "") == v.name, created=v.created, meta=v.meta)


def _listing(engine: Engine) -> schemas.CheckpointList:
    versions = [_info(engine, v) for v in engine.store.list()]
    return schemas.CheckpointList(versions=versions, active=engine.active(), backbone=engine.backbone_label)


def _one(engine: Engine, v: VersionInfo) -> schemas.CheckpointOut:
    return schemas.CheckpointOut(checkpoint=_info(engine, v), version=engine.active().get(v.task or ""), active=engine.active(), backbone=engine.backbone_label)


@router.get("", response_model=schemas.CheckpointList, summary="All versions with their metadata, and the active ones")
def list_versions(request: Request) -> schemas.CheckpointList:
    return _listing(request.app.state.engine)


@router.post("/save", response_model=schemas.CheckpointOut, status_code=201, responses=ERRORS, dependencies=AUTH,
             summary="Store the active model of a task again under a new name")
def save(body: schemas.SaveRequest, request: Request) -> schemas.CheckpointOut:
    engine: Engine = request.app.state.engine
    loaded = engine.model_for(task_name(body.task))
    save_fn = modelapi.resolve("save_checkpoint")
    meta = {**{k: v for k, v in engine.store.get(loaded.name).meta.items() if k not in ("task", "config", "format", "code_version")},
            "saved_from": loaded.name, "note": body.note}
    info = engine.store.create(body.name, lambda d: save_fn(loaded.model, d, meta), check=modelapi.resolve("load_checkpoint"))
    return _one(engine, info)


@router.post("/import", response_model=schemas.CheckpointOut, status_code=201, responses=ERRORS, dependencies=AUTH,
             openapi_extra={"requestBody": {"content": {BUNDLE_TYPE: {"schema": {"type": "string", "format": "binary"}}}, "required": True}},
             summary="Add a version from a bundle (tar of model.safetensors + meta.json)")
async def import_bundle(request: Request, name: str = Query(description="name of the new version")) -> schemas.CheckpointOut:
    engine: Engine = request.app.state.engine
    validate_name(name)
    files = engine.store.read_bundle(await request.body())

    def write(d):
        for fname in (MODEL_FILE, META_FILE):
            (d / fname).write_bytes(files[fname])

    def check(d):
        try:
            modelapi.resolve("load_checkpoint")(d)
        except ApiError:
            raise
        except Exception as err:  # noqa: BLE001 - anything unloadable is the uploader's error
            raise ApiError(422, f"body: the bundle is not a loadable checkpoint: {err}", "body") from None

    info = await run_in_threadpool(engine.store.create, name, write, check)
    return _one(engine, info)


@router.get("/{name}", response_model=schemas.CheckpointOut, responses=ERRORS, summary="One version's metadata")
def show(name: str, request: Request) -> schemas.CheckpointOut:
    engine: Engine = request.app.state.engine
    return _one(engine, engine.store.get(name))


@router.post("/{name}/activate", response_model=schemas.CheckpointList, responses=ERRORS, dependencies=AUTH,
             summary="Make a version active for its task (also how to roll back)")
def activate(name: str, request: Request) -> schemas.CheckpointList:
    engine: Engine = request.app.state.engine
    engine.activate(name)
    return _listing(engine)


@router.get("/{name}/export", responses={200: {"content": {BUNDLE_TYPE: {}}}, **ERRORS}, summary="Download a version as a bundle")
def export(name: str, request: Request) -> Response:
    engine: Engine = request.app.state.engine
    data = engine.store.export_bundle(name)
    return Response(data, media_type=BUNDLE_TYPE, headers={"Content-Disposition": f'attachment; filename="{validate_name(name)}.tar"'})


@router.delete("/{name}", response_model=schemas.CheckpointList, responses=ERRORS, dependencies=AUTH,
               summary="Delete a version that is not active")
def delete(name: str, request: Request) -> schemas.CheckpointList:
    engine: Engine = request.app.state.engine
    engine.store.delete(name)
    return _listing(engine)
