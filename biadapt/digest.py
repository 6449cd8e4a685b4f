"""One content digest for the caches that must never serve one input's result for another:
the evaluation's rendered observations and the server's target descriptions."""

from __future__ import annotations

import hashlib

import numpy as np


def digest(*parts: bytes | str | np.ndarray) -> str:
    """SHA-256 of the parts, each length-prefixed (so no two part lists collide by
    concatenation); an array counts with its dtype and shape, not only its bytes."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            chunks = [f"{part.dtype.str}{part.shape}".encode(), np.ascontiguousarray(part).tobytes()]
        else:
            chunks = [part.encode() if isinstance(part, str) else part]
        for data in chunks:
            h.update(len(data).to_bytes(8, "little"))
            h.update(data)
    return h.hexdigest()
