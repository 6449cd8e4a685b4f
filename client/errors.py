"""Exceptions of the client: each carries the HTTP status and the server's own message."""

from __future__ import annotations


class BiAdaptError(Exception):
    """Base class.  ``status`` is the HTTP status (None for transport failures)."""

    def __init__(self, message: str, status: int | None = None, field: str | None = None):
        super().__init__(message if status is None else f"[{status}] {message}")
        self.message = message
        self.status = status
        self.field = field


class BadRequestError(BiAdaptError):
    """400 / 413 / 422: the request was malformed; ``field`` names the culprit."""


class AuthError(BiAdaptError):
    """401 / 403: missing or wrong bearer token."""


class NotFoundError(BiAdaptError):
    """404: unknown checkpoint version or job."""


class ConflictError(BiAdaptError):
    """409: e.g. deleting the active version, or a name already taken."""


class UnavailableError(BiAdaptError):
    """503: the server lacks something (no active checkpoint, no supporting set, ...)."""


class ServerError(BiAdaptError):
    """Any other 5xx."""


class TransportError(BiAdaptError):
    """The server could not be reached (after the retries, for idempotent calls)."""


def error_for_status(status: int, message: str, field: str | None) -> BiAdaptError:
    if status in (401, 403):
        return AuthError(message, status, field)
    if status == 404:
        return NotFoundError(message, status, field)
    if status == 409:
        return ConflictError(message, status, field)
    if status == 503:
        return UnavailableError(message, status, field)
    if 400 <= status < 500:
        return BadRequestError(message, status, field)
    return ServerError(message, status, field)
