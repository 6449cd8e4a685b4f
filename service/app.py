"""The FastAPI app factory: state, middleware, error handlers and the routers."""

from __future__ import annotations

import logging
import time
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

import biadapt
from contract.schemas import ErrorBody
from service.engine import Engine
from service.errors import ApiError
from service.jobs import JobRecords, JobRunner, ProcessJobRunner
from service.limits import BodySizeLimit
from service.metrics import Metrics
from service.routes import adapt, checkpoint, inference, ops
from service.settings import ServiceSettings
from service.store import VersionStore

log = logging.getLogger("biadapt.service")

DESCRIPTION = """Bi-Adapt inference service.

* `/map` maps contact pairs from the supporting set (or explicit sources) onto a target image;
* `/propose` ranks bimanual actions on a point cloud;
* `/adapt` fine-tunes the active checkpoint of a task on new interactions, in a worker process;
* `/checkpoint` lists, activates (rolls back), saves, exports, imports and deletes versions.

Arrays travel as `{dtype, shape, data}` with `data` the base64 of little-endian bytes.
`/adapt`, the checkpoint calls that change state and export need `Authorization: Bearer <token>`.
Limits on the work of one request are in the schemas (422 beyond).
Every response names the active versions and the backbone (in the body for JSON results, and
in the `X-BiAdapt-Active` and `X-BiAdapt-Backbone` headers always).
"""


def error_response(
    request: Request, status: int, message: str, field: str | None = None, headers: dict[str, str] | None = None
) -> JSONResponse:
    engine: Engine = request.app.state.engine
    if field and not message.startswith(f"{field}:"):
        message = f"{field}: {message}"
    body = ErrorBody(error=message, field=field, active=engine.active(), backbone=engine.backbone_label)
    return JSONResponse(body.model_dump(), status_code=status, headers=headers)


HTTP_METHODS = ("DELETE", "GET", "HEAD", "OPTIONS", "PATCH", "POST", "PUT")


def _allowed_methods(request: Request) -> str:
    """Every method some route serves at the request's path, asked of the routes themselves
    (Starlette's own Allow names the first matching route's alone; /checkpoint/{name} has two)."""
    routes = request.app.router.routes
    return ", ".join(
        m
        for m in HTTP_METHODS
        if any(route.matches({**request.scope, "method": m})[0] == Match.FULL for route in routes)
    )


def _field_of(loc: tuple) -> str:
    parts = (
        [str(p) for p in loc[1:]] if loc and loc[0] in ("body", "query", "path", "header") else [str(p) for p in loc]
    )
    return ".".join(parts) or "body"


def served_headers(engine: Engine) -> dict[str, str]:
    """Active versions and backbone as headers.  Tasks, names and the backbone are all
    validated against ASCII patterns; ``ascii`` keeps the header safe whatever happens."""
    active = ",".join(f"{t}={v}" for t, v in engine.active().items())
    return {"X-BiAdapt-Active": ascii(active)[1:-1], "X-BiAdapt-Backbone": ascii(engine.backbone_label)[1:-1]}


def create_app(settings: ServiceSettings | None = None, runner: JobRunner | None = None) -> FastAPI:
    settings = settings or ServiceSettings()
    store = VersionStore(settings.checkpoint_dir)
    engine = Engine(settings, store)
    runner = runner or ProcessJobRunner(
        JobRecords(store.jobs_dir, settings.jobs_kept),
        settings.adapt_workers,
        settings.adapt_niceness,
        settings.adapt_threads,
    )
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
        response.headers.update(served_headers(engine))
        return response

    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)

    @app.exception_handler(ApiError)
    async def api_error(request: Request, err: ApiError):
        return error_response(request, err.status, err.message, err.field)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, err: RequestValidationError):
        first = err.errors()[0] if err.errors() else {"loc": ("body",), "msg": "invalid request"}
        if first.get("type") == "json_invalid":  # its loc holds the character offset, not a field
            offset = first.get("loc", ("body", "?"))[-1]
            return error_response(request, 422, f"body: not valid JSON (at character {offset})", "body")
        field = _field_of(tuple(first.get("loc", ())))
        return error_response(request, 422, f"{field}: {first.get('msg', 'invalid')}", field)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, err: StarletteHTTPException):
        field = "body" if err.status_code == 400 else None
        headers = dict(err.headers or {})
        if err.status_code == 405:  # RFC 9110 15.5.6: a 405 must list the target's methods
            headers["Allow"] = _allowed_methods(request)
        return error_response(request, err.status_code, str(err.detail), field, headers=headers)

    @app.exception_handler(Exception)
    async def internal_error(request: Request, err: Exception):
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return error_response(request, 500, "internal error (logged by the server)")

    for router in (ops.router, inference.router, adapt.router, checkpoint.router):
        app.include_router(router)
    return app
