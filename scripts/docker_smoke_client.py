"""The client half of scripts/docker_smoke.sh: talk to the containerised server as a user
would, through ``client.BiAdaptClient``, and fail loudly on any wrong answer.

It makes a real (untrained, default-shaped) checkpoint with the models' own API, imports it
over HTTP, activates it, checks the files landed on the mounted volume, then calls ``/map``
(with an explicit source, so the server needs no supporting set) and ``/propose`` on
synthetic RGB-D observations (numpy-drawn, no SAPIEN anywhere).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

from client import AuthError, BiAdaptClient, UnavailableError, explicit_source
from contract.bundle import pack_checkpoint_dir
from models.checkpoint import save_checkpoint
from models.correspondence.synthetic import synthetic_observation
from models.networks import PerceptionConfig, PerceptionModel

TASK = "unfolding"
VERSION = "smoke-v1"


def check(condition: bool, what: str) -> None:
    if not condition:
        raise SystemExit(f"FAILED: {what}")
    print(f"  ok: {what}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True, help="the container's base URL")
    parser.add_argument("--token", required=True, help="the BIADAPT_TOKEN the container was started with")
    parser.add_argument("--volume", type=Path, required=True, help="host folder mounted on the container's /data")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    with BiAdaptClient(args.url, token=args.token, timeout=120) as client:
        check(client.healthz()["status"] == "ok", "/healthz answers ok")
        try:
            client.readyz()
            check(False, "/readyz says not ready while no checkpoint is active")
        except UnavailableError as err:
            check(True, f"/readyz says not ready while no checkpoint is active ({err})")

        torch.manual_seed(args.seed)
        with tempfile.TemporaryDirectory() as tmp:
            save_checkpoint(
                PerceptionModel(PerceptionConfig(task=TASK)), Path(tmp), {"note": "untrained, docker smoke"}
            )
            bundle = pack_checkpoint_dir(tmp)
        try:
            BiAdaptClient(args.url, timeout=30).import_checkpoint(bundle, "no-token")
            check(False, "an import without the token is refused")
        except AuthError as err:
            check(True, f"an import without the token is refused ({err})")
        imported = client.import_checkpoint(bundle, VERSION).checkpoint
        check(
            imported.name == VERSION and imported.task == TASK,
            f"checkpoint imported through the client ({len(bundle)} bytes)",
        )
        check(client.activate(VERSION).active.get(TASK) == VERSION, f"{VERSION} is the active {TASK} version")
        ready = client.readyz()
        check(ready["ready"] and ready["active"] == {TASK: VERSION}, f"/readyz ready: {ready}")
        stored = sorted(p.name for p in args.volume.rglob("*") if p.is_file())
        check(
            "model.safetensors" in stored and "meta.json" in stored,
            f"the version store is on the mounted volume ({args.volume}: {stored})",
        )

        target = synthetic_observation("syn-pliers", angle=0.5, n_points=2048, seed=args.seed)
        src = synthetic_observation("syn-scissors", angle=0.0, n_points=2048, seed=args.seed + 1)
        kp = src.meta["keypoints_px"]
        source = explicit_source(
            src.rgb, src.depth, src.intrinsics, src.part_mask, kp["base_grip"], kp["moving_grip"], "smoke-source"
        )
        mapped = client.map(
            TASK,
            target.rgb,
            target.depth,
            target.intrinsics,
            target.cam_to_world,
            mask=target.mask,
            points=target.points,
            k=1,
            sources=[source],
            seed=args.seed,
        )  # an object mask, as a robot has
        pair = mapped.pairs[0]
        check(
            mapped.version == VERSION
            and len(mapped.pairs) == 1
            and pair.source_id == "smoke-source"
            and np.allclose(pair.p1, target.points[pair.point_index1]),
            f"/map: a candidate pair on the target cloud (backbone {mapped.backbone})",
        )

        on_pair = client.propose(
            target.points, TASK, candidates=mapped.pairs, n_samples=16, top_k=1, seed=args.seed
        ).actions[0]
        check(
            on_pair.candidate_index == 0
            and np.allclose(on_pair.p1, pair.p1, atol=1e-6)
            and np.allclose(on_pair.R1.T @ on_pair.R1, np.eye(3), atol=1e-5),
            f"/propose on the mapped pair: grippers at it, score {on_pair.score:.3f}",
        )
        ranked = client.propose(target.points, TASK, n_samples=16, top_k=3, seed=args.seed)
        scores = [a.score for a in ranked.actions]
        check(
            ranked.version == VERSION and len(scores) == 3 and scores == sorted(scores, reverse=True),
            f"/propose from the affordance heads: 3 actions ranked by score {[round(x, 3) for x in scores]}",
        )
        check('route="/propose",status="200"' in client.metrics(), "/metrics counts the /propose call")


if __name__ == "__main__":
    main()
