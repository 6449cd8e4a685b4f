"""The FastAPI app factory: state, middleware, error handlers and the routers."""

from __future__ import annotations

import logging
import time
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

import biadapt
from client.schemas import ErrorBody
from service.engine import Engine
from service.errors import ApiError
from service.jobs import JobRunner, ThreadJobRunner
from service.limits import BodySizeLimit
from service.metrics import Metrics
from service.routes import adapt, checkpoint, inference, ops
from service.settings import ServiceSettings
from service.store import VersionStore

log = logging.getLogger("biadapt.service")

DESCRIPTION = """Bi-Adapt inference service.

* `/map` maps contact pairs from the supporting set (or explicit sources) onto a target image;
* `/propose` ranks bimanual actions on a point cloud;
* `/adapt` fine-tunes the active checkpoint of a task on new interactions, in the background;
* `/checkpoint` lists, activates (rolls back), saves, exports, imports and deletes versions.

Arrays travel as `{dtype, shape, data}` with `data` the base64 of little-endian bytes.
`/adapt` and the checkpoint calls that change state need `Authorization: Bearer <token>`.
Every response names the active versions and the backbone (in the body for JSON results, and
in the `X-BiAdapt-Active` and `X-BiAdapt-Backbone` headers always).
"""


def error_response(request: Request, status: int, message: str, field: str | None = None) -> JSONResponse:
    engine: Engine = request.app.state.engine
    if field and not message.startswith(f"{field}:"):
        message = f"{field}: {message}"
    body = ErrorBody(error=message, field=field, active=engine.active(), backbone=engine.backbone_label)
    return JSONResponse(body.model_dump(), status_code=status)


def _field_of(loc: tuple) -> str:
    parts = [str(p) for p in loc if p != "body"]
    return ".".join(parts) or "body"


def create_app(settings: ServiceSettings | None = None, runner: JobRunner | None = None) -> FastAPI:
    settings = settings or ServiceSettings()
    store = VersionStore(settings.checkpoint_dir)
    engine = Engine(settings, store)
    runner = runner or ThreadJobRunner(settings.adapt_workers, settings.jobs_kept)
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if settings.torch_threads is not None:
            import torch

            torch.set_num_threads(settings.torch_threads)
        engine.start()
        log.info("serving versions %s with backbone %s", engine.active(), engine.backbone_label)
        yield
        runner.shutdown()

    app = FastAPI(title="Bi-Adapt", version=biadapt.__version__, description=DESCRIPTION, lifespan=lifespan)
    app.state.settings, app.state.store, app.state.engine = settings, store, engine
    app.state.runner, app.state.metrics = runner, metrics

    @app.middleware("http")
    async def served_headers_and_metrics(request: Request, call_next):
        start = time.perf_counter()
        response = await call_next(request)
        route = getattr(request.scope.get("route"), "path", "unmatched")
        metrics.requests.labels(route, request.method, str(response.status_code)).inc()
        metrics.latency.labels(route).observe(time.perf_counter() - start)
        response.headers["X-BiAdapt-Active"] = ",".join(f"{t}={v}" for t, v in engine.active().items())
        response.headers["X-BiAdapt-Backbone"] = engine.backbone_label
        return response

    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)

    @app.exception_handler(ApiError)
    async def api_error(request: Request, err: ApiError):
        return error_response(request, err.status, err.message, err.field)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, err: RequestValidationError):
        first = err.errors()[0] if err.errors() else {"loc": ("body",), "msg": "invalid request"}
        field = _field_of(tuple(first.get("loc", ())))
        return error_response(request, 422, f"{field}: {first.get('msg', 'invalid')}", field)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, err: StarletteHTTPException):
        return error_response(request, err.status_code, str(err.detail))

    @app.exception_handler(Exception)
    async def internal_error(request: Request, err: Exception):
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return error_response(request, 500, f"internal error: {type(err).__name__}: {err}")

    for router in (ops.router, inference.router, adapt.router, checkpoint.router):
        app.include_router(router)
    return app
