"""Bearer-token check for the calls that change state (/adapt, checkpoint changes) and for
export (it hands out the weights)."""

from __future__ import annotations

import hmac

from fastapi import Request

from service.errors import ApiError


def require_token(request: Request) -> None:
    """FastAPI dependency: 401 without a token, 403 with a wrong one (or none configured).
    The scheme is case-insensitive (RFC 7235); the token is compared byte for byte, in
    constant time, with nothing stripped."""
    configured = request.app.state.settings.token
    header = request.headers.get("authorization", "")
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer" or not given:
        raise ApiError(401, "this call needs 'Authorization: Bearer <token>'", "authorization")
    if configured is None:
        raise ApiError(
            403, "state-changing calls are disabled: the server has no token (set BIADAPT_TOKEN)", "authorization"
        )
    # Header values arrive as latin-1 text; their bytes are what the client sent.
    if not hmac.compare_digest(given.encode("latin-1"), configured.get_secret_value().encode("utf-8")):
        raise ApiError(403, "wrong bearer token", "authorization")


def require_export_token(request: Request) -> None:
    """The token, unless BIADAPT_OPEN_EXPORT opens export (for a trusted network)."""
    if not request.app.state.settings.open_export:
        require_token(request)
