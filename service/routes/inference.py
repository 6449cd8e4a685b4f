"""POST /map and POST /propose (synchronous handlers: they run on the thread pool)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from contract import schemas
from service import inference
from service.routes.responses import BODY_ERRORS, errors

router = APIRouter(tags=["inference"])
ERRORS = errors(*BODY_ERRORS, 404, 503)  # 404: a `version` the store does not hold


@router.post(
    "/map", response_model=schemas.MapResponse, responses=ERRORS, summary="Candidate contact pairs on a target image"
)
def map_contacts(body: schemas.MapRequest, request: Request) -> schemas.MapResponse:
    """Maps the supporting set's (or the explicit sources') contact pixels onto the target,
    back-projects them and snaps them to the target cloud."""
    return inference.map_contacts(request.app.state.engine, body)


@router.post(
    "/propose",
    response_model=schemas.ProposeResponse,
    responses=ERRORS,
    summary="Ranked bimanual actions on a point cloud",
)
def propose(body: schemas.ProposeRequest, request: Request) -> schemas.ProposeResponse:
    """Proposes and scores gripper action pairs with the task's active checkpoint, on the
    given candidate contact pairs (from /map) or on the network's own affordance."""
    return inference.propose(request.app.state.engine, body)
