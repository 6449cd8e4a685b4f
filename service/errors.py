"""The one exception type routes raise: a status, a message, and the field it is about."""

from __future__ import annotations


class ApiError(Exception):
    def __init__(self, status: int, message: str, field: str | None = None):
        super().__init__(message)
        self.status = status
        self.message = message
        self.field = field

    def __reduce__(self):  # picklable, to travel back from a worker process
        return (type(self), (self.status, self.message, self.field))


def bad_input(field: str, message: str) -> ApiError:
    return ApiError(422, f"{field}: {message}", field)


def unavailable(what: str) -> ApiError:
    return ApiError(503, f"not available: {what}")
