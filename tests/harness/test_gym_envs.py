"""The tasks are registered Gymnasium environments that pass Gymnasium's own checker."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from biadapt.rotations import matrix_to_rot6d  # noqa: E402
from biadapt.tasks import TASK_NAMES  # noqa: E402
from sim_harness.gym_envs import ENV_IDS  # noqa: E402  (registers)
from sim_harness.oracle import oracle_actions  # noqa: E402
from sim_harness.recording import CAPTION_HEIGHT, FilmSettings  # noqa: E402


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
    end = env.render()  # rgb_array: one frame, the end of the step (both views under a caption)
    assert end.dtype == np.uint8 and end.shape == (
        CAPTION_HEIGHT + FilmSettings().view_size,
        2 * FilmSettings().view_size,
        3,
    )
    env.close()


def _oracle_episode(env) -> dict:
    env.reset(seed=4, options={"object": "pen-1"})
    action = np.array([[*a.point, *matrix_to_rot6d(a.rotation)] for a in oracle_actions(env.unwrapped.env)], np.float32)
    return env.step(action)[4]


@pytest.mark.scene
@pytest.mark.subprocess
def test_record_video_writes_an_episode_from_its_start_and_end(tmp_path):
    """RecordVideo keeps one frame per render (the last of a list): under rgb_array an episode
    of one step is its start and its end, each the two views under a caption."""
    import imageio.v2 as imageio
    from gymnasium.wrappers import RecordVideo

    film = FilmSettings(view_size=128)
    env = RecordVideo(
        gym.make("BiAdapt/Uncapping-v0", split="train-test", render_mode="rgb_array", film=film),
        str(tmp_path / "videos"),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    assert _oracle_episode(env)["success"]
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames = list(imageio.get_reader(video).iter_data())
    assert len(frames) == 2 and frames[0].shape == (CAPTION_HEIGHT + 128, 256, 3)
    assert np.abs(frames[0].astype(int) - frames[1].astype(int)).mean() > 1  # the hands moved in


@pytest.mark.scene
@pytest.mark.subprocess
def test_rgb_array_list_films_every_frame_of_the_step(tmp_path):
    """rgb_array_list: the start, then every frame of the interaction (a valid trial runs all
    its steps, so the count is known), which Gymnasium's save_video writes as one MP4."""
    import imageio.v2 as imageio
    from gymnasium.utils.save_video import save_video

    from sim_harness.env import EnvConfig
    from sim_harness.primitive import PrimitiveConfig

    film = FilmSettings(frame_every=12, view_size=128, hold=3)
    env = gym.make(
        "BiAdapt/Uncapping-v0",
        split="train-test",
        render_mode="rgb_array_list",
        film=film,
        config=EnvConfig(dual_check=False),
    )
    info = _oracle_episode(env)
    assert info["valid"] and info["success"]
    frames = env.render()
    assert len(frames) == 1 + film.frames_of_full_trial(PrimitiveConfig().total_steps) and env.render() == []
    save_video(frames, str(tmp_path), fps=env.metadata["render_fps"], name_prefix="uncapping")
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    decoded = list(imageio.get_reader(video).iter_data())
    assert len(decoded) == len(frames) and decoded[0].shape == (CAPTION_HEIGHT + 128, 256, 3)
