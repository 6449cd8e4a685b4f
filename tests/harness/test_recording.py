"""Recorded episodes are playable MP4s of the right length, and `biadapt replay` re-runs a
logged episode and says so when it does not end as logged."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

imageio = pytest.importorskip("imageio.v2")

from biadapt.cli import build_app  # noqa: E402
from biadapt.tasks import TASK_NAMES  # noqa: E402
from sim_harness.evaluate import PolicySpec, evaluate  # noqa: E402
from sim_harness.primitive import PrimitiveConfig  # noqa: E402
from sim_harness.recording import CAPTION_HEIGHT, FilmSettings, RecordConfig, video_name  # noqa: E402

pytestmark = [pytest.mark.scene, pytest.mark.subprocess]

FILM = FilmSettings(frame_every=24, view_size=128, hold=2)  # cheap: 11 frames of a full trial, 128 px views
FULL_TRIAL = FILM.frames_of_full_trial(PrimitiveConfig().total_steps)


def decoded(path) -> list[np.ndarray]:
    return list(imageio.get_reader(path).iter_data())


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A recorded heuristic evaluation of 4 episodes per task, with the dual check."""
    out = tmp_path_factory.mktemp("videos")
    record = RecordConfig(str(out), film=FILM)
    return out, {task: evaluate(PolicySpec("heuristic"), task, "train-test", 4, record=record) for task in TASK_NAMES}


def test_a_recorded_evaluation_writes_one_playable_mp4_per_episode(recorded):
    out, results = recorded
    rows = [row for result in results.values() for row in result["results"]]
    names = {video_name(row["task"], row["instance_id"], row["seed"], "heuristic") for row in rows}
    assert {p.name for p in out.glob("*.mp4")} == names and len(names) == 4 * len(TASK_NAMES)

    # A valid trial that failed ran all its steps, alone (no re-runs): its length is known.
    single = next(r for r in rows if r["valid"] and not r["raw_success"])
    frames = decoded(out / video_name(single["task"], single["instance_id"], single["seed"], "heuristic"))
    assert len(frames) == FILM.hold + FULL_TRIAL
    assert frames[0].shape == (CAPTION_HEIGHT + 128, 256, 3) and frames[0].dtype == np.uint8
    # A success is followed by the dual check's one-hand re-runs, each ending held on screen.
    checked = next(r for r in rows if r["raw_success"])
    frames = decoded(out / video_name(checked["task"], checked["instance_id"], checked["seed"], "heuristic"))
    assert len(frames) >= FILM.hold + FULL_TRIAL + 2 * FILM.hold


def test_record_every_films_only_every_kth_episode(tmp_path):
    result = evaluate(
        PolicySpec("heuristic"), "uncapping", "train-test", 4, record=RecordConfig(str(tmp_path), every=3, film=FILM)
    )
    rows = {r["index"]: r for r in result["results"]}
    assert sorted(p.name for p in tmp_path.glob("*.mp4")) == sorted(
        video_name("uncapping", rows[i]["instance_id"], rows[i]["seed"], "heuristic") for i in (0, 3)
    )


def _write_log(path, rows):
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    return str(path)


def test_replay_reproduces_a_logged_episode_and_reports_an_altered_one(recorded, tmp_path):
    _, results = recorded
    rows = results["opening"]["results"]
    success = next(r for r in rows if r["success"])
    log = _write_log(tmp_path / "episodes.jsonl", rows)
    runner = CliRunner()
    result = runner.invoke(
        build_app(), ["replay", log, "--episode", str(success["index"]), "--out", str(tmp_path / "ep.mp4"), "--json"]
    )
    assert result.exit_code == 0, result.output
    assert "replayed as logged" in " ".join(result.output.split())
    frames = decoded(tmp_path / "ep.mp4")
    assert len(frames) >= FilmSettings().hold + FilmSettings().frames_of_full_trial(PrimitiveConfig().total_steps)

    # A failure logged as a success (and its joint turn changed): the replay says which fields differ, and fails.
    failure = next(r for r in rows if not r["success"])
    altered = [r | {"success": True, "joint_delta": r["joint_delta"] + 0.01} if r is failure else r for r in rows]
    log = _write_log(tmp_path / "altered.jsonl", altered)
    result = runner.invoke(build_app(), ["replay", log, "--episode", str(failure["index"]), "--out", str(tmp_path)])
    output = " ".join(result.output.split())  # rich wraps long lines
    assert result.exit_code == 1, output
    assert "did not replay as logged" in output and "success: logged True, replayed False" in output
    assert f"joint_delta: logged {failure['joint_delta'] + 0.01!r}, replayed {failure['joint_delta']!r}" in output


def test_replay_refuses_rows_it_cannot_rerun(tmp_path):
    log = _write_log(
        tmp_path / "old.jsonl", [{"index": 0, "instance_id": "pen-1", "seed": 3, "task": "uncapping", "success": True}]
    )
    runner = CliRunner()
    result = runner.invoke(build_app(), ["replay", log, "--episode", "0"])
    assert result.exit_code == 2 and "holds no actions" in " ".join(result.output.split())
    result = runner.invoke(build_app(), ["replay", log, "--episode", "5"])
    assert result.exit_code == 2 and "no episode with index 5" in " ".join(result.output.split())


def test_a_recorded_collection_replays_from_its_interactions(tmp_path):
    """collect --record films the interactions it wants; a collection row replays as logged."""
    from sim_harness.collect import CollectConfig, collect
    from sim_harness.dataset import read_interactions

    config = CollectConfig(task="uncapping", split="train", n_interactions=2, interactions_per_state=2, seed=5)
    collect(config, tmp_path / "data", record=RecordConfig(str(tmp_path / "videos"), every=2, film=FILM))
    records = read_interactions(tmp_path / "data")
    (video,) = (tmp_path / "videos").glob("*.mp4")
    first = records[0]
    assert video.name == video_name(
        "uncapping", first["instance_id"], f"{first['seed'][0]}-0", f"collect-{first['sampler']}"
    )
    result = CliRunner().invoke(
        build_app(),
        [
            "replay",
            str(tmp_path / "data" / "interactions.jsonl"),
            "--episode",
            "1",
            "--out",
            str(tmp_path / "replay.mp4"),
        ],
    )
    assert result.exit_code == 0, result.output
