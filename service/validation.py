"""Request bodies -> checked numpy arrays.  Every failure is a 422 naming the field."""

from __future__ import annotations

import numpy as np

from biadapt.tasks import get_task
from contract.wire import FLOAT_DTYPES, WireArray, WireError, decode_array
from service.errors import bad_input


def task_name(task: str, field: str = "task") -> str:
    try:
        return get_task(task).name
    except ValueError as err:
        raise bad_input(field, str(err)) from None


def array(wire: WireArray, field: str, **checks) -> np.ndarray:
    try:
        return decode_array(wire, field, **checks)
    except WireError as err:
        raise bad_input(err.field, err.message) from None


def float32(values, field: str) -> np.ndarray:
    """As float32, refusing values that overflow it (finite float64 can become Inf)."""
    with np.errstate(over="ignore"):
        out = np.asarray(values, dtype=np.float64).astype(np.float32)
    if not np.isfinite(out).all():
        raise bad_input(field, f"values beyond float32 (|x| > {float(np.finfo(np.float32).max):.3g}) or non-finite")
    return out


def float_array(wire: WireArray, field: str, shape: tuple[int | None, ...], min_rows: int = 0) -> np.ndarray:
    """A float wire array of ``shape``, as finite float32."""
    return float32(array(wire, field, dtypes=FLOAT_DTYPES, shape=shape, min_rows=min_rows), field)


def cloud(wire: WireArray, field: str) -> np.ndarray:
    """(N, 3) finite float32 world points, N >= 1."""
    if wire.shape[:1] == [0]:
        raise bad_input(field, "the point cloud is empty")
    return float_array(wire, field, shape=(None, 3), min_rows=1)


def point(values: list[float], field: str) -> np.ndarray:
    """A 3-vector (its length is checked by the schema) that fits float32."""
    float32(values, field)
    return np.asarray(values, dtype=np.float64)


def rotation(matrix: list[list[float]], field: str, tol: float = 1e-3) -> np.ndarray:
    """A proper rotation; the schema has already checked it is 3 lists of 3 numbers."""
    r = np.asarray(matrix, dtype=np.float64)
    if r.shape != (3, 3):
        raise bad_input(field, f"a rotation is 3x3; got shape {r.shape}")
    if not np.allclose(r.T @ r, np.eye(3), atol=tol) or np.linalg.det(r) < 0:
        raise bad_input(field, "not a rotation matrix (columns must be orthonormal, det +1)")
    return r


def image_set(
    rgb: WireArray, depth: WireArray | None, intrinsics: WireArray | None, mask: WireArray | None, prefix: str
) -> dict:
    """RGB (H, W, 3) uint8 with a matching depth (H, W), intrinsics (3, 3) and mask (H, W)."""
    out = {"rgb": array(rgb, f"{prefix}rgb", dtypes=("uint8",), shape=(None, None, 3))}
    h, w = out["rgb"].shape[:2]
    if h < 2 or w < 2:
        raise bad_input(f"{prefix}rgb", f"image of {h}x{w} pixels is too small")
    if depth is not None:
        d = float_array(depth, f"{prefix}depth", shape=(h, w))
        if (d < 0).any():
            raise bad_input(f"{prefix}depth", "negative depth")
        out["depth"] = d
    if intrinsics is not None:
        k = float_array(intrinsics, f"{prefix}intrinsics", shape=(3, 3))
        if not (k[0, 0] > 0 and k[1, 1] > 0 and np.allclose(k[2], [0, 0, 1])):
            raise bad_input(f"{prefix}intrinsics", "not a pinhole matrix (fx, fy > 0, last row 0 0 1)")
        out["intrinsics"] = k
    if mask is not None:
        m = array(mask, f"{prefix}mask", dtypes=("uint8", "bool"), shape=(h, w))
        out["mask"] = m.astype(np.uint8)
    return out


def object_mask(mask: np.ndarray, field: str) -> np.ndarray:
    """A target's mask must be an object mask (0/1): part labels are simulator ground truth,
    and accepting them would let a caller hand the mapper what a robot does not have."""
    if mask.size and int(mask.max()) > 1:
        raise bad_input(
            field,
            f"must be an object mask (bool, or uint8 0/1); it has value {int(mask.max())}: part labels are "
            "not accepted at test time (send mask > 0)",
        )
    return mask.astype(bool)


def extrinsics(wire: WireArray, field: str = "extrinsics") -> np.ndarray:
    t = float_array(wire, field, shape=(4, 4))
    if not np.allclose(t[3], [0, 0, 0, 1]):
        raise bad_input(field, "a camera-to-world transform has last row 0 0 0 1")
    rotation(t[:3, :3].tolist(), field, tol=1e-3)
    return t


def pixel(uv: list[float], hw: tuple[int, int], field: str) -> np.ndarray:
    h, w = hw
    u, v = uv
    if not (0 <= u < w and 0 <= v < h):
        raise bad_input(field, f"pixel ({u}, {v}) is outside the {w}x{h} image")
    return np.array([u, v], dtype=np.float64)
