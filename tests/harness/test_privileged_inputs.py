"""At test time a learned policy sends only what a robot has: recorded on the wire, and by value.

A recording proxy on loopback sits between the harness and a real served model; real SAPIEN
episodes (evaluation of every learned method, and the adaptation loop) run through it. Every
/map and /propose body is checked for simulator ground truth (part labels, a mask with values
above 1, any category, instance or joint information); the candidates sent to /propose must be
exactly what /map answered just before (not, say, the annotated grasps sent as numbers); and
the episodes rerun with the asset's annotations moved give the same rows, while the oracle,
which reads them, changes.
"""

from __future__ import annotations

import dataclasses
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
from sim_harness.env import BimanualEnv
from sim_harness.evaluate import PolicySpec, build_policy, evaluate, plan_episodes, run_episode
from sim_harness.remote_policy import LEARNED_POLICIES

TASK = "uncapping"
SPLIT, EPISODES = "novel-unseen", 2
PRIVILEGED_KEYS = {
    "part_mask",
    "point_parts",
    "parts",
    "meta",
    "category",
    "instance",
    "instance_id",
    "joint",
    "joint_q",
    "joint_value",
    "keypoints",
    "keypoints_px",
    "keypoints_world",
    "grasps",
    "pose",
    "camera",
}


class RecordingProxy:
    """Forwards every request to ``upstream`` and keeps (method, path, JSON body, JSON answer)."""

    def __init__(self, upstream: str):
        self.requests: list[tuple[str, str, object, object]] = []
        proxy = self

        class Handler(BaseHTTPRequestHandler):
            def _forward(self):
                body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
                headers = {k: v for k, v in self.headers.items() if k.lower() in ("authorization", "content-type")}
                answer = httpx.request(self.command, upstream + self.path, content=body, headers=headers, timeout=120)
                is_json = answer.headers.get("content-type", "").startswith("application/json")
                proxy.requests.append(
                    (self.command, self.path, json.loads(body) if body else None, answer.json() if is_json else None)
                )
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

    def __enter__(self) -> RecordingProxy:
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
            if key.lower() in PRIVILEGED_KEYS or any(
                n in key.lower() for n in ("part", "joint", "instance", "category")
            ):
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


def _scrambled(asset):
    """The asset's annotations, which a cheating policy could read, moved: each grasp 5 cm back
    along its approach (the fingers would close on air), keypoints 5 cm up, the names changed.
    The joint (what the physics and the score use) is the object's own."""
    back = {
        role: dataclasses.replace(g, point=list(np.asarray(g.point) - 0.05 * np.asarray(g.approach)))
        for role, g in asset.grasps.items()
    }
    up = {
        name: dataclasses.replace(k, xyz=list(np.asarray(k.xyz) + [0.0, 0.0, 0.05]))
        for name, k in asset.keypoints.items()
    }
    return dataclasses.replace(asset, grasps=back, keypoints=up, category="scrambled", instance_id="scrambled-0")


class ScrambledAnnotationsEnv(BimanualEnv):
    """Resets as usual (same scene, same picture), then hands out the scrambled asset."""

    def reset(self, seed=None, options=None):
        result = super().reset(seed=seed, options=options)
        self.asset = self.sim.asset = _scrambled(self.asset)
        return result


@pytest.fixture(scope="module")
def served(tmp_path_factory, tiny_server):
    with tiny_server(tmp_path_factory.mktemp("privileged"), TASK) as running:
        yield running


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, served, env):
    """Requests (with answers) of every learned method's evaluation episodes and of the
    adaptation loop, and each method's episode rows."""
    url, token = served
    rows = {}
    with RecordingProxy(url) as proxy:
        for policy in LEARNED_POLICIES:
            rows[policy] = evaluate(PolicySpec(policy, proxy.url), TASK, SPLIT, EPISODES)["results"]
        with BiAdaptClient(proxy.url, token=token, timeout=120) as client:
            explore(
                client,
                env,
                TASK,
                "mapped",
                AdaptConfig(budget=2, k_candidates=2, n_samples=4),
                InteractionLog(tmp_path_factory.mktemp("log")),
            )
        yield proxy.requests, rows


def test_learned_policies_send_nothing_privileged(recorded):
    requests, _ = recorded
    sent = [(m, p, b) for m, p, b, _ in requests if p in ("/map", "/propose")]
    paths = [p for _, p, _ in sent]
    assert (
        paths.count("/map") == 4 and paths.count("/propose") == 8
    )  # 2 Ours + 2 loop maps; 2 per method + 2 loop proposals
    names = set(list_categories())
    for _, path, body in sent:
        assert not _privileged_findings(body, path, names), _privileged_findings(body, path, names)
    masks = [decode_array(WireArray(**b["mask"]), "mask") for _, p, b in sent if p == "/map"]
    assert all(m.dtype == np.bool_ and m.any() for m in masks)


def test_propose_gets_exactly_the_candidates_map_answered(recorded):
    """Candidates travel as numbers: they must be the preceding /map answer's pairs, bit for bit
    (a client that sent the annotated grasps instead would pass the field-name check)."""
    requests, _ = recorded
    calls = [(p, b, a) for _, p, b, a in requests if p in ("/map", "/propose")]
    with_candidates = 0
    for i, (path, body, _) in enumerate(calls):
        if path != "/propose" or body.get("candidates") is None:
            continue
        before, _, answer = calls[i - 1]
        assert before == "/map", f"/propose {i} sent candidates that no /map answered"
        mapped = np.array([[pair["p1"], pair["p2"]] for pair in answer["pairs"]], dtype=np.float32)
        sent = decode_array(WireArray(**body["candidates"]), "candidates")
        assert sent.shape == mapped.shape and np.array_equal(sent, mapped)
        with_candidates += 1
    assert with_candidates == 4  # every /map was followed by its /propose
    assert (
        sum(1 for p, b, _ in calls if p == "/propose" and b.get("candidates") is None) == 4
    )  # DualAfford, M-Where2Act


def test_moved_annotations_change_no_learned_methods_rows(recorded, served):
    """The same episodes on a scrambled asset: every learned method's rows are unchanged; the
    oracle, which reads the annotations, is not (so the scrambling bites)."""
    url, _ = served
    _, rows = recorded
    episodes = plan_episodes(TASK, SPLIT, EPISODES)
    scrambled = ScrambledAnnotationsEnv()
    for policy in LEARNED_POLICIES:
        again = [run_episode(scrambled, build_policy(PolicySpec(policy, url)), e) for e in episodes]
        assert again == rows[policy], policy
    oracle = evaluate(PolicySpec("oracle"), TASK, SPLIT, EPISODES)["results"]
    fooled = [run_episode(scrambled, build_policy(PolicySpec("oracle")), e) for e in episodes]
    assert all(a["joint_delta"] != b["joint_delta"] for a, b in zip(oracle, fooled, strict=True))
