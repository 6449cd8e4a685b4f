"""``biadapt check physics``: its JSON shape, and that its agreement is measured, not assumed."""

import gzip
import json
import subprocess
import sys

import numpy as np
import pytest

from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes, run_episode
from sim_harness.physics_check import check_episodes, check_physics, outcome, replayed_episodes


@pytest.mark.scene
@pytest.mark.subprocess
def test_check_physics_cli_prints_agreement_per_task_computed_from_the_episodes(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "biadapt.cli",
            "check",
            "physics",
            "--episodes",
            "2",
            "--tasks",
            "uncapping",
            "--out",
            str(tmp_path / "report.json"),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    brief = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(brief["tasks"]) == {"uncapping"} and brief["tasks"]["uncapping"]["episodes"] == 2
    assert brief["min_agreement"] == brief["tasks"]["uncapping"]["agreement"]
    assert (
        brief["physics"]["more"]["solver_position_iterations"]
        == 4 * brief["physics"]["chosen"]["solver_position_iterations"]
    )
    rows = json.loads((tmp_path / "report.json").read_text())["episodes"]["uncapping"]
    for row in rows:  # the same flag is the comparison of the two runs' outcomes
        assert row["same"] == (outcome(row["chosen"]) == outcome(row["more"]))
    assert brief["tasks"]["uncapping"]["agreement"] == sum(r["same"] for r in rows) / len(rows)
    # The "chosen" side is the harness as evaluations run it: the same episodes in-process agree.
    env = BimanualEnv(EnvConfig(render=False))
    for row, episode in zip(rows, check_episodes("uncapping", 2), strict=True):
        info = run_episode(env, build_policy(PolicySpec("heuristic")), episode)
        assert row["chosen"] == {
            "instance_id": episode.instance_id,
            "seed": episode.seed,
            **{k: info[k] for k in row["chosen"] if k not in ("instance_id", "seed")},
        }


def test_outcomes_differ_when_success_validity_or_relabel_differ():
    success = {"success": True, "valid": True, "raw_success": True}
    relabelled = {"success": False, "valid": True, "raw_success": True}
    failure = {"success": False, "valid": True, "raw_success": False}
    invalid = {"success": False, "valid": False, "raw_success": False}
    assert len({outcome(o) for o in (success, relabelled, failure, invalid)}) == 4


def test_check_episodes_cycle_the_three_evaluation_splits():
    episodes = check_episodes("uncapping", 6)
    assert [e.index for e in episodes] == list(range(6))
    categories = [e.instance_id.split("-")[0] for e in episodes]
    assert categories[1] == categories[2] == "marker" and categories[0] in (
        "pen",
        "usb",
    )  # train-test, then the novel ones


@pytest.mark.subprocess
def test_check_physics_cli_refuses_an_unknown_task():
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "check", "physics", "--tasks", "bogus"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2 and "--tasks" in out.stderr and "Traceback" not in out.stderr


def test_a_finer_time_step_keeps_the_motion_in_time():
    from sim_harness.physics_check import refined
    from sim_harness.primitive import PrimitiveConfig
    from sim_harness.scene import PhysicsConfig

    base, fine = PrimitiveConfig(), PrimitiveConfig().for_timestep(1 / 480)
    assert fine.total_steps == 2 * base.total_steps and fine.contact_check_every == 2 * base.contact_check_every
    assert PrimitiveConfig().for_timestep(1 / 240) == base
    with pytest.raises(ValueError, match="whole number"):
        base.for_timestep(1 / 300)
    assert refined(PhysicsConfig(), 2, "timestep").timestep == PhysicsConfig().timestep / 2
    assert (
        refined(PhysicsConfig(), 2, "timestep").solver_position_iterations == PhysicsConfig().solver_position_iterations
    )


@pytest.mark.scene
@pytest.mark.subprocess
def test_check_physics_refines_the_time_step_on_request(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "biadapt.cli",
            "check",
            "physics",
            "--episodes",
            "1",
            "--tasks",
            "uncapping",
            "--refine",
            "timestep",
            "--factor",
            "2",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    brief = json.loads(out.stdout.strip().splitlines()[-1])
    assert (
        brief["refine"] == "timestep"
        and brief["physics"]["more"]["timestep"] == brief["physics"]["chosen"]["timestep"] / 2
    )


@pytest.mark.subprocess
def test_check_physics_refuses_a_rate_the_primitive_cannot_keep():
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "check", "physics", "--rate", "300"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and "multiple of 240" in out.stderr


def test_check_episodes_can_leave_novel_unseen_out():
    """A setting is chosen on train-test and novel-seen episodes only: none of the test split."""
    episodes = check_episodes("uncapping", 6, splits=("train-test", "novel-seen"))
    unseen = {e.instance_id for e in plan_episodes("uncapping", "novel-unseen", 10, 0)}
    assert len(episodes) == 6 and not unseen & {e.instance_id for e in episodes}
    with pytest.raises(ValueError, match="splits must be some of"):
        check_episodes("uncapping", 2, splits=("novel-unsen",))


@pytest.mark.scene
def test_replay_reruns_the_recorded_actions_not_a_policy(tmp_path):
    """Recorded episodes rerun with their own actions: one as recorded reproduces its record,
    one whose actions were moved 0.3 m up (the hands close on air) fails, whatever the oracle
    would have done; tasks without records are left out."""
    env = BimanualEnv(EnvConfig(render=False))
    oracle = build_policy(PolicySpec("oracle"))
    rows = [run_episode(env, oracle, episode) for episode in check_episodes("uncapping", 2)]
    assert rows[1]["success"]  # the oracle's grasps succeed here, so the moved copy's failure is the move's
    rows[1] = rows[1] | {f"p{k}": (np.asarray(rows[1][f"p{k}"]) + [0, 0, 0.3]).tolist() for k in (1, 2)}
    path = tmp_path / "records.jsonl.gz"
    path.write_bytes(gzip.compress("".join(json.dumps(r) + "\n" for r in rows).encode()))

    report = check_physics(["uncapping", "opening"], None, replay=[path])

    assert set(report["tasks"]) == {"uncapping"} and report["policy"] == "replay"
    first, moved = report["episodes"]["uncapping"]
    assert first["source"] == {"file": path.name, "index": 0, "success": rows[0]["success"]}
    assert {k: first["chosen"][k] for k in ("success", "valid", "joint_delta")} == {
        k: rows[0][k] for k in ("success", "valid", "joint_delta")
    }
    assert not moved["chosen"]["success"] and not moved["more"]["success"]


def test_replay_refuses_records_that_hold_no_actions(tmp_path):
    path = tmp_path / "collection.jsonl"
    path.write_text(json.dumps({"task": "uncapping", "instance_id": "pen-0", "seed": 1}) + "\n")
    with pytest.raises(ValueError, match="lacks p1, R1, p2, R2"):
        replayed_episodes([path], ["uncapping"])


@pytest.mark.subprocess
@pytest.mark.parametrize(
    "args, field",
    [
        (["--replay", "/nonexistent/records.jsonl"], "--replay"),
        (["--splits", "novel-seen,test"], "--splits"),
    ],
)
def test_check_physics_cli_refuses_bad_input_naming_the_option(args, field):
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "check", "physics", *args], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 2 and field in out.stderr and "Traceback" not in out.stderr


@pytest.mark.subprocess
def test_check_physics_cli_refuses_a_file_without_episode_records(tmp_path):
    path = tmp_path / "collection.jsonl"
    path.write_text(json.dumps({"task": "uncapping", "instance_id": "pen-0", "seed": 1}) + "\n")
    out = subprocess.run(
        [sys.executable, "-m", "biadapt.cli", "check", "physics", "--replay", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2 and "lacks p1, R1, p2, R2" in out.stderr and "Traceback" not in out.stderr
