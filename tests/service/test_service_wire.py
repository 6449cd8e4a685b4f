"""Wire encoding: exact round trips, and every malformed array named in its error."""

import base64

import numpy as np
import pytest

from contract.wire import WireArray, WireError, decode_array, encode_array


@pytest.mark.parametrize("dtype", ["bool", "uint8", "int32", "int64", "float32", "float64"])
def test_round_trip_is_exact(dtype):
    a = (np.random.default_rng(0).normal(size=(4, 5, 3)) * 1000).astype(dtype)
    wire = WireArray.model_validate_json(encode_array(a).model_dump_json())
    b = decode_array(wire, "x")
    assert b.dtype == a.dtype and b.shape == a.shape and np.array_equal(a, b)


def test_big_endian_input_is_sent_little_endian():
    a = np.arange(6, dtype=">f4").reshape(2, 3)
    wire = encode_array(a)
    assert base64.b64decode(wire.data) == np.arange(6, dtype="<f4").tobytes()
    assert np.array_equal(decode_array(wire, "x"), a)


def test_unsupported_dtype_is_refused():
    with pytest.raises(TypeError, match="complex128"):
        encode_array(np.zeros(3, complex))


@pytest.mark.parametrize(
    "wire, checks, message",
    [
        (encode_array(np.zeros((5, 2), np.float32)), {"shape": (None, 3)}, "does not match"),
        (encode_array(np.zeros((5, 3), np.uint8)), {"dtypes": ("float32",)}, "dtype uint8"),
        (encode_array(np.array([[0, np.nan, 0]], np.float32)), {}, "NaN or Inf"),
        (encode_array(np.array([[0, np.inf, 0]], np.float64)), {}, "NaN or Inf"),
        (WireArray(dtype="float32", shape=[2, 3], data="!!!"), {}, "base64"),
        (WireArray(dtype="float32", shape=[2, 3], data=base64.b64encode(b"\0" * 20).decode()), {}, "needs 24"),
        (WireArray(dtype="float32", shape=[10**9, 3], data=""), {}, "needs"),
        (WireArray(dtype="float32", shape=[1, 3], data="A" * 10_000), {}, "longer than"),
        (encode_array(np.zeros((0, 3), np.float32)), {"min_rows": 1}, "at least 1"),
    ],
)
def test_malformed_arrays_name_the_field(wire, checks, message):
    with pytest.raises(WireError, match=message) as err:
        decode_array(wire, "body.points", **checks)
    assert err.value.field == "body.points"
