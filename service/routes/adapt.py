"""POST /adapt (needs the token) and GET /adapt/{job_id}."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from client import schemas
from service import adaptation
from service.auth import require_token
from service.errors import ApiError

router = APIRouter(tags=["adaptation"])
ERRORS = {401: {"model": schemas.ErrorBody}, 403: {"model": schemas.ErrorBody}, 409: {"model": schemas.ErrorBody},
          422: {"model": schemas.ErrorBody}, 503: {"model": schemas.ErrorBody}}


@router.post("/adapt", response_model=schemas.AdaptJobOut, status_code=202, responses=ERRORS,
             dependencies=[Depends(require_token)], summary="Fine-tune on interaction results, in the background")
def adapt(body: schemas.AdaptRequest, request: Request) -> schemas.AdaptJobOut:
    """Starts fine-tuning the task's active version on the trials; the result is stored as a
    new version and made active when it is ready (unless ``activate`` is false)."""
    state = request.app.state
    return adaptation.job_out(state.engine, adaptation.start(state.engine, state.runner, body))


@router.get("/adapt/{job_id}", response_model=schemas.AdaptJobOut, responses={404: {"model": schemas.ErrorBody}},
            summary="Status, progress and resulting version of an adaptation job")
def adapt_status(job_id: str, request: Request) -> schemas.AdaptJobOut:
    state = request.app.state
    job = state.runner.get(job_id)
    if job is None:
        raise ApiError(404, f"unknown adapt job {job_id!r}", "job_id")
    return adaptation.job_out(state.engine, job)
