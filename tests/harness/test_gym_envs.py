"""The tasks are registered Gymnasium environments that pass Gymnasium's own checker."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from biadapt.rotations import matrix_to_rot6d  # noqa: E402
from biadapt.tasks import TASK_NAMES  # noqa: E402
from sim_harness.gym_envs import ENV_IDS  # noqa: E402  (registers)
from sim_harness.oracle import oracle_actions  # noqa: E402


def test_one_id_per_task():
    assert ENV_IDS == [f"BiAdapt/{t.capitalize()}-v0" for t in TASK_NAMES]
    assert all(env_id in gym.registry for env_id in ENV_IDS)


@pytest.mark.scene
def test_uncapping_passes_the_env_checker_and_scores_a_good_action():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("BiAdapt/Uncapping-v0", split="train-test", render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [w for w in caught if "gymnasium" in w.filename], [str(w.message) for w in caught]

    observation, info = env.reset(seed=4, options={"object": "pen-1"})
    assert env.observation_space.contains(observation) and info["instance_id"] == "pen-001"
    action = np.array([[*a.point, *matrix_to_rot6d(a.rotation)] for a in oracle_actions(env.unwrapped.env)], np.float32)
    assert env.action_space.contains(action)
    _, reward, terminated, truncated, info = env.step(action)
    assert (reward, terminated, truncated, info["valid"]) == (1.0, True, False, True)
    assert env.render().shape == observation["rgb"].shape
    env.close()
