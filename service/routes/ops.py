"""Liveness, readiness and Prometheus metrics."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

router = APIRouter(tags=["operations"])


@router.get("/healthz", summary="Liveness: the process answers")
def healthz(request: Request) -> dict:
    engine = request.app.state.engine
    return {"status": "ok", "version": None, "active": engine.active(), "backbone": engine.backbone_label}


@router.get("/readyz", summary="Readiness: a checkpoint is active and the backbone loaded (else 503)")
def readyz(request: Request) -> JSONResponse:
    engine = request.app.state.engine
    problems = []
    if not engine.active():
        problems.append("no active checkpoint for any task")
    if engine.backbone_error:
        problems.append(f"backbone: {engine.backbone_error}")
    body = {"ready": not problems, "problems": problems, "version": None, "active": engine.active(), "backbone": engine.backbone_label}
    return JSONResponse(body, status_code=200 if not problems else 503)


@router.get("/metrics", summary="Prometheus metrics (text exposition)")
def metrics(request: Request) -> Response:
    state = request.app.state
    for status, n in state.runner.counts().items():
        state.metrics.jobs.labels(status).set(n)
    state.metrics.active.clear()
    for task, version in state.engine.active().items():
        state.metrics.active.labels(task, version).set(1)
    return Response(generate_latest(state.metrics.registry), media_type=CONTENT_TYPE_LATEST)
