"""The error responses routes declare in the OpenAPI document: every one has an ErrorBody."""

from __future__ import annotations

from contract import schemas

DESCRIPTIONS = {
    400: "the body cannot be parsed (e.g. not UTF-8)",
    401: "no bearer token",
    403: "wrong bearer token, or none configured",
    404: "unknown version or job",
    409: "conflicts with the store (name taken, version active)",
    413: "the body exceeds BIADAPT_MAX_BODY_BYTES",
    422: "a field is invalid or beyond its limit; `field` names it",
    503: "something the call needs is not available (no active checkpoint, no supporting set, ...)",
}
BODY_ERRORS = (400, 413, 422)
AUTH_ERRORS = (401, 403)


def errors(*statuses: int) -> dict:
    return {s: {"model": schemas.ErrorBody, "description": DESCRIPTIONS[s]} for s in sorted(set(statuses))}
