"""Arrays on the wire: base64 of little-endian, C-order bytes, with dtype and shape.

Exact (no float formatting) and about 1.33x the raw size, inside ordinary JSON.  The client
encodes with :func:`encode_array`; the server decodes with :func:`decode_array`, which checks
everything a caller can get wrong and names the field in its error.
"""

from __future__ import annotations

import base64
import binascii
import math
from typing import Literal, cast

import numpy as np
from pydantic import BaseModel, Field

WireDtype = Literal["bool", "uint8", "int32", "int64", "float32", "float64"]
FLOAT_DTYPES: tuple[str, ...] = ("float32", "float64")
INT_DTYPES: tuple[str, ...] = ("int32", "int64")


class WireArray(BaseModel):
    """An n-d array: ``data`` is base64 of ``prod(shape) * itemsize`` little-endian bytes."""

    dtype: WireDtype
    shape: list[int] = Field(max_length=8)
    data: str


class WireError(ValueError):
    """A malformed array; ``field`` names it (dotted path, as in the request body)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def encode_array(array: np.ndarray) -> WireArray:
    """numpy -> WireArray, keeping the dtype (which must be one of ``WireDtype``)."""
    a = np.asarray(array)
    name = a.dtype.name
    if name not in WireDtype.__args__:  # type: ignore[attr-defined]
        raise TypeError(f"cannot send dtype {name}; use one of {', '.join(WireDtype.__args__)}")  # type: ignore[attr-defined]
    raw = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes()
    return WireArray(dtype=cast(WireDtype, name), shape=list(a.shape), data=base64.b64encode(raw).decode("ascii"))


def decode_array(
    wire: WireArray,
    field: str,
    *,
    dtypes: tuple[str, ...] | None = None,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
    min_rows: int = 0,
) -> np.ndarray:
    """WireArray -> numpy, checked.

    ``shape`` is a pattern (``None`` = any length), ``dtypes`` the accepted dtypes,
    ``finite`` rejects NaN/Inf in float arrays and ``min_rows`` a too-short first axis.
    """
    if dtypes is not None and wire.dtype not in dtypes:
        raise WireError(field, f"dtype {wire.dtype} not accepted; expected {' or '.join(dtypes)}")
    if any(n < 0 for n in wire.shape):
        raise WireError(field, f"negative dimension in shape {wire.shape}")
    if shape is not None:
        pattern = "(" + ", ".join("N" if n is None else str(n) for n in shape) + ")"
        if len(wire.shape) != len(shape) or any(
            p is not None and p != n for p, n in zip(shape, wire.shape, strict=True)
        ):
            raise WireError(field, f"shape {tuple(wire.shape)} does not match {pattern}")
    if wire.shape and wire.shape[0] < min_rows:
        raise WireError(field, f"has {wire.shape[0]} rows; at least {min_rows} required")
    dtype = np.dtype(wire.dtype).newbyteorder("<")
    expected = math.prod(wire.shape) * dtype.itemsize
    if len(wire.data) > 4 * (expected // 3 + 1) + 4:  # cheap guard before decoding
        raise WireError(field, f"data is longer than shape {tuple(wire.shape)} allows")
    try:
        raw = base64.b64decode(wire.data, validate=True)
    except (binascii.Error, ValueError):
        raise WireError(field, "data is not valid base64") from None
    if len(raw) != expected:
        raise WireError(field, f"data has {len(raw)} bytes; shape {tuple(wire.shape)} of {wire.dtype} needs {expected}")
    array = np.frombuffer(raw, dtype=dtype).reshape(wire.shape).astype(wire.dtype, copy=True)
    if finite and wire.dtype in FLOAT_DTYPES and not np.isfinite(array).all():
        raise WireError(field, "contains NaN or Inf")
    return array
