"""The Ray backend runs the same pool protocol as the process pool: same seeds, same records.

One local Ray (2 CPUs) for the module; each pool starts its own actors (scene + renderer),
so the pools are kept few and small: every actor or worker process compiles shaders once.
"""

import json
import sys

import pytest

ray = pytest.importorskip("ray")

from sim_harness.collect import CollectConfig, collect  # noqa: E402
from sim_harness.evaluate import PolicySpec, evaluate  # noqa: E402
from sim_harness.pool import Backend  # noqa: E402

pytestmark = [pytest.mark.scene, pytest.mark.subprocess]

RAY = Backend("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _records(folder):
    rows = [json.loads(line) for line in (folder / "interactions.jsonl").read_text().splitlines()]
    return sorted(rows, key=lambda r: r["id"])


def test_ray_collection_and_evaluation_match_the_process_pool(local_ray, tmp_path):
    config = CollectConfig(task="uncapping", n_interactions=4, interactions_per_state=2, workers=2, seed=3)
    collect(config, tmp_path / "process")
    collect(config, tmp_path / "ray", backend=RAY)
    on_process, on_ray = _records(tmp_path / "process"), _records(tmp_path / "ray")
    assert len(on_ray) == 4 and len({r["obs_id"] for r in on_ray}) == 2
    assert on_ray == on_process

    spec = PolicySpec("heuristic")  # one worker each: the default backend then runs in this process
    by_process = evaluate(spec, "capping", "train-test", 3, workers=1, seed=1)
    by_ray = evaluate(spec, "capping", "train-test", 3, workers=1, seed=1, backend=RAY)
    assert [r["index"] for r in by_ray["results"]] == [0, 1, 2]
    assert by_ray == by_process
    assert ray.is_initialized()  # a Ray the caller started is left running


def test_ray_workers_do_not_import_torch(local_ray):
    @ray.remote
    def harness_modules():  # what a collection or evaluation actor imports, beside Ray's own worker
        import sim_harness.collect
        import sim_harness.env
        import sim_harness.evaluate
        import sim_harness.heuristic
        import sim_harness.remote_policy  # noqa: F401

        return sorted({m.split(".")[0] for m in sys.modules})

    loaded = ray.get(harness_modules.remote())
    assert "sapien" in loaded and "torch" not in loaded
