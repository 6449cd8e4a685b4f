"""``biadapt bench collect``: our collection throughput against a DualAfford-like protocol.

Ours: one long-lived process per core, one render per object state, 20 interactions per
state restored from a physics snapshot, 270 steps per interaction.  Rates count valid
interactions; the first is over the whole run, process start-up and SAPIEN's first-frame
shader compilation included, the steady-state one from the first finished state on.  DualAfford-like: a fresh
Python process per trial that imports SAPIEN, builds the scene, renders, and runs the
interaction with DualAfford's step counts (about 5,500 steps, here at our 240 Hz).
With ``backend="ray"`` the same collection also runs on Ray actors in the same call, so the
two engines' rates are measured side by side under the same load.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time

from sim_harness.pool import Backend

DUALAFFORD_STEPS = {"approach_steps": 2000, "close_steps": 500, "pull_steps": 2500, "settle_steps": 500}
BENCH_TASK = "uncapping"


def timed_collection(interactions: int, workers: int, backend: Backend) -> dict:
    """One benchmark collection: valid interactions, wall time, start-up and both rates."""
    from sim_harness.collect import CollectConfig, collect

    config = CollectConfig(
        task=BENCH_TASK,
        split="train",
        n_interactions=interactions,
        interactions_per_state=20,
        workers=workers,
        seed=123,
    )
    first_state: dict = {}  # when the first state came back: start-up (imports, shader compilation) is behind us

    def note_first(done, total, n, valid):
        if n:  # the first call (n = 0) only positions a resumed progress bar
            first_state.setdefault("t", time.perf_counter())
            first_state.setdefault("valid", valid)

    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        counts = collect(config, tmp, progress=note_first, backend=backend)
    finished = time.perf_counter()
    return {
        "interactions": counts["interactions"],
        "valid": counts["valid"],
        "seconds": finished - started,
        "per_s": counts["valid"] / (finished - started),
        "steady_per_s": (counts["valid"] - first_state["valid"]) / max(finished - first_state["t"], 1e-9),
        "startup_seconds": first_state["t"] - started,
    }


def bench_collect(
    interactions: int = 1000, baseline_trials: int = 4, workers: int = 1, backend: Backend = Backend()
) -> dict:
    process = timed_collection(interactions, workers, Backend())
    ours = process["per_s"] / workers

    started = time.perf_counter()
    valid = 0
    for trial in range(baseline_trials):
        out = subprocess.run(
            [sys.executable, "-m", "sim_harness.bench", str(trial)], capture_output=True, text=True, check=True
        )
        valid += json.loads(out.stdout.strip().splitlines()[-1])["valid"]
    baseline_seconds = time.perf_counter() - started
    theirs = max(valid, 1) / baseline_seconds  # at least one, so the ratio stays finite
    result = {
        "task": BENCH_TASK,
        "workers": workers,
        "interactions": process["interactions"],
        "valid": process["valid"],
        "seconds": round(process["seconds"], 3),
        "interactions_per_s_per_core": round(ours, 2),  # valid ones, start-up included
        "steady_state_per_s_per_core": round(
            process["steady_per_s"] / workers, 2
        ),  # after the first state (renderer warm)
        "startup_seconds": round(process["startup_seconds"], 2),
        "dualafford_protocol_trials": baseline_trials,
        "dualafford_protocol_valid": valid,
        "dualafford_protocol_seconds_per_trial": round(baseline_seconds / baseline_trials, 3),
        "dualafford_protocol_steps_per_trial": sum(DUALAFFORD_STEPS.values()),
        "dualafford_protocol_per_s": round(theirs, 4),
        "speedup_vs_dualafford_protocol": round(ours / theirs, 1),
    }
    if backend.name == "ray":  # the same collection on Ray actors, right after the process pool's
        ray = timed_collection(interactions, workers, backend)
        if ray["valid"] != process["valid"]:
            raise RuntimeError(f"Ray collected {ray['valid']} valid interactions, the process pool {process['valid']}")
        result |= {
            "ray_seconds": round(ray["seconds"], 3),
            "ray_interactions_per_s_per_core": round(ray["per_s"] / workers, 2),
            "ray_steady_state_per_s_per_core": round(ray["steady_per_s"] / workers, 2),
            "ray_startup_seconds": round(ray["startup_seconds"], 2),
            "ray_vs_process_pool": round(ray["per_s"] / process["per_s"], 2),
        }
    return result


def _one_fresh_trial(trial: int) -> dict:
    """What one DualAfford-style subprocess does: everything from scratch, one trial."""
    import numpy as np

    from sim_harness.collect import CollectConfig, plan_states
    from sim_harness.env import BimanualEnv, EnvConfig
    from sim_harness.primitive import PrimitiveConfig
    from sim_harness.sampling import sample_interaction

    # The collector's first state and its trial number ``trial``: the same interaction.
    job = plan_states(CollectConfig(task=BENCH_TASK, n_interactions=20, seed=123))[0]
    env = BimanualEnv(EnvConfig(primitive=PrimitiveConfig(**DUALAFFORD_STEPS)))
    observation, _ = env.reset(seed=job.state_seed, options={"object": job.instance_id, "task": BENCH_TASK})
    assert observation is not None  # EnvConfig renders by default
    pair, _, _ = sample_interaction(env, observation, np.random.default_rng([job.state_seed, trial]), job.sampling)
    _, _, _, _, info = env.step(pair)
    return {"valid": int(info["valid"])}


if __name__ == "__main__":
    print(json.dumps(_one_fresh_trial(int(sys.argv[1]))))
