"""Thin client of the Bi-Adapt inference service: httpx, numpy and pydantic only."""

from client._calls import explicit_source, observed_source
from client.client import AsyncBiAdaptClient, BiAdaptClient
from client.errors import (
    AuthError,
    BadRequestError,
    BiAdaptError,
    ConflictError,
    NotFoundError,
    ServerError,
    TransportError,
    UnavailableError,
)
from client.plan import Plan, map_then_propose
from client.results import CandidatePair, InteractionRecord, MapResult, ProposedAction, ProposeResult

__all__ = [
    "AsyncBiAdaptClient",
    "AuthError",
    "BadRequestError",
    "BiAdaptClient",
    "BiAdaptError",
    "CandidatePair",
    "ConflictError",
    "InteractionRecord",
    "MapResult",
    "NotFoundError",
    "Plan",
    "ProposeResult",
    "ProposedAction",
    "ServerError",
    "TransportError",
    "UnavailableError",
    "explicit_source",
    "map_then_propose",
    "observed_source",
]
