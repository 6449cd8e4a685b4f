"""POST /adapt (needs the token) and GET /adapt/{job_id}."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Request

from contract import schemas
from service import adaptation
from service.auth import require_token
from service.errors import ApiError
from service.routes.responses import AUTH_ERRORS, BODY_ERRORS, errors

router = APIRouter(tags=["adaptation"])


@router.post(
    "/adapt",
    response_model=schemas.AdaptJobOut,
    status_code=202,
    responses=errors(*BODY_ERRORS, *AUTH_ERRORS, 404, 409, 503),
    dependencies=[Depends(require_token)],
    summary="Fine-tune on interaction results, in a worker process",
)
def adapt(body: schemas.AdaptRequest, request: Request) -> schemas.AdaptJobOut:
    """Starts fine-tuning the task's active version on the trials; the result is stored as a
    new version and made active when it is ready (unless ``activate`` is false)."""
    state = request.app.state
    return adaptation.job_out(state.engine, adaptation.start(state.engine, state.runner, body))


@router.get(
    "/adapt/{job_id}",
    response_model=schemas.AdaptJobOut,
    responses=errors(404, 422),
    summary="Status, progress and resulting version of an adaptation job (kept across restarts)",
)
def adapt_status(request: Request, job_id: str = Path(pattern=schemas.JOB_ID_PATTERN)) -> schemas.AdaptJobOut:
    state = request.app.state
    job = state.runner.get(job_id)
    if job is None:
        raise ApiError(404, f"unknown adapt job {job_id!r}", "job_id")
    return adaptation.job_out(state.engine, job)
