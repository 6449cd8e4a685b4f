"""Bearer-token check for the calls that change state (/adapt, checkpoint changes)."""

from __future__ import annotations

import hmac

from fastapi import Request

from service.errors import ApiError


def require_token(request: Request) -> None:
    """FastAPI dependency: 401 without a token, 403 with a wrong one (or none configured)."""
    configured = request.app.state.settings.token
    header = request.headers.get("authorization", "")
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer" or not given:
        raise ApiError(401, "this call needs 'Authorization: Bearer <token>'", "authorization")
    if configured is None:
        raise ApiError(403, "state-changing calls are disabled: the server has no token (set BIADAPT_TOKEN)", "authorization")
    if not hmac.compare_digest(given.strip().encode(), configured.get_secret_value().encode()):
        raise ApiError(403, "wrong bearer token", "authorization")
