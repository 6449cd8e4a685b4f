"""At test time a learned policy sends only what a robot has: recorded on the wire.

A recording proxy on loopback sits between the harness and a real served model; real SAPIEN
episodes (evaluation and the adaptation loop) run through it, and every /map and /propose
body is checked for simulator ground truth: part labels, a mask with values above 1, or any
category, instance or joint information.
"""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import numpy as np
import pytest

from client import BiAdaptClient
from contract.wire import WireArray, decode_array
from experiments.adaptation import AdaptConfig, InteractionLog, explore
from sim_harness.assets import list_categories
from sim_harness.evaluate import PolicySpec, evaluate

TASK = "uncapping"
PRIVILEGED_KEYS = {"part_mask", "point_parts", "parts", "meta", "category", "instance", "instance_id", "joint", "joint_q",
                   "joint_value", "keypoints", "keypoints_px", "keypoints_world", "grasps", "pose", "camera"}


class RecordingProxy:
    """Forwards every request to ``upstream`` and keeps (method, path, JSON body)."""

    def __init__(self, upstream: str):
        self.requests: list[tuple[str, str, object]] = []
        proxy = self

        class Handler(BaseHTTPRequestHandler):
            def _forward(self):
                body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
                proxy.requests.append((self.command, self.path, json.loads(body) if body else None))
                headers = {k: v for k, v in self.headers.items() if k.lower() in ("authorization", "content-type")}
                answer = httpx.request(self.command, upstream + self.path, content=body, headers=headers, timeout=120)
                self.send_response(answer.status_code)
                self.send_header("Content-Type", answer.headers.get("content-type", "application/json"))
                self.send_header("Content-Length", str(len(answer.content)))
                self.end_headers()
                self.wfile.write(answer.content)

            do_GET = do_POST = do_DELETE = _forward

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> "RecordingProxy":
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()


def _privileged_findings(value, path: str, names: set[str]) -> list[str]:
    """Where ``value`` (a JSON body) carries ground truth; WireArray data is checked as arrays."""
    found = []
    if isinstance(value, dict):
        if set(value) == {"dtype", "shape", "data"}:
            if path.rsplit(".", 1)[-1] == "mask":
                mask = decode_array(WireArray(**value), path)
                if mask.max(initial=0) > 1:
                    found.append(f"{path}: values up to {int(mask.max())} (part labels)")
            return found
        for key, item in value.items():
            if key.lower() in PRIVILEGED_KEYS or any(n in key.lower() for n in ("part", "joint", "instance", "category")):
                found.append(f"{path}.{key}: privileged field")
            found += _privileged_findings(item, f"{path}.{key}", names)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found += _privileged_findings(item, f"{path}.{i}", names)
    elif isinstance(value, str) and any(n in value.lower() for n in names):
        found.append(f"{path}: names an object ({value!r})")
    return found


def test_the_findings_catch_what_the_old_client_sent(env):
    """The check itself: a body with the part mask and a category is flagged."""
    observation, _ = env.reset(seed=3, options={"object": "pen-1", "task": TASK})
    from contract.wire import encode_array

    body = {"mask": encode_array(observation.part_mask).model_dump(), "task": TASK, "note": "pen-1"}
    found = _privileged_findings(body, "body", set(list_categories()))
    assert any("part labels" in f for f in found) and any("names an object" in f for f in found)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, tiny_server, env):
    """Requests sent by Ours and DualAfford in evaluation episodes and by the adaptation loop."""
    root = tmp_path_factory.mktemp("privileged")
    with tiny_server(root, TASK) as (url, token), RecordingProxy(url) as proxy:
        for policy in ("ours", "dualafford"):
            evaluate(PolicySpec(policy, proxy.url), TASK, "novel-unseen", 2)
        with BiAdaptClient(proxy.url, token=token, timeout=120) as client:
            explore(client, env, TASK, "mapped", AdaptConfig(budget=2, k_candidates=2, n_samples=4), InteractionLog(root / "log"))
        yield proxy.requests


def test_learned_policies_send_nothing_privileged(recorded):
    sent = [(m, p, b) for m, p, b in recorded if p in ("/map", "/propose")]
    paths = [p for _, p, _ in sent]
    assert paths.count("/map") == 4 and paths.count("/propose") == 6  # 2 Ours + 2 loop maps; 2 + 2 + 2 proposals
    names = set(list_categories())
    for method, path, body in sent:
        assert not _privileged_findings(body, path, names), _privileged_findings(body, path, names)
    masks = [decode_array(WireArray(**b["mask"]), "mask") for _, p, b in sent if p == "/map"]
    assert all(m.dtype == np.bool_ and m.any() for m in masks)
