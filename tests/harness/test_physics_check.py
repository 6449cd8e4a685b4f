"""``biadapt check physics``: its JSON shape, and that its agreement is measured, not assumed."""

import json
import subprocess
import sys

import pytest

from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, run_episode
from sim_harness.physics_check import check_episodes, outcome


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
