"""A collection's environment travels as one ``EnvConfig``; dataset.json records it by the
two switches it always recorded, in the same bytes (they enter the data's fingerprint)."""

import json

import numpy as np
import pytest

from sim_harness.collect import CollectConfig, _config_json
from sim_harness.env import EnvConfig, robot_env_config
from sim_harness.scene import PhysicsConfig

# dataset.json's "config" as harness 4's paper-cpu run wrote it (runs/paper-cpu-h4/seed-0/data/opening).
WRITTEN_BEFORE = """{
  "task": "opening",
  "split": "train",
  "interactions_per_state": 20,
  "workers": 2,
  "seed": 0,
  "dual_check": true,
  "sampling": {
    "tilt_std_deg": 25.0,
    "part_bias": 0.7,
    "guided_fraction": 0.5,
    "guided_radius": 0.04,
    "guided_tilt_deg": 15.0,
    "guided_roll_deg": 25.0
  },
  "depth_noise": false,
  "instances": []
}"""


def test_dataset_json_records_the_environment_as_before():
    config = CollectConfig(task="opening", workers=2)
    assert config.env == EnvConfig()
    assert json.dumps(_config_json(config), indent=2) == WRITTEN_BEFORE
    noisy = _config_json(CollectConfig(task="opening", env=robot_env_config(depth_noise=True, dual_check=False)))
    assert (noisy["depth_noise"], noisy["dual_check"]) == (True, False)
    assert list(noisy) == list(json.loads(WRITTEN_BEFORE))


def test_an_environment_the_switches_cannot_describe_is_refused():
    with pytest.raises(ValueError, match="dataset.json records it by those two switches"):
        CollectConfig(task="opening", env=EnvConfig(physics=PhysicsConfig(solver_position_iterations=10)))


@pytest.mark.scene
def test_a_collection_with_depth_noise_records_it_and_observes_through_it(tmp_path):
    from sim_harness.collect import collect

    config = CollectConfig(task="uncapping", n_interactions=1, interactions_per_state=1, env=robot_env_config(True))
    collect(config, tmp_path)
    assert json.loads((tmp_path / "dataset.json").read_text())["config"]["depth_noise"] is True
    (observation,) = (tmp_path / "observations").iterdir()
    with np.load(observation) as z:
        mask, depth = z["mask"], z["depth"]
    silent = mask & (depth == 0)  # exact depth reads everywhere on the object
    assert 0.01 < silent.sum() / mask.sum() < 0.5  # the sensor's edges read nothing


def test_a_collection_resumes_only_with_the_settings_it_started_with(tmp_path):
    """Appending with another environment or seed would mix two kinds of data: refused, the
    folder untouched; another worker count is only where the work runs: accepted."""
    from sim_harness.dataset import DatasetMismatch, DatasetWriter

    def header(config: CollectConfig) -> dict:
        return {"task": config.task, "split": config.split, "n_points": 8192, "config": _config_json(config)}

    DatasetWriter(tmp_path, header(CollectConfig(task="opening", workers=2)))
    written = (tmp_path / "dataset.json").read_bytes()
    DatasetWriter(tmp_path, header(CollectConfig(task="opening", workers=1)))
    for other in (
        CollectConfig(task="opening", env=robot_env_config(depth_noise=True)),
        CollectConfig(task="opening", seed=1),
    ):
        with pytest.raises(DatasetMismatch, match="depth_noise=False|seed=0"):
            DatasetWriter(tmp_path, header(other))
    assert (tmp_path / "dataset.json").read_bytes() == written
