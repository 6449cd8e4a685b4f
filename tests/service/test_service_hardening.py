"""The defects of issue 13, each reproduced against the real server: forged tasks, unbounded
work, sparse and deeply nested bundles, token matching, ragged and overflowing arrays."""

import io
import json
import os
import subprocess
import sys
import tarfile

import httpx
import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from biadapt.tasks import TASK_NAMES
from client import BiAdaptClient
from contract import schemas
from contract.bundle import pack_bundle
from contract.wire import encode_array
from models.checkpoint import save_checkpoint
from service.local import LocalServer
from service.settings import ServiceSettings
from service.store import VersionStore

from service_helpers import TASK, TOKEN, add_version, observation, tiny_model

AUTH = {"Authorization": f"Bearer {TOKEN}"}
OBS = observation()


def wire(a) -> dict:
    return encode_array(np.asarray(a)).model_dump()


def bundle_with_meta(tmp_path, change_meta=lambda m: None, task: str = TASK, extra_json: str = "") -> bytes:
    """A real checkpoint's bundle, with its meta.json edited by ``change_meta`` (and
    ``extra_json``, '"key": value' text added to the object as it is)."""
    folder = save_checkpoint(tiny_model(task=task), tmp_path / "ckpt")
    meta = json.loads((folder / "meta.json").read_text())
    change_meta(meta)
    text = json.dumps(meta)
    if extra_json:
        text = text[:-1] + ", " + extra_json + "}"
    return pack_bundle({"model.safetensors": (folder / "model.safetensors").read_bytes(), "meta.json": text.encode()})


def post_import(server, bundle: bytes, name: str) -> httpx.Response:
    return httpx.post(
        f"{server.url}/checkpoint/import?name={name}",
        content=bundle,
        headers={**AUTH, "content-type": "application/octet-stream"},
        timeout=60,
    )


def assert_refused(response: httpx.Response, status: int, field: str, *words: str) -> dict:
    assert response.status_code == status, response.text
    body = response.json()
    assert body["field"] == field, body
    for word in words:
        assert word in body["error"], body
    return body


def assert_store_untouched(server, name: str) -> None:
    listing = httpx.get(server.url + "/checkpoint", timeout=30)
    assert listing.status_code == 200 and name not in {v["name"] for v in listing.json()["versions"]}
    assert httpx.get(server.url + "/healthz").status_code == 200


# ------------------------------------------------------------------ 1. forged task
@pytest.mark.parametrize("forged", ["задача", "x\r\nX-Injected: 1", "opening", "Unfolding"])
def test_import_refuses_a_task_that_is_not_the_checkpoints_own(server, tmp_path, forged):
    bundle = bundle_with_meta(tmp_path, lambda m: m.update(task=forged))
    assert_refused(post_import(server, bundle, "forged"), 422, "body", "task")
    assert_store_untouched(server, "forged")


@pytest.mark.server
def test_unreadable_active_entries_are_skipped_logged_and_shown_in_readyz(tmp_path):
    store = VersionStore(tmp_path)
    add_version(store, "good", tiny_model(seed=1), activate=True)
    add_version(store, "forged", tiny_model(task="uncapping", seed=2))
    meta_path = store.versions_dir / "forged" / "meta.json"
    meta_path.write_text(json.dumps({**json.loads(meta_path.read_text()), "task": "opening"}))
    pointer = {TASK: "good", "opening": "forged", "задача": "good", "x\r\nX-Injected: 1": "good", "capping": 7}
    store.pointer.write_text(json.dumps(pointer))
    with LocalServer(ServiceSettings(port=0, checkpoint_dir=tmp_path)) as server:
        health = httpx.get(server.url + "/healthz")
        assert health.status_code == 200 and health.headers["x-biadapt-active"] == f"{TASK}=good"
        assert "x-injected" not in health.headers
        ready = httpx.get(server.url + "/readyz").json()
        assert ready["active"] == {TASK: "good"}
        problems = " ".join(ready["problems"])
        assert "opening" in problems and "forged" in problems and "capping" in problems
        propose = httpx.post(
            server.url + "/propose", json={"points": wire(OBS.points), "task": "opening", "n_samples": 2, "top_k": 1}
        )
        assert propose.status_code == 503


@pytest.mark.server
def test_a_pointer_that_is_not_json_does_not_stop_the_server(tmp_path):
    store = VersionStore(tmp_path)
    add_version(store, "good", tiny_model(seed=1))
    store.pointer.write_text('{"unfolding": "go')
    with LocalServer(ServiceSettings(port=0, checkpoint_dir=tmp_path)) as server:
        assert httpx.get(server.url + "/healthz").status_code == 200
        ready = httpx.get(server.url + "/readyz")
        assert ready.status_code == 503 and "active.json" in " ".join(ready.json()["problems"])


# ------------------------------------------------------------------ 2. bounded work
def propose_body(**changes) -> dict:
    return {"points": wire(OBS.points), "task": TASK, "n_samples": 2, "top_k": 1, **changes}


def test_propose_limits_are_in_the_schema_and_enforced(server):
    many = np.repeat(OBS.points[None, :2], schemas.MAX_CANDIDATES + 1, axis=0).astype(np.float32)
    over = httpx.post(server.url + "/propose", json=propose_body(candidates=wire(many)), timeout=60)
    assert_refused(over, 422, "candidates", str(schemas.MAX_CANDIDATES))
    k = schemas.MAX_PROPOSE_SAMPLES // schemas.MAX_N_SAMPLES + 1
    product = httpx.post(
        server.url + "/propose",
        json=propose_body(candidates=wire(many[:k]), n_samples=schemas.MAX_N_SAMPLES),
        timeout=60,
    )
    assert_refused(product, 422, "n_samples", str(schemas.MAX_PROPOSE_SAMPLES))
    samples = httpx.post(server.url + "/propose", json=propose_body(n_samples=schemas.MAX_N_SAMPLES + 1), timeout=60)
    assert_refused(samples, 422, "n_samples")
    spec = httpx.get(server.url + "/openapi.json").json()["components"]["schemas"]["ProposeRequest"]["properties"]
    assert (
        spec["n_samples"]["maximum"] == schemas.MAX_N_SAMPLES
        and str(schemas.MAX_PROPOSE_SAMPLES) in spec["n_samples"]["description"]
    )


def map_body(**changes) -> dict:
    body = {
        "rgb": wire(OBS.rgb),
        "depth": wire(OBS.depth),
        "intrinsics": wire(OBS.intrinsics),
        "extrinsics": wire(OBS.cam_to_world),
        "mask": wire((OBS.depth > 0).astype(np.uint8)),
        "task": TASK,
        "k": 1,
    }
    return {**body, **changes}


def test_map_limits_are_enforced(server):
    side = schemas.MAX_IMAGE_SIDE + 1
    tall = map_body(
        rgb=wire(np.zeros((side, 4, 3), np.uint8)),
        depth=wire(np.ones((side, 4), np.float32)),
        mask=wire(np.ones((side, 4), np.uint8)),
    )
    assert_refused(httpx.post(server.url + "/map", json=tall, timeout=60), 422, "rgb", str(schemas.MAX_IMAGE_SIDE))
    source = {
        "rgb": wire(OBS.rgb[:8, :8]),
        "depth": wire(OBS.depth[:8, :8]),
        "intrinsics": wire(OBS.intrinsics),
        "mask": wire(np.ones((8, 8), np.uint8)),
        "uv1": [1, 1],
        "uv2": [2, 2],
    }
    sources = map_body(sources=[source] * (schemas.MAX_SOURCES + 1))
    assert_refused(httpx.post(server.url + "/map", json=sources, timeout=60), 422, "sources")
    cloud = map_body(
        points={"dtype": "float32", "shape": [schemas.MAX_POINTS + 1, 3], "data": ""}
    )  # the schema refuses it by its shape
    assert_refused(httpx.post(server.url + "/map", json=cloud, timeout=60), 422, "points", str(schemas.MAX_POINTS))


# ------------------------------------------------------------------ 3. sparse tar
def sparse_member(name: str, real_size: int, stored: bytes) -> bytes:
    """An old-GNU sparse member header (type 'S') claiming ``real_size`` bytes, plus its data."""
    info = tarfile.TarInfo(name)
    info.size, info.type = len(stored), tarfile.GNUTYPE_SPARSE
    header = bytearray(info.tobuf(format=tarfile.GNU_FORMAT))
    header[386:398] = tarfile.itn(real_size - len(stored), 12, tarfile.GNU_FORMAT)  # one chunk at the end
    header[398:410] = tarfile.itn(len(stored), 12, tarfile.GNU_FORMAT)
    header[483:495] = tarfile.itn(real_size, 12, tarfile.GNU_FORMAT)
    header[148:156] = b"        "
    header[148:156] = b"%06o\0 " % sum(header)
    return bytes(header) + stored + b"\0" * (-len(stored) % 512)


def test_a_sparse_member_is_refused_before_anything_is_written(server, tmp_path):
    meta = json.dumps({"format": "biadapt-perception", "task": TASK}).encode()
    regular = tarfile.TarInfo("meta.json")
    regular.size = len(meta)
    body = sparse_member("model.safetensors", 16 * 2**20, b"x" * 512) + regular.tobuf(format=tarfile.GNU_FORMAT) + meta
    body += b"\0" * (-len(meta) % 512) + b"\0" * 1024
    with tarfile.open(fileobj=io.BytesIO(body)) as tar:
        assert tar.getmember("model.safetensors").issparse() and tar.getmember("model.safetensors").size == 16 * 2**20
    assert_refused(post_import(server, body, "sparse"), 422, "body", "sparse")
    assert_store_untouched(server, "sparse")


# ------------------------------------------------------------------ 4. meta.json bounds
@pytest.mark.parametrize("depth", [300, 2000])
def test_deeply_nested_meta_is_refused_and_nothing_is_committed(server, tmp_path, depth):
    bundle = bundle_with_meta(tmp_path, extra_json='"notes": ' + '{"a": ' * depth + "1" + "}" * depth)
    assert_refused(post_import(server, bundle, f"deep{depth}"), 422, "body", "nest")
    assert_store_untouched(server, f"deep{depth}")


def test_oversized_meta_is_refused(server, tmp_path):
    bundle = bundle_with_meta(tmp_path, lambda m: m.update(notes="x" * (schemas.MAX_META_BYTES + 1)))
    assert_refused(post_import(server, bundle, "bigmeta"), 422, "body", str(schemas.MAX_META_BYTES))
    assert_store_untouched(server, "bigmeta")


# ------------------------------------------------------------------ 5. token
@pytest.mark.parametrize("token", ["", "short", "a" * 15])
def test_an_empty_or_short_token_is_refused_at_start(token, monkeypatch):
    with pytest.raises(ValidationError, match="token"):
        ServiceSettings(token=token)
    monkeypatch.setenv("BIADAPT_TOKEN", token)
    with pytest.raises(ValidationError, match="token"):
        ServiceSettings()


@pytest.mark.subprocess
def test_the_server_refuses_to_start_with_a_short_token_and_does_not_echo_it():
    env = {**os.environ, "BIADAPT_TOKEN": "too-short-secre", "BIADAPT_PORT": "0"}
    run = subprocess.run([sys.executable, "-m", "service"], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "BIADAPT_TOKEN" in run.stderr and env["BIADAPT_TOKEN"] not in run.stdout + run.stderr


def test_the_header_is_compared_exactly(server):
    url = server.url + "/checkpoint/v1/activate"
    for header in (
        f"Bearer {TOKEN}".encode() + b"\xa0",
        b"Bearer \xa0",
        f"Bearer  {TOKEN}".encode(),
        f"Bearer {TOKEN[:-1]}".encode(),
    ):
        response = httpx.post(url, headers={"Authorization": header})
        assert response.status_code in (401, 403), (header, response.text)
        assert response.json()["field"] == "authorization"
    assert httpx.post(url, headers={"Authorization": f"bearer {TOKEN}"}).status_code == 200, (
        "the scheme is case-insensitive"
    )
    assert httpx.post(url, headers={"Authorization": f"BEARER {TOKEN}"}).status_code == 200


# ------------------------------------------------------------------ 6. ragged arrays
def adapt_trial(**changes) -> dict:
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
        "interactions": [{**trial, **changes}],
        "steps": 1,
        "activate": False,
    }


@pytest.mark.parametrize(
    "change, field",
    [
        ({"R1": [[1, 0, 0], [0, 1], [0, 0, 1]]}, "interactions.0.R1.1"),
        ({"R2": [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1]]}, "interactions.0.R2.0"),
        ({"R1": [[1, 0, 0], [0, 1, 0]]}, "interactions.0.R1"),
        ({"p1": [0, 0]}, "interactions.0.p1"),
    ],
)
def test_ragged_arrays_are_422_naming_the_field_on_a_kept_connection(server, change, field):
    with httpx.Client(base_url=server.url, headers=AUTH, timeout=60) as http:
        assert_refused(http.post("/adapt", json=adapt_trial(**change)), 422, field)
        assert http.get("/healthz").status_code == 200


# ------------------------------------------------------------------ 7. float32 overflow
def test_values_beyond_float32_are_refused_at_submission(server):
    adapt = httpx.post(server.url + "/adapt", json=adapt_trial(p1=[1e39, 0, 0]), headers=AUTH, timeout=60)
    assert_refused(adapt, 422, "interactions.0.p1", "float32")
    huge = OBS.points.astype(np.float64) * 1e300
    propose = httpx.post(server.url + "/propose", json=propose_body(points=wire(huge)), timeout=60)
    assert_refused(propose, 422, "points", "float32")
    candidates = np.full((1, 2, 3), 1e300)
    propose = httpx.post(server.url + "/propose", json=propose_body(candidates=wire(candidates)), timeout=60)
    assert_refused(propose, 422, "candidates", "float32")


# ------------------------------------------------------------------ export token, error bodies
def test_export_needs_the_token_unless_opened(server, tmp_path):
    assert httpx.get(server.url + "/checkpoint/v1/export").status_code == 401
    with BiAdaptClient(server.url, token=TOKEN) as client:
        assert client.export_checkpoint("v1")[:4]
    store = VersionStore(tmp_path)
    add_version(store, "v1", tiny_model(seed=1))
    with LocalServer(ServiceSettings(port=0, checkpoint_dir=tmp_path, open_export=True)) as opened:
        assert httpx.get(opened.url + "/checkpoint/v1/export").status_code == 200


def test_error_bodies_name_no_internals(server, tmp_path):
    bundle = bundle_with_meta(tmp_path, lambda m: m["config"].update(hidden=48))  # weights no longer fit the config
    body = assert_refused(post_import(server, bundle, "mismatch"), 422, "body", "weights")
    assert ".tmp-" not in body["error"] and str(server.settings.checkpoint_dir) not in body["error"]
    assert "ValueError" not in body["error"], body
    assert_store_untouched(server, "mismatch")


def test_the_schemas_accept_exactly_the_task_vocabulary():
    tasks = TypeAdapter(schemas.TaskName)
    assert [tasks.validate_python(task) for task in TASK_NAMES] == list(TASK_NAMES)
    for wrong in ("Unfolding", "pouring", ""):
        with pytest.raises(ValidationError):
            tasks.validate_python(wrong)
