"""A table of malformed requests: each gets its 4xx naming the field; the server stays up."""

import io
import json
import pickle
import tarfile

import httpx
import numpy as np
import pytest

from contract.wire import encode_array

from service_helpers import TASK, TOKEN, observation

OBS = observation()


def wire(a) -> dict:
    return encode_array(np.asarray(a)).model_dump()


def propose_body(**changes) -> dict:
    return {"points": wire(OBS.points), "task": TASK, "n_samples": 2, "top_k": 1, **changes}


def map_body(**changes) -> dict:
    body = {
        "rgb": wire(OBS.rgb),
        "depth": wire(OBS.depth),
        "intrinsics": wire(OBS.intrinsics),
        "extrinsics": wire(OBS.cam_to_world),
        "mask": wire(OBS.mask),
        "task": TASK,
        "k": 1,
    }
    return {**body, **changes}


def source(**changes) -> dict:
    return {
        "rgb": wire(OBS.rgb),
        "depth": wire(OBS.depth),
        "intrinsics": wire(OBS.intrinsics),
        "mask": wire(OBS.part_mask),
        "uv1": [10, 10],
        "uv2": [20, 20],
        **changes,
    }


def adapt_body(**changes) -> dict:
    trial = {
        "points": wire(OBS.points),
        "p1": [0, 0, 0],
        "R1": np.eye(3).tolist(),
        "p2": [0, 0, 0],
        "R2": np.eye(3).tolist(),
        "success": True,
    }
    return {
        "category": "syn-pliers",
        "task": TASK,
        "interactions": [{**trial, **changes.pop("trial", {})}],
        "steps": 1,
        **changes,
    }


def tar_of(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


NAN_POINTS = OBS.points.copy()
NAN_POINTS[3, 1] = np.nan
BAD_B64 = {"dtype": "float32", "shape": [2, 3], "data": "not base64!"}
META = json.dumps({"format": "biadapt-perception", "task": TASK, "config": {}}).encode()

CASES = [
    # (id, method, path, json body | raw bytes, expected status, field named in the error)
    ("points wrong shape", "POST", "/propose", propose_body(points=wire(OBS.points[:, :2])), 422, "points"),
    ("points wrong dtype", "POST", "/propose", propose_body(points=wire(OBS.points.astype(np.uint8))), 422, "points"),
    ("points NaN", "POST", "/propose", propose_body(points=wire(NAN_POINTS)), 422, "points"),
    ("points empty", "POST", "/propose", propose_body(points=wire(np.zeros((0, 3), np.float32))), 422, "points"),
    ("points bad base64", "POST", "/propose", propose_body(points=BAD_B64), 422, "points"),
    (
        "points byte count",
        "POST",
        "/propose",
        propose_body(points={**wire(OBS.points[:4]), "shape": [5, 3]}),
        422,
        "points",
    ),
    ("too few points for the model", "POST", "/propose", propose_body(points=wire(OBS.points[:10])), 422, None),
    (
        "candidates Inf",
        "POST",
        "/propose",
        propose_body(candidates=wire(np.full((1, 2, 3), np.inf, np.float32))),
        422,
        "candidates",
    ),
    (
        "candidates shape",
        "POST",
        "/propose",
        propose_body(candidates=wire(np.zeros((1, 3, 3), np.float32))),
        422,
        "candidates",
    ),
    ("unknown task", "POST", "/propose", propose_body(task="juggling"), 422, "task"),
    ("no model for task", "POST", "/propose", propose_body(task="capping"), 503, "task"),
    ("n_samples zero", "POST", "/propose", propose_body(n_samples=0), 422, "n_samples"),
    ("unknown field", "POST", "/propose", propose_body(colour="red"), 422, "colour"),
    ("missing field", "POST", "/propose", {"task": TASK}, 422, "points"),
    ("not JSON", "POST", "/propose", b"{not json", 422, "body"),  # FastAPI's 422, as docs/contracts.md says
    ("depth shape mismatch", "POST", "/map", map_body(depth=wire(OBS.depth[:50])), 422, "depth"),
    ("rgb dtype", "POST", "/map", map_body(rgb=wire(OBS.rgb.astype(np.float32))), 422, "rgb"),
    (
        "intrinsics not pinhole",
        "POST",
        "/map",
        map_body(intrinsics=wire(np.zeros((3, 3), np.float32))),
        422,
        "intrinsics",
    ),
    ("extrinsics not rigid", "POST", "/map", map_body(extrinsics=wire(np.ones((4, 4), np.float32))), 422, "extrinsics"),
    ("empty mask", "POST", "/map", map_body(mask=wire(np.zeros_like(OBS.mask))), 422, "mask"),
    ("part-labelled mask", "POST", "/map", map_body(mask=wire(OBS.part_mask)), 422, "mask"),
    ("k zero", "POST", "/map", map_body(k=0), 422, "k"),
    ("too many perturbed candidates", "POST", "/map", map_body(k=40, perturbations=1), 422, "perturbations"),
    ("unknown distinct_by", "POST", "/map", map_body(distinct_by="category"), 422, "distinct_by"),
    ("source pixel out of range", "POST", "/map", map_body(sources=[source(uv1=[500, 3])]), 422, "sources.0.uv1"),
    ("source pixel negative", "POST", "/map", map_body(sources=[source(uv2=[3, -1])]), 422, "sources.0.uv2"),
    (
        "source NaN pixel",
        "POST",
        "/map",
        json.dumps(map_body(sources=[source(uv1=[float("nan"), 3])])).encode(),
        422,
        "sources.0.uv1.0",
    ),
    (
        "trial rotation invalid",
        "POST",
        "/adapt",
        adapt_body(trial={"R1": (2 * np.eye(3)).tolist()}),
        422,
        "interactions.0.R1",
    ),
    (
        "trial NaN point",
        "POST",
        "/adapt",
        json.dumps(adapt_body(trial={"p2": [0, float("nan"), 0]})).encode(),
        422,
        "interactions.0.p2.1",
    ),
    (
        "trial empty cloud",
        "POST",
        "/adapt",
        adapt_body(trial={"points": wire(np.zeros((0, 3), np.float32))}),
        422,
        "interactions.0.points",
    ),
    ("no trials", "POST", "/adapt", {**adapt_body(), "interactions": []}, 422, "interactions"),
    ("category is a path", "POST", "/adapt", adapt_body(category="../x"), 422, "category"),
    ("adapt name is a path", "POST", "/adapt", adapt_body(name="../../etc"), 422, "name"),
    ("unknown version", "POST", "/checkpoint/nope/activate", None, 404, "name"),
    ("version name with dots", "POST", "/checkpoint/..evil/activate", None, 422, "name"),
    ("hidden version name", "GET", "/checkpoint/.tmp-x", None, 422, "name"),
    ("unknown job", "GET", "/adapt/" + "0" * 32, None, 404, "job_id"),
    ("malformed job id", "GET", "/adapt/0123", None, 422, "job_id"),
    ("delete active version", "DELETE", "/checkpoint/v1", None, 409, "name"),
    ("save over existing name", "POST", "/checkpoint/save", {"name": "v2", "task": TASK}, 409, "name"),
    (
        "import name is a path",
        "POST",
        "/checkpoint/import?name=../x",
        tar_of({"model.safetensors": b"", "meta.json": META}),
        422,
        "name",
    ),
    ("import not a tar", "POST", "/checkpoint/import?name=junk", b"hello", 422, "body"),
    (
        "import extra member",
        "POST",
        "/checkpoint/import?name=junk",
        tar_of({"model.safetensors": b"x", "meta.json": META, "run.sh": b"rm -rf /"}),
        422,
        "body",
    ),
    (
        "import path member",
        "POST",
        "/checkpoint/import?name=junk",
        tar_of({"../model.safetensors": b"x", "meta.json": META}),
        422,
        "body",
    ),
    (
        "import pickle as weights",
        "POST",
        "/checkpoint/import?name=junk",
        tar_of({"model.safetensors": pickle.dumps({"w": [1, 2]}), "meta.json": META}),
        422,
        "body",
    ),
    ("oversized body", "POST", "/propose", b"x" * (3 * 2**20), 413, "body"),
    ("unknown route", "GET", "/nowhere", None, 404, None),
]


@pytest.mark.parametrize("method, path, body, status, field", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gets_4xx_naming_the_field(server, client, method, path, body, status, field):
    """... and leaves the store as it was: no version added, none activated."""
    before = client.checkpoints()
    headers = {"Authorization": f"Bearer {TOKEN}"}
    if isinstance(body, bytes):
        response = httpx.request(
            method, server.url + path, content=body, headers={**headers, "content-type": "application/json"}, timeout=60
        )
    else:
        response = httpx.request(method, server.url + path, json=body, headers=headers, timeout=60)
    assert response.status_code == status, response.text
    error = response.json()
    assert error["error"] and "backbone" in error and "active" in error
    if field is not None:
        assert error["field"] == field and field in error["error"]
    assert httpx.get(server.url + "/healthz").status_code == 200
    after = client.checkpoints()
    assert after.active == before.active and {v.name for v in after.versions} == {v.name for v in before.versions}


@pytest.mark.parametrize(
    "method, path, allowed",
    [("PUT", "/healthz", {"GET"}), ("GET", "/propose", {"POST"}), ("PATCH", "/checkpoint/v1", {"GET", "DELETE"})],
)
def test_a_wrong_method_gets_405_with_the_allowed_ones(server, method, path, allowed):
    """RFC 9110 15.5.6: a 405 lists the target's methods in Allow (in the error body's shape)."""
    response = httpx.request(method, server.url + path, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=60)
    assert response.status_code == 405, response.text
    assert {m.strip() for m in response.headers["allow"].split(",")} == allowed
    assert response.json()["error"]
