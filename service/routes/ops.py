"""Liveness, readiness and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, PlainTextResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from contract import schemas

router = APIRouter(tags=["operations"])


@router.get("/healthz", response_model=schemas.Health, summary="Liveness: the process answers")
def healthz(request: Request) -> schemas.Health:
    engine = request.app.state.engine
    return schemas.Health(status="ok", active=engine.active(), backbone=engine.backbone_label, device=engine.device)


@router.get(
    "/readyz",
    response_model=schemas.Readiness,
    responses={503: {"model": schemas.Readiness, "description": "not ready; `problems` says why"}},
    summary="Readiness: a checkpoint is active, the backbone loaded and nothing was skipped at start (else 503)",
)
def readyz(request: Request) -> JSONResponse:
    engine = request.app.state.engine
    problems = list(engine.start_problems)
    if not engine.active():
        problems.append("no active checkpoint for any task")
    if engine.backbone_error:
        problems.append(f"backbone: {engine.backbone_error}")
    body = schemas.Readiness(
        ready=not problems,
        problems=problems,
        active=engine.active(),
        backbone=engine.backbone_label,
        device=engine.device,
    )
    return JSONResponse(body.model_dump(), status_code=200 if not problems else 503)


@router.get(
    "/metrics",
    response_class=PlainTextResponse,
    summary="Prometheus metrics (text exposition)",
    responses={
        200: {"content": {"text/plain": {"schema": {"type": "string"}}}, "description": "Prometheus text format 0.0.4"}
    },
)
def metrics(request: Request) -> PlainTextResponse:
    state = request.app.state
    for status, n in state.runner.counts().items():
        state.metrics.jobs.labels(status).set(n)
    state.metrics.active.clear()
    for task, version in state.engine.active().items():
        state.metrics.active.labels(task, version).set(1)
    return PlainTextResponse(generate_latest(state.metrics.registry), media_type=CONTENT_TYPE_LATEST)
